"""Packings of 2D discs that fill a region: lattices and a dense random packing.

Every generator returns a :class:`Packing` whose discs lie wholly inside a
:class:`Region2D` (centre at distance >= radius from every boundary curve) and do not
overlap.  Everything is deterministic; the random packing draws its radii from
``np.random.default_rng(seed)``.  The heavy work is done by numba kernels on plain arrays
(the private module ``dem/_packing_kernels.py``) or by vectorised numpy, never by a Python loop over
particles.

Bonds between discs are made from :func:`contact_pairs` (pairs with a gap below a
tolerance); :func:`mean_coordination` counts them and :func:`spatial_order` reorders the
particles cell by cell for cache-friendly loops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bemdem.dem import _packing_kernels as K
from bemdem.errors import ModelError

__all__ = [
    "Region2D",
    "Packing",
    "square_lattice",
    "hexagonal_lattice",
    "random_packing",
    "contact_pairs",
    "mean_coordination",
    "spatial_order",
]

_EPS = np.finfo(float).eps
_MAX_LATTICE_POINTS = 20_000_000
_MAX_CELLS = 50_000_000
_LOOK = 16  # radii looked ahead for a disc that fits a gap at the boundary
_FIT = 8  # radii looked ahead for the best-fitting disc on the advancing front
#: the random packing's generators (:func:`random_packing`)
GENERATORS = ("front", "compaction")


# --------------------------------------------------------------------------- helpers


def _positive(where: str, name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: {name} = {value!r} is not a number") from None
    if not (v > 0 and math.isfinite(v)):
        raise ModelError(f"{where}: {name} = {value!r} must be positive and finite")
    return v


def _nonnegative(where: str, name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: {name} = {value!r} is not a number") from None
    if not (v >= 0 and math.isfinite(v)):
        raise ModelError(f"{where}: {name} = {value!r} must be >= 0 and finite")
    return v


def _signed_area(ring: np.ndarray) -> float:
    """Shoelace formula, positive for a counter-clockwise ring."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _ring(vertices, name: str) -> np.ndarray:
    try:
        ring = np.array(vertices, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"Region2D: {name} is not an array of (x, y) vertices") from None
    if ring.ndim != 2 or ring.shape[1] != 2:
        raise ModelError(f"Region2D: {name} must have shape [m, 2], got {ring.shape}")
    if not np.all(np.isfinite(ring)):
        raise ModelError(f"Region2D: {name} has non-finite vertices")
    # drop repeated consecutive vertices, including a closing copy of the first one
    if len(ring):
        keep = np.any(ring != np.roll(ring, 1, axis=0), axis=1)
        keep[0] = True
        ring = ring[keep]
        if len(ring) > 1 and np.array_equal(ring[0], ring[-1]):
            ring = ring[:-1]
    if len(ring) < 3:
        raise ModelError(f"Region2D: {name} needs at least 3 distinct vertices")
    return ring


