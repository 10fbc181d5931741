"""Strength ratios the bond laws reach: UCS, Brazilian (BTS) and direct tension of one
random packing with each law, on the virtual laboratory.

    python benchmarks/bond_laws.py [--width 24] [--seed 1]

Material E = 50 GPa, nu = 0.2 (plane strain); bonds 10 MPa in tension and ``c_ratio``
times that in shear; radii 0.8 to 1.2 mm.  Cases: the paper's contact bond, and the
Mohr-Coulomb bond (``friction_angle`` phi_b) with interaction ranges 1.0 to 1.5
(Scholtès & Donzé 2013), and the flat-jointed bond (Potyondy 2012; 4 elements, face
width 1) at ranges 1.0 to 1.8.  Prints one row per case with UCS, BTS, tension, the
ratios UCS/BTS and UCS/T, the coordination, E and nu of the UCS test (target 50 GPa,
0.2), its crack initiation over its UCS, and the seconds; it is a study, not a test.
``--laws flat_joint`` runs one law's cases.
"""

from __future__ import annotations

import argparse
import os
import time

from bemdem.laboratory import run_lab

CASES = [
    ("contact", 0.0, 1.0, 3.0),
    ("contact", 0.0, 1.3, 3.0),
    ("mohr_coulomb", 30.0, 1.0, 3.0),
    ("mohr_coulomb", 45.0, 1.0, 3.0),
    ("mohr_coulomb", 45.0, 1.3, 3.0),
    ("mohr_coulomb", 60.0, 1.3, 3.0),
    ("mohr_coulomb", 45.0, 1.5, 3.0),
    ("contact", 0.0, 1.8, 3.0),
    ("mohr_coulomb", 45.0, 1.8, 3.0),
    ("mohr_coulomb", 45.0, 2.0, 3.0),
    ("flat_joint", 45.0, 1.0, 3.0),
    ("flat_joint", 45.0, 1.2, 3.0),
    ("flat_joint", 45.0, 1.2, 6.0),
    ("flat_joint", 45.0, 1.3, 3.0),
    ("flat_joint", 45.0, 1.5, 3.0),
    ("flat_joint", 45.0, 1.8, 3.0),
]


def model(law: str, phi: float, rng: float, c_ratio: float, seed: int) -> dict:
    r = 1.0e-3
    bonds = {"law": law, "kn": "auto", "kt": "auto", "tensile_strength": 1.0e7,
             "shear_strength": c_ratio * 1.0e7, "range": rng}
    if law in ("mohr_coulomb", "flat_joint"):
        bonds["friction_angle"] = phi
    return {"name": "bond-laws", "plane": "strain",
            "materials": {"rock": {"E": 5.0e10, "nu": 0.2, "density": 2700.0}},
            "subdomains": {"rock": {
                "type": "dem", "material": "rock",
                "region": {"polygon": [[0, 0], [1, 0], [1, 1], [0, 1]],
                           "names": ["base", "right", "top", "left"]},
                "conditions": [{"on": "base", "displacement": [0.0, 0.0]}],
                "packing": {"kind": "random", "r_min": 0.8 * r, "r_max": 1.2 * r,
                            "seed": seed},
                "bonds": bonds}}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=float, default=24.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--laws", nargs="+", default=None,
                    help="only these laws' cases (default all)")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores); width "
          f"{args.width:g} diameters, seed {args.seed}")
    print(f"{'law':>13} {'phi_b':>5} {'range':>5} {'c/T':>4} {'UCS MPa':>8} {'BTS MPa':>8} "
          f"{'T MPa':>7} {'UCS/BTS':>7} {'UCS/T':>6} {'coord':>5} {'E GPa':>6} {'nu':>5} "
          f"{'CI/UCS':>6} {'s':>5}")
    for law, phi, rng, c_ratio in CASES:
        if args.laws and law not in args.laws:
            continue
        m = model(law, phi, rng, c_ratio, args.seed)
        t0 = time.perf_counter()
        out = {}
        for test in ("ucs", "brazilian", "tension"):
            # compression needs room past the default strain limit at large ranges
            res = run_lab(test, m, "rock", width=args.width,
                          strain_limit=0.03 if test == "ucs" else None)
            out[test] = res.summary.get("peak_stress") or float("nan")
            if test == "ucs":
                coord = res.summary["specimen"].get("coordination", float("nan"))
                status = res.status
                E, nu = (res.summary.get(k) or float("nan") for k in ("E", "nu"))
                ci = (res.summary.get("crack_initiation") or {}).get("ratio") or float("nan")
        sec = time.perf_counter() - t0
        u, b, t = out["ucs"], out["brazilian"], out["tension"]
        print(f"{law:>13} {phi:5.0f} {rng:5.2f} {c_ratio:4.1f} {u / 1e6:8.2f} {b / 1e6:8.2f} "
              f"{t / 1e6:7.2f} {u / b:7.2f} {u / t:6.2f} {coord:5.2f} {E / 1e9:6.1f} {nu:5.3f} "
              f"{ci:6.2f} {sec:5.0f} {status}",
              flush=True)


if __name__ == "__main__":
    main()
