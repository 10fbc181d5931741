"""Builder of a ``type: dem_fem`` subdomain: FEM zone, particles, overlap, conditions.

Conditions name edges of either part.  On the FEM zone a displacement fixes the nodes of
the edge; a traction or pressure becomes consistent nodal forces (``t L / 2`` to each end
of every element edge).  On the particles a displacement acts on the layer next to the
edge (as for ``type: dem``), each disc bonded to an anchor at its foot on the edge by a
bond of half length (twice the stiffness), so that the edge, not the discs' centres, is
where the displacement holds; tractions are shared by tributary length.  Where an edge of
both parts runs through the overlap, loads are shared by the bridging weights.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from bemdem.dem.bonds import Bonds, ContactLaw, FlatJoint
from bemdem.dem.calibrate import Calibration
from bemdem.dem.packing import Packing, Region2D, mean_coordination
from bemdem.dem.simulation import Damping
from bemdem.dem.state import Discs
from bemdem.demfem import Bridging, DemFemSystem, weighted_system
from bemdem.demfem.aligned import aligned_zone
from bemdem.demfem.insitu import (
    Excavation,
    excavate,
    matched_prestrain,
    prestrain_bonds,
    relax_prestrain,
    strain_of,
    wall_offset,
)
from bemdem.demfem.overlap import boundary_pieces
from bemdem.elastic import Elastic
from bemdem.errors import ModelError
from bemdem.fem.mesh import (
    FemMesh,
    annulus_mesh,
    boundary_edges,
    nodes_on_circle,
    nodes_on_segment,
    polygon_mesh,
    read_mesh,
)
from bemdem.model.build_dem import edge_particles, keyed, pack_and_bond, region_edges
from bemdem.model.schema import DemFemSubdomain, Model

__all__ = ["DemFemSetup", "build_demfem"]


@dataclass
class DemFemSetup:
    """A DEM/FEM subdomain ready to run.

    Attributes
    ----------
    name, spec : name and schema; system : the coupled explicit system
    dem_region, fem_region : the particles' region and the FEM zone; mesh : the FEM mesh
    bridging : the overlap weights; packing : discs before bonding (anchors excluded)
    n_real : number of real discs (anchors follow them in ``system.sim.discs``)
    dem_edges : edge name -> disc ids next to it; fem_edges : edge name -> node ids in order
    prescribed : {"dem": (mask, target), "fem": (mask, target)} displacement conditions
    calibration, coordination, area_per_particle : as for ``type: dem``
    """

    name: str
    spec: DemFemSubdomain
    system: DemFemSystem
    dem_region: Region2D
    fem_region: Region2D
    mesh: FemMesh
    bridging: Bridging
    packing: Packing
    n_real: int
    calibration: Calibration | None
    prescribed: dict
    dem_edges: dict[str, np.ndarray] = field(default_factory=dict)
    fem_edges: dict[str, np.ndarray] = field(default_factory=dict)
    coordination: float = 0.0
    area_per_particle: float = 0.0
    excavation: Excavation | None = None
    insitu: np.ndarray | None = None

    @property
    def sim(self):
        return self.system.sim

    def _tol(self) -> float:
        return 1e-9 * max(self.dem_region.scale(), self.fem_region.scale())

    def _in_opening(self, p: np.ndarray, margin: float) -> np.ndarray:
        """Points inside the excavated opening, farther than ``margin`` from its wall."""
        if self.excavation is None:
            return np.zeros(len(p), bool)
        return self.excavation.region.contains(p, margin=margin)

    def contains(self, points) -> np.ndarray:
        """Points in the DEM region or the FEM zone (closed), the excavated opening (open)
        left out: its discs are gone."""
        p = np.atleast_2d(np.asarray(points, float))
        return ((self.bridging.in_dem(p) | self.bridging.in_fem(p))
                & ~self._in_opening(p, self._tol()))

    def classify(self, points) -> np.ndarray:
        """INSIDE, ON (the boundary, within 1e-9 of the size) or OUTSIDE, as for BEM; a
        point in the excavated opening is OUTSIDE, one on its wall ON."""
        from bemdem.bem.interior import INSIDE, ON_BOUNDARY, OUTSIDE

        p = np.atleast_2d(np.asarray(points, float))
        tol = self._tol()
        strict = ((self.dem_region.contains(p, margin=tol)
                   | self.fem_region.contains(p, margin=tol))
                  & ~self._in_opening(p, -tol))
        near = self.contains(p)
        return np.where(strict, INSIDE, np.where(near, ON_BOUNDARY, OUTSIDE))

    def supported(self) -> bool:
        """Enough displacement conditions of its own to be held against rigid motion."""
        return any(c.displacement is not None for c in self.spec.conditions)


def _mesh_loops(mesh: FemMesh) -> Region2D:
    """The region a mesh covers, from its boundary edges chained into loops."""
    edges = boundary_edges(mesh)
    nxt = {int(a): int(b) for a, b in edges}
    loops, seen = [], set()
    for start in nxt:
        if start in seen:
            continue
        loop, k = [], start
        while k not in seen:
            seen.add(k)
            loop.append(k)
            k = nxt.get(k, start)
        loops.append(mesh.nodes[loop])
    loops.sort(key=lambda p: -abs(0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1)
                                              - np.roll(p[:, 0], -1) * p[:, 1])))
    return Region2D(loops[0], tuple(loops[1:]))


def _fem_zone(spec: DemFemSubdomain, label: str, divisions: dict | None):
    """FEM mesh, its region, and edge name -> list of geometric edges."""
    f = spec.fem
    if f.mesh is not None:
        path = Path(f.mesh)
        if not path.is_file():
            raise ModelError(f"{label}.fem.mesh: no file {str(path)!r}")
        mesh = read_mesh(path)
        if f.element != mesh.kind:
            raise ModelError(f"{label}.fem.element: {f.element} but the mesh file has "
                             f"{mesh.kind} elements")
        region = _mesh_loops(mesh)
        edges = [("segment", np.asarray(p[0], float), np.asarray(p[1], float), None, name)
                 for name, p in f.edges.items()]
        return mesh, region, edges
    region, edges = region_edges(f.boundary, f"{label}.fem.boundary")
    b = f.boundary
    size = float(f.size)
    try:
        if b.annulus is not None:
            sectors = (divisions or {}).get(b.edge_names()[1])
            mesh = annulus_mesh(tuple(b.annulus.center), float(b.annulus.inner),
                                float(b.annulus.outer), size, f.element, sectors=sectors)
        else:
            if b.holes:
                raise ModelError("holes in a meshed FEM zone are not supported; give a mesh "
                                 "file instead")
            names = b.edge_names()
            div = None
            if divisions:
                L = [np.linalg.norm(np.subtract(b.polygon[(k + 1) % len(b.polygon)],
                                                b.polygon[k])) for k in range(len(b.polygon))]
                div = [int(divisions.get(names[k], max(1, np.ceil(L[k] / size - 1e-9))))
                       for k in range(len(b.polygon))]
            mesh = polygon_mesh(np.asarray(b.polygon, float), size, f.element, div)
    except ModelError as exc:
        raise keyed(f"{label}.fem", exc) from None
    return mesh, region, edges


def _aligned_zone(spec: DemFemSubdomain, label: str, pk: Packing, dem_region: Region2D,
                  divisions: dict | None):
    """The FEM zone of ``spec`` meshed in register with the lattice
    (:func:`bemdem.demfem.aligned.aligned_zone`): ``(fem spec, mesh, note)``, or None when
    that does not apply (then the zone is meshed as given)."""
    b = spec.fem.boundary
    if b is None or b.polygon is None or b.holes:
        return None
    zone = aligned_zone(np.asarray(b.polygon, float), b.edge_names(), float(spec.fem.size),
                        spec.fem.element, pk.positions, pk.radii, pk.kind, dem_region,
                        divisions)
    if zone is None:
        return None
    spec_fem = b.model_copy(update={"polygon": [tuple(p) for p in zone.polygon]})
    return spec_fem, zone.mesh, f"{label}.fem: {zone.note}"


def _matched(pk: Packing, bonds: Bonds, sigma0, dem_region: Region2D,
             bridging: Bridging):
    """:func:`matched_prestrain` over the discs-only part of the DEM region (the tied discs
    held), its area from a 257 x 257 grid: ``(pre-strain, its relaxed displacements)``."""
    fem = bridging.fem

    def window(p):
        return dem_region.contains(p) & ~fem.contains(p)

    x0, y0, x1, y1 = dem_region.bounds()
    g = (np.arange(257) + 0.5) / 257
    X, Y = np.meshgrid(x0 + g * (x1 - x0), y0 + g * (y1 - y0))
    area = float(window(np.column_stack([X.ravel(), Y.ravel()])).mean()) * (x1 - x0) * (
        y1 - y0)
    return matched_prestrain(pk.positions, pk.radii, bonds, sigma0,
                             bridging.in_fem(pk.positions), window, area, responses=True)


def _opening(spec, label: str) -> Region2D:
    ex = spec.excavation
    try:
        if ex.circle is not None:
            c = ex.circle
            return Region2D.annulus(tuple(c.center), 0.0, float(c.radius))
        return Region2D(np.asarray(ex.polygon, float))
    except ModelError as exc:
        raise keyed(f"{label}.excavation", exc) from None


def _excavate(spec, label, pk: Packing, bonds: Bonds, dem_region: Region2D,
              fem_region: Region2D, bridging: Bridging, strain0, relaxed=None):
    """Take the opening's discs out; their bonds' in-situ forces become the support (in the
    ``relaxed`` state [n, 3] if given, else the one :func:`relax_prestrain` finds)."""
    from dataclasses import replace

    opening = _opening(spec, label)
    scale = dem_region.scale()
    ring = boundary_pieces(opening, 0.004 * scale)[:, 0]
    outside = ~dem_region.contains(ring, margin=1e-9 * scale)
    if np.any(outside):
        p = ring[np.flatnonzero(outside)[0]]
        raise ModelError(f"{label}.excavation leaves the DEM region (its boundary passes "
                         f"{np.round(p, 6).tolist()}, outside the discs): the opening must lie "
                         "within subdomains.*.dem.region")
    if np.any(fem_region.contains(ring, margin=1e-9 * scale)):
        raise ModelError(f"{label}.excavation reaches into the FEM zone: the opening's wall "
                         "must be made of discs only")
    offset = wall_offset(pk.positions, bonds, opening, 2.0 * float(np.mean(pk.radii)))
    tied = bridging.in_fem(pk.positions)
    if relaxed is None and pk.kind not in ("square", "hexagonal"):
        relaxed = relax_prestrain(pk.positions, pk.radii, bonds, strain0, tied)
    try:
        keep, kept, wall, support = excavate(pk.positions, pk.radii, bonds, opening, strain0,
                                             weight=bridging.alpha, offset=offset,
                                             keep=tied, relaxed=relaxed)
    except ModelError as exc:
        raise keyed(f"{label}.excavation", exc) from None
    ex = spec.excavation
    exc = Excavation(opening, ex.name, wall, support, int(np.count_nonzero(~keep)),
                     [float(s) for s in ex.stages], offset)
    return replace(pk, positions=pk.positions[keep], radii=pk.radii[keep]), kept, exc


def _flush_note(bridging: Bridging, pk: Packing, label: str) -> str | None:
    """A note when the FEM zone's side runs past a hexagonal lattice's material in the
    overlap.

    Across its rows a hexagonal lattice's material ends at the centres of its edge discs
    (rows of n and n - 1 discs alternate: the bonds between two rows carry a width r
    each from the first centre to the last), a radius inside its region.  An FEM zone's
    side flush with the DEM region then has a strip r wide of the overlap that carries
    the FEM's share ``1 - alpha`` alone (a column 0.5 m wide with discs of 0.0125 m read
    0.6% more compliant than its parts); a DEM region a radius wider makes the two flush.
    """
    if pk.kind != "hexagonal" or bridging.kind == "none":
        return None
    fem, dem = bridging.fem, bridging.dem
    r = float(pk.radii.max())
    pieces = boundary_pieces(fem, 0.25 * r)
    t = pieces[:, 1] - pieces[:, 0]
    mid = pieces.mean(axis=1)
    side = (np.abs(t[:, 0]) <= 1e-9 * np.linalg.norm(t, axis=1)) & \
        dem.contains(mid, margin=-bridging.tol) & ~bridging.is_fem_end(pieces)
    if not side.any():
        return None
    _, i = cKDTree(pk.positions).query(mid[side])
    bare = np.abs(pk.positions[i, 0] - mid[side, 0])
    x_side = np.round(mid[side, 0], 9)
    sides = {float(x): float(bare[x_side == x].min()) for x in np.unique(x_side)}
    sides = {x: b for x, b in sides.items() if b > 0.5 * r}  # each side on its own
    if not sides:
        return None
    xs, gap = list(sides), max(sides.values())
    where = ("side at x = " if len(xs) == 1 else "sides at x = ") + \
        ", ".join(f"{x:.6g}" for x in xs)
    verb = "lies" if len(xs) == 1 else "lie"
    return (f"{label}: the FEM zone's {where} m {verb} {gap:.3g} m beyond the hexagonal "
            "lattice's material in the overlap (across its rows the lattice ends at the "
            "centres of its edge discs): there the FEM's share carries alone and the coupled "
            f"body is softer; a DEM region wider by {gap:.3g} m "
            f"{'on that side' if len(xs) == 1 else 'on those sides'} makes them flush")


def _edge_nodes(mesh: FemMesh, edge) -> np.ndarray:
    if edge[0] == "segment":
        return nodes_on_segment(mesh, edge[1], edge[2])
    return nodes_on_circle(mesh, edge[1], edge[2])


def _nodal_forces(mesh: FemMesh, ids: np.ndarray, edge, traction, pressure, t: float,
                  closed: bool) -> np.ndarray:
    """Consistent nodal forces [len(ids), 2] of a uniform traction (or pressure against the
    outward normal) on the chain of nodes ``ids`` (linear element edges)."""
    x = mesh.nodes[ids]
    seq = np.vstack([x, x[:1]]) if closed else x
    f = np.zeros((len(ids), 2))
    for k in range(len(seq) - 1):
        a, b = seq[k], seq[k + 1]
        L = float(np.linalg.norm(b - a))
        if traction is not None:
            tr = np.asarray(traction, float)
        else:
            tan = (b - a) / L
            nrm = np.array([tan[1], -tan[0]])
            mid = 0.5 * (a + b)
            if edge[0] == "circle":
                out = (mid - edge[1]) * edge[3]
                nrm = nrm if nrm @ out > 0 else -nrm
            elif edge[3] is not None:
                nrm = edge[3]
            tr = -float(pressure) * nrm
        f[k] += 0.5 * L * t * tr
        f[(k + 1) % len(ids)] += 0.5 * L * t * tr
    return f


def _anchor(discs: Discs, bonds: Bonds, ids: np.ndarray, feet: np.ndarray,
            free: np.ndarray, law: ContactLaw):
    """Append a fixed anchor disc at each foot point, bonded to disc ``ids`` by a bond of
    its centre-to-foot length ``d`` with the stiffnesses scaled by ``2 r / d`` (a bond of
    length ``2 r`` over a length ``d``).  ``free`` [k, 2]: components left free by the
    condition; the anchor bond's spring along a free direction is removed (a roller:
    the normal spring when the edge normal is free, the tangential one when the edge's
    direction is).  Anchors that slide would leave a soft mode of sliding anchors and
    rotating discs, which grew unstable in long runs.  The discs' bonds keep their
    strengths; the anchor bonds take the law's."""
    n = discs.n
    k = len(ids)
    r = discs.radius[ids]
    d = np.linalg.norm(feet - discs.x0[ids], axis=1)
    d = np.maximum(d, 1e-3 * r)
    scale = 2.0 * r / d
    x0 = np.vstack([discs.x0, feet])
    radius = np.concatenate([discs.radius, 1e-3 * r])
    mass = np.concatenate([discs.mass, discs.mass[ids]])
    inertia = np.concatenate([discs.inertia, discs.inertia[ids]])
    new = Discs(x0, radius, mass, inertia, discs.thickness)
    new.f_ext[:n] = discs.f_ext
    new.fix[n:] = 1
    pairs = np.vstack([np.column_stack([bonds.i, bonds.j]),
                       np.column_stack([ids, n + np.arange(k)])])
    kn_b = bonds.kn[0] if bonds.n else 1.0
    kt_b = bonds.kt[0] if bonds.n else 1.0
    nrm = (feet - discs.x0[ids]) / d[:, None]
    keep_n = np.ones(k)
    keep_t = np.ones(k)
    for c in range(2):
        along = np.abs(nrm[:, c]) > 1 - 1e-6   # the normal is this axis
        across = np.abs(nrm[:, c]) < 1e-6      # the edge runs along this axis
        f = free[:, c]
        keep_n[f & along] = 0.0
        keep_t[f & across] = 0.0
        bad = f & ~along & ~across
        if np.any(bad):
            raise ModelError("a displacement condition with a null component on an edge "
                             "that is not parallel to x or y cannot anchor the discs; give "
                             "both components")
    kn = np.concatenate([bonds.kn, kn_b * scale * keep_n])
    kt = np.concatenate([bonds.kt, kt_b * scale * keep_t])
    out = Bonds.between(x0, pairs, kn, kt)
    bonds.strengths_from(law)
    out.set_strengths(np.concatenate([bonds.tensile, np.full(k, law.tensile_strength)]),
                      np.concatenate([bonds.cohesion, np.full(k, law.shear_strength)]),
                      np.concatenate([bonds.tan_phi, np.zeros(k)]))
    if bonds.joint is not None:
        fj = FlatJoint.intact(out.n, bonds.joint.elements, bonds.joint.width)
        fj.state[:bonds.n] = bonds.joint.state
        fj.ft[:bonds.n] = bonds.joint.ft
        fj.rot[:bonds.n] = bonds.joint.rot
        out.joint = fj
    return new, out


