"""BEM cost against size: assembly, factorisation and condensation for 250 to 4000 nodes.

A finite square plate with a circular hole (quadratic elements): bottom fixed, top
loaded, the hole wall the interface to condense onto.  Prints one row per size:

    nodes  elements  unknowns  assembly_s  factorisation_s  condensation_s  iface_nodes

``condensation_s`` is the load solve plus the multi-right-hand-side solve for K and the
products with the consistent matrix (the factorisation of that system is counted in
``factorisation_s``).  Run: ``python benchmarks/bem_scaling.py [--sizes 250 500 ...]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np

from bemdem.bem.mesh import CurveSpec, build_mesh
from bemdem.bem.region import BemRegion, EdgeCondition
from bemdem.elastic import Elastic


def model(n_nodes: int) -> BemRegion:
    """Square 10 x 10 m with a hole of radius 1 m; about ``n_nodes`` quadratic nodes."""
    perimeter = 40.0 + 2 * np.pi
    size = 2.0 * perimeter / n_nodes
    outer = CurveSpec("polygon", ("bottom", "right", "top", "left"), "quadratic", size,
                      vertices=np.array([[-5, -5], [5, -5], [5, 5], [-5, 5.0]]))
    hole = CurveSpec("circle", ("hole",), "quadratic", size, center=(0.0, 0.0), radius=1.0)
    mesh = build_mesh([outer, hole], infinite=False)
    return BemRegion("plate", mesh, Elastic(1e10, 0.25), False, (0, 0, 0),
                     {"bottom": EdgeCondition(displacement=(0.0, 0.0)),
                      "top": EdgeCondition(pressure=1e6)})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[250, 500, 1000, 2000, 4000])
    args = ap.parse_args()
    model(64).condense(["hole"])  # compile the kernels outside the timings
    print(f"# threads: numba {numba.get_num_threads()}, cores {os.cpu_count()}")
    print(f"{'nodes':>6} {'elements':>8} {'unknowns':>8} {'assembly_s':>10} "
          f"{'factorisation_s':>15} {'condensation_s':>14} {'iface_nodes':>11}")
    for n in args.sizes:
        reg = model(n)
        t0 = time.perf_counter()
        reg.node_rows()
        t_asm = time.perf_counter() - t0
        t0 = time.perf_counter()
        c = reg.condense(["hole"])
        t_cond_total = time.perf_counter() - t0
        t_fac = reg.timings["factorisation"]
        print(f"{reg.mesh.n_nodes:6d} {reg.mesh.n_elements:8d} {2 * reg.mesh.n_nodes:8d} "
              f"{t_asm:10.3f} {t_fac:15.3f} {t_cond_total - t_fac:14.3f} "
              f"{len(c.nodes):11d}")


if __name__ == "__main__":
    main()
