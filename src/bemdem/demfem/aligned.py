"""FEM zones meshed in register with a lattice of discs across the overlap.

The weighted DEM and the weighted FEM pass the same forces through the tie under a
uniform strain when each element row holds whole rows of discs, and not when the rows cut
the elements (benchmarks/README.md, "Figures quoted by docstrings").  So when the FEM zone
is a rectangle (of any orientation) whose end inside the discs is parallel to rows
of the lattice (rows of disc centres at least a radius apart: a square lattice's along
its axes and diagonals, a hexagonal one's along its three directions and the three
between them), :func:`aligned_zone` moves that end to the nearest boundary between two
rows (it is no physical boundary), gives each row of elements across the overlap one row
of discs at its middle (two rows per element read 1e-4 off: the 2 x 2 Gauss rule is then
not what the discs sample), and cuts the rest of the zone, up to its outer edge, into
rows of about the element size.  A square lattice at 45 degrees to an overlap meshed as
given has no stable consistent weights (:func:`bemdem.demfem.overlap.affine_consistency`).

Where the lattice's rows along the overlap are in register (a square lattice along its
axes), :func:`lattice_columns` puts the element columns on the lattice's columns too:
where they do not match, no correction of the weights can be found (the bonds along the
rows reach none of the fields a symmetric FE correction misses; benchmarks/README.md,
"Figures quoted by docstrings").
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from bemdem.dem.packing import Region2D
from bemdem.demfem.overlap import end_pieces
from bemdem.fem.mesh import FemMesh

__all__ = ["AlignedZone", "aligned_zone", "lattice_columns"]


@dataclass(frozen=True)
class AlignedZone:
    """A rectangular FEM zone meshed in register with the discs (:func:`aligned_zone`).

    Attributes
    ----------
    polygon : [4, 2] float64
        The zone's corners, those of its end moved by ``shift`` into the zone.
    mesh : FemMesh
        Its elements: one row per row of discs across the overlap, then rows of about
        the element size up to the outer edge.
    row_spacing : float
        Spacing of the rows of discs (and of the element rows across the overlap), m.
    columns : [m + 1] float64 or None
        Element column edges along the end (0 to its length) when they lie on the
        lattice's columns (:func:`lattice_columns`), else None.
    shift : float
        Distance the end moved, m (positive into the zone).
    tol : float
        Tolerance on the corners' coordinates, m.
    """

    polygon: np.ndarray
    mesh: FemMesh
    row_spacing: float
    columns: np.ndarray | None
    shift: float
    tol: float

    @property
    def note(self) -> str:
        """What was done, for the model's notes."""
        cols = self.columns
        return (f"element rows laid on the rows of discs across the overlap "
                f"(1 disc row per element row of {self.row_spacing:.4g} m"
                + (f"; element columns on the lattice's columns, {cols[2] - cols[1]:.4g} m"
                   if cols is not None and len(cols) > 3 else "") + ")"
                + (f"; the FEM zone's end moved by {self.shift:.4g} m, between two rows of "
                   f"discs" if abs(self.shift) > self.tol else ""))


@dataclass(frozen=True)
class _Frame:
    """A rectangle's end side ``k`` from corner ``a`` along ``e1`` (length ``width``),
    ``e2`` its inward normal, the far side at ``y_far`` along ``e2``."""

    poly: np.ndarray
    vec: np.ndarray
    k: int
    a: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    width: float
    y_far: float
    tol: float


def _end_frame(poly: np.ndarray, dem_region: Region2D, probe: float) -> _Frame | None:
    """The frame of a rectangle's one end inside the DEM region, or None (not a
    rectangle, or not exactly one side an end)."""
    sides = np.stack([poly, np.roll(poly, -1, axis=0)], axis=1)
    vec = sides[:, 1] - sides[:, 0]
    length = np.linalg.norm(vec, axis=1)
    tol = 1e-6 * float(length.max())  # coordinates typed into a model file are rounded
    if length.min() <= tol:
        return None
    unit = vec / length[:, None]
    if np.abs(np.einsum("ij,ij->i", unit, np.roll(unit, -1, axis=0))).max() > 1e-5:
        return None  # not a rectangle
    ends = np.flatnonzero(end_pieces(sides, Region2D(poly), dem_region, probe, tol))
    if len(ends) != 1:
        return None
    k = int(ends[0])
    a = poly[k]
    e1 = unit[k]
    e2 = np.array([-e1[1], e1[0]])
    if float((poly.mean(axis=0) - a) @ e2) < 0:
        e2 = -e2  # into the zone
    return _Frame(poly, vec, k, a, e1, e2, float(length[k]),
                  float(((poly - a) @ e2).max()), tol)


