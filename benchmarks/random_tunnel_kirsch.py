"""The elastic tunnel on a random packing with ``kn: auto`` against Kirsch.

The built-in ``tunnel`` example (a circular opening of radius ``a = 2 m`` in plane strain,
E = 10 GPa, ``sigma_0 = (-5, -10) MPa``, an infinite BEM outside ``3 a``, a DEM/FEM annulus
inside) with its hexagonal lattice replaced by a random packing of radii ``a / 67`` to
``a / 40`` (``--r-min``, ``--r-max``), the bond stiffnesses ``kn: auto``, ``kt: auto``
(:func:`bemdem.dem.calibrate.calibrate`, the virtual test) and unbreakable bonds, run for
several packing seeds and Poisson ratios, with either random generator (``--generator``:
the advancing front, the default, or the compaction of :mod:`bemdem.dem.compaction`).
Each run's ``summary["validation"]`` (Kirsch, :func:`bemdem.runner.opening.kirsch_validation`)
gives:

wall mean : the mean of ``|u_r - u_r^K|`` over the wall discs, relative to the largest
    Kirsch ``|u_r|`` on the wall (``u_r_mean_rel_error``);
wall max : the largest such error (``u_r_max_rel_error``);
ring 1.5a : the largest error of ``u_r`` on the ring ``r = 1.5 a`` (24 Love-Weber circles,
    relative to the largest Kirsch ``|u_r|`` on the ring).

The targets (issue 14): wall mean within 3%, the 1.5 a ring within 3%.  Run::

    python benchmarks/random_tunnel_kirsch.py [--seeds 1 2 3] [--nu 0.2 0.3] \
        [--generator front|compaction]

and read the table printed at the end (target against achieved).
"""

from __future__ import annotations

import argparse
import os
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--nu", type=float, nargs="+", default=[0.2, 0.3])
    ap.add_argument("--r-min", type=float, default=2.0 / 67)
    ap.add_argument("--r-max", type=float, default=2.0 / 40)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--generator", choices=["front", "compaction"], default="front",
                    help="the random packing's generator (packing.generator)")
    args = ap.parse_args()
    if args.threads:
        os.environ["NUMBA_NUM_THREADS"] = str(args.threads)
    import bemdem

    rows = []
    for nu in args.nu:
        for seed in args.seeds:
            sets = ["subdomains.near.dem.packing.kind=random",
                    f"subdomains.near.dem.packing.r_min={args.r_min}",
                    f"subdomains.near.dem.packing.r_max={args.r_max}",
                    "subdomains.near.dem.packing.radius=null",
                    f"subdomains.near.dem.packing.seed={seed}",
                    f"subdomains.near.dem.packing.generator={args.generator}",
                    f"materials.rock.nu={nu}",
                    "output.vtk=false", "output.figures=false"]
            t0 = time.perf_counter()
            load = os.getloadavg()[0]
            res = bemdem.run(bemdem.load_model("tunnel", sets))
            dt = time.perf_counter() - t0
            if "validation" not in res.summary:
                print(f"nu {nu} seed {seed}: no validation (status "
                      f"{res.summary.get('status')}): {res.summary.get('notes')}", flush=True)
                continue
            v = res.summary["validation"]
            ring = v.get("r=1.5a", {})
            cal = res.summary["subdomains"]["near"].get("calibration") or {}
            row = (nu, seed, v["wall"]["u_r_mean_rel_error"], v["wall"]["u_r_max_rel_error"],
                   ring.get("u_r_max_rel_error", float("nan")), dt, load)
            rows.append(row)
            print(f"nu {nu} seed {seed}: wall mean {100 * row[2]:.2f}%, max {100 * row[3]:.2f}%,"
                  f" ring 1.5a {100 * row[4]:.2f}%  ({dt:.0f} s, load {load:.1f}; "
                  f"calibration checked at E {cal.get('achieved_E', float('nan')):.4g}, "
                  f"nu {cal.get('achieved_nu', float('nan')):.4g})",
                  flush=True)
    print(f"\ngenerator {args.generator}")
    print("| nu | seed | wall mean (target < 3%) | wall max | ring 1.5a (target < 3%) | s |")
    print("|---|---|---|---|---|---|")
    for nu, seed, wm, wx, rg, dt, load in rows:
        print(f"| {nu} | {seed} | {100 * wm:.2f}% | {100 * wx:.2f}% | {100 * rg:.2f}% | "
              f"{dt:.0f} (load {load:.1f}) |")
    for nu in args.nu:
        sel = [r for r in rows if r[0] == nu]
        if not sel:
            continue
        wm = sum(r[2] for r in sel) / len(sel)
        rg = sum(r[4] for r in sel) / len(sel)
        print(f"nu {nu}: mean over seeds: wall mean {100 * wm:.2f}% (target 3%), "
              f"ring 1.5a {100 * rg:.2f}% (target 3%): "
              f"{'met' if wm < 0.03 and rg < 0.03 else 'NOT met'}")


if __name__ == "__main__":
    main()
