"""Builders: turn a validated model into solver objects.

The only code, besides :mod:`bemdem.model.schema`, that reads the model file's
structure; solvers below it take plain arguments.
"""

from __future__ import annotations

import numpy as np

from bemdem.bem.interior import INSIDE, OUTSIDE, classify_points
from bemdem.bem.mesh import CurveSpec, build_mesh
from bemdem.bem.region import BemRegion, EdgeCondition
from bemdem.elastic import Elastic
from bemdem.errors import GeometryError, ModelError
from bemdem.model.schema import BemSubdomain, CircleCurve, Model

__all__ = [
    "build_bem_region", "build_regions", "build_dems", "check_model", "locate_probes",
    "require_supported",
]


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


def locate_probes(model: Model, regions: dict[str, BemRegion],
                  dems: dict | None = None) -> list[tuple[str, np.ndarray]]:
    """For every probe point, the region that contains it.

    A point on the shared boundary of two regions belongs to the first; a point inside one
    region and inside or on another is an error (the subdomains overlap).

    Returns
    -------
    list of (region name or "", point [2]) in probe order

    Raises
    ------
    ModelError
        Naming each probe point that lies outside every region, or in overlapping ones.
    """
    out = []
    bad = []
    for k, probe in enumerate(model.output.probes):
        pts = np.asarray(probe.points, float)
        codes = {rname: classify_points(reg, pts) for rname, reg in regions.items()}
        if dems:
            from bemdem.model.build_dem import dem_contains

            for dname, setup in dems.items():
                if hasattr(setup, "classify"):
                    codes[dname] = setup.classify(pts)
                else:
                    codes[dname] = np.where(dem_contains(setup, pts), INSIDE, OUTSIDE)
        for j, p in enumerate(pts):
            holders = [rn for rn, c in codes.items() if c[j] != OUTSIDE]
            inside = [rn for rn in holders if codes[rn][j] == INSIDE]
            key = f"output.probes.{k}.points.{j} {p.tolist()} ('{probe.name}')"
            if not holders:
                bad.append(key)
            elif inside and len(holders) > 1:
                raise ModelError(
                    f"{key} lies in subdomains {', '.join(repr(h) for h in holders)}, which "
                    "overlap there; subdomains must not overlap"
                )
            out.append((holders[0] if holders else "", p))
    if bad:
        raise ModelError("probe point(s) outside every region: " + "; ".join(bad[:10]))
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


def check_model(model: Model) -> list[str]:
    """Validate what the schema cannot: geometry, probes, supports.  Returns notes."""
    divisions = None
    if model.interfaces:
        from bemdem.coupled_run import interface_divisions, lattice_divisions

        bem_div, div_notes = lattice_divisions(model)
        regions = build_regions(model, bem_div)
        divisions = interface_divisions(model, regions)
    else:
        regions = build_regions(model)
    dems = build_dems(model, divisions)
    notes = []
    for name, reg in regions.items():
        m = reg.mesh
        notes.append(
            f"subdomain '{name}': {m.n_elements} elements, {m.n_nodes} nodes, "
            f"{m.n_tnodes} traction nodes ({'infinite' if reg.infinite else 'finite'} region)"
        )
        notes += [f"subdomain '{name}': {n}" for n in m.notes]
    for name, setup in dems.items():
        if hasattr(setup, "mesh"):
            notes.append(f"subdomain '{name}': FEM zone of {len(setup.mesh.elements)} "
                         f"{setup.mesh.kind} elements, {len(setup.system.tied)} discs tied")
            ex = getattr(setup, "excavation", None)
            if ex is not None:
                notes.append(
                    f"subdomain '{name}': excavation '{ex.name}': {ex.removed} discs removed "
                    f"(cut {ex.offset:.3g} m inside the opening), {len(ex.wall)} wall discs "
                    f"carry the support, released in stages {ex.stages}")
        notes.append(
            f"subdomain '{name}': {setup.sim.discs.n} discs, {setup.sim.bonds.n} bonds, "
            f"dt = {setup.sim.dt:.3g} s (critical {setup.sim.dt_crit:.3g} s), "
            f"kn = {setup.sim.law.kn:.4g} N/m, kt = {setup.sim.law.kt:.4g} N/m"
        )
    coupled = set()
    if model.interfaces:
        from bemdem.coupled_run import build_partners
        from bemdem.coupling import solving_sequence_of

        partners, ifaces = build_partners(model, regions, dems)
        seq = solving_sequence_of(partners, ifaces)
        coupled = set(partners)
        notes.append(f"solving sequence {seq.order} (solved {seq.solve_order}); conditions: "
                     + "; ".join(f"{k}: " + ", ".join(f"{n} {v}" for n, v in c.items())
                                 for k, c in seq.to_dict()["conditions"].items()))
    require_supported({n: r for n, r in regions.items() if n not in coupled})
    locate_probes(model, regions, dems)
    return notes
