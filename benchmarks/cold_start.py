"""The first ``bemdem run`` on a fresh install against the next ones (issue 18).

numba compiles every kernel a model needs the first time it runs and caches the machine
code (``cache=True``); a fresh install has an empty cache.  This script runs ``bemdem run
MODEL`` in a new process with ``NUMBA_CACHE_DIR`` pointing at an empty folder (cold: what
a user's first run does), then again with the same folder (warm), ``--repeats`` times
each, and prints the wall times and the phases the run's ``summary.json`` records, with
the load average before and after.  The targets: cold at most 20 s, warm default at most
3 s, on an idle 2-core machine.

    python benchmarks/cold_start.py [MODEL] [--repeats 2]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _run(model: str | None, cache: Path, out: Path) -> tuple[float, dict]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    cmd = [sys.executable, "-c", "from bemdem.cli import main; main()", "run"]
    cmd += ([model] if model else []) + ["--out", str(out), "--overwrite", "--quiet"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if proc.returncode not in (0, 3):
        raise SystemExit(f"bemdem run failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    summary = json.loads((out / "summary.json").read_text())
    return dt, summary


def _phases(summary: dict) -> str:
    timings = summary.get("timings") or {}
    if not isinstance(timings, dict):
        return ""
    parts = [f"{k} {v:.2f}" for k, v in timings.items() if isinstance(v, (int, float))]
    return ", ".join(parts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", nargs="?", default=None)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    print(f"# load average before: {os.getloadavg()}")
    print("run   seconds  phases (s)")
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeats):
            cache = Path(tmp) / f"cache{k}"
            cache.mkdir()
            for kind in ("cold", "warm", "warm"):
                dt, s = _run(args.model, cache, Path(tmp) / f"out{k}")
                print(f"{kind:5} {dt:8.1f}  {_phases(s)}", flush=True)
    print(f"# load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