def _segments(rings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges [M, 4], the next edge of each in its ring, and the ring of each edge."""
    seg, nxt, owner = [], [], []
    base = 0
    for k, ring in enumerate(rings):
        m = len(ring)
        seg.append(np.hstack([ring, np.roll(ring, -1, axis=0)]))
        nxt.append(base + (np.arange(m) + 1) % m)
        owner.append(np.full(m, k))
        base += m
    return (np.ascontiguousarray(np.vstack(seg)), np.concatenate(nxt).astype(np.int64),
            np.concatenate(owner))


def _points(points) -> tuple[np.ndarray, tuple[int, ...]]:
    P = np.asarray(points, dtype=float)
    if P.ndim == 0 or P.shape[-1] != 2:
        raise ModelError(f"points must have shape [..., 2], got {P.shape}")
    return np.ascontiguousarray(P.reshape(-1, 2)), P.shape[:-1]


# --------------------------------------------------------------------------- region


def axis_rectangle(vertices) -> tuple[float, float, float, float] | None:
    """``(x0, y0, x1, y1)`` when the 4 vertices form an axis-aligned rectangle, else None."""
    v = np.asarray(vertices, float)
    if v.shape != (4, 2):
        return None
    (x0, y0), (x1, y1) = v.min(axis=0), v.max(axis=0)
    if (np.allclose(np.sort(v[:, 0]), [x0, x0, x1, x1])
            and np.allclose(np.sort(v[:, 1]), [y0, y0, y1, y1])):
        return float(x0), float(y0), float(x1), float(y1)
    return None


def fitted_columns(width: float, radius: float) -> tuple[int, float]:
    """Whole columns of a square lattice across ``width``: ``(n, r)`` with ``2 r n = width``
    and ``r`` the radius nearest the one asked for."""
    n = max(1, int(round(width / (2 * radius))))
    return n, width / (2 * n)


@dataclass(frozen=True, eq=False)
class Region2D:
    """A polygon with optional polygonal holes, or an annulus.

    Attributes
    ----------
    outer : [m, 2] float64
        Vertices of the outer polygon (stored counter-clockwise; either orientation is
        accepted, a repeated closing vertex is dropped).
    holes : tuple of [m_k, 2] float64
        Polygonal holes (stored clockwise), wholly inside ``outer`` and disjoint.
    circle : (cx, cy, r_inner, r_outer) or None
        Exact annulus data, set by :meth:`annulus`.  When present, containment, distances,
        area and bounds use the circles ``r_inner <= |x - c| <= r_outer`` (a disc when
        ``r_inner = 0``) and ``outer``/``holes`` are only their inscribed polygons.

    Raises
    ------
    ModelError
        A ring with fewer than 3 distinct or non-finite vertices, a region of zero area, a
        self-intersecting outer polygon or hole, a hole crossing or outside the outer
        polygon or another hole.
    """

    outer: np.ndarray
    holes: tuple[np.ndarray, ...] = ()
    circle: tuple[float, float, float, float] | None = None

    def __post_init__(self):
        outer = _ring(self.outer, "the outer polygon")
        holes = self.holes
        if isinstance(holes, np.ndarray) and holes.ndim == 2:
            holes = (holes,)  # one hole given bare
        holes = tuple(_ring(h, f"holes[{k}]") for k, h in enumerate(holes))
        if _signed_area(outer) < 0:
            outer = outer[::-1].copy()
        holes = tuple(h[::-1].copy() if _signed_area(h) > 0 else h for h in holes)
        if self.circle is not None:
            try:
                cx, cy, rin, rout = (float(v) for v in self.circle)
            except (TypeError, ValueError):
                raise ModelError("Region2D: circle must be (cx, cy, r_inner, r_outer)") from None
            if not (math.isfinite(cx) and math.isfinite(cy)):
                raise ModelError(f"Region2D: annulus centre ({cx}, {cy}) is not finite")
            if not (rout > 0 and math.isfinite(rout)):
                raise ModelError(f"Region2D: annulus outer radius {rout} must be positive")
            if not (0 <= rin < rout):
                raise ModelError(
                    f"Region2D: annulus inner radius {rin} must be >= 0 and below the outer "
                    f"radius {rout} (zero area otherwise)"
                )
            circ = np.array([cx, cy, rin, rout])
            seg = np.zeros((0, 4))
            object.__setattr__(self, "circle", (cx, cy, rin, rout))
        else:
            circ = np.zeros(4)
            rings = (outer, *holes)
            names = ["the outer polygon"] + [f"holes[{i}]" for i in range(len(holes))]
            for name, ring in zip(names, rings, strict=True):
                span = float(np.ptp(ring, axis=0).max())
                if np.linalg.matrix_rank(ring - ring[0], tol=1e-12 * span) < 2:
                    raise ModelError(f"Region2D: {name} has zero area (collinear vertices)")
            seg, nxt, owner = _segments(rings)
            k, l = K.first_crossing(seg, nxt)
            if k >= 0:
                a, b = int(owner[k]), int(owner[l])
                if a == b:
                    raise ModelError(
                        f"Region2D: {names[a]} is self-intersecting (its edges "
                        f"{k - np.flatnonzero(owner == a)[0]} and "
                        f"{l - np.flatnonzero(owner == a)[0]} meet)"
                    )
                raise ModelError(f"Region2D: {names[b]} crosses {names[a]}")
            if holes:
                seg_out, _, _ = _segments((outer,))
                firsts = np.array([h[0] for h in holes])
                inside = K.contains(firsts, np.zeros(len(holes)), seg_out, circ)
                for i in np.flatnonzero(~inside):
                    raise ModelError(f"Region2D: holes[{i}] lies outside the outer polygon")
                for i, hi in enumerate(holes):
                    for j, hj in enumerate(holes):
                        if i != j:
                            sj, _, _ = _segments((hj,))
                            if K.contains(hi[:1].copy(), np.zeros(1), sj, circ)[0]:
                                raise ModelError(f"Region2D: holes[{i}] lies inside holes[{j}]")
            ext = np.ptp(outer, axis=0)
            area = _signed_area(outer) + sum(_signed_area(h) for h in holes)
            if not area > 1e-12 * float(ext[0] * ext[1]):
                raise ModelError(f"Region2D: the region has zero area (area = {area:.6g})")
        outer.setflags(write=False)
        for h in holes:
            h.setflags(write=False)
        seg.setflags(write=False)
        circ.setflags(write=False)
        object.__setattr__(self, "outer", outer)
        object.__setattr__(self, "holes", holes)
        object.__setattr__(self, "_seg", seg)
        object.__setattr__(self, "_circ", circ)

    # ----------------------------------------------------------------- constructors

    @classmethod
    def annulus(cls, center, inner, outer, segments: int = 256) -> Region2D:
        """The annulus ``inner <= |x - center| <= outer`` (a disc when ``inner = 0``).

        The polygons (``segments`` vertices on each circle) are kept for drawing; the
        containment tests and distances use the exact circles.
        """
        try:
            cx, cy = (float(v) for v in center)
        except (TypeError, ValueError):
            raise ModelError(f"Region2D.annulus: center = {center!r} must be (x, y)") from None
        rout = _positive("Region2D.annulus", "outer", outer)
        rin = _nonnegative("Region2D.annulus", "inner", inner)
        if not rin < rout:
            raise ModelError(
                f"Region2D.annulus: inner = {rin} must be below outer = {rout} (zero area)"
            )
        if int(segments) != segments or segments < 8:
            raise ModelError(f"Region2D.annulus: segments = {segments!r} must be an integer >= 8")
        th = 2.0 * np.pi * np.arange(int(segments)) / int(segments)
        ring = np.column_stack([np.cos(th), np.sin(th)])
        holes = (np.array([cx, cy]) + rin * ring[::-1],) if rin > 0 else ()
        return cls(np.array([cx, cy]) + rout * ring, holes, circle=(cx, cy, rin, rout))

    @classmethod
    def rectangle(cls, x0, y0, x1, y1) -> Region2D:
        """The axis-aligned rectangle ``[x0, x1] x [y0, y1]``."""
        x0, y0, x1, y1 = (float(v) for v in (x0, y0, x1, y1))
        if not (x1 > x0 and y1 > y0):
            raise ModelError(
                f"Region2D.rectangle: ({x0}, {y0})-({x1}, {y1}) has zero area "
                "(need x1 > x0 and y1 > y0)"
            )
        return cls(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))

    # ----------------------------------------------------------------- queries

    def contains(self, points, margin=0.0) -> np.ndarray:
        """Which points lie inside at distance >= ``margin`` from the boundary.

        Parameters
        ----------
        points : [..., 2] array_like
        margin : float or array broadcastable to ``points.shape[:-1]``
            ``margin = r`` keeps a disc of radius r wholly inside; ``margin < 0`` also
            accepts points outside within ``-margin`` of the boundary.  With ``margin = 0``
            a point exactly on the boundary may fall either way.

        Returns
        -------
        bool array of shape ``points.shape[:-1]``.

        Notes
        -----
        Polygons: even-odd crossing rule over the outer ring and the holes, and the exact
        distance to the nearest edge.  Annulus: ``r_inner + margin <= |x - c| <=
        r_outer - margin``.
        """
        P, shape = _points(points)
        m = np.ascontiguousarray(np.broadcast_to(np.asarray(margin, dtype=float), shape)
                                 .reshape(-1))
        return K.contains(P, m, self._seg, self._circ).reshape(shape)

    def boundary_distance(self, points) -> np.ndarray:
        """Distance from each point to the nearest boundary curve (inside or outside)."""
        P, shape = _points(points)
        return K.boundary_distance(P, self._seg, self._circ).reshape(shape)

    def area(self) -> float:
        """Area: ``pi (r_outer^2 - r_inner^2)`` or the shoelace sum ``|A_outer| - sum |A_hole|``."""
        if self.circle is not None:
            _, _, rin, rout = self.circle
            return math.pi * (rout * rout - rin * rin)
        return _signed_area(self.outer) + sum(_signed_area(h) for h in self.holes)

    def bounds(self) -> tuple[float, float, float, float]:
        """Bounding box ``(x_min, y_min, x_max, y_max)``."""
        if self.circle is not None:
            cx, cy, _, rout = self.circle
            return (cx - rout, cy - rout, cx + rout, cy + rout)
        lo = self.outer.min(axis=0)
        hi = self.outer.max(axis=0)
        return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))

    def scale(self) -> float:
        """Length scale of the region and its coordinates, m.

        ``max(|x_min|, |y_min|, |x_max|, |y_max|, x_max - x_min, y_max - y_min)`` of the
        bounds: the size that rounding of the coordinates is relative to (tolerances are
        small multiples of it).
        """
        x0, y0, x1, y1 = self.bounds()
        return max(abs(x0), abs(y0), abs(x1), abs(y1), x1 - x0, y1 - y0)

    def boundary_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The boundary in the form the geometry kernels take: ``(edges, circle)``.

        Returns
        -------
        edges : [m, 4] float64, read-only
            Each edge ``(x_a, y_a, x_b, y_b)`` of the outer ring (counter-clockwise) and
            the holes (clockwise), ring after ring; empty for an annulus.
        circle : [4] float64, read-only
            ``(cx, cy, r_inner, r_outer)`` of an annulus, zeros for a polygon.
        """
        return self._seg, self._circ


# --------------------------------------------------------------------------- packing


@dataclass
class Packing:
    """Discs: centres ``positions`` [n, 2] (m), ``radii`` [n] (m) and the generator ``kind``."""

    positions: np.ndarray
    radii: np.ndarray
    kind: str

    def __post_init__(self):
        self.positions = np.ascontiguousarray(self.positions, dtype=float).reshape(-1, 2)
        self.radii = np.ascontiguousarray(self.radii, dtype=float).reshape(-1)
        if len(self.radii) != len(self.positions):
            raise ModelError(
                f"Packing: {len(self.positions)} positions but {len(self.radii)} radii"
            )

    def __len__(self) -> int:
        return len(self.radii)

    def packing_fraction(self, region: Region2D) -> float:
        """``sum(pi r_i^2) / region.area()``."""
        return float(np.pi * np.sum(self.radii**2) / region.area())


def _origin(where, origin, default):
    if origin is None:
        return default
    try:
        ox, oy = (float(v) for v in origin)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: origin = {origin!r} must be (x, y)") from None
    if not (math.isfinite(ox) and math.isfinite(oy)):
        raise ModelError(f"{where}: origin = {origin!r} is not finite")
    return ox, oy


def _index_range(lo, hi, o, s):
    """Integers k with o + k s possibly in [lo, hi] (one spare on each side)."""
    k0 = math.floor((lo - o) / s) - 1
    k1 = math.ceil((hi - o) / s) + 1
    return np.arange(k0, k1 + 1)


def _lattice(where, region, radius, X, Y, kind):
    count = X.size
    if count > _MAX_LATTICE_POINTS:
        raise ModelError(f"{where}: radius = {radius} would need {count} lattice points")
    P = np.column_stack([X.reshape(-1), Y.reshape(-1)])
    # rounding slack of the lattice coordinates (a few ulps), far below 1e-12 of the scale
    tol = 8.0 * _EPS * (region.scale() + radius)
    P = P[region.contains(P, radius - tol)]
    if len(P) == 0:
        raise ModelError(f"{where}: no disc of radius {radius} fits in the region")
    return Packing(P, np.full(len(P), radius), kind)


def square_lattice(region: Region2D, radius, gap=0.0, origin=None) -> Packing:
    """Discs of one radius on a square grid, wholly inside the region.

    Centres ``origin + (i, j) (2 radius + gap)`` for all integers i, j whose disc lies
    inside (centre at distance >= radius from the boundary, up to a few ulps of the
    coordinates); rows of increasing y, each by increasing x.

    Parameters
    ----------
    region : Region2D
    radius : float > 0
    gap : float >= 0
        Clear distance between neighbouring discs.
    origin : (x, y), optional
        One lattice centre; default ``(x_min + radius, y_min + radius)`` of the bounds, so
        that a ``W x H`` rectangle holds ``floor((W + gap) / (2 radius + gap))`` discs per row.

    Returns
    -------
    Packing of kind ``"square"``; packing fraction ``pi / 4`` in the bulk when gap = 0.

    Raises
    ------
    ModelError
        radius not positive, gap negative, or no disc fits.
    """
    where = "square_lattice"
    radius = _positive(where, "radius", radius)
    gap = _nonnegative(where, "gap", gap)
    x0, y0, x1, y1 = region.bounds()
    ox, oy = _origin(where, origin, (x0 + radius, y0 + radius))
    s = 2.0 * radius + gap
    i = _index_range(x0, x1, ox, s)
    j = _index_range(y0, y1, oy, s)
    if i.size * j.size > _MAX_LATTICE_POINTS:
        raise ModelError(f"{where}: radius = {radius} would need {i.size * j.size} lattice points")
    Y, X = np.meshgrid(oy + j * s, ox + i * s, indexing="ij")
    return _lattice(where, region, radius, X, Y, "square")


def hexagonal_lattice(region: Region2D, radius, gap=0.0, origin=None) -> Packing:
    """Discs of one radius on a triangular grid, wholly inside the region.

    With ``a = radius + gap / 2`` the centres are
    ``origin + ((2 i + (j mod 2)) a, j sqrt(3) a)``: rows spaced ``sqrt(3) a``, every other
    row shifted by ``a``, so that each disc is at centre distance ``2 a`` from its six
    neighbours (touching them when gap = 0).  Bulk packing fraction
    ``pi / (2 sqrt 3) = 0.9069`` for gap = 0, the densest of the plane (Thue 1910;
    Fejes Toth 1940).

    Parameters, returns and errors as :func:`square_lattice` (kind ``"hexagonal"``).
    """
    where = "hexagonal_lattice"
    radius = _positive(where, "radius", radius)
    gap = _nonnegative(where, "gap", gap)
    x0, y0, x1, y1 = region.bounds()
    ox, oy = _origin(where, origin, (x0 + radius, y0 + radius))
    a = radius + 0.5 * gap
    hrow = math.sqrt(3.0) * a
    j = _index_range(y0, y1, oy, hrow)
    i = _index_range(x0 - a, x1, ox, 2.0 * a)
    if i.size * j.size > _MAX_LATTICE_POINTS:
        raise ModelError(f"{where}: radius = {radius} would need {i.size * j.size} lattice points")
    shift = (j % 2) * a
    X = ox + shift[:, None] + (2.0 * a) * i[None, :]
    Y = np.broadcast_to((oy + j * hrow)[:, None], X.shape)
    return _lattice(where, region, radius, X, Y, "hexagonal")


# --------------------------------------------------------------------------- random packing


def _deepest_point(region: Region2D) -> tuple[float, float]:
    """The point of a 65 x 65 grid over the bounds farthest inside the region."""
    x0, y0, x1, y1 = region.bounds()
    g = np.linspace(0.0, 1.0, 65)
    Y, X = np.meshgrid(y0 + g * (y1 - y0), x0 + g * (x1 - x0), indexing="ij")
    P = np.column_stack([X.ravel(), Y.ravel()])
    d = np.where(region.contains(P), region.boundary_distance(P), -np.inf)
    k = int(np.argmax(d))
    if not np.isfinite(d[k]):
        c = region.outer.mean(axis=0)
        return float(c[0]), float(c[1])
    return float(P[k, 0]), float(P[k, 1])


def _boundary_cells(region: Region2D, x0, y0, h, nx, ny, rq):
    """Boundary data of the kernels: edges, circle, edge neighbours and per-cell edge lists.

    ``(seg, circ, eprev, enext, start, edges, cin, rq)``; ``cin[c]`` tells whether the
    centre of cell c is inside (exact test), ``start``/``edges`` list the edges within
    ``rq`` of each cell (see ``build_local`` in ``dem/_packing_kernels.py``).
    """
    seg, circ = region.boundary_arrays()
    if region.circle is not None:
        z = np.zeros(1, dtype=np.int64)
        return (seg, circ, z, z, np.zeros(nx * ny + 1, dtype=np.int64), z,
                np.zeros(1, dtype=np.bool_), float(rq))
    _, enext, _ = _segments((region.outer, *region.holes))
    eprev = np.empty_like(enext)
    eprev[enext] = np.arange(len(enext))
    start, edges = K.build_local(seg, x0, y0, h, nx, ny, rq)
    cx = x0 + (np.arange(nx) + 0.5) * h
    cy = y0 + (np.arange(ny) + 0.5) * h
    cin = region.contains(np.column_stack([np.tile(cx, ny), np.repeat(cy, nx)]))
    return (seg, circ, eprev, enext, start, edges, cin, float(rq))


def random_packing(region: Region2D, r_min, r_max, seed=0, target_fraction=None,
                   sides: str = "random", generator: str = "front") -> Packing:
    """Dense random packing of discs with radii uniform in ``[r_min, r_max]``.

    Two generators: ``generator="front"`` (the default), the advancing front described
    below, and ``generator="compaction"``, a compaction by radius expansion in a periodic
    box cut to the region (:mod:`bemdem.dem.compaction`), isotropic and homogeneous
    (``docs/packings.md``).  Both return discs wholly inside the region, not overlapping,
    of kind ``"random"``; ``sides`` and the steps below are the front's.

    Method
    ------
    1. Advancing front (Feng, Han & Owen, "Filling domains with disks: an advancing front
       approach", IJNME 56 (2003) 699-713), grown from the deepest point of the region
       (of a 65 x 65 grid over its bounds).  The front is a closed counter-clockwise
       chain of discs, started by three mutually touching discs.  The front disc nearest
       the seed (binary heap) and one of its two chain neighbours, the successor or the
       predecessor at random (``sides="random"``, drawn from ``default_rng(seed)`` after
       the radii), receive a new disc C touching both, outside the chain: for the edge
       A -> B, from the triangle ``|AB| = d``, ``|AC| = r_A + r``, ``|BC| = r_B + r``,
       ``C = A + t u + h n`` with ``t = (|AC|^2 - |BC|^2 + d^2) / 2d``,
       ``h = sqrt(|AC|^2 - t^2)``.  A front disc D overlapping C shortens the chain (the
       discs from B to D, or from D to A, leave the front; FHO section 3) and C is
       recomputed.  FHO's own choice, always the edge after the disc (``sides="after"``,
       kept to reproduce earlier packings), turns the front one way round the seed and
       leaves a spiral fabric: the contact normals lean off the radial direction,
       ``2 F_rt = -0.07``, a local anisotropy of 0.11 (:func:`bemdem.dem.fabric.homogeneity`);
       the random side removes it.  Either way the packing is stiffer within about 20
       diameters of the seed, where the front is strongly curved (coordination 4.6 within
       5 diameters, 4.25 beyond 30), and stiffer along the radius than across it (by 10
       to 15% in ``C_rr / C_tt``), see ``docs/packings.md``.
    2. Radii: ``default_rng(seed).uniform(r_min, r_max)`` drawn once, used in order; at
       each step the next 8 are tried and the one whose disc C comes closest to a third
       disc or to the boundary is swapped forward ("best fit").  The radii placed are
       thus the draws themselves, reordered (at most a few of the last ones are unused),
       so their distribution stays uniform, while the fit raises the packing fraction
       by ~0.01 and the coordination by ~0.15 over plain FHO.
    3. Boundary: a C crossing the boundary (centre nearer than r) is replaced by the disc
       touching A (or B) and the boundary in the same wedge, of the radius among the
       next 16 that fits tightest; if none fits, A is retired (it stays on the front
       but is never chosen again), as it is when C is blocked only by discs already
       behind the front.
    4. Gap fill: near the boundary, discs touching a disc and either another disc or the
       boundary are added where they fit, the largest of the next 16 radii first, the
       position nearest the boundary first.
    5. Reorder by :func:`spatial_order` with cells of ``2 r_max``.

    Every disc touches the two it was built on (contacts exact to rounding; overlaps
    below ``1e-9 r_min``, checked), so the mean coordination is a little above 4.  Uniform
    cell lists make the cost linear in the number of discs (about 0.5 s for 1e5 discs).

    Parameters
    ----------
    region : Region2D
    r_min, r_max : float, 0 < r_min <= r_max
    seed : int
        Seed of ``np.random.default_rng``; the same seed gives the same packing.
    sides : "random" or "after"
        Which edge of the chosen front disc is built on (step 1): either at random (the
        default) or always the one after it (FHO).
    generator : "front" or "compaction"
        The advancing front (default) or the compaction (:mod:`bemdem.dem.compaction`).
    target_fraction : float in (0, 1], optional
        Required packing fraction: a ModelError is raised if the packing falls short
        (e.g. in a region only a few discs wide).  A constructive packing is not
        compacted further, and thinning it would break its contacts, so this is a check,
        not a control.

    Returns
    -------
    Packing of kind ``"random"`` (its packing fraction and coordination are in
    benchmarks/README.md, "Figures quoted by docstrings").

    Raises
    ------
    ModelError
        r_min or r_max not positive, r_min > r_max, target_fraction outside (0, 1] or not
        reached, an unknown ``sides`` or ``generator``, ``sides="after"`` with the
        compaction, or no disc fits in the region.
    """
    where = "random_packing"
    r_min = _positive(where, "r_min", r_min)
    r_max = _positive(where, "r_max", r_max)
    if r_min > r_max:
        raise ModelError(f"{where}: r_min = {r_min} exceeds r_max = {r_max}")
    if target_fraction is not None:
        tf = float(target_fraction)
        if not 0 < tf <= 1:
            raise ModelError(f"{where}: target_fraction = {target_fraction!r} must be in (0, 1]")
    try:
        seed = int(seed)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: seed = {seed!r} must be an integer") from None
    if sides not in ("random", "after"):
        raise ModelError(f"{where}: sides = {sides!r} must be 'random' or 'after'")
    if generator not in GENERATORS:
        raise ModelError(f"{where}: generator = {generator!r} must be one of "
                         + ", ".join(repr(g) for g in GENERATORS))
    if generator == "compaction":
        if sides != "random":
            raise ModelError(f"{where}: sides = {sides!r} applies to the front generator "
                             "only (generator = 'compaction' has no front)")
        from bemdem.dem.compaction import compaction_packing

        pk, _ = compaction_packing(region, r_min, r_max, seed)
        return _checked(where, region, pk.positions, pk.radii, r_min, r_max,
                        target_fraction)

    x0, y0, x1, y1 = region.bounds()
    scale = region.scale() + r_max
    eps = min(max(1e-9 * r_min, 64.0 * _EPS * scale), 1e-7 * r_min)
    lift = max(1e-12 * r_max, 32.0 * _EPS * scale)
    h = 2.0 * r_max * (1.0 + 1e-9)
    pad = 2.0 * h
    gx0, gy0 = x0 - pad, y0 - pad
    nx = int(math.ceil((x1 - x0 + 2 * pad) / h)) + 1
    ny = int(math.ceil((y1 - y0 + 2 * pad) / h)) + 1
    if nx * ny > _MAX_CELLS:
        raise ModelError(
            f"{where}: r_max = {r_max} is too small for a region of this size "
            f"({nx * ny} grid cells)"
        )
    # no more discs than area / (pi r_min^2) fit without overlap, plus the 3 seed discs
    cap = int(region.area() / (np.pi * r_min * r_min)) + 64
    sx, sy = _deepest_point(region)
    bnd = _boundary_cells(region, gx0, gy0, h, nx, ny, 3.0 * r_max * (1.0 + 1e-6) + 4.0 * lift)

    rng = np.random.default_rng(seed)
    pool = rng.uniform(r_min, r_max, size=cap + 8)
    # which edge of the chosen front disc is built on: after it or before it, at random
    flips = rng.random(cap + 8) < 0.5 if sides == "random" else np.zeros(1, dtype=np.bool_)
    if r_min == r_max:
        pool[:] = r_min
    pos, rad, n, used, status, _, _ = K.advancing_front(pool, flips, sx, sy, bnd,
                                                         gx0, gy0, h, nx, ny, cap, eps, lift,
                                                         _LOOK, _FIT)
    if status:  # pragma: no cover - the capacity bounds every packing
        raise RuntimeError(f"{where}: capacity {cap} exhausted (internal error)")
    pos, rad = pos[:n], rad[:n]
    keep, _ = K.local_query(pos, rad, bnd, gx0, gy0, h, nx, ny)  # drops stray seed discs
    m = int(np.count_nonzero(keep))
    P = np.empty((cap + 8, 2))
    R = np.empty(cap + 8)
    P[:m], R[:m] = pos[keep], rad[keep]
    if m == 0:
        # region too small for the seed discs: one disc at the deepest point, if any fits
        depth = float(region.boundary_distance(np.array([sx, sy]))) if region.contains(
            np.array([sx, sy])) else 0.0
        window = pool[used:used + _LOOK]
        k = used + int(np.argmin(window))
        if pool[k] <= depth:
            pool[used], pool[k] = pool[k], pool[used]
            P[0], R[0] = (sx, sy), pool[used]
            used += 1
            m = 1
    _, depth = K.local_query(P[:m], R[:m], bnd, gx0, gy0, h, nx, ny)
    queue = np.flatnonzero(depth < R[:m] + 2.0 * r_max)
    n2, _, status = K.fill_gaps(P, R, m, pool, used, queue.astype(np.int64), bnd,
                                gx0, gy0, h, nx, ny, eps, lift, _LOOK)
    if status:  # pragma: no cover
        raise RuntimeError(f"{where}: capacity {cap} exhausted (internal error)")
    pos, rad = P[:n2], R[:n2]
    keep = region.contains(pos, rad)
    return _checked(where, region, pos[keep], rad[keep], r_min, r_max, target_fraction)


def _checked(where, region, pos, rad, r_min, r_max, target_fraction) -> Packing:
    """The random packing in spatial order, checked: some disc, no overlap, the fraction."""
    if len(rad) == 0:
        raise ModelError(
            f"{where}: no disc with radius in [{r_min}, {r_max}] fits in the region"
        )
    bad = contact_pairs(pos, rad, -1e-6 * r_min)
    if len(bad):  # pragma: no cover - guards the construction
        raise RuntimeError(f"{where}: {len(bad)} overlapping pairs (internal error)")
    order = spatial_order(pos, 2.0 * r_max)
    packing = Packing(pos[order], rad[order], "random")
    if target_fraction is not None:
        tf = float(target_fraction)
        phi = packing.packing_fraction(region)
        if phi < tf:
            raise ModelError(
                f"{where}: packing fraction {phi:.4f} is below target_fraction = {tf} "
                f"(r_min = {r_min}, r_max = {r_max})"
            )
    return packing


# --------------------------------------------------------------------------- pairs, order


def contact_pairs(positions, radii, tolerance) -> np.ndarray:
    """All pairs ``i < j`` with ``|x_i - x_j| - (r_i + r_j) <= tolerance``.

    ``|x_i - x_j|`` is evaluated as ``sqrt(dx^2 + dy^2)``.  A cell list with cells of side
    ``>= 2 max(r) + tolerance`` (enlarged so that there are at most ~4 n cells) finds them
    in O(n) work, exactly equal to the brute-force double loop.

    Parameters
    ----------
    positions : [n, 2] float
    radii : [n] float >= 0
    tolerance : float
        Largest gap counted (may be negative: then only overlaps deeper than
        ``-tolerance`` are returned).

    Returns
    -------
    int64 [b, 2], rows sorted by (i, j).
    """
    P = np.ascontiguousarray(positions, dtype=float)
    R = np.ascontiguousarray(radii, dtype=float).reshape(-1)
    if P.ndim != 2 or P.shape[1] != 2 or len(P) != len(R):
        raise ModelError(
            f"contact_pairs: positions {P.shape} and radii {R.shape} must be [n, 2] and [n]"
        )
    tol = float(tolerance)
    if not math.isfinite(tol):
        raise ModelError(f"contact_pairs: tolerance = {tolerance!r} must be finite")
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(R)) and np.all(R >= 0)):
        raise ModelError("contact_pairs: positions and radii must be finite, radii >= 0")
    n = len(R)
    cut = 2.0 * float(R.max()) + tol if n else -1.0
    if n < 2 or cut < 0:
        return np.zeros((0, 2), dtype=np.int64)
    lo = P.min(axis=0)
    ext = P.max(axis=0) - lo
    h = max(cut * (1.0 + 1e-9), 1e-300)
    cells = 4 * n + 16
    h = max(h, float(np.sqrt(ext[0] * ext[1] / cells)), float(ext.max()) / cells)
    h *= 1.0 + 1e-12
    nx = int(ext[0] // h) + 1
    ny = int(ext[1] // h) + 1
    return K.contact_pairs(P, R, tol, float(lo[0]), float(lo[1]), h, nx, ny)


def mean_coordination(n, pairs) -> float:
    """Mean number of partners per particle, ``2 len(pairs) / n``."""
    if int(n) != n or n <= 0:
        raise ModelError(f"mean_coordination: n = {n!r} must be a positive integer")
    return 2.0 * len(pairs) / int(n)


def spatial_order(positions, cell_size) -> np.ndarray:
    """Permutation that sorts particles by cell: rows of cells by increasing y, each by x.

    Cells ``(floor((x - x_min) / cell_size), floor((y - y_min) / cell_size))``; particles in
    one cell keep their order (stable).  ``positions[order]`` is the reordered set.
    """
    P = np.asarray(positions, dtype=float)
    if P.ndim != 2 or P.shape[1] != 2:
        raise ModelError(f"spatial_order: positions must be [n, 2], got {P.shape}")
    h = _positive("spatial_order", "cell_size", cell_size)
    if len(P) == 0:
        return np.zeros(0, dtype=np.int64)
    if not np.all(np.isfinite(P)):
        raise ModelError("spatial_order: positions must be finite")
    c = np.floor((P - P.min(axis=0)) / h)
    return np.lexsort((np.arange(len(P)), c[:, 0], c[:, 1])).astype(np.int64)
