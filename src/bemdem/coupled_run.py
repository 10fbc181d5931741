"""Building and running a coupled model: partners, interfaces, the iterative loop.

An interface ``{between: [A, B], on: EDGE}`` joins the edges named EDGE of both
subdomains.  A BEM region discretises the edge; a DEM/FEM zone takes the same number of
element edges there (``divisions``), so both sides hold the same nodes, matched here one
to one (unmatched nodes are an error that lists them).  Transfer is work-consistent when
both sides interpolate the edge with the same shape functions: linear BEM elements on an
edge under linear FE edges, which is required.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from bemdem.bem.partner import BemPartner
from bemdem.coupling import (
    Condition,
    Interface,
    accelerator_from_config,
    couple,
    solving_sequence_of,
)
from bemdem.dem.packing import axis_rectangle, fitted_columns
from bemdem.demfem.region import DemFemRegion
from bemdem.errors import ModelError, SolverError
from bemdem.model.schema import Model

__all__ = ["lattice_divisions", "interface_divisions", "build_partners", "run_coupling",
           "run_condensed", "attach_condensed", "solve_condensed", "condensed_neighbours"]


def _key(iface) -> str:
    return f"{iface.between[0]}-{iface.between[1]}:{iface.on}"


def lattice_divisions(model: Model) -> tuple[dict, list[str]]:
    """Element counts for BEM interface edges over a square lattice: so that the element
    edges fall between columns of discs, the count is the number of columns (one column per
    element, whatever ``size`` asks).

    Applies to a horizontal interface edge spanning the x-range of a rectangular DEM region
    packed as a square lattice (the radius fitted to whole columns, see
    :func:`bemdem.model.build_dem.pack_and_bond`).  Returns ``({bem: {edge: n}}, notes)``.
    """
    out: dict = {}
    notes: list[str] = []
    for iface in model.interfaces:
        a, b = iface.between
        for bem, dfm in ((a, b), (b, a)):
            sb, sd = model.subdomains[bem], model.subdomains[dfm]
            if sb.type != "bem" or sd.type != "dem_fem" or sd.dem.packing.kind != "square":
                continue
            poly = sd.dem.region.polygon
            rect = None if poly is None or sd.dem.region.holes else axis_rectangle(poly)
            if rect is None:
                continue
            x0, _, x1, _ = rect
            for curve in sb.boundary:
                if getattr(curve, "polygon", None) is None:
                    continue
                v = np.asarray(curve.polygon, float)
                names = curve.edge_names()
                for k in range(len(v)):
                    e0, e1 = v[k], v[(k + 1) % len(v)]
                    if names[k] != iface.on or abs(e0[1] - e1[1]) > 1e-9 * (x1 - x0):
                        continue
                    if not np.allclose(sorted([e0[0], e1[0]]), [x0, x1], atol=1e-9 * (x1 - x0)):
                        continue
                    n_c, _ = fitted_columns(x1 - x0, float(sd.dem.packing.radius))
                    # one column per element: the disc then sits where the element's 2 x 2
                    # Gauss rule is symmetric (two columns per element read 1e-4 off)
                    out.setdefault(bem, {})[iface.on] = n_c
                    notes.append(f"subdomains.{bem}: {n_c} elements on edge {iface.on!r}, "
                                 "one per column of discs")
    return out, notes


def interface_divisions(model: Model, regions: dict) -> dict:
    """For every DEM/FEM subdomain, edge name -> element edges its BEM neighbour puts there;
    a BEM interface edge must have linear elements."""
    out: dict = {}
    for k, iface in enumerate(model.interfaces):
        a, b = iface.between
        for bem, other in ((a, b), (b, a)):
            if bem in regions and model.subdomains[other].type == "dem_fem":
                m = regions[bem].mesh
                els = m.elements_named([iface.on])
                if np.any(m.nen[els] != 2):
                    raise ModelError(
                        f"interfaces[{k}] ({bem}, {other} on {iface.on!r}): the BEM edge must "
                        f"have linear elements (`element: linear` for subdomains.{bem}) so that "
                        "it interpolates the interface as the FEM zone's linear edges do")
                out.setdefault(other, {})[iface.on] = int(len(els))
    return out


def _match(points_a: np.ndarray, points_b: np.ndarray, where: str) -> np.ndarray:
    """Index into ``points_b`` of each point of ``points_a`` (one to one)."""
    scale = max(float(np.ptp(np.vstack([points_a, points_b]), axis=0).max()), 1e-300)
    tol = 1e-6 * scale
    d, idx = cKDTree(points_b).query(points_a)
    bad_a = np.flatnonzero(d > tol)
    unused = np.setdiff1d(np.arange(len(points_b)), idx[d <= tol])
    if bad_a.size or unused.size or len(points_a) != len(points_b):
        msg = [f"{where}: the two sides' interface nodes do not match"]
        if bad_a.size:
            msg.append("unmatched on the first side: " + ", ".join(
                str(np.round(points_a[i], 9).tolist()) for i in bad_a[:8]))
        if unused.size:
            msg.append("unmatched on the second side: " + ", ".join(
                str(np.round(points_b[i], 9).tolist()) for i in unused[:8]))
        raise ModelError("; ".join(msg))
    return idx


def build_partners(model: Model, regions: dict, dems: dict, progress=None):
    """Partners and interfaces of a coupled model."""
    ifaces = []
    bem_edges: dict[str, dict] = {}
    fem_edges: dict[str, dict] = {}
    for k, iface in enumerate(model.interfaces):
        a, b = iface.between
        key = _key(iface)
        ifaces.append(Interface(key, a, b))
        for s in (a, b):
            t = model.subdomains[s].type
            if t == "bem":
                bem_edges.setdefault(s, {})[key] = iface.on
            elif t == "dem_fem":
                fem_edges.setdefault(s, {})[key] = iface.on
            else:
                raise ModelError(f"interfaces[{k}]: subdomain {s!r} is of type {t}; a `dem` "
                                 "subdomain has no FEM zone to couple through, use `dem_fem`")
    partners = {name: BemPartner(regions[name], edges) for name, edges in bem_edges.items()}
    ref_points = {}
    for iface in ifaces:
        for s in iface.sides:
            if s not in partners:
                continue
            pts = partners[s].interface_nodes(iface.key)
            if iface.key in ref_points:  # the second BEM side lists them as the first does
                partners[s].reorder(iface.key, _match(ref_points[iface.key], pts,
                                                      f"interface {iface.key}"))
            else:
                ref_points[iface.key] = pts
    for name, edges in fem_edges.items():
        setup = dems[name]
        for key in edges:
            for bem in (s for s in bem_edges if key in bem_edges[s]):
                pts = partners[bem].interface_nodes(key)
                scale = max(float(np.ptp(pts, axis=0).max()), 1e-300)
                inside = setup.fem_region.contains(pts, margin=1e-6 * scale)
                if np.any(inside):
                    p = pts[np.flatnonzero(inside)[0]]
                    raise ModelError(
                        f"interface {key}: the edge {edges[key]!r} of BEM region {bem!r} runs "
                        f"inside the FEM zone of {name!r} (its node {np.round(p, 6).tolist()} "
                        "is inside the zone): the BEM region would overlap the FEM zone; put "
                        "the interface on the zone's outer edge (same curve, same radius)")
        qs = setup.spec.quasi_static
        ids = {}
        for key, edge in edges.items():
            nodes = setup.fem_edges.get(edge)
            if nodes is None:
                raise ModelError(f"subdomains.{name}: the interface edge {edge!r} must be an "
                                 "edge of its FEM zone")
            pts = setup.mesh.nodes[nodes]
            if key in ref_points:
                order = _match(ref_points[key], pts, f"interface {key}")
                nodes = nodes[order]
            else:
                ref_points[key] = pts
            ids[key] = nodes
        partners[name] = DemFemRegion(
            name, setup.system, ids, setup.supported(), setup.prescribed,
            ramp=qs.ramp, total=qs.total, tolerance=qs.tolerance, max_steps=qs.max_steps,
            progress=progress)
    return partners, ifaces


def condensed_neighbours(partners: dict, ifaces: list) -> dict[str, str]:
    """BEM region -> the DEM/FEM subdomain it is condensed into (``coupling.mode:
    condensed``): every interface must join one of each, and a BEM region one DEM/FEM."""
    where = "coupling.mode: condensed"
    neighbour: dict[str, str] = {}
    for iface in ifaces:
        bem = [s for s in iface.sides if isinstance(partners[s], BemPartner)]
        dfm = [s for s in iface.sides if isinstance(partners[s], DemFemRegion)]
        if len(bem) != 1 or len(dfm) != 1:
            raise ModelError(f"{where} needs every interface between a BEM region and a "
                             f"dem_fem subdomain ({iface.key} is not)")
        if neighbour.setdefault(bem[0], dfm[0]) != dfm[0]:
            raise ModelError(f"{where}: BEM region {bem[0]!r} touches two DEM/FEM subdomains; "
                             "it can be condensed into one only")
    if not neighbour:
        raise ModelError(f"{where} needs an interface between a BEM region and a dem_fem one")
    return neighbour


def attach_condensed(partners: dict, ifaces: list, hold: bool = False) -> dict[str, str]:
    """Each BEM region's ``F = F0 + K u`` (eqs. 13-22) as a boundary operator on the FE
    nodes of its DEM/FEM neighbour.  ``F0`` is ramped with the neighbour's loads, or with
    ``hold`` applied at full value from the start (an in-situ state, whose installed stresses
    it balances).  Returns :func:`condensed_neighbours`."""
    neighbour = condensed_neighbours(partners, ifaces)
    for bem, dfm in neighbour.items():
        p, d = partners[bem], partners[dfm]
        ids = np.full(len(p.cond.nodes), -1, dtype=np.int64)
        for key, rows in p._rows.items():
            ids[rows] = d.edges[key]
        if np.any(ids < 0):
            raise ModelError(f"coupling.mode: condensed: BEM region {bem!r} has interface "
                             "nodes without FE nodes")
        if hold:
            d.system.add_operator(ids, np.zeros(2 * len(ids)), p.cond.K)
            np.add.at(d.system.base_n, ids, -p.cond.F0.reshape(-1, 2))
        else:
            d.system.add_operator(ids, p.cond.F0, p.cond.K)
    return neighbour


def solve_condensed(partners: dict, neighbour: dict[str, str]) -> dict:
    """One quasi-static run of each DEM/FEM subdomain with its condensed neighbours, then
    the BEM regions at the FE nodes' displacements.  Returns what ``summary.json``
    records: ``subdomains`` (costs), ``seconds``, ``converged``, ``unbalanced_ratio``."""
    import time

    t0 = time.perf_counter()
    out = {"mode": "condensed", "subdomains": {}}
    for dfm in sorted(set(neighbour.values())):
        partners[dfm].solve({})
        out["subdomains"][dfm] = partners[dfm].last_cost()
    for bem, dfm in neighbour.items():
        p, d = partners[bem], partners[dfm]
        p.solve({key: Condition("dirichlet", d.system.fem.u[d.edges[key]].copy())
                 for key in p._rows})
    ratios = [c.get("unbalanced_ratio") or 0.0 for c in out["subdomains"].values()]
    out["seconds"] = time.perf_counter() - t0
    out["converged"] = bool(max(ratios) < 1e-4)
    out["unbalanced_ratio"] = float(max(ratios))
    return out


def run_condensed(model: Model, partners: dict, ifaces: list) -> dict:
    """``coupling.mode: condensed``: the BEM regions act inside the DEM/FEM's explicit loop
    (:func:`attach_condensed`), so one quasi-static run solves the coupled problem; the BEM
    interface displacements are then the FE nodes'.  Returns what ``summary.json``
    records."""
    return solve_condensed(partners, attach_condensed(partners, ifaces))


def run_coupling(model: Model, partners: dict, ifaces: list, progress=None):
    """The solving sequence and the iteration; returns (result, sequence)."""
    cs = model.coupling
    seq = solving_sequence_of(partners, ifaces)
    try:
        acc = accelerator_from_config(cs.accelerator)
    except ModelError as exc:
        raise ModelError(f"coupling.accelerator: {exc}") from None
    try:
        result = couple(partners, ifaces, seq, acc, tolerance=float(cs.tolerance),
                        max_iterations=int(cs.max_iterations), beta=float(cs.beta),
                        progress=progress)
    except SolverError as exc:
        exc.sequence = seq
        raise
    return result, seq
