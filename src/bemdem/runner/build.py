"""The build sequence of a run, written once: ``bemdem run`` and ``bemdem check`` share it.

From a validated model: the element counts that put interface edges on a square
lattice's columns (:func:`lattice_divisions`), the BEM regions, the element counts of the
FEM zones' interface edges (:func:`interface_divisions`), the in-situ stress's admissibility
(:func:`check_insitu`), the memory the model needs against the machine's
(:func:`check_resources`, before anything is built), the supports of the subdomains solved
alone, the DEM and DEM/FEM subdomains, and the owner of every probe (:func:`locate_probes`).
:func:`check_out` tests an output folder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bemdem.bem.interior import INSIDE, OUTSIDE
from bemdem.dem.packing import axis_rectangle, fitted_columns
from bemdem.errors import ModelError
from bemdem.model.build import build_dems, build_regions, require_held, require_supported
from bemdem.model.schema import Model
from bemdem.runner.kinds import kind_of

__all__ = ["Built", "build", "check_model", "lattice_divisions", "interface_divisions",
           "check_insitu", "insitu_notes", "estimate_resources", "available_memory",
           "check_resources", "locate_probes", "check_out"]


@dataclass
class Built:
    """A model turned into solver objects.

    Attributes
    ----------
    model : the model
    regions : BEM subdomain name -> :class:`~bemdem.bem.region.BemRegion`
    dems : DEM and DEM/FEM subdomain name -> its setup
    probes : (owner name, point [2]) per probe point, in the model's order
    notes : what the builder chose on the user's behalf
    """

    model: Model
    regions: dict
    dems: dict
    probes: list
    notes: list[str] = field(default_factory=list)

    @property
    def coupled(self) -> bool:
        """True when the model has interfaces."""
        return bool(self.model.interfaces)

    def subdomains(self) -> dict:
        """Every built subdomain by name, in the model's order."""
        return {n: self.regions.get(n, self.dems.get(n)) for n in self.model.subdomains
                if n in self.regions or n in self.dems}


def build(model: Model, force: bool = False) -> Built:
    """Build every subdomain of ``model`` and locate its probes.

    The in-situ stress is checked first, then the memory the model would need
    (:func:`check_resources`: refused when over the machine's available memory, unless
    ``force``); then each kind of subdomain is built and, when
    solved alone, refused if it floats (a BEM region before the discs are packed, a DEM
    or DEM/FEM subdomain after its geometry is built, so that its own errors come first);
    a probe outside every subdomain (in an excavated opening too) last.
    """
    divisions = None
    check_insitu(model)
    notes = insitu_notes(model) + check_resources(model, force)
    if model.interfaces:
        bem_div, lattice_notes = lattice_divisions(model)
        notes += lattice_notes
        regions = build_regions(model, bem_div)
        divisions = interface_divisions(model, regions)
    else:
        regions = build_regions(model)
    # a region solved alone that floats is refused before the discs are packed (and before
    # any coupled solve, after which the run would otherwise find it)
    coupled = {s for iface in model.interfaces for s in iface.between}
    require_supported({n: r for n, r in regions.items() if n not in coupled})
    dems = build_dems(model, divisions)
    require_held(model)  # after the geometry's own errors, as for the BEM regions
    probes = locate_probes(model, regions, dems)
    for name, reg in regions.items():
        notes += [f"{name}: {n}" for n in reg.mesh.notes]
    return Built(model, regions, dems, probes, notes)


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



def check_insitu(model: Model) -> None:
    """An in-situ stress is the state of an unbounded rock mass before excavation: the BEM
    carries it to infinity; a DEM/FEM subdomain takes it only as the neighbour of an
    infinite region, and a ``dem`` subdomain (no FEM zone to couple through) not at all."""
    s = model.insitu_stress
    stressed = any(abs(float(v)) > 0 for v in (s.sxx, s.syy, s.sxy))
    subs = model.subdomains
    infinite = {n for n, sd in subs.items() if sd.type == "bem" and sd.region == "infinite"}
    for name, sd in subs.items():
        if sd.type == "dem" and stressed:
            raise ModelError(
                f"insitu_stress: subdomain {name!r} is of type dem; an in-situ stress is "
                "installed in `dem_fem` subdomains coupled to an infinite BEM region only; "
                "set it to zero, or load the discs through their boundary conditions")
        if sd.type != "dem_fem":
            continue
        neighbours = {s_ for i in model.interfaces if name in i.between for s_ in i.between}
        if stressed and not (neighbours & infinite):
            raise ModelError(
                f"insitu_stress: subdomain {name!r} is not coupled to an infinite BEM region. "
                "The in-situ stress is the stress of a rock mass without bounds; a model that "
                "ends at finite boundaries would need them loaded by it (give those loads as "
                "tractions instead, and set insitu_stress to zero), or add an infinite BEM "
                "region around the DEM/FEM subdomain")
        if sd.excavation is not None and not stressed:
            raise ModelError(
                f"subdomains.{name}.excavation: the model has no insitu_stress, so the "
                "excavation would release nothing; give insitu_stress")