def _foot(edge, x: np.ndarray) -> np.ndarray:
    if edge[0] == "segment":
        a, b = edge[1], edge[2]
        v = b - a
        s = np.clip((x - a) @ v / (v @ v), 0.0, 1.0)
        return a + s[:, None] * v
    c, R = edge[1], edge[2]
    d = x - c
    return c + R * d / np.linalg.norm(d, axis=1)[:, None]


def build_demfem(model: Model, name: str, divisions: dict | None = None) -> DemFemSetup:
    """Mesh, pack, weight and tie subdomain ``name`` and apply its conditions.

    ``divisions``: edge name -> number of element edges on it (so that an interface edge
    carries the nodes its neighbour puts there).
    """
    spec: DemFemSubdomain = model.subdomains[name]
    label = f"subdomains.{name}"
    mat = model.materials[spec.material]
    if mat.density is None:
        raise ModelError(f"materials.{spec.material}.density: a dem_fem subdomain needs a "
                         "density")
    t = float(model.thickness)
    p = _Parts.build(model, spec, label, divisions)
    pk, bonds, bridging, mesh, pk_notes = p.pk, p.bonds, p.bridging, p.mesh, p.notes
    elastic = Elastic(float(mat.E), float(mat.nu), model.plane)
    sigma0, strain_dem, relaxed = _insitu_strain(model, label, elastic, p)
    exc = None
    if spec.excavation is not None:
        pk, bonds, exc = _excavate(spec, label, pk, bonds, p.dem_region, p.fem_region,
                                   bridging, strain_dem, relaxed)
    pos, r = pk.positions, pk.radii
    rmax = float(r.max())
    discs = Discs.from_packing(pos, r, float(mat.density), t)
    n_real = discs.n
    dem_edges, by_name, fem_edges, fem_by_name = _edge_sets(p, pos, r, rmax, label)
    loads = _apply_conditions(spec, label, mesh, bridging, discs, pos, r, rmax, by_name,
                              fem_by_name, t)
    fmask, ftarget, f_nodes, (anchor_ids, anchor_feet, anchor_disp) = loads
    if anchor_ids:
        ids = np.concatenate(anchor_ids)
        feet = np.concatenate(anchor_feet)
        disp = np.concatenate(anchor_disp)
        ids, first = np.unique(ids, return_index=True)
        feet, disp = feet[first], disp[first]
        discs, bonds = _anchor(discs, bonds, ids, feet, np.isnan(disp), p.law)
    n_all = discs.n
    dmask, dtarget = np.zeros((n_all, 2), bool), np.zeros((n_all, 2))
    if anchor_ids:
        a_rows = n_real + np.arange(len(ids))
        dmask[a_rows] = ~np.isnan(disp)
        dtarget[a_rows] = np.nan_to_num(disp)
    damping = Damping(spec.dem.damping.kind, float(spec.dem.damping.coefficient))
    try:
        system = weighted_system(
            discs, bonds, p.law, damping, mesh, elastic, float(mat.density), bridging,
            spec.overlap.constraint, float(spec.overlap.penalty),
            dt=spec.time_step.dt, safety=float(spec.time_step.safety),
            untied=np.arange(n_all) >= n_real)
    except ModelError as exc:
        raise keyed(f"{label}", exc) from None
    system.notes += pk_notes
    system.fem.f_ext[:] = f_nodes
    system.fem.f_ext[fmask] = 0.0
    if np.any(sigma0 != 0):
        # bond pre-strain after the weighting, so that each model carries its share
        prestrain_bonds(system.sim.discs.x0, system.sim.bonds, strain_dem)
        system.fem.add_initial_stress(sigma0)
    if exc is not None:
        system.base_p[exc.wall] += exc.support
    coord = mean_coordination(n_real, np.column_stack([bonds.i, bonds.j])[
        (bonds.i < n_real) & (bonds.j < n_real)])
    return DemFemSetup(name, spec, system, p.dem_region, p.fem_region, mesh, bridging, pk,
                       n_real, p.calibration, {"dem": (dmask, dtarget), "fem": (fmask, ftarget)},
                       dem_edges, fem_edges, coord, p.cell, exc, sigma0)