def _disc_rows(positions: np.ndarray, fr: _Frame, r: float) -> np.ndarray | None:
    """Offsets along ``e2`` of the rows of disc centres parallel to the end, or None when
    there are no such rows at least ``0.95 r`` apart."""
    t = np.sort((positions - fr.a) @ fr.e2)
    cut = np.flatnonzero(np.diff(t) > 1e-3 * r)
    rows = np.array([g.mean() for g in np.split(t, cut + 1)])
    if len(rows) < 2 or np.diff(rows).min() < 0.95 * r:
        # no rows along the end, or only a minor direction's, a square lattice's at
        # atan(1/3) or atan(2/3) (rows 0.63 r and 0.55 r apart): laid on those, the
        # consistency correction is not found, on the mesh as given it is
        return None
    return rows


def _row_levels(rows: np.ndarray, fr: _Frame, size: float) -> tuple[np.ndarray, float] | None:
    """Element row boundaries along ``e2`` (the first the moved end) and the rows'
    spacing, or None when no row of discs would lie in the overlap."""
    sp = float(np.median(np.diff(rows)))
    bounds = np.concatenate([[rows[0] - sp / 2], 0.5 * (rows[1:] + rows[:-1]),
                             [rows[-1] + sp / 2]])
    # the end may move by up to half a row spacing either way, the zone staying non-empty
    ok = (np.abs(bounds) <= 0.5 * sp + fr.tol) & (bounds < fr.y_far - fr.tol)
    if not np.any(ok):
        return None
    cand = bounds[ok]
    y_new = float(cand[np.argmin(np.abs(cand))])
    front = rows[-1] + sp / 2
    if y_new >= front - fr.tol:
        return None  # no row of discs would lie in the overlap: leave it as given
    levels = [y_new]  # one disc row per element row: at the rows' Gauss-symmetric middle
    while True:
        nxt = levels[-1] + sp
        if nxt > front + fr.tol or nxt >= fr.y_far - fr.tol:
            break
        levels.append(nxt)
    rest = fr.y_far - levels[-1]
    n_rest = max(1, int(np.ceil(rest / size - 1e-9)))
    levels += list(levels[-1] + rest * np.arange(1, n_rest + 1) / n_rest)
    return np.array(levels), sp


