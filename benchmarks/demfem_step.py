"""The cost of one DEM/FEM step against its parts' own steps (issue 18).

The compression default (``bemdem run``: a square lattice of bonded discs under an FEM
zone, Lagrange tie) is built with the disc radius divided by ``f`` (about ``400 f^2`` discs),
and three things are timed in the same run, alternately, best of ``--repeats``:

- ``system``: :meth:`DemFemSystem.step <bemdem.demfem.system.DemFemSystem.step>` (DEM,
  FEM and the tie);
- ``dem``: the system's own DEM stepped alone (:meth:`Simulation.step
  <bemdem.dem.simulation.Simulation.step>`, the same discs and bonds);
- ``fem``: its FEM zone stepped alone (:meth:`FemModel.step
  <bemdem.fem.explicit.FemModel.step>`).

It prints ``discs bonds nodes tied system_us dem_us fem_us ratio`` with ``ratio =
system / (dem + fem)`` (the target: at most 2) and the load average before and after.  All
on one thread unless ``--threads`` says otherwise (the machine is shared; the system also
runs small models on one thread).  The states stepped are the built ones under the full
load (a transient, as in a coupled solve).

Run: ``python benchmarks/demfem_step.py [--factors 1 2 4 8 16] [--seconds 1.0]
[--repeats 3] [--threads 1]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numba

import bemdem
from bemdem.runner.build import build

BASE_RADIUS = 0.0125


def _system(factor: float):
    model = bemdem.load_model("compression", [
        f"subdomains.lower.dem.packing.radius={BASE_RADIUS / factor!r}"])
    built = build(model, force=True)
    return next(iter(built.dems.values())).system


def _per_step(advance, seconds: float, repeats: int) -> float:
    """Best time of one step [s] over ``repeats`` runs of about ``seconds`` each."""
    advance(2)
    t0 = time.perf_counter()
    advance(5)
    n = max(5, int(seconds / max((time.perf_counter() - t0) / 5, 1e-9)))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        advance(n)
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--factors", type=float, nargs="+", default=[1, 2, 4, 8, 16])
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    numba.set_num_threads(args.threads)
    print(f"# load average before: {os.getloadavg()}")
    print("discs bonds nodes tied system_us dem_us fem_us ratio")
    for f in args.factors:
        s = _system(f)
        s.step(1)
        times = {"system": [], "dem": [], "fem": []}
        for _ in range(args.repeats):
            times["system"].append(_per_step(lambda n, s=s: s.step(n), args.seconds, 1))
            times["dem"].append(_per_step(lambda n, s=s: s.sim.step(n), args.seconds, 1))
            times["fem"].append(_per_step(lambda n, s=s: s.fem.step(n), args.seconds, 1))
        t = {k: min(v) * 1e6 for k, v in times.items()}
        print(f"{s.sim.discs.n} {s.sim.bonds.n} {s.fem.u.shape[0]} {len(s.tied)} "
              f"{t['system']:.1f} {t['dem']:.1f} {t['fem']:.1f} "
              f"{t['system'] / (t['dem'] + t['fem']):.2f}", flush=True)
    print(f"# load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