@dataclass
class _Parts:
    """The packed and bonded discs, the meshed FEM zone and the overlap's weights of a
    subdomain, with the notes of their building."""

    dem_region: Region2D
    dem_edge_geo: list
    pk: Packing
    calibration: Calibration | None
    bonds: Bonds
    law: ContactLaw
    cell: float
    notes: list[str]
    mesh: FemMesh
    fem_region: Region2D
    fem_edge_geo: list
    bridging: Bridging

    @classmethod
    def build(cls, model: Model, spec: DemFemSubdomain, label: str,
              divisions: dict | None) -> _Parts:
        dem_region, dem_edge_geo = region_edges(spec.dem.region, f"{label}.dem.region")
        origin = None
        if spec.excavation is not None:
            # a lattice point at the opening's centre: the discs then have the opening's
            # symmetries (crown and invert, the two springlines see the same wall)
            origin = tuple(_opening(spec, label).outer.mean(axis=0)) \
                if spec.excavation.circle is None else tuple(spec.excavation.circle.center)
        pk, cal, bonds, law, cell, pk_notes = pack_and_bond(
            model, spec.material, dem_region, spec.dem.packing, spec.dem.bonds,
            f"{label}.dem", origin=origin)
        aligned = _aligned_zone(spec, label, pk, dem_region, divisions)
        if aligned is not None:
            spec_fem, mesh, note = aligned
            fem_region, fem_edge_geo = region_edges(spec_fem, f"{label}.fem.boundary")
            pk_notes.append(note)
        else:
            mesh, fem_region, fem_edge_geo = _fem_zone(spec, label, divisions)
        try:
            bridging = Bridging(dem_region, fem_region, spec.overlap.weighting,
                                spacing=0.25 * float(min(pk.radii.min(),
                                                         spec.fem.size or np.inf)),
                                particles=(pk.positions, pk.radii))
        except ModelError as exc:
            raise keyed(f"{label}.overlap", exc) from None
        flush = _flush_note(bridging, pk, label)
        if flush:
            pk_notes.append(flush)
        return cls(dem_region, dem_edge_geo, pk, cal, bonds, law, cell, pk_notes, mesh,
                   fem_region, fem_edge_geo, bridging)


