"""Builders: turn a validated model into solver objects.

The only code, besides :mod:`bemdem.model.schema`, that reads the model file's
structure; solvers below it take plain arguments.
"""

from __future__ import annotations

import numpy as np

from bemdem.bem.mesh import CurveSpec, build_mesh
from bemdem.bem.region import BemRegion, EdgeCondition
from bemdem.elastic import Elastic
from bemdem.errors import GeometryError, ModelError
from bemdem.model.schema import BemSubdomain, CircleCurve, Model

__all__ = ["build_bem_region", "build_regions", "build_dems", "require_supported",
           "require_held"]


def _curve_spec(curve, label: str, divisions: dict | None = None) -> CurveSpec:
    if isinstance(curve, CircleCurve):
        return CurveSpec(
            "circle", (curve.name,), curve.element, curve.size,
            center=tuple(curve.circle.center), radius=float(curve.circle.radius), label=label,
        )
    return CurveSpec(
        "polygon", tuple(curve.edge_names()), curve.element, curve.size,
        vertices=np.asarray(curve.polygon, float), label=label,
        divisions=tuple(sorted((divisions or {}).items())),
    )


def _edge_conditions(sub: BemSubdomain) -> dict[str, EdgeCondition]:
    merged: dict[str, dict] = {}
    for c in sub.conditions:
        d = merged.setdefault(c.on, {})
        if c.displacement is not None:
            d["displacement"] = tuple(None if v is None else float(v) for v in c.displacement)
        if c.traction is not None:
            d["traction"] = tuple(float(v) for v in c.traction)
        if c.pressure is not None:
            d["pressure"] = float(c.pressure)
    return {k: EdgeCondition(**v) for k, v in merged.items()}


def build_bem_region(model: Model, name: str, divisions: dict | None = None) -> BemRegion:
    """The :class:`~bemdem.bem.region.BemRegion` of subdomain ``name`` (``divisions``:
    edge name -> number of elements, overriding the element size there).

    Raises
    ------
    ModelError, GeometryError
        With the key path of the culprit (``subdomains.NAME.boundary.K``, ``materials``...).
    """
    sub = model.subdomains[name]
    specs = [
        _curve_spec(c, f"subdomains.{name}.boundary.{k}", divisions)
        for k, c in enumerate(sub.boundary)
    ]
    try:
        mesh = build_mesh(specs, sub.region == "infinite")
    except GeometryError as exc:
        raise GeometryError(f"subdomain '{name}': {exc}") from None
    mat = model.materials[sub.material]
    try:
        elastic = Elastic(float(mat.E), float(mat.nu), model.plane)
    except ModelError as exc:
        raise ModelError(f"materials.{sub.material}: {exc}") from None
    s = model.insitu_stress
    return BemRegion(
        name, mesh, elastic, infinite=sub.region == "infinite",
        insitu=(float(s.sxx), float(s.syy), float(s.sxy)),
        conditions=_edge_conditions(sub), thickness=float(model.thickness),
    )


def build_regions(model: Model, divisions: dict | None = None) -> dict[str, BemRegion]:
    """Every BEM subdomain's solver object, by name (``divisions``: subdomain -> edge name
    -> number of elements)."""
    return {name: build_bem_region(model, name, (divisions or {}).get(name))
            for name, sub in model.subdomains.items() if sub.type == "bem"}


def build_dems(model: Model, divisions: dict | None = None) -> dict:
    """Every DEM and DEM/FEM subdomain, packed, bonded and calibrated, by name.

    ``divisions``: subdomain -> {edge name: element edges} for the FEM zones' interfaces.
    """
    from bemdem.model.build_dem import build_dem
    from bemdem.model.build_demfem import build_demfem

    out = {}
    for name, sub in model.subdomains.items():
        if sub.type == "dem":
            out[name] = build_dem(model, name)
        elif sub.type == "dem_fem":
            out[name] = build_demfem(model, name, (divisions or {}).get(name))
    return out


def require_supported(regions: dict[str, BemRegion]) -> None:
    """Raise for a region solved alone that floats under its displacement conditions."""
    for name, reg in regions.items():
        if not reg.is_supported():
            raise ModelError(
                f"subdomains.{name}: the region floats (its displacement conditions do not stop "
                "rigid-body motion); add displacement conditions, e.g. {on: EDGE, "
                "displacement: [0, 0]}"
            )


def require_held(model: Model) -> None:
    """Raise for a DEM or DEM/FEM subdomain that floats: no displacement condition of its
    own and no interface to a subdomain that could hold it (as :func:`require_supported`
    refuses a BEM region solved alone).  A coupled one is left to the solving sequence,
    which refuses a floating island of coupled subdomains."""
    coupled = {s for iface in model.interfaces for s in iface.between}
    for name, sub in model.subdomains.items():
        if sub.type not in ("dem", "dem_fem") or name in coupled:
            continue
        if not any(c.displacement is not None for c in sub.conditions):
            raise ModelError(
                f"subdomains.{name}: the subdomain floats (it has no displacement condition, "
                "and no interface couples it to another subdomain); add displacement "
                "conditions, e.g. {on: EDGE, displacement: [0, 0]}"
            )
