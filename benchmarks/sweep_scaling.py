"""Sweep scaling: 8 small cases on an embedded cluster of 1 worker and of 2 workers.

Each case is the built-in ``dem_block`` (429 bonded discs, about 2 s on one thread) with
another Young's modulus.  Per cluster size the cluster is started and warmed (one case
per worker, so that every worker has imported bemdem and loaded numba's cached kernels),
then the 8 cases run through :func:`bemdem.sweep` into a folder.  Printed: the sweep's
wall time, the sum of the cases' own run times (``seconds`` in sweep.csv), the overhead
per case (wall time x workers - run times, over the cases) and the speed-up of 2 workers
over 1.  The cluster's start is printed apart: it is paid once per sweep.

    python benchmarks/sweep_scaling.py [--cases 8] [--workers 1 2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import bemdem
from bemdem.sweep.execute import connect

SETS = ["output.figures=false", "output.vtk=false"]


def measure(workers: int, cases: int, folder: Path) -> dict:
    t0 = time.perf_counter()
    with connect(workers=workers) as conn:
        start = time.perf_counter() - t0
        warm = [1.0e11 * (1 + 0.001 * k) for k in range(workers)]
        bemdem.sweep("dem_block", {"materials.rock.E": warm}, client=conn.client,
                     overrides=SETS)
        values = [1.0e11 * (1 + 0.1 * k) for k in range(cases)]
        t1 = time.perf_counter()
        df = bemdem.sweep("dem_block", {"materials.rock.E": values}, client=conn.client,
                          overrides=SETS, out=folder / f"w{workers}")
        wall = time.perf_counter() - t1
    assert (df["status"] == "ok").all(), df[["status", "message"]]
    run = float(df["seconds"].sum())
    return {"workers": workers, "start": start, "wall": wall, "run": run,
            "overhead": (wall * workers - run) / cases}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=8)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.workers:
            rows.append(measure(n, args.cases, Path(tmp)))
    print(f"{'workers':>7} {'start_s':>8} {'wall_s':>8} {'run_s':>8} {'overhead_s':>11} "
          f"{'speed-up':>8}")
    base = rows[0]["wall"]
    for r in rows:
        print(f"{r['workers']:>7} {r['start']:8.2f} {r['wall']:8.2f} {r['run']:8.2f} "
              f"{r['overhead']:11.3f} {base / r['wall']:8.2f}")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
