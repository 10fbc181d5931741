"""Calibration of the bonds' strengths to a rock's UCS and Brazilian strength (BTS):
target against achieved, on the virtual laboratory.

    python benchmarks/calibrate_strengths.py [--width 20] [--seeds 1] [--tolerance 0.05]
                                             [--max-evaluations 12] [--case granite|soft]

Cases (random packing, radii 0.8 to 1.2 mm, plane strain, ``kn: auto``):

- ``granite``: Lac du Bonnet-like, E 69 GPa, nu 0.26, UCS 200 MPa, BTS 9 MPa (UCS/BTS
  22), with the strongest law measured so far (``mohr_coulomb``, phi_b 45 degrees,
  range 1.8: UCS/BTS about 14 in docs/bond_laws.md): expected to be refused (nu 0.26
  is above what that packing's bonds reach in plane strain, 0.255, before any strength);
- ``granite_nu025``: the same with nu 0.25, to see the strengths' refusal and its
  reachable interval;
- ``soft``: a softer rock within reach, E 30 GPa, nu 0.2, UCS 80 MPa, BTS 10 MPa
  (UCS/BTS 8), ``mohr_coulomb`` phi_b 45 degrees, range 1.5.  (With nu 0.25 and range
  1.3 UCS/BTS stays between 2.7 and 4.4: a larger nu means a smaller kt / kn.)

Prints per case the target and achieved UCS and BTS (mean and scatter over the seeds),
the bonds found, the evaluations, laboratory runs and seconds, and the load average; it
is a study, not a test.
"""

from __future__ import annotations

import argparse
import os
import time

from bemdem.errors import ModelError
from bemdem.laboratory import calibrate_strengths

CASES = {
    "granite": {"E": 69e9, "nu": 0.26, "ucs": 200e6, "tensile": 9e6,
                "law": "mohr_coulomb", "friction_angle": 45.0, "range": 1.8},
    "granite_nu025": {"E": 69e9, "nu": 0.25, "ucs": 200e6, "tensile": 9e6,
                      "law": "mohr_coulomb", "friction_angle": 45.0, "range": 1.8},
    "soft": {"E": 30e9, "nu": 0.2, "ucs": 80e6, "tensile": 10e6,
             "law": "mohr_coulomb", "friction_angle": 45.0, "range": 1.5},
}


def model(case: dict) -> dict:
    r = 1.0e-3
    bonds = {"law": case["law"], "kn": "auto", "kt": "auto", "range": case["range"],
             "tensile_strength": 1.0e7, "shear_strength": 3.0e7}
    if case["law"] == "mohr_coulomb":
        bonds["friction_angle"] = case["friction_angle"]
    return {"name": "calibrate-strengths", "plane": "strain",
            "materials": {"rock": {"E": case["E"], "nu": case["nu"], "density": 2700.0,
                                   "strength": {"ucs": case["ucs"],
                                                "tensile": case["tensile"]}}},
            "subdomains": {"rock": {
                "type": "dem", "material": "rock",
                "region": {"polygon": [[0, 0], [1, 0], [1, 1], [0, 1]],
                           "names": ["base", "right", "top", "left"]},
                "conditions": [{"on": "base", "displacement": [0.0, 0.0]}],
                "packing": {"kind": "random", "r_min": 0.8 * r, "r_max": 1.2 * r,
                            "seed": 1},
                "bonds": bonds}}}


def show(h: dict) -> None:
    """One evaluation, as it comes."""
    print(f"    sigma_t {h['sigma_t'] / 1e6:7.2f} MPa, c/sigma_t {h['ratio_c_t']:6.3g}: "
          f"UCS {h['ucs']['mean'] / 1e6:7.2f}, BTS {h['tensile']['mean'] / 1e6:6.2f}, "
          f"UCS/BTS {h['ucs_over_bts']:5.2f} {','.join(sorted(set(h['statuses'])))}",
          flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=float, default=20.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--tolerance", type=float, default=0.05)
    ap.add_argument("--max-evaluations", type=int, default=12)
    ap.add_argument("--case", choices=sorted(CASES), nargs="+",
                    default=["soft", "granite", "granite_nu025"])
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores); width "
          f"{args.width:g} diameters, seeds {args.seeds}, tolerance {args.tolerance:g}, "
          f"at most {args.max_evaluations} evaluations", flush=True)
    for name in args.case:
        case = CASES[name]
        t0 = time.perf_counter()
        print(f"\n{name}: E {case['E'] / 1e9:g} GPa, nu {case['nu']:g}; target UCS "
              f"{case['ucs'] / 1e6:g} MPa, BTS {case['tensile'] / 1e6:g} MPa (UCS/BTS "
              f"{case['ucs'] / case['tensile']:.3g}); bonds.law {case['law']}, phi_b "
              f"{case['friction_angle']:g}, range {case['range']:g}", flush=True)
        try:
            res = calibrate_strengths(model(case), "rock", seeds=args.seeds,
                                      width=args.width, tolerance=args.tolerance,
                                      max_evaluations=args.max_evaluations, progress=show)
        except ModelError as err:
            print(f"  refused after {time.perf_counter() - t0:.0f} s "
                  f"(load average {os.getloadavg()[0]:.2f}): {err}")
            continue
        for key, label in (("ucs", "UCS"), ("tensile", "BTS")):
            a = res.achieved[key]
            print(f"  {label}: target {res.target[key] / 1e6:8.2f} MPa, achieved "
                  f"{a['mean'] / 1e6:8.2f} +- {a['std'] / 1e6:.2f} MPa ({100 * a['error']:+.1f}%)")
        e, nu = res.achieved["E"] or float("nan"), res.achieved["nu"] or float("nan")
        print(f"  E {e / 1e9:.1f} GPa, nu {nu:.3f}; "
              f"converged {res.converged}; c/sigma_t {res.ratio:.3g}; bonds {res.bonds}")
        print(f"  {res.evaluations} evaluations, {res.lab_runs} lab runs, {res.seconds:.0f} s "
              f"(load average {os.getloadavg()[0]:.2f})")
        for note in res.notes:
            print(f"  note: {note}")


if __name__ == "__main__":
    main()