def _insitu_strain(model: Model, label: str, elastic: Elastic, p: _Parts):
    """The in-situ stress ``sigma_0`` (xx, yy, xy), the bonds' pre-strain and, for a
    random packing, its relaxed state (:func:`_matched`; with a note), else None."""
    sigma0 = np.array([float(model.insitu_stress.sxx), float(model.insitu_stress.syy),
                       float(model.insitu_stress.sxy)])
    strain0 = strain_of(sigma0, elastic)
    strain_dem, relaxed = strain0, None
    if np.any(sigma0 != 0) and p.pk.kind == "random":
        strain_dem, relaxed = _matched(p.pk, p.bonds, sigma0, p.dem_region, p.bridging)
        fmt = ", ".join  # (eps_xx, eps_yy, gamma_xy) to 4 digits
        p.notes.append(f"{label}.dem: the random packing's pre-strain set to "
                       f"({fmt(f'{v:.4g}' for v in strain_dem)}) where D^-1 sigma_0 is "
                       f"({fmt(f'{v:.4g}' for v in strain0)}), so that its relaxed state "
                       "has the mean stress sigma_0")
    return sigma0, strain_dem, relaxed


def _edge_sets(p: _Parts, pos: np.ndarray, r: np.ndarray, rmax: float, label: str):
    """Per edge name: the discs next to it, its geometric DEM edges, the FE nodes on it
    (in order) and its geometric FEM edges."""
    dem_edges: dict[str, np.ndarray] = {}
    by_name: dict[str, list] = {}
    for e in p.dem_edge_geo:
        by_name.setdefault(e[-1], []).append(e)
    for nm, es in by_name.items():
        dem_edges[nm] = np.unique(np.concatenate(
            [edge_particles(e, pos, r, rmax)[0] for e in es]))
    fem_edges: dict[str, np.ndarray] = {}
    fem_by_name: dict[str, list] = {}
    for e in p.fem_edge_geo:
        fem_by_name.setdefault(e[-1], []).append(e)
        ids = _edge_nodes(p.mesh, e)
        if ids.size < 2:
            raise ModelError(f"{label}.fem: edge {e[-1]!r} carries {ids.size} mesh node(s); "
                             "it must run along the mesh boundary")
        fem_edges[e[-1]] = ids if e[-1] not in fem_edges else np.concatenate(
            [fem_edges[e[-1]], ids])
    return dem_edges, by_name, fem_edges, fem_by_name