def insitu_notes(model: Model) -> list[str]:
    """A note for each tensile (positive) normal component of the in-situ stress: stresses
    are tension-positive here, the opposite of Examine2D's convention, so a sign copied
    from there puts the rock mass in tension."""
    s = model.insitu_stress
    return [f"insitu_stress.{key} = {float(v):g} Pa is tensile: stresses are tension-positive "
            "in bemdem (the opposite of Examine2D's compression-positive convention), so a "
            "rock mass in compression has negative components"
            for key, v in (("sxx", s.sxx), ("syy", s.syy)) if float(v) > 0]


# ------------------------------------------------------------------ resources

#: Bytes per disc and per bond of a DEM run (positions, velocities, forces, contact lists;
#: measured: about 1.1 kB per disc with its ~3 bonds on dem_block, building and solving).
BYTES_PER_DISC = 700
BYTES_PER_BOND = 160
#: Bonds per disc of a bonded packing (3 on a hexagonal lattice, 2 on a square one).
BONDS_PER_DISC = 3.0
#: Area fraction of a random packing.
RANDOM_FRACTION = 0.85
#: Bytes per FEM node (sparse stiffness, mass, state).
BYTES_PER_FEM_NODE = 2000
#: Dense (2 N)^2 float64 blocks alive at the peak of a BEM solve: H, G, the system matrix
#: (factorised in place) and its columns gathered from H and G.
BEM_DENSE_BLOCKS = 4
#: Seconds per collocation row and column of H and G (numba quadrature), and floating point
#: operations per second of the LU factorisation: rough, for the time estimate only.
BEM_SECONDS_PER_ENTRY = 2e-7
LU_FLOPS = 2e10


@dataclass
class Estimate:
    """Rough resources of one subdomain: ``bytes`` of memory at the peak, ``seconds`` of
    build and solve (None when not estimated), what they count (``what``) and the key that
    sets them (``key``: the element size of the curve with the most nodes, the radius)."""

    name: str
    bytes: float
    seconds: float | None
    what: str
    key: str = ""


def _ring_area(ring) -> float:
    v = np.asarray(ring, float)
    return 0.5 * abs(float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])))


def _region_area(r) -> float:
    if r.annulus is not None:
        return math.pi * (float(r.annulus.outer) ** 2 - float(r.annulus.inner) ** 2)
    return max(_ring_area(r.polygon) - sum(_ring_area(h) for h in r.holes), 0.0)


def _disc_count(region, packing) -> float:
    area = _region_area(region)
    if packing.kind == "hexagonal" and packing.radius is not None:
        return area / (2 * math.sqrt(3) * float(packing.radius) ** 2)
    if packing.kind == "square" and packing.radius is not None:
        return area / (4 * float(packing.radius) ** 2)
    if packing.r_min is None or packing.r_max is None:
        return 0.0
    a, b = float(packing.r_min), float(packing.r_max)
    return RANDOM_FRACTION * area / (math.pi * (a * a + a * b + b * b) / 3)


def _bem_nodes(sub) -> tuple[int, int, float, int]:
    """(nodes, traction nodes, boundary length, index of the curve with the most nodes) of
    a BEM subdomain's mesh, counted as the mesher counts elements (ceil(length / size) per
    polygon edge, at least 4 on a circle; no size: 64 elements over the boundary)."""
    pieces = []
    for curve in sub.boundary:
        quad = 2 if curve.element == "quadratic" else 1
        if getattr(curve, "polygon", None) is not None:
            v = np.asarray(curve.polygon, float)
            with np.errstate(over="ignore", invalid="ignore"):
                lengths = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
            if not np.all(np.isfinite(lengths)):
                e = int(np.flatnonzero(~np.isfinite(lengths))[0])
                raise ModelError(
                    f"boundary.{len(pieces)}.polygon: edge {e} from {v[e].tolist()} to "
                    f"{v[(e + 1) % len(v)].tolist()} is too long to be measured (its length "
                    "overflows); give coordinates of a size a model can have")
            pieces.append((curve.size, quad, lengths, len(v)))
        else:
            pieces.append((curve.size, quad, None, 2 * math.pi * float(curve.circle.radius)))
    total = sum(float(np.sum(p[2])) if p[2] is not None else p[3] for p in pieces)
    nodes = vertices = 0
    most = (-1, 0)
    for k, (size, quad, lengths, extra) in enumerate(pieces):
        h = float(size) if size is not None else total / 64.0
        if lengths is not None:
            n_el = int(sum(max(1, math.ceil(ln / h - 1e-9)) for ln in lengths))
            vertices += extra
        else:
            n_el = max(4, math.ceil(extra / h - 1e-9))
        nodes += quad * n_el
        most = max(most, (quad * n_el, -k))
    return nodes, nodes + vertices, total, -most[1]


