"""Lac du Bonnet granite in the virtual laboratory: E 69 GPa, nu 0.26 (plane strain),
UCS 200 MPa, Brazilian 9 MPa (UCS/BTS 22), with auto bonds.

    python benchmarks/calibrate_granite.py [--law flat_joint] [--range 1.2] [--seeds 3]
                                           [--width 20] [--friction-angle 45]

Calibrates the bonds' strengths (``bemdem.laboratory.calibrate_strengths``, the means over
the seeds matched within 5%), then runs a UCS test of the calibrated rock on each seed and
prints target against achieved for E, nu, UCS and BTS (mean and scatter over the seeds),
the crack initiation over the UCS, and the seconds.  It is a study, not a test.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from bemdem.laboratory import calibrate_strengths, run_lab

TARGET = {"E": 69e9, "nu": 0.26, "ucs": 200e6, "tensile": 9e6}


def model(law: str, rng: float, phi: float, seeds: int, width: float) -> dict:
    r = 1.0e-3
    bonds = {"law": law, "kn": "auto", "kt": "auto", "range": rng,
             "tensile_strength": "auto", "shear_strength": "auto"}
    if law != "contact":
        bonds["friction_angle"] = phi
    strength = {"ucs": TARGET["ucs"], "tensile": TARGET["tensile"], "seeds": seeds,
                "width": width}
    return {"name": "granite", "plane": "strain",
            "materials": {"granite": {"E": TARGET["E"], "nu": TARGET["nu"],
                                      "density": 2650.0, "strength": strength}},
            "subdomains": {"rock": {
                "type": "dem", "material": "granite",
                "region": {"polygon": [[0, 0], [0.05, 0], [0.05, 0.05], [0, 0.05]],
                           "names": ["base", "right", "top", "left"]},
                "conditions": [{"on": "base", "displacement": [0.0, 0.0]}],
                "packing": {"kind": "random", "r_min": 0.8 * r, "r_max": 1.2 * r,
                            "seed": 1},
                "bonds": bonds}}}


def _row(name, target, values, scale, unit):
    v = np.asarray(values, float) / scale
    t = target / scale
    print(f"{name:>16} {t:10.4g} {v.mean():10.4g} {v.std(ddof=1) if v.size > 1 else 0:8.3g} "
          f"{100 * (v.mean() / t - 1):+7.1f}%  {unit}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--law", default="flat_joint")
    ap.add_argument("--range", type=float, default=1.2)
    ap.add_argument("--friction-angle", type=float, default=45.0)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--width", type=float, default=20.0)
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores); law {args.law}, "
          f"range {args.range:g}, phi_b {args.friction_angle:g}, {args.seeds} seeds, "
          f"{args.width:g} diameters")
    m = model(args.law, args.range, args.friction_angle, args.seeds, args.width)
    t0 = time.perf_counter()
    cal = calibrate_strengths(
        m, "rock", seeds=tuple(range(1, args.seeds + 1)), width=args.width,
        progress=lambda r: print(f"  sigma_t {r['sigma_t']:.4g} c {r['c']:.4g}: UCS "
                                 f"{r['ucs']['mean'] / 1e6:.1f} BTS "
                                 f"{r['tensile']['mean'] / 1e6:.2f} MPa", flush=True))
    t_cal = time.perf_counter() - t0
    fixed = {f"subdomains.rock.bonds.{k}": v for k, v in cal.bonds.items()}
    labs = [run_lab("ucs", m, "rock", overrides=fixed, width=args.width, seed=s)
            for s in range(1, args.seeds + 1)]
    print(f"calibration: {cal.evaluations} evaluations, {cal.lab_runs} lab runs, "
          f"{t_cal:.0f} s; converged {cal.converged}; bonds {cal.bonds}")
    print(f"{'quantity':>16} {'target':>10} {'achieved':>10} {'scatter':>8} {'error':>8}")
    _row("E", TARGET["E"], [r.E for r in labs], 1e9, "GPa (UCS test, 10-50% of peak)")
    _row("nu", TARGET["nu"], [r.nu for r in labs], 1.0, "")
    _row("UCS", TARGET["ucs"], cal.achieved["ucs"]["values"], 1e6, "MPa")
    _row("BTS", TARGET["tensile"], cal.achieved["tensile"]["values"], 1e6, "MPa")
    ci = [r.summary["crack_initiation"]["ratio"] for r in labs]
    print(f"crack initiation / UCS: {np.mean(ci):.3f} (seeds {np.round(ci, 3).tolist()}); "
          f"total {time.perf_counter() - t0:.0f} s; load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
