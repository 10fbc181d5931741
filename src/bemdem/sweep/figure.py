"""``sweep.png``: the headline results against the first varied key.

One panel per headline quantity (at most four, chosen by :func:`quantities`), one line
per value of the other varied keys, and, with seeds, the mean over the seeds with their
range as a band.  Only cases that ran to an end (``ok``, ``not_converged``) are drawn.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

__all__ = ["plot_sweep", "quantities", "MAX_PANELS"]

MAX_PANELS = 4

#: headline columns in the order they are preferred for the figure
_PREFERRED = ("wall.crown", "wall.springline_right", "damage.max_depth",
              "damage.broken_tension", "damage.broken_shear")
_PREFIXES = ("wall.", "damage.", "validation.", "probe.")


def quantities(df: pd.DataFrame, limit: int = MAX_PANELS) -> list[str]:
    """The headline columns drawn: an excavation's wall displacements and damage, else
    the validation errors, else the first probe values, else the iterations; only
    columns with a finite value that is not the same in every case (when any varies)."""
    cols = [c for c in df.columns if isinstance(c, str)]

    def usable(c):
        values = pd.to_numeric(df[c], errors="coerce").to_numpy(float)
        return np.isfinite(values).any()

    def varies(c):
        values = pd.to_numeric(df[c], errors="coerce").dropna().to_numpy(float)
        return values.size > 1 and np.ptp(values) > 0

    ordered = [c for c in _PREFERRED if c in cols]
    for prefix in _PREFIXES:
        ordered += [c for c in cols if c.startswith(prefix) and c not in ordered]
    ordered.append("iterations")
    ordered = [c for c in ordered if c in cols and usable(c)]
    chosen = [c for c in ordered if varies(c)] or ordered
    return chosen[:limit]


def _numeric(values: pd.Series) -> tuple[np.ndarray, list[str] | None]:
    """x positions: the values if they are numbers, else 0, 1, ... with their labels."""
    x = pd.to_numeric(values, errors="coerce")
    if x.notna().all():
        return x.to_numpy(float), None
    labels = list(dict.fromkeys(str(v) for v in values))
    return np.array([labels.index(str(v)) for v in values], float), labels


def plot_sweep(path: Path, df: pd.DataFrame, varied: list[str], title: str) -> Path | None:
    """Draw ``df`` (a sweep's table) into ``path``; None when nothing can be drawn (no
    case ran to an end, or no headline quantity)."""
    done = df[df["status"].isin(["ok", "not_converged"])] if len(df) else df
    if done.empty:
        return None
    xkey = varied[0] if varied else ("seed" if "seed" in done else "index")
    others = [k for k in varied[1:]]
    ys = quantities(done)
    if not ys:
        return None
    x_all, labels = _numeric(done[xkey])
    done = done.assign(_x=x_all)
    groups = done.groupby([done[k].astype(str) for k in others], sort=False) if others \
        else [((), done)]
    fig, axes = plt.subplots(len(ys), 1, figsize=(6.4, 2.6 * len(ys) + 0.6), squeeze=False,
                             sharex=True)
    for ax, y in zip(axes[:, 0], ys, strict=True):
        for key, part in groups:
            key = key if isinstance(key, tuple) else (key,)
            name = ", ".join(f"{k}={v}" for k, v in zip(others, key, strict=True))
            values = pd.to_numeric(part[y], errors="coerce")
            stats = values.groupby(part["_x"]).agg(["mean", "min", "max", "count"])
            line, = ax.plot(stats.index, stats["mean"], "o-", ms=4, label=name or None)
            if (stats["count"] > 1).any():
                ax.fill_between(stats.index, stats["min"], stats["max"], alpha=0.25,
                                color=line.get_color(), lw=0)
        ax.set_ylabel(y)
        ax.grid(alpha=0.3)
        if others:
            ax.legend(fontsize=7)
    ax = axes[-1, 0]
    ax.set_xlabel(xkey)
    if labels is not None:
        ax.set_xticks(range(len(labels)), labels, rotation=20, fontsize=7)
    band = " (seeds: mean and range)" if "seed" in done and done["seed"].nunique() > 1 \
        and xkey != "seed" else ""
    fig.suptitle(f"{title}{band}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
