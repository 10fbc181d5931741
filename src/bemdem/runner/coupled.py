"""The iterative coupled run (paper section 4.3): partners, interfaces, the loop.

An interface ``{between: [A, B], on: EDGE}`` joins the edges named EDGE of both
subdomains.  A BEM region discretises the edge; a DEM/FEM zone takes the same number of
element edges there (:func:`bemdem.runner.build.interface_divisions`), so both sides hold the
same nodes, matched here one to one (unmatched nodes are an error that lists them).
Transfer is work-consistent when both sides interpolate the edge with the same shape
functions: linear BEM elements on an edge under linear FE edges, which is required.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from bemdem.bem.partner import BemPartner
from bemdem.coupling import Interface, accelerator_from_config, couple, solving_sequence_of
from bemdem.demfem.partner import DemFemPartner
from bemdem.errors import ModelError, SolverError
from bemdem.model.schema import Model

__all__ = ["build_partners", "run_coupling", "interface_key"]


def interface_key(iface) -> str:
    """The key of a model's interface: ``A-B:EDGE``."""
    return f"{iface.between[0]}-{iface.between[1]}:{iface.on}"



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
    """Partners and interfaces of a coupled model: a :class:`BemPartner` per BEM region
    (condensed once), a :class:`DemFemPartner` per DEM/FEM subdomain, their interface
    nodes listed in one order on both sides."""
    ifaces, bem_edges, fem_edges = _interfaces(model)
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
                _outside_fem_zone(partners[bem].interface_nodes(key), setup, key, edges[key],
                                  bem)
        qs = setup.spec.quasi_static
        partners[name] = DemFemPartner(
            name, setup.system, _fem_interface_nodes(setup, edges, ref_points),
            setup.supported(), setup.prescribed, ramp=qs.ramp, total=qs.total,
            tolerance=qs.tolerance, max_steps=qs.max_steps, progress=progress)
    return partners, ifaces


def _interfaces(model: Model):
    """The interfaces, and per BEM and DEM/FEM subdomain its interface key -> edge name."""
    ifaces = []
    bem_edges: dict[str, dict] = {}
    fem_edges: dict[str, dict] = {}
    for k, iface in enumerate(model.interfaces):
        a, b = iface.between
        key = interface_key(iface)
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
    return ifaces, bem_edges, fem_edges


def _outside_fem_zone(pts: np.ndarray, setup, key: str, edge: str, bem: str) -> None:
    """Refuse a BEM interface edge whose nodes run inside the FEM zone."""
    scale = max(float(np.ptp(pts, axis=0).max()), 1e-300)
    inside = setup.fem_region.contains(pts, margin=1e-6 * scale)
    if np.any(inside):
        p = pts[np.flatnonzero(inside)[0]]
        raise ModelError(
            f"interface {key}: the edge {edge!r} of BEM region {bem!r} runs inside the FEM "
            f"zone of {setup.name!r} (its node {np.round(p, 6).tolist()} is inside the "
            "zone): the BEM region would overlap the FEM zone; put the interface on the "
            "zone's outer edge (same curve, same radius)")


def _fem_interface_nodes(setup, edges: dict, ref_points: dict) -> dict:
    """Interface key -> the FEM zone's node ids on it, in the neighbour's order."""
    ids = {}
    for key, edge in edges.items():
        nodes = setup.fem_edges.get(edge)
        if nodes is None:
            raise ModelError(f"subdomains.{setup.name}: the interface edge {edge!r} must be "
                             "an edge of its FEM zone")
        pts = setup.mesh.nodes[nodes]
        if key in ref_points:
            nodes = nodes[_match(ref_points[key], pts, f"interface {key}")]
        else:
            ref_points[key] = pts
        ids[key] = nodes
    return ids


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


def solve_coupled(ctx) -> None:
    """A coupled model's phase of the run: condense the BEM regions onto their interfaces,
    then excavate in stages, run condensed, or iterate (paper section 4.3); record it in
    the summary and keep the partners, their histories and the BEM solutions in ``ctx``."""
    from bemdem.dem.driver import History
    from bemdem.runner.kinds import kind_of
    from bemdem.runner.staged import excavated

    model, dems = ctx.model, ctx.built.dems
    dem_progress = ctx.report.dem_progress()
    progress = ctx.report.coupling_progress(float(model.coupling.tolerance))
    with ctx.report.phase("condense", "condensing the BEM regions onto their interfaces"):
        ctx.partners, ctx.ifaces = build_partners(model, ctx.built.regions, dems,
                                                  progress=dem_progress)
    for name, p in ctx.partners.items():
        if isinstance(p, BemPartner):
            ctx.subdomain_summary(name)["condense_seconds"] = p.condense_seconds
    discs = {n: p for n, p in ctx.partners.items() if n in dems}
    try:
        if excavated(dems) is not None:
            from bemdem.runner.excavation import run_excavation

            run_excavation(ctx, progress=progress, dem_progress=dem_progress)
        elif ctx.resume:
            raise ModelError("--resume continues a staged excavation; this model has none")
        elif model.coupling.mode == "condensed":
            _run_condensed(ctx)
        else:
            _run_iterated(ctx, progress)
    except SolverError:
        for name, p in discs.items():  # the state reached, for a look in ParaView
            kind_of(dems[name]).write(ctx.out, dems[name], History(p.history), figures=False)
        raise
    for name, p in ctx.partners.items():
        if isinstance(p, BemPartner):
            ctx.solutions[name] = p.solution()
    for name, p in discs.items():
        ctx.histories[name] = History(p.history)
        ctx.summary["subdomains"][name] = kind_of(dems[name]).summary(dems[name],
                                                                     ctx.histories[name])
        if model.coupling.mode != "condensed" or excavated(dems) is not None:
            ctx.summary["subdomains"][name]["solves"] = p.solves


def _run_condensed(ctx) -> None:
    from bemdem.runner.condensed import run_condensed

    with ctx.report.phase("coupling", "solving with the BEM condensed into the DEM/FEM loop"):
        info = run_condensed(ctx.partners, ctx.ifaces)
    ctx.summary["coupling"] = info
    ctx.summary["converged"] = info["converged"]
    ctx.summary["iterations"] = 0
    if not info["converged"]:
        ctx.summary["notes"].append("condensed run ended out of equilibrium (unbalanced ratio "
                                    f"{info['unbalanced_ratio']:.3g})")


def _run_iterated(ctx, progress) -> None:
    model = ctx.model
    try:
        with ctx.report.phase("coupling", f"iterating {len(ctx.partners)} subdomains "
                              f"({model.coupling.accelerator.get('type', '?')})"):
            result, seq = run_coupling(model, ctx.partners, ctx.ifaces, progress=progress)
    except SolverError as exc:
        res = getattr(exc, "result", None)
        if res is not None:
            ctx.summary["coupling"] = res.to_dict()
        raise
    ctx.summary["coupling"] = result.to_dict()
    ctx.summary["converged"] = bool(result.converged)
    ctx.summary["iterations"] = int(result.iterations)
    ctx.summary["residuals"] = [float(r) for r in result.residuals]
    ctx.summary["sequence"] = seq.to_dict()
    ctx.summary["accelerator"] = dict(model.coupling.accelerator)
    if not result.converged:
        ctx.summary["notes"].append(f"coupling did not converge in {result.iterations} "
                                    f"iterations (last residual {result.residuals[-1]:.3g})")
