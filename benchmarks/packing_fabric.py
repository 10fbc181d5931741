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

With ``--generator compaction`` the same measures of the compaction generator
(:mod:`bemdem.dem.compaction`, ``random_packing(..., generator="compaction")``): part 1
for its packing (``sides`` does not apply), part 2 in the same boxes (it has no seed: the
boxes are 25-65 diameters from the square's centre along x, along y, and at the centre),
part 3 with the whole window measured (no core).  Part 4 times about 10,000 discs
(radii 0.5 to 1 in a 148 x 148 square, seeds 1 to 3).

Run ``python benchmarks/packing_fabric.py [--generator front|compaction] [--parts 1 2 3 4]
[--nu 0.2 0.3]``; the figures are in ``docs/packings.md`` and ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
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
from bemdem.dem.compaction import compaction_packing
from bemdem.dem.fabric import homogeneity
from bemdem.dem.packing import Region2D, random_packing

R_MIN, R_MAX = 0.008, 0.012
D = R_MIN + R_MAX


def sample(diameters, seed, sides="random", generator="front"):
    side = diameters * D
    pk = random_packing(Region2D.rectangle(0, 0, side, side), R_MIN, R_MAX, seed=seed,
                        sides=sides, generator=generator)
    b = Bonds.from_packing(pk.positions, pk.radii, 1.0, 1.0, 0.05 * R_MIN, 1.0)
    return pk.positions, pk.radii, np.column_stack([b.i, b.j]), side


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--generator", choices=["front", "compaction"], default="front")
    ap.add_argument("--parts", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--nu", type=float, nargs="+", default=[0.2, 0.3])
    args = ap.parse_args()
    gen = args.generator
    compaction = gen == "compaction"
    print(f"generator {gen}, load average {os.getloadavg()[0]:.1f}")
    if 1 in args.parts:
        print("1. homogeneity, 120 diameters")
        for sides in (("random",) if compaction else ("after", "random")):
            for seed in (1, 2):
                t = time.perf_counter()
                x, r, p, side = sample(120, seed, sides, gen)
                dt = time.perf_counter() - t
                h = homogeneity(x, r, p)
                ph, z, f = h["packing_fraction"], h["coordination"], h["fabric"]
                print(f"  sides={sides:6s} seed {seed}: {len(r)} discs ({dt:.1f} s, load "
                      f"{os.getloadavg()[0]:.1f}), phi {ph['mean']:.4f} (region "
                      f"{np.pi * np.sum(r * r) / side ** 2:.4f}; radial trend "
                      f"{ph['radial']:+.4f} +- {ph['radial_se']:.4f}), z {z['mean']:.3f} "
                      f"(all discs {2 * len(p) / len(r):.3f}; radial "
                      f"{z['radial']:+.3f} +- {z['radial_se']:.3f}, x {z['x']:+.3f}, y "
                      f"{z['y']:+.3f}), a {f['anisotropy_net']:.3f}, local a "
                      f"{f['local_anisotropy']:.3f}; homogeneous {h['homogeneous']}, "
                      f"isotropic {h['isotropic']}", flush=True)
    if 2 in args.parts:
        print("2. local stiffness (kt / kn = 0.34), 140 diameters")
        for seed in (1, 2):
            x, r, _, side = sample(140, seed, generator=gen)
            c = side / 2
            boxes = [("25-65 D along x", (c + 25 * D, c + 65 * D, c - 20 * D, c + 20 * D)),
                     ("at the seed", (c - 20 * D, c + 20 * D, c - 20 * D, c + 20 * D))]
            if compaction:
                boxes.insert(1, ("25-65 D along y", (c - 20 * D, c + 20 * D, c + 25 * D,
                                                     c + 65 * D)))
            for label, (x0, x1, y0, y1) in boxes:
                s = (x[:, 0] > x0) & (x[:, 0] < x1) & (x[:, 1] > y0) & (x[:, 1] < y1)
                b = Bonds.from_packing(x[s], r[s], 1.0, 1.0, 0.05 * R_MIN, 1.0)
                C = network_elasticity(x[s], r[s], np.column_stack([b.i, b.j]), 1.0, 1.0,
                                       0.34)
                print(f"  seed {seed}, {label}: C11 {C[0, 0]:.4f} C22 {C[1, 1]:.4f} "
                      f"(C22 / C11 {C[1, 1] / C[0, 0]:.3f}) C12 {C[0, 1]:.4f} C33 "
                      f"{C[2, 2]:.4f}", flush=True)
    if 3 in args.parts:
        print("3. representative size of kn: auto (E 10 GPa)")
        for nu in args.nu:
            for seed in (1, 2, 3):
                t = time.perf_counter()
                cal = calibrate("random", 1e10, nu, 1.0, "strain", R_MIN, R_MAX, seed,
                                generator=gen)
                dt = time.perf_counter() - t
                row = []
                for width in (160,):
                    x, r, p, side = sample(width, 100 + seed, generator=gen)
                    core = None if compaction else (side / 2, side / 2, CORE_DIAMETERS * D)
                    lam, mu = network_lame(x, r, p, 1.0, cal.kn, cal.kt, core=core)
                    row.append(_from_lame(lam, mu, "strain"))
                print(f"  nu {nu} seed {seed}: kt/kn {cal.kt / cal.kn:.4f}, check (80 D) E "
                      f"{cal.achieved[0] / 1e9:.3f} GPa nu {cal.achieved[1]:.4f}; 160 D E "
                      f"{row[0][0] / 1e9:.3f} nu {row[0][1]:.4f} "
                      f"({dt:.1f} s, load {os.getloadavg()[0]:.1f})",
                      flush=True)
    if 4 in args.parts:
        print("4. time of about 10,000 discs (radii 0.5 to 1, a 148 x 148 square)")
        reg = Region2D.rectangle(0, 0, 148, 148)
        random_packing(Region2D.rectangle(0, 0, 10, 10), 0.5, 1.0, generator=gen)  # compiled
        for seed in (1, 2, 3):
            load = os.getloadavg()[0]
            t = time.perf_counter()
            if compaction:
                pk, box = compaction_packing(reg, 0.5, 1.0, seed)
                more = (f" ({len(box.radii)} in the box, {box.minimisations} minimisations, "
                        f"{box.steps} FIRE steps, box phi {box.fraction:.4f}, pressure "
                        f"{box.pressure:.2e}, deepest overlap {box.max_overlap / 0.5:.1e} "
                        f"r_min, rattlers {box.rattlers}, seated {box.seated})")
            else:
                pk, more = random_packing(reg, 0.5, 1.0, seed=seed), ""
            dt = time.perf_counter() - t
            print(f"  seed {seed}: {len(pk)} discs in {dt:.2f} s{more}; load {load:.2f}",
                  flush=True)


if __name__ == "__main__":
    main()
