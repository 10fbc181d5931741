"""The headline results of one run, as flat ``column -> number`` pairs for a sweep's table.

Every value comes from the run's :attr:`~bemdem.Result.summary` and probes, by what the
model holds:

- ``iterations``: coupling iterations (an excavation: summed over its stages);
- ``validation.<sample>.<quantity>``: the errors against the model's analytic reference;
- ``wall.<point>``: an excavation's wall displacements (m) at its last stage;
- ``grc.<stage>.support`` and ``grc.<stage>.<point>``: its ground-reaction points;
- ``damage.max_depth`` (m), ``damage.broken_tension``, ``damage.broken_shear``;
- ``<subdomain>.broken_tension``, ``<subdomain>.broken_shear``: the broken bonds of a
  DEM or DEM/FEM subdomain run alone;
- ``probe.<name>.<k>.<ux|uy|sxx|syy|sxy>``: every probe point's values.
"""

from __future__ import annotations

import math
from numbers import Real

__all__ = ["headline", "iterations", "PROBE_VALUES"]

#: the probe columns carried into a sweep's table
PROBE_VALUES = ("ux", "uy", "sxx", "syy", "sxy")


def _number(value) -> float | None:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, Real):
        return float(value)
    if value is None:
        return math.nan
    return None


def _put(out: dict, key: str, value) -> None:
    number = _number(value)
    if number is not None:
        out[key] = number


def _flatten(prefix: str, value, out: dict) -> None:
    if isinstance(value, dict):
        for key, item in value.items():
            if key != "kind":
                _flatten(f"{prefix}.{key}", item, out)
        return
    _put(out, prefix, value)


def iterations(summary: dict) -> float:
    """Coupling iterations: the summary's ``iterations``, or an excavation's summed over
    its stages; NaN for a model that does not iterate."""
    exc = summary.get("excavation") or {}
    per_stage = exc.get("iterations_per_stage")
    if per_stage:
        return float(sum(per_stage))
    value = summary.get("iterations")
    return math.nan if value is None else float(value)


def _excavation(exc: dict, out: dict) -> None:
    stages = exc.get("stages") or []
    if stages:
        for point, value in (stages[-1].get("wall") or {}).items():
            if not point.endswith("_angle"):
                _put(out, f"wall.{point}", value)
    for rec in exc.get("grc") or []:
        for key, value in rec.items():
            if key != "stage":
                _put(out, f"grc.{rec['stage']}.{key}", value)
    damage = exc.get("damage") or {}
    if damage:
        _put(out, "damage.max_depth", damage.get("max_depth"))
        bonds = damage.get("bonds") or {}
        _put(out, "damage.broken_tension", bonds.get("broken_tension"))
        _put(out, "damage.broken_shear", bonds.get("broken_shear"))


def headline(summary: dict, probes=None) -> dict[str, float]:
    """The headline results of a run (see the module's docstring).

    Parameters
    ----------
    summary : the run's summary dict (``summary.json``)
    probes : its probes as a DataFrame (``probe, x, y, ux, uy, sxx, syy, sxy``), or None

    Returns
    -------
    dict
        Column name -> float (NaN where the run has no value).
    """
    out: dict[str, float] = {"iterations": iterations(summary)}
    validation = summary.get("validation")
    if isinstance(validation, dict):
        _flatten("validation", validation, out)
    exc = summary.get("excavation")
    if isinstance(exc, dict):
        _excavation(exc, out)
    else:
        for name, sub in (summary.get("subdomains") or {}).items():
            states = sub.get("bonds_by_state") if isinstance(sub, dict) else None
            if states:
                _put(out, f"{name}.broken_tension", states.get("broken_tension"))
                _put(out, f"{name}.broken_shear", states.get("broken_shear"))
    if probes is not None and len(probes):
        count: dict[str, int] = {}
        for row in probes.itertuples(index=False):
            name = str(row.probe)
            k = count[name] = count.get(name, -1) + 1
            for col in PROBE_VALUES:
                out[f"probe.{name}.{k}.{col}"] = float(getattr(row, col))
    return out