def _quad_grid(fr: _Frame, ys: np.ndarray, cols: np.ndarray, element: str) -> FemMesh:
    """The structured mesh of element rows ``ys`` (along ``e2``, the first the end) and
    columns ``cols`` (fractions of the end's length), bilinear over the zone's corners."""
    poly, k, y_new = fr.poly, fr.k, float(ys[0])
    nx = len(cols) - 1
    # bilinear over the zone's own corners (the end moved), so that the nodes of its
    # edges lie on them whatever the rounding of the corners' coordinates
    c00, c10 = fr.a + y_new * fr.e2, poly[(k + 1) % 4] + y_new * fr.e2
    c11, c01 = poly[(k + 2) % 4], poly[(k + 3) % 4]
    xi, eta = np.meshgrid(cols, (ys - y_new) / (ys[-1] - y_new))
    xi, eta = xi.ravel()[:, None], eta.ravel()[:, None]
    nodes = ((1 - xi) * (1 - eta) * c00 + xi * (1 - eta) * c10 + xi * eta * c11
             + (1 - xi) * eta * c01)
    ids = np.arange(len(nodes)).reshape(len(ys), nx + 1)
    q = np.column_stack([ids[:-1, :-1].ravel(), ids[:-1, 1:].ravel(), ids[1:, 1:].ravel(),
                         ids[1:, :-1].ravel()])
    if fr.e1[0] * fr.e2[1] - fr.e1[1] * fr.e2[0] < 0:
        q = q[:, ::-1]  # counter-clockwise in x, y
    if element == "tri3":
        q = np.vstack([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    return FemMesh(nodes, q, element)


def aligned_zone(polygon: np.ndarray, edge_names: Sequence[str], size: float, element: str,
                 positions: np.ndarray, radii: np.ndarray, lattice: str,
                 dem_region: Region2D, divisions: Mapping[str, int] | None = None
                 ) -> AlignedZone | None:
    """Mesh a rectangular FEM zone with its element rows on the rows of discs across the
    overlap (see the module docstring).

    Parameters
    ----------
    polygon : [4, 2] float
        The zone's corners.
    edge_names : sequence of 4 str
        The names of its sides (side ``j`` from corner ``j`` to ``j + 1``), for
        ``divisions``.
    size : float
        Element size asked for, m.
    element : {"quad4", "tri3"}
    positions : [n, 2] float
        Disc centres (anchors excluded).
    radii : [n] float
        Disc radii.
    lattice : str
        The packing's kind; only "square" and "hexagonal" lattices have rows.
    dem_region : Region2D
        The discs' region (the zone's end is the side inside it).
    divisions : mapping of str to int, optional
        Element counts asked for along named sides; those of the sides across the rows
        must agree and give the number of uniform columns where the lattice has no
        columns in register (else :func:`lattice_columns` sets them).

    Returns
    -------
    AlignedZone or None
        None when this does not apply (then the zone is meshed as given): not a
        rectangle, not one side an end, no rows of discs along the end, or the sides
        across the rows asked for different counts.
    """
    if len(polygon) != 4 or lattice not in ("square", "hexagonal"):
        return None
    poly = np.asarray(polygon, float)
    fr = _end_frame(poly, dem_region, 2.0 * float(np.max(radii)))
    if fr is None:
        return None
    r = float(np.min(radii))
    rows = _disc_rows(positions, fr, r)
    if rows is None:
        return None
    levels = _row_levels(rows, fr, float(size))
    if levels is None:
        return None
    ys, sp = levels
    along = [j for j in range(4) if abs(float(fr.vec[j] @ fr.e2)) <= fr.tol]
    div = divisions or {}
    counts = {int(div[edge_names[j]]) for j in along if edge_names[j] in div}
    if len(counts) > 1:
        return None
    nx = counts.pop() if counts else max(1, int(np.ceil(fr.width / float(size) - 1e-9)))
    columns = lattice_columns(positions, fr.a, fr.e1, fr.e2, rows, fr.width, float(size), r)
    cols = np.linspace(0.0, 1.0, nx + 1) if columns is None else columns / fr.width
    y_new = float(ys[0])
    mesh = _quad_grid(fr, ys, cols, element)
    new_poly = poly.copy()
    on_end = np.abs((poly - fr.a) @ fr.e2) <= fr.tol
    new_poly[on_end] += y_new * fr.e2
    return AlignedZone(new_poly, mesh, sp, columns, y_new, fr.tol)


def lattice_columns(positions: np.ndarray, a: np.ndarray, e1: np.ndarray, e2: np.ndarray,
                    rows: np.ndarray, width: float, size: float, r: float
                    ) -> np.ndarray | None:
    """Element column edges on a lattice's columns of discs.

    Each element column holds ``round(size / pitch)`` columns of discs, its edges halfway
    between two; the two end columns take the rest (half to one and a half columns wide).

    Parameters
    ----------
    positions : [n, 2] float
        Disc centres.
    a, e1, e2 : [2] float
        The end's first corner, its direction and the inward normal.
    rows : [m] float
        Offsets of the rows of disc centres along ``e2`` (ascending).
    width : float
        Length of the end, m.
    size : float
        Element size asked for, m.
    r : float
        The smallest disc radius, m.

    Returns
    -------
    [k + 1] float or None
        Column edges from 0 to ``width`` along ``e1``; None when the rows are offset by
        half a pitch (no columns across the rows), too few discs lie on the first two
        rows, the elements are finer than three quarters of the pitch (left as asked),
        or no whole inner column fits.
    """
    rel = positions - a
    t = rel @ e2
    s = rel @ e1
    near = np.abs(t[:, None] - rows[None, :2]) < 1e-3 * r
    if near.sum() < 6 or not near[:, 0].any() or not near[:, 1].any():
        return None
    s0, s1 = np.sort(s[near[:, 0]]), np.sort(s[near[:, 1]])
    if len(s0) < 3:
        return None
    pitch = float(np.median(np.diff(s0)))
    if not pitch > 0.95 * r:
        return None
    phase = (s1 - s0[0]) / pitch
    if np.abs(phase - np.round(phase)).max() > 1e-3:
        return None  # the next row is offset: the lattice has no columns across the rows
    if size < 0.75 * pitch:
        return None  # finer elements than the discs: left as asked (the cell tie's case)
    w = pitch * max(1, int(round(size / pitch)))
    k0 = np.ceil((0.5 * w - (s0[0] + 0.5 * pitch)) / w)
    k1 = np.floor((width - 0.5 * w - (s0[0] + 0.5 * pitch)) / w)
    if k1 < k0:
        return None
    inner = s0[0] + 0.5 * pitch + w * np.arange(k0, k1 + 1)
    return np.concatenate([[0.0], inner, [width]])
