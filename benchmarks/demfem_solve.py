"""Cost of one quasi-static DEM/FEM solve against the number of particles.

The built-in ``demfem_column`` (the paper's lower half-plate, 0.5 x 0.5 m: bonded discs on
a square lattice in y < 0.45, a quad4 FEM zone in y > 0.35 tied by Lagrange multipliers,
pressure 50 MPa on top, base fixed) under the paper's protocol: the load ramped over
0.01 s and held to 0.02 s (section 5).  Disc radius 0.025, 0.0125 and 0.00625 m with
elements of one particle spacing (size = 2 r; finer elements than the discs leave FE
nodes between the tied discs held by the FEM's small weight only).

For each size: particles, FE elements, tied particles, explicit steps, wall time of the
solve, time per step, and the share of the FEM and of the DEM kernels, timed alone for
the same number of steps on a second build (``FemModel.step`` and ``Simulation.step``;
what remains is the tie and the loop's overhead).  One warm-up build and a few steps
first, so that numba's compilation (cached on disk) is not timed.

On a machine shared with other CPU-bound processes use ``--threads 1``: with as many
numba threads as cores, a parallel kernel waits for a descheduled worker, and a step of
these small models was seen to take 12 ms instead of 28 us.

Run: ``python benchmarks/demfem_solve.py [--radii 0.025 0.0125 0.00625] [--threads N]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numba

from bemdem.model import load_model
from bemdem.model.build_demfem import build_demfem
from bemdem.runner.single import run_demfem


def setup_for(radius: float):
    model = load_model("demfem_column", [
        f"subdomains.lower.dem.packing.radius={radius}",
        f"subdomains.lower.fem.size={2 * radius}",
        "subdomains.lower.quasi_static={ramp: 0.01, total: 0.02}",
    ])
    return build_demfem(model, "lower")


def top_error(setup) -> float:
    """Mean u_y of the top nodes against the exact -p H / E (p = 50 MPa, E = 100 GPa)."""
    u = setup.system.fem.u[setup.fem_edges["top"], 1].mean()
    return float(u / (-5e7 * 0.5 / 1e11) - 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--radii", type=float, nargs="+", default=[0.025, 0.0125, 0.00625])
    ap.add_argument("--threads", type=int, default=None,
                    help="numba threads (default: numba's, usually all cores)")
    args = ap.parse_args()
    if args.threads:
        numba.set_num_threads(args.threads)
    warm = setup_for(0.025)
    warm.system.step(10)
    warm.system.fem.step(10)
    warm.system.sim.step(10)
    print(f"numba threads {numba.get_num_threads()}, load average before "
          f"{os.getloadavg()[0]:.2f}")
    cols = ("radius", "particles", "elements", "tied", "steps", "wall_s", "us_per_step",
            "fem_share", "dem_share", "top_error")
    print(" ".join(f"{c:>11}" for c in cols))
    for r in args.radii:
        setup = setup_for(r)
        system = setup.system
        t0 = time.perf_counter()
        run_demfem(setup)
        wall = time.perf_counter() - t0
        steps = system.steps
        other = setup_for(r)
        t0 = time.perf_counter()
        other.system.fem.step(steps)
        t_fem = time.perf_counter() - t0
        t0 = time.perf_counter()
        other.system.sim.step(steps, check_every=1 << 30)
        t_dem = time.perf_counter() - t0
        row = (f"{r:11.5f}", f"{setup.n_real:11d}", f"{setup.mesh.elements.shape[0]:11d}",
               f"{len(system.tied):11d}", f"{steps:11d}", f"{wall:11.2f}",
               f"{1e6 * wall / steps:11.1f}", f"{t_fem / wall:11.2f}", f"{t_dem / wall:11.2f}",
               f"{top_error(setup):11.2e}")
        print(" ".join(row), flush=True)
    print(f"load average after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