def _bytes(n: float) -> str:
    for unit, k in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= k:
            return f"{n / k:.3g} {unit}"
    return f"{n / 1e3:.3g} kB"


def _duration(seconds: float) -> str:
    if seconds < 1:
        return "under a second"
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.3g} h"


def _count(n: float) -> str:
    return f"{int(n)}" if n < 1e7 else f"{n:.3g}"


def estimate_resources(model: Model) -> list[Estimate]:
    """Memory (and roughly time) each subdomain needs, from the model alone, before
    anything is built.

    A BEM region assembles dense H and G of (2 N)^2 float64 each and factorises a system
    matrix of the same size (N nodes counted from the boundary's length, the element size
    and the element order); discs are counted from the region's area and the radii (a
    lattice's cell, a packing fraction of 0.85 when random), with ~3 bonds each; a FEM
    zone from its area and element size.
    """
    out = []
    for name, sub in model.subdomains.items():
        if sub.type == "bem":
            try:
                n, nt, length, k = _bem_nodes(sub)
            except ModelError as exc:
                raise ModelError(f"subdomains.{name}.{exc}") from None
            dof = 2.0 * n
            mem = 8.0 * dof * (dof + 2.0 * nt) + 8.0 * (BEM_DENSE_BLOCKS - 2) * dof * dof
            secs = BEM_SECONDS_PER_ENTRY * dof * (dof + 2 * nt) / 2 + (2 / 3) * dof ** 3 / LU_FLOPS
            what = (f"dense BEM matrices of {_count(n)} nodes ({_count(2 * n)} unknowns) on "
                    f"a {length:.4g} m boundary")
            out.append(Estimate(name, mem, secs, what, f"subdomains.{name}.boundary.{k}.size"))
            continue
        dem = sub.dem if sub.type == "dem_fem" else sub
        discs = _disc_count(dem.region, dem.packing)
        mem = discs * (BYTES_PER_DISC + BONDS_PER_DISC * BYTES_PER_BOND)
        what = f"about {discs:.3g} discs and {BONDS_PER_DISC * discs:.3g} bonds"
        if sub.type == "dem_fem" and sub.fem.size is not None and sub.fem.boundary is not None:
            fem_nodes = _region_area(sub.fem.boundary) / float(sub.fem.size) ** 2
            mem += fem_nodes * BYTES_PER_FEM_NODE
            what += f", {fem_nodes:.3g} FEM nodes"
        key = f"subdomains.{name}.{'dem.' if sub.type == 'dem_fem' else ''}packing."
        key += "radius" if dem.packing.kind != "random" else "r_min"
        out.append(Estimate(name, mem, None, what, key))
    return out


def available_memory() -> int | None:
    """Bytes of memory available to a new process: ``MemAvailable`` of /proc/meminfo, else
    the free physical pages (``os.sysconf``); None when neither can be read."""
    import os

    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


#: Fraction of the available memory a model may be estimated to need: the rest is left to
#: the interpreter, the libraries and the estimate's own error.
MEMORY_MARGIN = 0.8
#: A BEM solve estimated to take longer than this (s) gets a note.
LONG_SOLVE = 600.0


def check_resources(model: Model, force: bool = False,
                    available: int | None = None) -> list[str]:
    """Refuse a model whose estimated memory (:func:`estimate_resources`, summed over its
    subdomains) exceeds :data:`MEMORY_MARGIN` of the machine's available memory
    (:func:`available_memory`, or ``available``), naming the largest subdomain, its
    estimate and the memory available; with ``force`` go on with a note.  Returns notes (a
    BEM solve estimated to take long, a forced run)."""
    est = estimate_resources(model)
    notes = [f"subdomains.{e.name}: the BEM solve may take about {_duration(e.seconds)} "
             f"({e.what})" for e in est if e.seconds is not None and e.seconds > LONG_SOLVE]
    if not est:
        return notes
    avail = available_memory() if available is None else available
    total = sum(e.bytes for e in est)
    if avail is None or total <= MEMORY_MARGIN * avail:
        return notes
    big = max(est, key=lambda e: e.bytes)
    when = "" if big.seconds is None else f", about {_duration(big.seconds)}"
    others = "" if len(est) == 1 else f"; {_bytes(total)} for the whole model"
    text = (f"{big.key}: subdomain {big.name!r} needs about {_bytes(big.bytes)} of memory "
            f"({big.what}"
            f"{when}){others}, more than {MEMORY_MARGIN:.0%} of the {_bytes(avail)} the "
            "machine has available")
    if not force:
        hint = ("a larger element size" if big.seconds is not None
                else "larger discs or a smaller region")
        raise ModelError(f"{text}; give {hint}, or --force (force=True) to try anyway")
    return notes + [f"{text}; going on (--force)"]


