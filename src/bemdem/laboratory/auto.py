"""``auto`` bond laws and strengths: calibrated to the material's strength, and cached.

A ``dem`` or ``dem_fem`` subdomain may leave its bond law (``bonds.law: auto``) or its
strengths (``bonds.tensile_strength`` / ``shear_strength: auto``) to the laboratory.
:func:`resolve_strengths` replaces them by numbers before a model is built:

:func:`~bemdem.laboratory.calibrate.calibrate_strengths` finds them on the subdomain's
own material, packing statistics, bond law (for ``auto``, the simplest that reaches the
targets) and stiffnesses, averaged over several packing seeds.

Each result is cached in a JSON file named by the hash of everything it depends on (the
material with its strength block, which says the seeds, specimen width and tolerance;
the packing without its seed, the bonds without their strengths, the damping, time
step, plane, thickness, and :data:`VERSION`), in
``$BEMDEM_CACHE`` or ``~/.cache/bemdem``, so that a second run starts at once.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from bemdem.errors import ModelError
from bemdem.laboratory.calibrate import calibrate_strengths
from bemdem.laboratory.specimen import source_part
from bemdem.model.load import load_model
from bemdem.model.schema import Model

__all__ = ["VERSION", "Resolved", "cache_folder", "resolve_strengths"]

#: the version of the calibration's inputs and method: a change invalidates the cache
VERSION = 2


@dataclass
class Resolved:
    """A model with its ``auto`` bonds replaced by calibrated numbers.

    Attributes
    ----------
    model : the resolved model (the input itself when nothing was ``auto``)
    calibrations : ``{subdomain: calibration.json dict}``
    cached : ``{subdomain: True if read from the cache}``
    notes : one line per calibrated subdomain (law, strengths, achieved, cache)
    """

    model: Model
    calibrations: dict[str, dict] = field(default_factory=dict)
    cached: dict[str, bool] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def cache_folder() -> Path:
    """``$BEMDEM_CACHE`` or ``~/.cache/bemdem``, the strength calibrations below
    ``strengths/``."""
    root = os.environ.get("BEMDEM_CACHE")
    return (Path(root) if root else Path.home() / ".cache" / "bemdem") / "strengths"


def _prefix(model: Model, name: str) -> str:
    sub = model.subdomains[name]
    return f"subdomains.{name}.bonds" if sub.type == "dem" else f"subdomains.{name}.dem.bonds"


def _key(model: Model, name: str) -> str:
    material, packing, bonds, damping, time_step = source_part(model, name)
    pk = packing.model_dump(mode="json")
    pk.pop("seed", None)
    bd = bonds.model_dump(mode="json")
    for k in ("tensile_strength", "shear_strength"):
        if bd[k] == "auto":
            bd.pop(k)
    payload = {"version": VERSION, "material": model.materials[material].model_dump(mode="json"),
               "packing": pk, "bonds": bd, "damping": damping.model_dump(mode="json"),
               "time_step": time_step.model_dump(mode="json"), "plane": model.plane,
               "thickness": model.thickness}
    text = json.dumps(payload, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def resolve_strengths(model, *, threads: int | None = None, cache: bool = True,
                      progress=None) -> Resolved:
    """Replace every ``auto`` bond law and strength of ``model`` by calibrated numbers.

    Parameters
    ----------
    model : path, example name, mapping or Model
        As :func:`bemdem.load_model` takes it.  Each calibrated subdomain's material
        ``strength`` block gives the targets and how they are matched: ``seeds`` (packing
        seeds 1 to ``seeds``, the mean over them matched), ``width`` (the specimens',
        in mean particle diameters) and ``tolerance``.
    threads : int, optional
        Numba threads of each laboratory run.
    cache : bool
        Read and write the cache (:func:`cache_folder`).
    progress : callable, optional
        Called with each calibration evaluation's record.

    Returns
    -------
    Resolved

    Raises
    ------
    ModelError
        A target no law reaches (with the reachable ranges), or the calibration's own
        refusals.
    """
    m = load_model(model)
    out = Resolved(m)
    overrides: dict[str, object] = {}
    for name, sub in m.subdomains.items():
        bonds = sub.bonds_spec()
        if bonds is None or not bonds.calibrated:
            continue
        block = m.materials[sub.material].strength
        seeds = tuple(range(1, int(block.seeds) + 1))
        path = cache_folder() / f"{_key(m, name)}.json"
        hit = cache and path.is_file()
        if hit:
            cal = json.loads(path.read_text())
        else:
            cal = calibrate_strengths(m, name, seeds=seeds, width=float(block.width),
                                      tolerance=float(block.tolerance), threads=threads,
                                      progress=progress).to_dict()
            if cache:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(json.dumps(cal, indent=2) + "\n")
        prefix = _prefix(m, name)
        if not cal["converged"]:
            ach = cal["achieved"]
            raise ModelError(
                f"{prefix}: the calibration of the auto bonds to "
                f"materials.{sub.material}.strength did not reach the tolerance "
                f"{100 * cal['tolerance']:g}% (best: UCS {100 * ach['ucs']['error']:+.1f}%, "
                f"BTS {100 * ach['tensile']['error']:+.1f}% at tensile_strength "
                f"{cal['tensile_strength']:.4g} Pa, shear_strength "
                f"{cal['shear_strength']:.4g} Pa; kept in {path}); give more seeds or a "
                "larger tolerance in the strength block, or the strengths themselves")
        overrides |= {f"{prefix}.{k}": v for k, v in cal["bonds"].items()}
        out.calibrations[name] = cal
        out.cached[name] = hit
        ach = cal["achieved"]
        out.notes.append(
            f"{name}: bonds calibrated to materials.{cal['material']}.strength "
            f"({'cached ' + path.name if hit else 'in ' + format(cal['seconds'], '.0f') + ' s'}): "
            f"law {cal['law']}, tensile_strength {cal['tensile_strength']:.4g} Pa, "
            f"shear_strength {cal['shear_strength']:.4g} Pa; UCS {ach['ucs']['mean']:.4g} Pa "
            f"({100 * ach['ucs']['error']:+.1f}%), BTS {ach['tensile']['mean']:.4g} Pa "
            f"({100 * ach['tensile']['error']:+.1f}%)")
    if overrides:
        out.model = load_model(m, overrides)
    return out
