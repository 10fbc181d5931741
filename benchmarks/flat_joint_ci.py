"""Crack initiation against strength ratio of flat-jointed bonds: what the face's
parameters trade.

    NUMBA_NUM_THREADS=1 python benchmarks/flat_joint_ci.py

Granite-like springs (E 69 GPa, nu 0.26, plane strain, ``kn: auto``), a random packing of
radii 0.8 to 1.2 mm (seed 1), ``sigma_t`` 10 MPa; for each case (interaction range, ``c /
sigma_t``, ``phi_b``, elements, face width) a UCS and a Brazilian test at 20 diameters.
Prints UCS, BTS, their ratio, the UCS test's crack initiation over its UCS, E and nu, the
tests' statuses and the load average.  Lac du Bonnet granite asks UCS / BTS 22 with crack
initiation at 0.3 to 0.5 of the UCS.  It is a study, not a test.
"""

from __future__ import annotations

import os

from bemdem.laboratory import run_lab

CASES = ([(1.2, ct, 45, 4, 1.0) for ct in (1, 2, 3, 6, 10)]
         + [(1.2, 6, phi, 4, 1.0) for phi in (20, 60)]
         + [(1.2, 6, 45, el, 1.0) for el in (2, 8)]
         + [(1.2, 6, 45, 4, wd) for wd in (0.5, 1.5, 2.0)]
         + [(1.0, ct, 45, 4, 1.5) for ct in (3, 6)])


def rock(rng, ct, phi, el, wd, nu=0.26, E=6.9e10) -> dict:
    b = {"law": "flat_joint", "kn": "auto", "kt": "auto", "tensile_strength": 1e7,
         "shear_strength": ct * 1e7, "range": rng, "friction_angle": phi, "elements": el,
         "width": wd}
    return {"name": "fj-ci", "plane": "strain",
            "materials": {"rock": {"E": E, "nu": nu, "density": 2650.0}},
            "subdomains": {"s": {"type": "dem", "material": "rock",
                                 "region": {"polygon": [[0, 0], [1, 0], [1, 1], [0, 1]]},
                                 "packing": {"kind": "random", "r_min": 0.8e-3,
                                             "r_max": 1.2e-3, "seed": 1},
                                 "bonds": b}}}


def main() -> None:
    print("range c/T phi elements width | UCS BTS ratio CI/UCS E nu | statuses load")
    for c in CASES:
        u = run_lab("ucs", rock(*c), "s", width=20).summary
        b = run_lab("brazilian", rock(*c), "s", width=20).summary
        ci = (u.get("crack_initiation") or {}).get("ratio")
        ci = float("nan") if ci is None else ci
        print(*c, "|", f"{u['peak_stress'] / 1e6:.1f} {b['peak_stress'] / 1e6:.2f} "
              f"{u['peak_stress'] / b['peak_stress']:.1f} {ci:.2f} {u['E'] / 1e9:.1f} "
              f"{u['nu']:.3f} | {u['status']} {b['status']} {os.getloadavg()[0]:.1f}",
              flush=True)


if __name__ == "__main__":
    main()