def _apply_conditions(spec: DemFemSubdomain, label: str, mesh: FemMesh, bridging: Bridging,
                      discs: Discs, pos: np.ndarray, r: np.ndarray, rmax: float,
                      by_name: dict, fem_by_name: dict, t: float):
    """The conditions on both parts: the FE nodes' prescribed components and targets
    [nodes, 2] and loads [nodes, 2] (weighted ``1 - alpha``), the discs' loads (weighted
    ``alpha``, added to ``discs.f_ext``) and the untied discs to anchor, with their feet
    and displacements (NaN where free)."""
    in_fem = bridging.in_fem(pos)
    alpha = bridging.alpha(pos)
    nn = mesh.nodes.shape[0]
    fmask, ftarget = np.zeros((nn, 2), bool), np.zeros((nn, 2))
    f_nodes = np.zeros((nn, 2))
    anchor_ids, anchor_feet, anchor_disp = [], [], []
    for k, c in enumerate(spec.conditions):
        where = f"{label}.conditions[{k}] (on {c.on!r})"
        hit = False
        for e in fem_by_name.get(c.on, []):
            hit = True
            ids = _edge_nodes(mesh, e)
            if c.displacement is not None:
                for comp in range(2):
                    if c.displacement[comp] is not None:
                        fmask[ids, comp] = True
                        ftarget[ids, comp] = float(c.displacement[comp])
            else:
                closed = e[0] == "circle"
                f = _nodal_forces(mesh, ids, e, c.traction, c.pressure, t, closed)
                f_nodes[ids] += f * bridging.fem_weight(mesh.nodes[ids])[:, None]
        for e in by_name.get(c.on, []):
            ids, trib, nrm = edge_particles(e, pos, r, rmax)
            if c.displacement is not None:
                ids = ids[~in_fem[ids]]  # tied discs follow the FE nodes
                if ids.size:
                    hit = True
                    anchor_ids.append(ids)
                    anchor_feet.append(_foot(e, pos[ids]))
                    anchor_disp.append(np.repeat([[np.nan if v is None else float(v)
                                                   for v in c.displacement]], ids.size, 0))
            else:
                hit = hit or ids.size > 0
                f = (np.outer(trib * t, np.asarray(c.traction, float)) if c.traction is not None
                     else -float(c.pressure) * (trib * t)[:, None] * nrm)
                np.add.at(discs.f_ext, ids, f * alpha[ids, None])
        if not hit:
            raise ModelError(f"{where}: no FE node or disc lies on that edge")
    return fmask, ftarget, f_nodes, (anchor_ids, anchor_feet, anchor_disp)
