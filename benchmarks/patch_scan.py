"""Patch test through the DEM/FEM overlap over angles, element sizes and lattices.

A 0.4 x 0.4 block turned by ``deg``: bonded discs (r = 0.0125 m, nu = 0) in its local
t in [0, 0.25], the FEM zone in t in [0.15, 0.4] (an overlap four diameters wide, the
multiplier tie).  A uniform strain is imposed on everything within ``band`` of the block's
outer boundary (FE nodes; untied discs, their rotations held at zero; tied discs' rotations
held too), ramped over 200 steps and relaxed to an unbalanced ratio of 1e-10.  Printed per
case: the largest displacement errors of the discs and of the FE nodes relative to max |u|,
the build time, and whether the discs' rotations had to be tied (``rot``) or no consistent
weights were found (``plain``).  The session-5 figures: 61 of 64 cases below 1e-6 with a
band of 0.1 (``docs/architecture.md``).

    python benchmarks/patch_scan.py [--band 0.1] [--sizes 0.02 0.025 0.03 0.045]
                                    [--angles 0 10 17 30 40 45 60 90]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bemdem.demfem.patch import uniform_strain_patch
from bemdem.model import validate_model
from bemdem.model.build_demfem import build_demfem

STRAIN = np.array([[1.0e-5, 0.3e-5], [0.3e-5, -0.5e-5]])


def _rotate(points, deg):
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.asarray(points, float) @ np.array([[c, s], [-s, c]])


def block(deg: float, size: float, packing: str):
    dem = _rotate([[0, 0], [0.4, 0], [0.4, 0.25], [0, 0.25]], deg)
    fem = _rotate([[0, 0.15], [0.4, 0.15], [0.4, 0.4], [0, 0.4]], deg)
    sub = {"type": "dem_fem", "material": "rock",
           "fem": {"boundary": {"polygon": fem.tolist()}, "element": "quad4", "size": size},
           "dem": {"region": {"polygon": dem.tolist()},
                   "packing": {"kind": packing, "radius": 0.0125},
                   "bonds": {"kn": "auto", "kt": "auto"},
                   "damping": {"kind": "local", "coefficient": 0.7}},
           "overlap": {"weighting": "linear", "constraint": "lagrange"},
           "quasi_static": {"tolerance": 1e-10}, "conditions": []}
    model = validate_model({"name": "patch-scan", "plane": "strain",
                            "materials": {"rock": {"E": 1e11, "nu": 0.0, "density": 2700.0}},
                            "subdomains": {"sub": sub},
                            "output": {"vtk": False, "figures": False}})
    return build_demfem(model, "sub")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--band", type=float, default=0.1)
    ap.add_argument("--sizes", type=float, nargs="+", default=[0.02, 0.025, 0.03, 0.045])
    ap.add_argument("--angles", type=float, nargs="+",
                    default=[0, 10, 17, 30, 40, 45, 60, 90])
    args = ap.parse_args()
    print(f"{'lattice':10s} {'deg':>5s} {'size/d':>6s} {'disc err':>9s} {'node err':>9s} "
          f"{'build s':>7s}  tie")
    passed = total = 0
    for packing in ("square", "hexagonal"):
        for size in args.sizes:
            for deg in args.angles:
                t = time.perf_counter()
                setup = block(deg, size, packing)
                built = time.perf_counter() - t
                notes = " ".join(setup.system.notes)
                how = ("rot" if setup.system.R is not None else
                       "plain" if "no consistent" in notes else "")
                ep, en, _ = uniform_strain_patch(setup, STRAIN, args.band)
                total += 1
                passed += ep < 1e-6 and en < 1e-6
                print(f"{packing:10s} {deg:5.0f} {size / 0.025:6.2f} {ep:9.2e} {en:9.2e} "
                      f"{built:7.1f}  {how}", flush=True)
    print(f"{passed} of {total} below 1e-6 (band {args.band} m)")


if __name__ == "__main__":
    main()