def locate_probes(model: Model, regions: dict,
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
        codes = {rname: kind_of(reg).classify(reg, pts) for rname, reg in regions.items()}
        for dname, setup in (dems or {}).items():
            codes[dname] = kind_of(setup).classify(setup, pts)
        for j, p in enumerate(pts):
            holders = [rn for rn, c in codes.items() if c[j] != OUTSIDE]
            inside = [rn for rn in holders if codes[rn][j] == INSIDE]
            key = f"output.probes.{k}.points.{j} {p.tolist()} ('{probe.name}')"
            if not holders:
                bad.append(key + _in_opening(p, dems or {}))
            elif inside and len(holders) > 1:
                raise ModelError(
                    f"{key} lies in subdomains {', '.join(repr(h) for h in holders)}, which "
                    "overlap there; subdomains must not overlap"
                )
            out.append((holders[0] if holders else "", p))
    if bad:
        raise ModelError("probe point(s) outside every region: " + "; ".join(bad[:10]))
    return out



def _in_opening(point: np.ndarray, dems: dict) -> str:
    """`` (in the opening excavated from subdomains.NAME)`` if ``point`` lies there."""
    for name, setup in dems.items():
        exc = getattr(setup, "excavation", None)
        if exc is not None and bool(exc.region.contains(point[None, :])[0]):
            return f" (in the opening excavated from subdomains.{name})"
    return ""


def check_out(folder) -> Path:
    """Make sure the output folder ``folder`` can be written, before anything is solved:
    it is created if missing (with its parents), and a file is written into it and removed.

    For a caller that takes an ``--out`` and wants it tested before it builds or solves
    anything (the run's outputs, :class:`bemdem.runner.outputs.Outputs`, create and lock
    their folder before the build; ``bemdem check`` takes no folder today).

    Raises
    ------
    ModelError
        Naming ``--out`` and the folder: it exists and is not a folder, it cannot be
        created, or it cannot be written.
    """
    import os
    import tempfile

    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise ModelError(f"--out {path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ModelError(f"--out {path}: cannot create the folder ({exc.strerror or exc})"
                         ) from None
    try:
        fd, probe = tempfile.mkstemp(prefix=".bemdem-write-check-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ModelError(f"--out {path}: cannot write into the folder "
                         f"({exc.strerror or exc})") from None
    return path


def check_model(model: Model, force: bool = False) -> list[str]:
    """Validate what the schema cannot, with the run's own build sequence (:func:`build`):
    ``auto`` bonds calibrated as the run calibrates them (and cached for it), geometry,
    in-situ stress, memory (``force``: go on past the machine's), supports, the solving
    sequence, probes.  Returns notes."""
    from bemdem.coupling import solving_sequence_of
    from bemdem.laboratory.auto import resolve_strengths
    from bemdem.runner.coupled import build_partners

    resolved = resolve_strengths(model)
    model = resolved.model
    built = build(model, force)
    notes = list(resolved.notes)
    for name, obj in built.subdomains().items():
        notes += [f"subdomain '{name}': {n}" for n in kind_of(obj).describe(obj)]
    notes += built.notes
    coupled = set()
    if model.interfaces:
        partners, ifaces = build_partners(model, built.regions, built.dems)
        seq = solving_sequence_of(partners, ifaces)
        coupled = set(partners)
        notes.append(f"solving sequence {seq.order} (solved {seq.solve_order}); conditions: "
                     + "; ".join(f"{k}: " + ", ".join(f"{n} {v}" for n, v in c.items())
                                 for k, c in seq.to_dict()["conditions"].items()))
    require_supported({n: r for n, r in built.regions.items() if n not in coupled})
    return notes


def owners_of(points: np.ndarray, regions: dict, dems: dict) -> np.ndarray:
    """The subdomain holding each point (the first that does, in the model's order of
    BEM regions then discs), or ``""`` outside every one."""
    pts = np.atleast_2d(np.asarray(points, float))
    owners = np.full(len(pts), "", dtype=object)
    for name, obj in {**regions, **dems}.items():
        free = owners == ""
        if not np.any(free):
            break
        inside = kind_of(obj).classify(obj, pts[free]) != OUTSIDE
        owners[np.flatnonzero(free)[inside]] = name
    return owners
