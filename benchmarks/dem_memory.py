"""Memory of a million bonded discs: peak resident set size while stepping.

A hexagonal lattice of about 10^6 discs (R = 0.01 m) in a square, every touching pair
bonded (about 3 10^6 bonds), stepped 20 times.  Prints particles, bonds, the peak RSS of
the process (getrusage) and the bytes per particle.  The issue's bar: under 2 GB.
Run: ``python benchmarks/dem_memory.py [--n 1000000]``.
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np

from bemdem.dem.bonds import Bonds, ContactLaw
from bemdem.dem.packing import Region2D, hexagonal_lattice
from bemdem.dem.simulation import Damping, Simulation
from bemdem.dem.state import Discs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    args = ap.parse_args()
    r = 0.01
    side = np.sqrt(args.n * 2 * np.sqrt(3) * r * r)
    t0 = time.perf_counter()
    pk = hexagonal_lattice(Region2D.rectangle(0, 0, side, side), r)
    d = Discs.from_packing(pk.positions, pk.radii, 2700.0)
    law = ContactLaw(1e8, 3e7)
    b = Bonds.from_packing(pk.positions, pk.radii, law.kn, law.kt, 1e-6 * r)
    sim = Simulation(d, b, law, Damping("local", 0.7))
    t_setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    sim.step(20)
    t_step = (time.perf_counter() - t0) / 20
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(f"{'particles':>10} {'bonds':>9} {'setup_s':>8} {'s_per_step':>10} "
          f"{'peak_rss_MB':>11} {'bytes_per_particle':>18}")
    print(f"{d.n:>10} {b.n:>9} {t_setup:>8.2f} {t_step:>10.4f} {peak / 2**20:>11.0f} "
          f"{peak / d.n:>18.0f}")


if __name__ == "__main__":
    main()
