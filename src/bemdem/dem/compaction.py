"""An isotropic, homogeneous random packing: compaction by radius expansion in a periodic box.

The standard genesis of a bonded-particle rock (Potyondy & Cundall, "A bonded-particle
model for rock", IJRMMS 41 (2004) 1329-1364, section 3.1; Yade's "growing radii"): discs
placed at random at a low packing fraction grow together until they jam, pushed apart by
repulsive frictionless contacts.  Here

1. the radii are drawn from ``np.random.default_rng(seed).uniform(r_min, r_max)`` until
   they would fill the periodic box at the densest packing fraction of the plane,
   ``pi / (2 sqrt 3)``, and the centres from the same generator, uniform in the box.  The
   box covers the region's bounding box plus :data:`MARGIN_DIAMETERS` largest diameters
   on every side; being periodic it has no walls, so no wall layering and no
   preferred direction or point (the advancing front's seed);
2. all radii are scaled by one factor ``g`` (from the packing fraction
   :data:`START_FRACTION`) and the energy of the harmonic overlaps is minimised by FIRE
   (Bitzek et al., PRL 97 (2006) 170201) after each growth of ``g`` by ``1 + dg``; once
   the minimum carries a pressure, ``g`` is bisected until the pressure of the minimum is
   within a factor 2 of :data:`PRESSURE` (in units of the contact stiffness over ``r_max``:
   overlaps of about ``1e-4 r_max``): the packing is jammed, every disc but the rattlers
   held by force-bearing contacts (kernels in ``dem/_compaction_kernels.py``);
3. the box is scaled about its centre so that the radii are the draws themselves and the
   deepest overlap is nil: the force-bearing contacts open by at most the largest overlap
   of step 2 (reported; below ``1e-3 r_min``), far below the bond tolerance (5% of
   ``r_min``), so that the bonds pick every force-bearing contact and the near ones;
4. each disc with fewer than two partners within :data:`CONTACT_GAP` ``r_min`` (the
   rattlers, caged but free) is moved, radius kept, to the nearest position within
   :data:`SEAT_REACH` that touches two neighbours and overlaps none: a bonded disc with
   fewer than two partners leaves the static network singular;
5. the discs wholly inside the region (centre at distance >= radius from the boundary,
   :meth:`Region2D.contains`) are kept, as by every generator, then those left with
   fewer than two partners (theirs were cut away) leave until none is left, and the rest
   are reordered by :func:`spatial_order`.  The cut leaves a looser layer along the
   boundary (``docs/packings.md``).

Figures (packing fraction, coordination, isotropy, time) are in ``docs/packings.md`` and
``benchmarks/README.md`` ("packing_fabric.py").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bemdem.dem import _compaction_kernels as K
from bemdem.errors import ModelError

__all__ = ["Compaction", "compact_periodic", "compaction_packing", "MARGIN_DIAMETERS",
           "PRESSURE", "START_FRACTION"]

#: margin of the periodic box about the region's bounding box, largest diameters a side
MARGIN_DIAMETERS = 2.0
#: packing fraction of the random start (the radii are then grown)
START_FRACTION = 0.7
#: target pressure of the jammed packing, in units of the contact stiffness / r_max
PRESSURE = 3e-5
#: largest residual force on a disc at a minimum, relative to PRESSURE (times r_max k):
#: a tenth of a mean contact force at the target
FORCE_TOLERANCE = 0.1
#: growth of the radii between minimisations before the first jammed one
GROWTH = 5e-3
#: Verlet skin, in units of r_max
SKIN = 0.3
#: discs within this gap touch (times r_min): the force-bearing contacts open by less
CONTACT_GAP = 1e-3
#: farthest a disc with fewer than two partners is moved to touch two, times r_max
SEAT_REACH = 1.0
_HEXAGONAL = math.pi / (2.0 * math.sqrt(3.0))
_MAX_DISCS = 20_000_000
_MAX_STEPS = 20_000_000
_TRACE = 200


@dataclass(frozen=True)
class Compaction:
    """A jammed periodic packing (before the region's cut).

    Attributes
    ----------
    positions : [n, 2] float64
        Centres in ``[x0, x0 + Lx) x [y0, y0 + Ly)``, m.
    radii : [n] float64
        The radii drawn, m.
    box : (x0, y0, Lx, Ly)
        The periodic box, m.
    fraction : float
        Packing fraction of the box, ``sum(pi r^2) / (Lx Ly)``.
    pressure : float
        Pressure of the jammed minimum, units of the contact stiffness over r_max.
    max_overlap : float
        The deepest overlap at the minimum, m; the largest gap the final scaling opens
        between force-bearing contacts.
    contacts : int
        Force-bearing contacts at the minimum.
    rattlers : int
        Discs with fewer than 3 force-bearing contacts (no part of the rigid network).
    minimisations, steps, builds : int
        FIRE minimisations, FIRE steps in all, Verlet list builds.
    trace : [m, 3] float64
        ``(g, pressure, steps)`` of each minimisation (``g`` the radii's scale).
    seated : int
        Discs with fewer than two partners moved in their cages to touch two (step 4).
    loose : int
        Discs left with fewer than two partners.
    """

    positions: np.ndarray
    radii: np.ndarray
    box: tuple[float, float, float, float]
    fraction: float
    pressure: float
    max_overlap: float
    contacts: int
    rattlers: int
    minimisations: int
    steps: int
    builds: int
    trace: np.ndarray
    seated: int
    loose: int


def compact_periodic(r_min: float, r_max: float, width: float, height: float, seed: int = 0,
                     origin=(0.0, 0.0), pressure: float = PRESSURE) -> Compaction:
    """Jam discs of radii uniform in ``[r_min, r_max]`` in a periodic box of at least
    ``width x height`` (steps 1 to 4 of the module docstring); the box is centred on the
    centre of ``origin + (width, height) / 2`` and slightly larger than asked (by the
    factor ``sqrt(pi / (2 sqrt 3) / fraction)``, about 1.04)."""
    where = "compaction"
    rng = np.random.default_rng(int(seed))
    area = float(width) * float(height)
    mean_area = math.pi * (r_min * r_min + r_min * r_max + r_max * r_max) / 3.0
    estimate = int(_HEXAGONAL * area / mean_area * 1.05) + 64
    if estimate > _MAX_DISCS:
        raise ModelError(f"{where}: r_min = {r_min} is too small for a region of this size "
                         f"(about {estimate} discs)")
    radii = rng.uniform(r_min, r_max, size=estimate)
    if r_min == r_max:
        radii[:] = r_min
    total = np.cumsum(np.pi * radii * radii)
    n = int(np.searchsorted(total, _HEXAGONAL * area)) + 1
    if n > estimate:  # pragma: no cover - the estimate's 5% spare covers the draws
        raise RuntimeError(f"{where}: {n} discs exceed the draws (internal error)")
    radii = np.ascontiguousarray(radii[:n])
    # units of r_max inside the kernels
    Lx, Ly = width / r_max, height / r_max
    pos = np.ascontiguousarray(rng.uniform(0.0, 1.0, size=(n, 2)) * np.array([Lx, Ly]))
    rad = radii / r_max
    phi_n = float(np.pi * np.sum(rad * rad) / (Lx * Ly))
    g0 = math.sqrt(START_FRACTION / phi_n)
    cell = 2.0 + SKIN
    ncx, ncy = int(Lx // cell), int(Ly // cell)
    if ncx < 3 or ncy < 3:  # pragma: no cover - the margin makes the box >= 8 r_max
        raise RuntimeError(f"{where}: the box is too small for its cell list")
    trace = np.zeros((_TRACE, 3))
    g, P, mins, steps, status, builds = K.compact(pos, rad, Lx, Ly, g0, ncx, ncy, SKIN,
                                                  pressure, FORCE_TOLERANCE * pressure,
                                                  GROWTH, _MAX_STEPS, trace)
    if status:  # pragma: no cover - guards the construction
        raise RuntimeError(f"{where}: the compaction did not reach the pressure {pressure:g} "
                           f"(status {status}, {mins} minimisations, {steps} steps)")
    pi, pj, sx, sy = K.verlet_pairs(pos, rad, g, Lx, Ly, ncx, ncy, SKIN)
    F = np.zeros_like(pos)
    _, _, ncont, maxov = K.forces(pos, rad, g, pi, pj, sx, sy, F)
    # contacts per disc, for the rattlers
    d = pos[pj] + np.column_stack([sx, sy]) - pos[pi]
    touching = np.hypot(d[:, 0], d[:, 1]) < g * (rad[pi] + rad[pj])
    deg = np.bincount(pi[touching], minlength=n) + np.bincount(pj[touching], minlength=n)
    # scale so that the radii are the draws and no pair overlaps
    s = min(g, K.min_ratio(pos, rad, pi, pj, sx, sy)) * (1.0 - 1e-12)
    # the rattlers (and discs with one partner) moved in their cages to touch two discs
    pos = np.ascontiguousarray(pos / s)
    partners, moved = K.seat_rattlers(pos, rad, Lx / s, Ly / s, CONTACT_GAP * r_min / r_max,
                                      SEAT_REACH)
    pos *= s
    Wx, Wy = Lx * r_max / s, Ly * r_max / s
    cx = float(origin[0]) + 0.5 * float(width)
    cy = float(origin[1]) + 0.5 * float(height)
    x = (pos - 0.5 * np.array([Lx, Ly])) * (r_max / s) + np.array([cx, cy])
    return Compaction(x, radii, (cx - 0.5 * Wx, cy - 0.5 * Wy, Wx, Wy),
                      float(np.pi * np.sum(radii * radii) / (Wx * Wy)), float(P),
                      float(maxov * r_max / g), int(ncont), int(np.count_nonzero(deg < 3)),
                      int(mins), int(steps), int(builds), trace[:min(mins, _TRACE)],
                      int(moved), int(np.count_nonzero(partners < 2)))


def compaction_packing(region, r_min: float, r_max: float, seed: int = 0):
    """Discs of radii uniform in ``[r_min, r_max]`` wholly inside ``region``, cut from a
    jammed periodic packing (module docstring).  Returns ``(Packing, Compaction)``; the
    checks of the arguments are :func:`bemdem.dem.packing.random_packing`'s."""
    from bemdem.dem.packing import Packing, contact_pairs, spatial_order

    x0, y0, x1, y1 = region.bounds()
    m = MARGIN_DIAMETERS * 2.0 * r_max
    box = compact_periodic(r_min, r_max, x1 - x0 + 2 * m, y1 - y0 + 2 * m, seed,
                           origin=(x0 - m, y0 - m))
    keep = region.contains(box.positions, box.radii)
    pos, rad = box.positions[keep], box.radii[keep]
    # discs left with fewer than two partners (the cut took theirs) leave, until none
    while len(rad):
        p = contact_pairs(pos, rad, CONTACT_GAP * r_min)
        deg = np.bincount(p.ravel(), minlength=len(rad))
        if np.all(deg >= 2):
            break
        pos, rad = pos[deg >= 2], rad[deg >= 2]
    order = spatial_order(pos, 2.0 * r_max) if len(rad) else np.zeros(0, np.int64)
    return Packing(pos[order], rad[order], "random"), box
