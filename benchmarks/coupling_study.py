"""The paper's compression test (section 5) under each coupling scheme.

Constant relaxation (the paper's eqs. 25-26, a few alpha/beta values), Aitken, IQN-ILS and
the condensed mode (the BEM's F = F0 + K u inside the DEM/FEM loop), each run of the
built-in ``compression`` model printing iterations, DEM/FEM solves, explicit steps, wall time
of the coupling and of the whole run, and the mean and max relative error of u_y along the
axis against u_y = -p y / E.

    python benchmarks/coupling_study.py [--set KEY=VALUE ...] [--max-iterations 60]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from bemdem.model.load import load_model
from bemdem.runner import run_model

SCHEMES = [
    ("constant a=1.0 b=1.0", "{type: constant, alpha: 1.0}", 1.0),
    ("constant a=0.7 b=1.0", "{type: constant, alpha: 0.7}", 1.0),
    ("constant a=0.5 b=1.0", "{type: constant, alpha: 0.5}", 1.0),
    ("constant a=0.5 b=0.5", "{type: constant, alpha: 0.5}", 0.5),
    ("aitken", "{type: aitken}", 1.0),
    ("iqn-ils", "{type: iqn-ils}", 1.0),
    ("condensed", None, 1.0),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], help="model override KEY=VALUE")
    ap.add_argument("--max-iterations", type=int, default=60)
    args = ap.parse_args()
    print(f"{'scheme':22s} {'conv':>5s} {'iter':>5s} {'solves':>6s} {'steps':>7s} "
          f"{'coupling s':>10s} {'run s':>7s} {'mean err':>9s} {'max err':>9s}")
    for label, acc, beta in SCHEMES:
        over = [*args.set, f"coupling.max_iterations={args.max_iterations}",
                f"coupling.beta={beta}"]
        over += ["coupling.mode=condensed"] if acc is None else [f"coupling.accelerator={acc}"]
        model = load_model("compression", over)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            s = run_model(model, Path(tmp), quiet=True)
            wall = time.perf_counter() - t0
        c = s.get("coupling", {})
        lower = s["subdomains"].get("lower", {})
        if acc is None:
            solves, its = 1, 0
        else:
            solves, its = c.get("solves", {}).get("lower", 0), s.get("iterations", 0)
        v = s.get("validation") or {}
        print(f"{label:22s} {str(s.get('converged')):>5s} {its:5d} {solves:6d} "
              f"{lower.get('steps', 0):7d} {s['timings'].get('coupling', 0):10.2f} {wall:7.2f} "
              f"{v.get('mean_relative_error', float('nan')):9.2e} "
              f"{v.get('max_relative_error', float('nan')):9.2e}")


if __name__ == "__main__":
    main()
