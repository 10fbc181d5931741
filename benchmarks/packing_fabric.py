"""Random packings fit for rock: homogeneity, fabric and the size effect of ``kn: auto``.

Three measures of :func:`bemdem.dem.packing.random_packing` (radii 0.008 to 0.012 m):

1. homogeneity and fabric (:func:`bemdem.dem.fabric.homogeneity`, 6 x 6 windows) of a
   square of 120 mean diameters, FHO's order (``sides="after"``) against the random side
   (the default);
2. the local elastic anisotropy: the stiffness ``C`` (:func:`bemdem.dem.calibrate.
   network_elasticity`, ``kt / kn = 0.34``) of a 40 x 40 diameter box 25 to 65 diameters
   from the seed along x, and one at the seed;
3. the calibration's representative size: ``kn``, ``kt`` of :func:`bemdem.dem.calibrate.
   calibrate` (E = 10 GPa, nu = 0.2 and 0.3, plane strain, seeds 1 to 3) measured on fresh
   samples of 160 mean diameters (twice the calibration's), outside the
   core of 20 diameters about the seed.

Run ``python benchmarks/packing_fabric.py``; the figures are in ``docs/packings.md``.
"""

from __future__ import annotations

import os
import time

import numpy as np

from bemdem.dem.bonds import Bonds
from bemdem.dem.calibrate import (
    CORE_DIAMETERS,
    _from_lame,
    calibrate,
    network_elasticity,
    network_lame,
)
from bemdem.dem.fabric import homogeneity
from bemdem.dem.packing import Region2D, random_packing

R_MIN, R_MAX = 0.008, 0.012
D = R_MIN + R_MAX


def sample(diameters, seed, sides="random"):
    side = diameters * D
    pk = random_packing(Region2D.rectangle(0, 0, side, side), R_MIN, R_MAX, seed=seed,
                        sides=sides)
    b = Bonds.from_packing(pk.positions, pk.radii, 1.0, 1.0, 0.05 * R_MIN, 1.0)
    return pk.positions, pk.radii, np.column_stack([b.i, b.j]), side


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.1f}")
    print("1. homogeneity, 120 diameters")
    for sides in ("after", "random"):
        for seed in (1, 2):
            x, r, p, _ = sample(120, seed, sides)
            h = homogeneity(x, r, p)
            ph, z, f = h["packing_fraction"], h["coordination"], h["fabric"]
            print(f"  sides={sides:6s} seed {seed}: phi {ph['mean']:.4f} (radial trend "
                  f"{ph['radial']:+.4f} +- {ph['radial_se']:.4f}), z {z['mean']:.3f} (radial "
                  f"{z['radial']:+.3f} +- {z['radial_se']:.3f}, x {z['x']:+.3f}, y "
                  f"{z['y']:+.3f}), a {f['anisotropy_net']:.3f}, local a "
                  f"{f['local_anisotropy']:.3f}; homogeneous {h['homogeneous']}, isotropic "
                  f"{h['isotropic']}")
    print("2. local stiffness (kt / kn = 0.34), 140 diameters")
    for seed in (1, 2):
        x, r, _, side = sample(140, seed)
        c = side / 2
        for label, (x0, x1, y0, y1) in (("25-65 D along x", (c + 25 * D, c + 65 * D,
                                                              c - 20 * D, c + 20 * D)),
                                        ("at the seed", (c - 20 * D, c + 20 * D,
                                                         c - 20 * D, c + 20 * D))):
            s = (x[:, 0] > x0) & (x[:, 0] < x1) & (x[:, 1] > y0) & (x[:, 1] < y1)
            b = Bonds.from_packing(x[s], r[s], 1.0, 1.0, 0.05 * R_MIN, 1.0)
            C = network_elasticity(x[s], r[s], np.column_stack([b.i, b.j]), 1.0, 1.0, 0.34)
            print(f"  seed {seed}, {label}: C11 {C[0, 0]:.4f} C22 {C[1, 1]:.4f} "
                  f"(C22 / C11 {C[1, 1] / C[0, 0]:.3f}) C12 {C[0, 1]:.4f} C33 {C[2, 2]:.4f}")
    print("3. representative size of kn: auto (E 10 GPa)")
    for nu in (0.2, 0.3):
        for seed in (1, 2, 3):
            t = time.perf_counter()
            cal = calibrate("random", 1e10, nu, 1.0, "strain", R_MIN, R_MAX, seed)
            dt = time.perf_counter() - t
            row = []
            for width in (160,):
                x, r, p, side = sample(width, 100 + seed)
                lam, mu = network_lame(x, r, p, 1.0, cal.kn, cal.kt,
                                       core=(side / 2, side / 2, CORE_DIAMETERS * D))
                row.append(_from_lame(lam, mu, "strain"))
            print(f"  nu {nu} seed {seed}: kt/kn {cal.kt / cal.kn:.4f}, check (80 D) E "
                  f"{cal.achieved[0] / 1e9:.3f} GPa nu {cal.achieved[1]:.4f}; 160 D E "
                  f"{row[0][0] / 1e9:.3f} nu {row[0][1]:.4f} "
                  f"({dt:.1f} s, load {os.getloadavg()[0]:.1f})",
                  flush=True)


if __name__ == "__main__":
    main()
