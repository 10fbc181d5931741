"""A virtual-lab UCS test of about 5000 discs: discs, steps, seconds, peak, E, nu, the
platens' agreement and the machine's load average.

    python benchmarks/lab_ucs.py [--width 50] [--kind random|hexagonal] [--threads N]

Material: E = 50 GPa, nu = 0.2, plane strain, bonds 20 MPa in tension, 60 MPa in shear;
a random packing (r 0.8 to 1.2 mm) or a hexagonal lattice (r 1 mm).
"""

from __future__ import annotations

import argparse
import os
import time

from bemdem.laboratory import run_lab


def model(kind: str) -> dict:
    r = 1.0e-3
    packing = ({"kind": "random", "r_min": 0.8 * r, "r_max": 1.2 * r, "seed": 1}
               if kind == "random" else {"kind": kind, "radius": r})
    return {"name": "bench", "plane": "strain",
            "materials": {"rock": {"E": 5.0e10, "nu": 0.2, "density": 2700.0}},
            "subdomains": {"rock": {
                "type": "dem", "material": "rock",
                "region": {"polygon": [[0, 0], [1, 0], [1, 1], [0, 1]]},
                "packing": packing,
                "bonds": {"kn": "auto", "kt": "auto", "tensile_strength": 2.0e7,
                          "shear_strength": 6.0e7}}}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=float, default=50.0)
    ap.add_argument("--kind", default="random")
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()
    run_lab("ucs", model(args.kind), "rock", width=6, threads=1)   # compile / load caches
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    res = run_lab("ucs", model(args.kind), "rock", width=args.width, threads=args.threads)
    sec = time.perf_counter() - t0
    s = res.summary
    rate = s["loading_rate"]
    print(f"packing {args.kind}, width {args.width:g} diameters")
    print(f"discs {s['specimen']['discs']}  bonds {s['specimen']['bonds']}  "
          f"steps {s['steps']}  seconds {sec:.1f} (build included)  status {res.status}")
    print(f"peak {s['peak_stress'] / 1e6:.2f} MPa at axial strain "
          f"{-s['peak_axial_strain']:.3e}; crack initiation "
          f"{(s['crack_initiation']['stress'] or float('nan')) / 1e6:.2f} MPa")
    print(f"E {s['E'] / 1e9:.2f} GPa  nu {s['nu']:.3f} (target 50 GPa, 0.2; interior gauge "
          f"E {s['elastic_fit_interior']['E'] / 1e9:.2f} GPa, nu "
          f"{s['elastic_fit_interior']['nu']:.3f})")
    print(f"platens differ by {100 * rate['relative_difference_at_peak']:.2f}% at the peak "
          f"(largest above 10% of the peak: "
          f"{100 * rate['max_relative_difference_before_peak']:.2f}%)")
    print(f"load average before {load0[0]:.2f}, after {os.getloadavg()[0]:.2f} "
          f"({os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
