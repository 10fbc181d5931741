"""Coupling iterations per excavation stage of the built-in ``tunnel`` (issue 18).

    python benchmarks/stage_iterations.py [--reuse 0 3] [--relaxation 0.1]
                                          [--tensile 0 4e6] [--set KEY=VALUE ...]

Runs the example (discs of a / 50, five stages, IQN-ILS) for each IQN-ILS ``reuse``
(load steps whose secant columns are kept, Degroote et al. 2010) and each bond tensile
strength (0: unbreakable; else the shear strength is three times it), and prints the
iterations of each stage, the stages' seconds, the bonds broken, the crown and springline
displacements and, for unbreakable bonds, the Kirsch errors, with the load average.  The
target: at most 4 iterations per release stage with the same accuracy.  A study, not a
test.
"""

from __future__ import annotations

import argparse
import os

import bemdem


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reuse", type=int, nargs="+", default=[0, 3])
    ap.add_argument("--relaxation", type=float, default=0.1)
    ap.add_argument("--tensile", type=float, nargs="+", default=[0.0, 4e6])
    ap.add_argument("--set", dest="sets", action="append", default=[])
    args = ap.parse_args()
    print("reuse tensile_MPa iterations stage_s broken crown_mm springline_mm "
          "wall_max_err ring_err load")
    for ts in args.tensile:
        for reuse in args.reuse:
            sets = [f"coupling.accelerator.reuse={reuse}",
                    f"coupling.accelerator.initial_relaxation={args.relaxation}",
                    "output.vtk=false", "output.figures=false", *args.sets]
            if ts > 0:
                sets += [f"subdomains.near.dem.bonds.tensile_strength={ts}",
                         f"subdomains.near.dem.bonds.shear_strength={3 * ts}"]
            load = os.getloadavg()[0]
            s = bemdem.run(bemdem.load_model("tunnel", sets)).summary
            ex = s["excavation"]
            its = [st["iterations"] for st in ex["stages"]]
            sec = sum(st["seconds"] for st in ex["stages"])
            b = ex["damage"]["bonds"]
            last = ex["grc"][-1]
            v = s.get("validation", {})
            wall = v.get("wall", {}).get("u_r_max_rel_error", float("nan"))
            ring = v.get("r=1.5a", {}).get("u_r_max_rel_error", float("nan"))
            print(f"{reuse} {ts / 1e6:g} {its} {sec:.1f} "
                  f"{b['broken_tension'] + b['broken_shear']} {1e3 * last['crown']:.4f} "
                  f"{1e3 * last['springline_right']:.4f} {wall:.5f} {ring:.5f} {load:.2f} "
                  f"({s['status']})", flush=True)


if __name__ == "__main__":
    main()
