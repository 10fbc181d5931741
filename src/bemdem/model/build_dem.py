"""Builder of a ``type: dem`` subdomain: packing, bonds, calibration, conditions.

Conditions act on the discs next to a named edge: along the edge, in strips of width
``2 r_max``, those within ``r_max`` of the strip's smallest gap (the outer layer of a
lattice, both rows of a zigzag edge, the steps of a staircase under a slanted edge).
A displacement moves them (per component); a traction or pressure becomes forces shared
among them by their tributary length along the edge, ``F_i = t l_i thickness``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bemdem.dem.bonds import Bonds, ContactLaw, FlatJoint, bond_areas, strength_factors
from bemdem.dem.calibrate import Calibration, calibrate
from bemdem.dem.packing import (
    Packing,
    Region2D,
    axis_rectangle,
    fitted_columns,
    hexagonal_lattice,
    mean_coordination,
    random_packing,
    square_lattice,
)
from bemdem.dem.simulation import Damping, Simulation
from bemdem.dem.state import Discs
from bemdem.errors import ModelError
from bemdem.model.schema import BondSpec, DemRegionSpec, DemSubdomain, Model, PackingSpec

__all__ = ["keyed", "DemSetup", "build_dem", "dem_contains", "edge_particles", "pack_and_bond",
           "region_edges"]


@dataclass
class DemSetup:
    """A DEM subdomain ready to run.

    Attributes
    ----------
    name, spec : the subdomain's name and schema
    region : the packed region
    packing : discs before bonding; sim : the simulation
    calibration : how kn, kt were found (None when both were given)
    prescribed : (mask [n, 2], target [n, 2]) displacement conditions
    edges : edge name -> particle ids next to it
    coordination : mean number of bonds per disc
    area_per_particle : area one disc stands for (lattice cell; region area / n if random)
    """

    name: str
    spec: DemSubdomain
    region: Region2D
    packing: Packing
    sim: Simulation
    calibration: Calibration | None
    prescribed: tuple[np.ndarray, np.ndarray]
    edges: dict[str, np.ndarray] = field(default_factory=dict)
    coordination: float = 0.0
    area_per_particle: float = 0.0
    notes: list[str] = field(default_factory=list)


#: The function names dem/packing.py's messages start with: a builder reports the message
#: under the model's key path instead.
_PACKING_PREFIXES = ("hexagonal_lattice: ", "square_lattice: ", "random_packing: ",
                     "Region2D.annulus: ", "Region2D: ")


def keyed(label: str, exc: Exception, tail: str = "") -> ModelError:
    """``exc`` reported under the key path ``label`` (``subdomains.X.packing: ...``), without
    the name of the function of :mod:`bemdem.dem.packing` that raised it."""
    text = str(exc)
    for prefix in _PACKING_PREFIXES:
        if text.startswith(prefix):
            text = text[len(prefix):]
            break
    return ModelError(f"{label}: {text}{tail}")


def region_edges(r: DemRegionSpec, label: str) -> tuple[Region2D, list[tuple]]:
    """Region and its named edges: ("segment", a, b, outward normal, name) or
    ("circle", center, radius, +1 outward / -1 inward normal, name)."""
    names = r.edge_names()
    try:
        if r.annulus is not None:
            a = r.annulus
            reg = Region2D.annulus(tuple(a.center), float(a.inner), float(a.outer))
            c = np.asarray(a.center, float)
            edges = [("circle", c, float(a.outer), 1.0, names[1])]
            if a.inner > 0:
                edges.append(("circle", c, float(a.inner), -1.0, names[0]))
            return reg, edges
        outer = np.asarray(r.polygon, float)
        holes = tuple(np.asarray(h, float) for h in r.holes)
        reg = Region2D(outer, holes)
    except ModelError as exc:
        raise keyed(label, exc) from None
    edges = []
    for ring, ring_names, is_hole in [(outer, names[: len(outer)], False)] + [
        (h, ["hole"] * len(h), True) for h in holes
    ]:
        area = 0.5 * np.sum(ring[:, 0] * np.roll(ring[:, 1], -1) - np.roll(ring[:, 0], -1)
                            * ring[:, 1])
        sign = 1.0 if (area > 0) != is_hole else -1.0  # right normal outward when CCW
        for k in range(len(ring)):
            a, b = ring[k], ring[(k + 1) % len(ring)]
            t = (b - a) / np.linalg.norm(b - a)
            edges.append(("segment", a, b, sign * np.array([t[1], -t[0]]), ring_names[k]))
    return reg, edges


def _layer(gap: np.ndarray, proj: np.ndarray, rmax: float) -> np.ndarray:
    """The discs of the layer next to an edge.

    Along the edge (``proj``: position along it) the discs are binned in strips of width
    ``2 r_max``; in each strip those within ``r_max`` of the strip's smallest gap are kept,
    so that a staircase of lattice discs under a slanted or curved edge is followed.  Discs
    farther than four diameters from the edge are never taken.
    """
    near = np.flatnonzero(gap <= float(gap.min()) + 4 * rmax) if gap.size else gap
    if near.size == 0 or gap[near].min() > 4 * rmax:
        return np.zeros(0, dtype=np.int64)
    strip = np.floor(proj[near] / (2 * rmax)).astype(np.int64)
    strip -= strip.min()
    best = np.full(strip.max() + 1, np.inf)
    np.minimum.at(best, strip, gap[near])
    # a strip with no disc at the surface takes its neighbours' level
    lo = np.minimum(best, np.minimum(np.roll(best, 1), np.roll(best, -1)))
    keep = gap[near] <= np.minimum(best[strip], lo[strip] + rmax) + rmax * (1 + 1e-9)
    return near[keep]


def edge_particles(edge, pos, radii, rmax):
    """Ids of the discs next to the edge, their tributary lengths and outward normals."""
    if edge[0] == "segment":
        _, a, b, nrm, _ = edge
        v = b - a
        L = float(np.linalg.norm(v))
        s = np.clip((pos - a) @ v / (L * L), 0.0, 1.0)
        dist = np.linalg.norm(pos - (a + s[:, None] * v), axis=1)
        ids = _layer(dist - radii, s * L, rmax)
        proj = s[ids] * L
        normals = np.repeat(nrm[None, :], ids.size, axis=0)
        closed = False
    else:
        _, c, R, sgn, _ = edge
        d = pos - c
        rr = np.linalg.norm(d, axis=1)
        ids = _layer(np.abs(rr - R) - radii, np.mod(np.arctan2(d[:, 1], d[:, 0]), 2 * np.pi) * R,
                     rmax)
        ang = np.mod(np.arctan2(d[ids, 1], d[ids, 0]), 2 * np.pi)
        proj = ang * R
        L = 2 * np.pi * R
        normals = sgn * d[ids] / rr[ids, None]
        closed = True
    if ids.size == 0:
        return ids, np.zeros(0), np.zeros((0, 2))
    order = np.argsort(proj)
    ids, proj, normals = ids[order], proj[order], normals[order]
    mid = 0.5 * (proj[1:] + proj[:-1])
    if closed:
        wrap = 0.5 * (proj[0] + L - proj[-1])
        lo = np.concatenate([[proj[0] - wrap], mid])
        hi = np.concatenate([mid, [proj[-1] + wrap]])
    else:
        lo = np.concatenate([[0.0], mid])
        hi = np.concatenate([mid, [L]])
    return ids, hi - lo, normals


def pack_and_bond(model: Model, material: str, region: Region2D, pk_spec: PackingSpec,
                  bs: BondSpec, label: str, origin=None):
    """Packing, calibration (``kn: auto``), bonds, contact law and the lattice cell area.

    Returns ``(packing, calibration | None, bonds, law, cell_area, notes)``.  ``origin``: a
    lattice point (lattices only; default the region's lower-left corner).

    A square lattice in an axis-aligned rectangle takes the radius nearest the one asked
    for at which whole columns fill the width (``2 r n = W``, with a note): otherwise a
    strip of the width holds no disc and the block is that much too compliant (a 0.5 m
    block of discs of radius 0.02 m holds 12 columns, 0.48 m: 4% too compliant).
    """
    mat = model.materials[material]
    notes: list[str] = []
    if bs.calibrated:
        keys = [k for k in ("law", "tensile_strength", "shear_strength")
                if getattr(bs, k) == "auto"]
        raise ModelError(
            f"{label}.bonds.{keys[0]}: auto is calibrated by the laboratory before the "
            "model is built (bemdem run, check and lab do it; from Python, "
            "bemdem.laboratory.resolve_strengths(model))")
    try:
        if pk_spec.kind == "square":
            radius = float(pk_spec.radius)
            rect = (axis_rectangle(region.outer)
                    if region.circle is None and not region.holes else None)
            if rect is not None:
                x0, _, x1, _ = rect
                n, fit = fitted_columns(x1 - x0, radius)
                if abs(fit - radius) > 1e-9 * radius:
                    notes.append(f"{label}.packing.radius: {radius:g} m adjusted to {fit:.6g} m "
                                 f"so that {n} columns fill the {x1 - x0:g} m width")
                    radius = fit
            pk = square_lattice(region, radius, origin=origin)
        elif pk_spec.kind == "hexagonal":
            pk = hexagonal_lattice(region, float(pk_spec.radius), origin=origin)
        else:
            pk = random_packing(region, float(pk_spec.r_min), float(pk_spec.r_max),
                                seed=pk_spec.seed, generator=pk_spec.generator)
    except ModelError as exc:
        asked = (f" (radius {float(pk_spec.radius):g} m asked, fitted to whole columns)"
                 if notes else "")
        raise keyed(f"{label}.packing", exc, asked) from None
    t = float(model.thickness)
    cal = None
    kn, kt = bs.kn, bs.kt
    if kn == "auto" or kt == "auto":
        gap = (float(bs.tolerance) / float(pk_spec.r_min)
               if bs.tolerance is not None and pk_spec.kind == "random" else 0.05)
        try:
            cal = calibrate(pk_spec.kind, float(mat.E), float(mat.nu), t, model.plane,
                            pk_spec.r_min, pk_spec.r_max, pk_spec.seed, bond_gap=gap,
                            bond_range=float(bs.range),
                            radius=None if pk_spec.kind == "random" else float(pk.radii[0]),
                            joint=((int(bs.elements), float(bs.width))
                                   if bs.law == "flat_joint" else None),
                            generator=pk_spec.generator)
        except ModelError as exc:
            raise keyed(f"{label}.bonds.kn: auto", exc) from None
        kn = cal.kn if kn == "auto" else float(kn)
        kt = cal.kt if kt == "auto" else float(kt)
    r = pk.radii
    tol = float(bs.tolerance) if bs.tolerance is not None else 0.05 * float(r.min())
    bonds = Bonds.from_packing(pk.positions, r, kn, kt, tol, float(bs.range))
    law = ContactLaw(
        kn=kn, kt=kt,
        tensile_strength=_force(bs.tensile_strength, 2 * np.mean(r) * t),
        shear_strength=_force(bs.shear_strength, 2 * np.mean(r) * t),
        friction=float(bs.friction),
    )
    _bond_strengths(bonds, r, t, bs)
    if pk_spec.kind == "hexagonal":
        cell = 2 * np.sqrt(3) * float(pk_spec.radius) ** 2
    elif pk_spec.kind == "square":
        cell = 4 * float(pk.radii[0]) ** 2
    else:
        cell = region.area() / len(pk)
    return pk, cal, bonds, law, cell, notes


def _force(stress, area) -> float:
    return np.inf if stress is None else float(stress) * float(np.mean(area))


def _bond_strengths(bonds: Bonds, radii: np.ndarray, thickness: float, bs: BondSpec) -> None:
    """Each bond's strengths from the stresses of ``bs`` on its own section
    (:func:`bemdem.dem.bonds.bond_areas`), scattered by ``bs.strength_scatter``; the
    ``mohr_coulomb`` and ``flat_joint`` laws' ``tan(friction_angle)``; a flat joint's
    intact elements, its strengths on its face ``2 width min(r_i, r_j) t``."""
    area = bond_areas(radii, bonds.i, bonds.j, thickness)
    if bs.law == "flat_joint":
        area = area * float(bs.width)
    factor = strength_factors(bonds.n, float(bs.strength_scatter), int(bs.strength_seed))
    tan_phi = np.tan(np.radians(float(bs.friction_angle))) if bs.law != "contact" else 0.0
    bonds.set_strengths(
        np.inf if bs.tensile_strength is None else float(bs.tensile_strength) * area * factor,
        np.inf if bs.shear_strength is None else float(bs.shear_strength) * area * factor,
        tan_phi)
    if bs.law == "flat_joint":
        bonds.joint = FlatJoint.intact(bonds.n, int(bs.elements), float(bs.width))


def build_dem(model: Model, name: str) -> DemSetup:
    """Pack, bond and calibrate subdomain ``name`` and apply its conditions."""
    spec: DemSubdomain = model.subdomains[name]
    label = f"subdomains.{name}"
    mat = model.materials[spec.material]
    if mat.density is None:
        raise ModelError(f"materials.{spec.material}.density: a DEM subdomain needs a density")
    region, edges = region_edges(spec.region, f"{label}.region")
    pk_spec = spec.packing
    pk, cal, bonds, law, cell, notes = pack_and_bond(model, spec.material, region, pk_spec,
                                                     spec.bonds, label)
    t = float(model.thickness)
    r = pk.radii
    rmax = float(r.max())
    discs = Discs.from_packing(pk.positions, r, float(mat.density), t)
    n = discs.n
    mask = np.zeros((n, 2), bool)
    target = np.zeros((n, 2))
    by_edge: dict[str, list] = {}
    for e in edges:
        by_edge.setdefault(e[-1], []).append(e)
    edge_ids = {}
    for nm, es in by_edge.items():
        parts = [edge_particles(e, pk.positions, r, rmax) for e in es]
        edge_ids[nm] = np.unique(np.concatenate([p[0] for p in parts]))
    for c in spec.conditions:
        if c.displacement is None:
            continue
        ids = edge_ids[c.on]
        if ids.size == 0:
            raise ModelError(f"{label}: no disc lies next to edge '{c.on}'")
        for comp in range(2):
            if c.displacement[comp] is not None:
                mask[ids, comp] = True
                target[ids, comp] = float(c.displacement[comp])
    for c in spec.conditions:
        if c.displacement is not None and c.traction is None and c.pressure is None:
            continue
        for e in by_edge[c.on]:
            ids, trib, nrm = edge_particles(e, pk.positions, r, rmax)
            if c.traction is not None:
                f = np.outer(trib * t, np.asarray(c.traction, float))
            else:
                f = -float(c.pressure) * (trib * t)[:, None] * nrm
            np.add.at(discs.f_ext, ids, f)
    discs.f_ext[mask] = 0.0
    dt = spec.time_step.dt
    damping = Damping(spec.damping.kind, float(spec.damping.coefficient))
    try:
        sim = Simulation(discs, bonds, law, damping, dt=dt,
                         safety=float(spec.time_step.safety), skin=0.1 * float(np.mean(r)))
    except ModelError as exc:
        raise keyed(f"{label}.time_step", exc,
                    f" ({n} disc(s), {len(bonds.i)} bond(s) in the packing)") from None
    coord = mean_coordination(n, np.column_stack([bonds.i, bonds.j]))
    return DemSetup(name, spec, region, pk, sim, cal, (mask, target), edge_ids, coord, cell,
                    notes)


def dem_contains(setup: DemSetup, points: np.ndarray) -> np.ndarray:
    """Points in the DEM region (closed), as booleans."""
    pts = np.atleast_2d(np.asarray(points, float))
    return setup.region.contains(pts, margin=-1e-9 * max(np.ptp(setup.packing.positions), 1.0))

