"""Plain-text outputs: ``summary.json`` and ``probes.csv``."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

__all__ = ["write_json", "write_probes_csv", "PROBE_COLUMNS"]

PROBE_COLUMNS = ("probe", "x", "y", "ux", "uy", "sxx", "syy", "sxy")


def _plain(obj):
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.generic):
        return _plain(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: Path, data: dict) -> Path:
    """Write ``data`` as indented JSON (numpy values converted, NaN as null)."""
    path = Path(path)
    path.write_text(json.dumps(_plain(data), indent=2) + "\n")
    return path


def write_probes_csv(path: Path, names, points, u, stress) -> Path:
    """One row per probe point: ``probe,x,y,ux,uy,sxx,syy,sxy`` (SI units, tension positive).

    Parameters
    ----------
    names : [n] probe name of each row; points : [n, 2]; u : [n, 2]; stress : [n, 3]
    """
    path = Path(path)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(PROBE_COLUMNS)
        for name, p, d, s in zip(names, points, u, stress, strict=True):
            w.writerow([name, *(f"{v:.10g}" for v in (*p, *d, *s))])
    return path
