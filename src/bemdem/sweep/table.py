"""A sweep's table: one row per case, and the files it is written to.

Columns: ``case`` (the id), ``index``, one column per varied key (a list or mapping
value as its JSON text), ``seed`` (with seeds), ``status``, ``message``, ``seconds`` (the
case's run time on its worker), then the headline results
(:mod:`bemdem.sweep.headline`).  ``sweep.csv`` holds it, and ``sweep.parquet`` too where
pyarrow is installed.  A finished case's row is read back from its folder for
``--resume``.
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pandas as pd

from bemdem.sweep.cases import Case
from bemdem.sweep.execute import ROW_FILE
from bemdem.sweep.headline import headline

__all__ = ["FINISHED", "frame", "write_table", "stored_row", "CSV", "PARQUET", "STATUSES"]

#: statuses of a case that --resume does not run again (the run ended with a result)
FINISHED = ("ok", "not_converged", "failed")
#: every status a case can have in the table
STATUSES = ("ok", "not_converged", "failed", "lost", "interrupted", "pending")
CSV = "sweep.csv"
PARQUET = "sweep.parquet"

_FIRST = ("status", "message", "seconds", "iterations")


def _cell(value):
    if isinstance(value, list | tuple | dict):
        return json.dumps(value)
    return value


def frame(cases: list[Case], rows: dict[str, dict]) -> pd.DataFrame:
    """The table of ``cases``; a case without a row is ``pending``."""
    records = []
    for case in cases:
        rec = {"case": case.id, "index": case.index}
        rec.update({k: _cell(v) for k, v in case.values.items()})
        if case.seed is not None:
            rec["seed"] = case.seed
        row = rows.get(case.id) or {"status": "pending", "message": None}
        for key in _FIRST:
            rec[key] = row.get(key, math.nan if key in ("seconds", "iterations") else None)
        rec.update({k: v for k, v in row.items() if k not in _FIRST})
        records.append(rec)
    df = pd.DataFrame.from_records(records)
    if "case" not in df:
        df = pd.DataFrame(columns=["case", "index", *_FIRST])
    return df


def write_table(folder: Path, df: pd.DataFrame) -> list[Path]:
    """``sweep.csv`` (floats written exactly), and ``sweep.parquet`` where pyarrow is
    installed; returns the paths written."""
    folder = Path(folder)
    paths = [folder / CSV]
    df.to_csv(paths[0], index=False)
    if importlib.util.find_spec("pyarrow") is not None:
        paths.append(folder / PARQUET)
        df.to_parquet(paths[1], index=False)
    return paths


def stored_row(folder: Path) -> dict | None:
    """The row of the case run in ``folder`` if it finished (:data:`FINISHED`), else
    None: the row its task wrote, or, without it, one made from ``summary.json`` and
    ``probes.csv`` (probe values then to the 10 digits the file holds)."""
    folder = Path(folder)
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    status = summary.get("status") if isinstance(summary, dict) else None
    if status not in FINISHED:
        return None
    try:
        row = json.loads((folder / ROW_FILE).read_text())
        if isinstance(row, dict) and row.get("status") == status:
            return row
    except (OSError, ValueError):
        pass
    probes = folder / "probes.csv"
    table = pd.read_csv(probes) if probes.is_file() else None
    seconds = (summary.get("timings") or {}).get("total", math.nan)
    return {"status": status, "message": summary.get("message"), "seconds": seconds,
            **headline(summary, table)}
