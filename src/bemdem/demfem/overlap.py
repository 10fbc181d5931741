"""Geometry of the DEM/FEM overlap: bridging weights and the particle-to-node operator.

In the overlap the particles are tied to the finite-element field (paper section 4.2,
after Rojek & Onate 2007 and Labra et al.), ``u_p = sum_I N_I(x_p) u_I`` (translations),
and each model carries a share of the energy so that the overlap is neither twice as
stiff nor twice as heavy: the DEM (masses, bond stiffnesses) is weighted by ``alpha``,
the FEM (masses, stiffness integrand) by ``1 - alpha``, with ``alpha = 1`` where the FEM
zone ends inside the particles and ``alpha = 0`` where the particles end inside the FEM
zone (bridging domain, Xiao & Belytschko 2004, eqs. 6-8):

    s(x) = d_D(x) / (d_D(x) + d_F(x)),   alpha = s (linear)  or  3 s^2 - 2 s^3 (smooth)

``d_D`` is the distance to the part of the DEM region's boundary that lies inside the FEM
zone (its end), ``d_F`` the distance to the part of the FEM zone's boundary inside the
DEM region.  Boundary parts the two regions share (the lateral sides of a column, say)
are the union's outer boundary and are not ends.

The discs seldom fill their region to its end (a lattice has whole rows): given the
discs, the DEM's end is taken where their material ends, ``d_D(x) = min_s (|x - s| -
g_s)`` over the end's sample points ``s``, ``g_s`` the gap from ``s`` to the nearest disc
surface; without it the sliver between the last discs and the region's end would carry
only the FEM's share ``1 - alpha`` of the stiffness (a column with a gap of 1.5 radii over
an overlap of 5 diameters read 2.8% too compliant in the FEM zone).

Where alpha varies the weighted bonds do not balance disc by disc under a uniform strain,
and through the tie their unbalance reaches the FE nodes as a quadrature, over the bonds,
of ``int alpha sigma grad N_I`` that the FEM's Gauss quadrature of ``int (1 - alpha) sigma
grad N_I`` does not cancel (the bridging domain's ghost forces).
:func:`affine_consistency` removes them: bond weights and a Gauss-point correction of the
FEM stiffness such that every affine field is an equilibrium of the coupled system.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve
from scipy.spatial import cKDTree

from bemdem.dem.packing import Region2D
from bemdem.errors import ModelError
from bemdem.fem.mesh import FemMesh

__all__ = ["Bridging", "Consistency", "affine_consistency", "boundary_pieces", "end_pieces",
           "natural_coordinates", "particle_cells", "shape_functions", "tie_operator"]


def boundary_pieces(region: Region2D, spacing: float) -> np.ndarray:
    """Straight pieces [m, 2, 2] (start, end) along the region's boundary curves, at most
    ``spacing`` long (chords of the circles of an annulus)."""
    out = []
    if region.circle is not None:
        cx, cy, rin, rout = region.circle
        for r in (rin, rout):
            if r > 0:
                n = max(64, int(np.ceil(2 * np.pi * r / spacing)))
                th = 2 * np.pi * np.arange(n + 1) / n
                p = np.column_stack([cx + r * np.cos(th), cy + r * np.sin(th)])
                out.append(np.stack([p[:-1], p[1:]], axis=1))
        return np.vstack(out)
    for ring in (region.outer, *region.holes):
        for a, b in zip(ring, np.roll(ring, -1, axis=0), strict=True):
            n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
            s = np.arange(n + 1)[:, None] / n
            p = a + s * (b - a)
            out.append(np.stack([p[:-1], p[1:]], axis=1))
    return np.vstack(out)


def end_pieces(pieces: np.ndarray, own: Region2D, other: Region2D, probe: float,
               tol: float) -> np.ndarray:
    """Which boundary pieces [m, 2, 2] of region ``own`` are an *end* inside ``other``:
    the piece lies inside ``other`` and so does the point ``probe`` beyond it, outwards
    from ``own``.

    A piece whose outside, one probe away, leaves ``other`` is a boundary the two regions
    share (a column's lateral side), even when ``other`` reaches a little past it: a
    hexagonal lattice's material ends at the centres of its edge discs, a radius inside
    its region, so an FEM zone flush with that material lies inside the DEM region by a
    radius and is still no end.  ``probe = 0`` tests the piece's midpoint alone.
    """
    mid = pieces.mean(axis=1)
    inside = other.contains(mid, margin=tol)
    if probe <= 0.0 or not inside.any():
        return inside
    t = pieces[:, 1] - pieces[:, 0]
    n = np.column_stack([t[:, 1], -t[:, 0]]) / np.maximum(
        np.linalg.norm(t, axis=1), 1e-300)[:, None]
    a, b = mid + probe * n, mid - probe * n
    out = np.where(own.contains(a, margin=-tol)[:, None], b, a)  # the side outside own
    return inside & other.contains(out, margin=-tol)


def _segment_distance(p: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` [m, 2] to segments ``seg`` [m, k, 2, 2] -> [m, k]."""
    a, b = seg[:, :, 0], seg[:, :, 1]
    v = b - a
    w = p[:, None, :] - a
    t = np.clip(np.sum(w * v, axis=2) / np.maximum(np.sum(v * v, axis=2), 1e-300), 0, 1)
    return np.linalg.norm(w - t[..., None] * v, axis=2)


class _Ends:
    """The pieces of one region's end, each with a gap subtracted from its distance."""

    def __init__(self, pieces: np.ndarray, gap: np.ndarray):
        self.pieces, self.gap = pieces, gap
        self.tree = cKDTree(pieces.mean(axis=1))
        self.k = min(16, len(pieces))

    def distance(self, p: np.ndarray) -> np.ndarray:
        if len(p) == 0:
            return np.zeros(0)
        _, ik = self.tree.query(p, k=self.k)
        ik = ik.reshape(len(p), -1)
        d = _segment_distance(p, self.pieces[ik]) - self.gap[ik]
        return np.maximum(d.min(axis=1), 0.0)


@dataclass
class Bridging:
    """The bridging weight ``alpha(x)`` of an overlap.

    Parameters
    ----------
    dem, fem : the particles' region and the FEM zone
    kind : "linear", "smooth" (C1 cubic) or "none" (alpha = 1 in all the DEM region: the
        unweighted overlap, twice as stiff there; kept for comparison)
    spacing : length of the boundary pieces the ends are cut into (distances to them are
        exact: straight edges are exact, circles are chords of that length)
    particles : (centres [n, 2], radii [n]) of the discs: the DEM's end is where their
        material ends (see the module docstring)
    """

    dem: Region2D
    fem: Region2D
    kind: str = "linear"
    spacing: float | None = None
    particles: tuple[np.ndarray, np.ndarray] | None = None

    def __post_init__(self):
        if self.kind not in ("linear", "smooth", "none"):
            raise ModelError(f"overlap.weighting must be linear, smooth or none "
                             f"(got {self.kind!r})")
        scale = max(self.dem.scale(), self.fem.scale())
        h = self.spacing or 1e-3 * scale
        tol = 1e-7 * scale
        sd = boundary_pieces(self.dem, h)
        sf = boundary_pieces(self.fem, h)
        probe = 0.0 if self.particles is None else 2.0 * float(np.max(self.particles[1]))
        dem_end = sd[end_pieces(sd, self.dem, self.fem, probe, tol)]
        fem_end = sf[end_pieces(sf, self.fem, self.dem, probe, tol)]
        if dem_end.size == 0 and fem_end.size == 0:
            raise ModelError("the DEM region and the FEM zone do not overlap")
        if dem_end.size == 0:
            raise ModelError("the DEM region does not end inside the FEM zone: no part of its "
                             "boundary lies inside it, so the weights cannot fall to zero")
        if fem_end.size == 0:
            raise ModelError("the FEM zone does not end inside the DEM region: no part of its "
                             "boundary lies inside it, so the weights cannot rise to one")
        gap = np.zeros(len(dem_end))
        if self.particles is not None:
            x, r = (np.asarray(a, float) for a in self.particles)
            mid = dem_end.mean(axis=1)
            d, i = cKDTree(x).query(mid)
            g = np.maximum(d - r[i], 0.0)
            # the smallest gap within two radii along the end: the front of the discs'
            # material, not its scallops between discs
            near = cKDTree(mid).query_ball_point(mid, 2.0 * float(r.max()))
            gap = np.array([g[k].min() for k in near])
            # below a tenth of a radius the gap is the packing's clearance, not a sliver
            gap[gap < 0.1 * float(r.min())] = 0.0
        self._dem_end = _Ends(dem_end, gap)
        self._fem_end = _Ends(fem_end, np.zeros(len(fem_end)))
        self._tol = tol
        self._probe = probe

    @property
    def tol(self) -> float:
        """Geometric tolerance of the overlap's containment tests, m: ``1e-7`` of the
        larger region's :meth:`~bemdem.dem.packing.Region2D.scale`."""
        return self._tol

    def is_fem_end(self, pieces: np.ndarray) -> np.ndarray:
        """Which pieces [m, 2, 2] of the FEM zone's boundary end inside the DEM region (see
        :func:`end_pieces`); the others are the union's outer boundary."""
        return end_pieces(np.asarray(pieces, float), self.fem, self.dem, self._probe,
                          self._tol)

    def in_dem(self, points) -> np.ndarray:
        return self.dem.contains(np.asarray(points, float), margin=-self._tol)

    def in_fem(self, points) -> np.ndarray:
        return self.fem.contains(np.asarray(points, float), margin=-self._tol)

    def alpha(self, points) -> np.ndarray:
        """DEM weight at the points [m, 2]: 1 in the DEM-only part, 0 outside the DEM."""
        p = np.atleast_2d(np.asarray(points, float))
        a = np.where(self.in_dem(p), 1.0, 0.0)
        both = np.flatnonzero(self.in_dem(p) & self.in_fem(p))
        if self.kind == "none" or both.size == 0:
            return a
        dd = self._dem_end.distance(p[both])
        df = self._fem_end.distance(p[both])
        s = dd / np.maximum(dd + df, 1e-300)
        a[both] = s if self.kind == "linear" else s * s * (3.0 - 2.0 * s)
        return a

    def fem_weight(self, points) -> np.ndarray:
        """FEM weight ``1 - alpha`` (1 in the FEM-only part)."""
        p = np.atleast_2d(np.asarray(points, float))
        if self.kind == "none":
            return np.ones(len(p))
        return 1.0 - self.alpha(p)


def _quad_natural(xe: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Natural coordinates of points ``p`` [m, 2] in bilinear quads ``xe`` [m, 4, 2]
    (Newton on the bilinear map from the centre)."""
    xi = np.zeros((len(p), 2))
    for _ in range(30):
        s, t = xi[:, 0], xi[:, 1]
        N = 0.25 * np.stack([(1 - s) * (1 - t), (1 + s) * (1 - t), (1 + s) * (1 + t),
                             (1 - s) * (1 + t)], axis=1)
        dNs = 0.25 * np.stack([-(1 - t), (1 - t), (1 + t), -(1 + t)], axis=1)
        dNt = 0.25 * np.stack([-(1 - s), -(1 + s), (1 + s), (1 - s)], axis=1)
        r = np.einsum("ma,maj->mj", N, xe) - p
        J = np.stack([np.einsum("ma,maj->mj", dNs, xe), np.einsum("ma,maj->mj", dNt, xe)],
                     axis=2)
        d = np.linalg.solve(J, r[..., None])[..., 0]
        xi -= d
        if np.abs(d).max(initial=0) < 1e-14:
            break
    return xi


def natural_coordinates(mesh: FemMesh, elements: np.ndarray, points) -> np.ndarray:
    """Local coordinates [m, 2] of points in the given quad4 elements (zeros for tri3)."""
    p = np.atleast_2d(np.asarray(points, float))
    if mesh.kind != "quad4":
        return np.zeros((len(p), 2))
    return _quad_natural(mesh.nodes[mesh.elements[elements]], p)


def shape_functions(mesh: FemMesh, points) -> tuple[np.ndarray, np.ndarray]:
    """Element containing each point and its shape-function values there.

    Returns
    -------
    elem : [m] int, the element (-1 for a point outside the mesh)
    N : [m, nen] shape functions ``N_I(x_p)`` (rows sum to 1)
    """
    p = np.atleast_2d(np.asarray(points, float))
    xe_all = mesh.nodes[mesh.elements]
    centres = xe_all.mean(axis=1)
    tree = cKDTree(centres)
    nen = mesh.elements.shape[1]
    elem = np.full(len(p), -1, dtype=np.int64)
    N = np.zeros((len(p), nen))
    k = min(len(centres), 12)
    _, cand = tree.query(p, k=k)
    cand = np.atleast_2d(cand).reshape(len(p), k)
    best = np.full(len(p), np.inf)
    for c in range(k):
        e = cand[:, c]
        xe = xe_all[e]
        if mesh.kind == "quad4":
            nat = _quad_natural(xe, p)
            s, t = nat[:, 0], nat[:, 1]
            Nc = 0.25 * np.stack([(1 - s) * (1 - t), (1 + s) * (1 - t), (1 + s) * (1 + t),
                                  (1 - s) * (1 + t)], axis=1)
            out = np.maximum(np.abs(nat).max(axis=1) - 1.0, 0.0)
        else:
            a, b, cc = xe[:, 0], xe[:, 1], xe[:, 2]
            T = np.stack([b - a, cc - a], axis=2)
            lam = np.linalg.solve(T, (p - a)[..., None])[..., 0]
            Nc = np.column_stack([1 - lam.sum(axis=1), lam[:, 0], lam[:, 1]])
            out = np.maximum(-Nc.min(axis=1), 0.0)
        better = out < best
        best[better] = out[better]
        elem[better] = e[better]
        N[better] = Nc[better]
    far = best > 1e-9  # natural coordinates: tolerance relative to the element
    elem[far] = -1
    N[far] = 0.0
    return elem, N


def rotation_operator(mesh: FemMesh, points) -> sp.csr_matrix:
    """The FE field's rotation at the points, ``omega = (du_y/dx - du_x/dy) / 2``, as a
    matrix [m, 2 nodes] on the nodal displacements (dofs ``2 I + c``): exact for every
    linear field (its rotation is constant), so a tie of the particles' rotations to it
    passes rigid rotations and uniform strains alike.

    Raises
    ------
    ModelError
        If a point lies outside the mesh.
    """
    p = np.atleast_2d(np.asarray(points, float))
    elem, _ = shape_functions(mesh, p)
    if np.any(elem < 0):
        bad = int(np.flatnonzero(elem < 0)[0])
        raise ModelError(f"point {p[bad].tolist()} lies outside the FEM zone")
    conn = mesh.elements[elem]
    xe = mesh.nodes[conn]
    if mesh.kind == "quad4":
        nat = natural_coordinates(mesh, elem, p)
        s_, t_ = nat[:, 0], nat[:, 1]
        dnat = 0.25 * np.stack([np.stack([-(1 - t_), (1 - t_), (1 + t_), -(1 + t_)], axis=1),
                                np.stack([-(1 - s_), -(1 + s_), (1 + s_), (1 - s_)], axis=1)],
                               axis=1)  # [m, 2 (s, t), 4]
    else:
        dnat = np.broadcast_to(np.array([[-1.0, 1.0, 0.0], [-1.0, 0.0, 1.0]]),
                               (len(p), 2, 3))
    J = np.einsum("mna,maj->mnj", dnat, xe)  # d x_j / d nat_n
    dN = np.einsum("mjn,mna->maj", np.linalg.inv(J), dnat)  # d N_a / d x_j
    nen = conn.shape[1]
    rows = np.repeat(np.arange(len(p)), 2 * nen)
    cols = np.stack([2 * conn, 2 * conn + 1], axis=2).reshape(len(p), -1).ravel()
    vals = 0.5 * np.stack([-dN[:, :, 1], dN[:, :, 0]], axis=2).reshape(len(p), -1).ravel()
    return sp.csr_matrix((vals, (rows, cols)), shape=(len(p), 2 * mesh.nodes.shape[0]))


def _point_tie(mesh: FemMesh, points) -> tuple[sp.csr_matrix, np.ndarray]:
    """``N`` [m, nodes] at the points and which points lie outside the mesh."""
    elem, N = shape_functions(mesh, points)
    m, nen = N.shape
    rows = np.repeat(np.arange(m), nen)
    cols = mesh.elements[np.maximum(elem, 0)].ravel()
    return sp.csr_matrix((N.ravel(), (rows, cols)), shape=(m, mesh.nodes.shape[0])), elem < 0


def particle_cells(x: np.ndarray, radius: np.ndarray, centres: np.ndarray,
                   own: np.ndarray, inside=None, m: int = 12
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Sample points of the particles' cells, for :func:`tie_operator`.

    The cell of particle ``p`` is its Voronoi cell among all the particles' centres (the
    points nearer to ``x_p`` than to any other centre), within a square window of
    half-side ``1.5 r_p`` (it holds the cell of a square lattice, corners at ``sqrt(2)
    r``, and of a hexagonal one, ``2 r / sqrt(3)``), where ``inside(points)`` holds (the
    particles' region: the cell of an edge particle ends with the material).  Sampled at
    the midpoints of an ``m x m`` grid over the window (cell size ``r / 4`` for m = 12:
    the midpoint rule is exact for the piecewise linear shape functions of elements whose
    edges run on the grid lines, as aligned meshes of half a particle spacing do).

    Parameters
    ----------
    x [k, 2], radius [k] : the particles whose cells are wanted
    centres [n, 2] : all the particles' centres; own [k] : the index of each of ``x`` in
        ``centres``
    inside : optional callable ``points [q, 2] -> bool [q]``

    Returns
    -------
    owner [q] : the particle (0..k-1) each sample belongs to; points [q, 2]
    """
    g = (np.arange(m) + 0.5) / m * 2.0 - 1.0
    off = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    pts = (x[:, None, :] + 1.5 * radius[:, None, None] * off[None]).reshape(-1, 2)
    owner = np.repeat(np.arange(len(x)), len(off))
    _, nearest = cKDTree(centres).query(pts)
    keep = nearest == np.asarray(own)[owner]
    if inside is not None:
        keep[keep] = inside(pts[keep])
    return owner[keep], pts[keep]


def tie_operator(mesh: FemMesh, points, cells: tuple[np.ndarray, np.ndarray] | None = None
                 ) -> sp.csr_matrix:
    """The tie ``T`` [m, nodes] of particles to the FE field, ``u_p = (T u)_p``; every
    point must lie in the mesh (ModelError naming the first that does not).

    Without ``cells``: the point tie ``T = N(x_p)``, ``u_p = sum_I N_I(x_p) u_I``.

    With ``cells`` (``(owner, samples)`` of :func:`particle_cells`): the FE field's mean
    over the particle's cell ``C_p``, corrected to reproduce linear fields exactly,

        T_pI = N_I(x_p) + <N_I>_{C_p} - N_I(<x>_{C_p})

    (``<.>`` the mean over the cell's samples; ``<x> = x_p`` for a lattice's cell, which
    then gives the cell mean itself).  This is the tie of multipliers that are constant
    on the particles' cells, the coarser of the two discretisations when the elements are
    finer than the particles (the bridging domain's multiplier space should be the
    coarse one: Xiao & Belytschko 2004, section 3; Ben Dhia & Rateau 2005 for the
    Arlequin method).  The point tie does not see the FE modes that vanish at the
    particles' centres but not on their cells (with elements of half a spacing, nodes
    between two tied discs moving against the discs' nodes): they are held by the FEM's
    weight ``1 - alpha`` alone, and a uniform strain's ghost forces on them cannot be
    removed by a symmetric correction (a square column with elements of one radius read
    1.9% too compliant).  Where a cell lies in one element (elements of a particle
    spacing or more, the particle inside), the mean of the bilinear field over the
    centrosymmetric cell is its value at the centre: the two ties agree.
    """
    p = np.atleast_2d(np.asarray(points, float))
    N, out = _point_tie(mesh, p)
    bad = np.flatnonzero(out)
    if bad.size:
        raise ModelError(f"point {p[bad[0]].tolist()} of the overlap lies "
                         f"outside the FEM mesh ({bad.size} point(s))")
    if cells is None:
        return N
    owner, s = cells
    Ns, out_s = _point_tie(mesh, s)
    owner, s, Ns = owner[~out_s], s[~out_s], Ns[~out_s]
    count = np.bincount(owner, minlength=len(p)).astype(float)
    has = count > 0
    inv = np.where(has, 1.0 / np.maximum(count, 1.0), 0.0)
    A = sp.csr_matrix((inv[owner], (owner, np.arange(len(s)))), shape=(len(p), len(s)))
    mean_n = (A @ Ns).tocsr()
    centroid = np.where(has[:, None], A @ s, p)
    Nc, out_c = _point_tie(mesh, centroid)
    use = sp.diags((has & ~out_c).astype(float))
    T = (N + use @ (mean_n - Nc)).tocsr()
    T.data[np.abs(T.data) < 1e-14] = 0.0
    T.eliminate_zeros()
    return T


# --------------------------------------------------------------------------- consistency

_STRAINS = np.eye(3)  # unit Voigt strains (eps_xx, eps_yy, gamma_xy)
_SYM = np.array([np.outer(np.eye(3)[a], np.eye(3)[b]) + np.outer(np.eye(3)[b], np.eye(3)[a])
                 for a in range(3) for b in range(a, 3)]) / np.array(
                     [2.0 if a == b else 1.0 for a in range(3) for b in range(a, 3)])[:, None, None]


@dataclass
class Consistency:
    """What :func:`affine_consistency` found.

    Attributes
    ----------
    bond_alpha [b] : the bonds' weights (the DEM's share of each bond)
    extra_d [e, g, 3, 3] : stiffness added to the FEM integrand at each Gauss point
        (``K_e += sum_g B^T extra_d B det J t``), zero outside the overlap
    residual_before, residual_after : largest unbalanced force (or moment / radius) of the
        unit affine states at the balanced rows, relative to a bond's force at unit strain
    applied : False when the correction was not applied (then a note says why)
    note : what was done
    """

    bond_alpha: np.ndarray
    extra_d: np.ndarray | None
    residual_before: float
    residual_after: float
    applied: bool
    note: str

    @property
    def consistent(self) -> bool:
        """Whether uniform strains pass without ghost forces: corrected, or so already."""
        return self.applied or bool(self.residual_before < 1e-10)


def _bond_operators(x0, radius, bi, bj, n):
    """Linear bond kinematics: normal and tangential relative displacements [b, 3n] of the
    particles' (u_x, u_y, theta), ``dn = n.(u_j - u_i)``, ``dt = t.(u_j - u_i) - l_i th_i
    - l_j th_j`` (the same springs as the DEM kernels, at the reference positions)."""
    dx = x0[bj] - x0[bi]
    L = np.linalg.norm(dx, axis=1)
    nv = dx / L[:, None]
    tv = np.column_stack([-nv[:, 1], nv[:, 0]])
    li = L * radius[bi] / (radius[bi] + radius[bj])
    lj = L - li
    nb = len(bi)
    rows = np.repeat(np.arange(nb), 6)
    cols = np.column_stack([3 * bi, 3 * bi + 1, 3 * bi + 2, 3 * bj, 3 * bj + 1,
                            3 * bj + 2]).ravel()

    def op(vi, vj, ti, tj):
        vals = np.column_stack([vi[:, 0], vi[:, 1], ti, vj[:, 0], vj[:, 1], tj]).ravel()
        return sp.csr_matrix((vals, (rows, cols)), shape=(nb, 3 * n))

    zero = np.zeros(nb)
    return op(-nv, nv, zero, zero), op(-tv, tv, -li, -lj), L


def affine_consistency(x0: np.ndarray, radius: np.ndarray, bonds_i: np.ndarray,
                       bonds_j: np.ndarray, kn: np.ndarray, kt: np.ndarray,
                       bond_alpha: np.ndarray, tied: np.ndarray, tie: sp.csr_matrix,
                       mesh: FemMesh, D: np.ndarray, thickness: float,
                       gauss_weight: np.ndarray, is_fem_end, *, max_iter: int = 30,
                       attempts: int = 6, rotation_tie: sp.csr_matrix | None = None
                       ) -> Consistency:
    """Make the weighted DEM and the weighted FEM balance node by node under every affine
    displacement (the ghost forces of the bridging domain removed).

    Under a uniform strain the alpha-weighted bonds do not balance disc by disc where alpha
    varies; through the tie they reach the FE nodes as a quadrature, over the bonds, of
    ``int alpha sigma grad N_I``, which the FEM's 2 x 2 Gauss quadrature of ``int (1 -
    alpha) sigma grad N_I`` does not cancel.  Here the two shares are made to cancel
    exactly for the three unit strains (so for every affine field: rigid motions are free
    of force in both parts) by corrections that keep both parts elastic (symmetric):

    - a symmetric stiffness ``dD_g`` added to the FEM integrand at every Gauss point of the
      overlap's elements and of the ring of elements around them (where the FEM's weight
      is large, so that a correction there keeps it positive);
    - the weights of the bonds between tied discs (those with an untied end keep weight 1,
      so that the untied discs, all of whose bonds then have weight 1, stay balanced).

    The discs keep the continuum's rotation (none under a symmetric strain): their moments
    must balance at it, through the bond weights.  (With the rotations as further
    unknowns the exact state has the tied discs turned by up to 0.24 gamma under a shear
    gamma: a patch test holding the rotations of a wider band of discs at zero then reads
    1e-4 to 3e-4 off; with the rotations kept, 1e-14 in a static solve.)

    A symmetric FE stress alone cannot do it: it carries no net "reciprocal flux" (the
    quantity sum_k int phi c_k . sigma_k n across the overlap, conserved by any symmetric
    stress for fields phi varying only along the overlap), which the lattice's bonds across
    the FEM zone's end fix discretely; bonds that straddle element boundaries can.

    Balanced rows: the FE nodes of the overlap's elements and the moments of the tied discs,
    except within one element of the union's outer boundary (there the residual of an
    affine field is the boundary traction, which the two parts represent differently).
    The minimum-norm correction (bond weights penalised relative to their weight, FE
    stiffness relative to the FEM's weight) is one linear solve (the residual is linear
    in the unknowns; a second step takes up round-off).  Applied only when the unit-weight
    DEM balances its interior discs under an affine field (lattices): for a packing whose
    own affine state is not an equilibrium there is no affine patch test to pass.

    The phases: :func:`_affine_equilibrium` (the lattice check), :func:`_correction_zone`
    and :func:`_balanced_rows` (the unknowns and the rows), :func:`_dem_rows` and
    :func:`_fem_columns` (the residual's parts), :class:`_MinNorm` (the minimum-norm
    steps) and :func:`_stable_correction` (the attempts).

    Parameters
    ----------
    x0, radius : the discs (all, anchors included); bonds_i, bonds_j, kn, kt : the bonds
        with their full (unit-weight) stiffnesses; bond_alpha : their bridging weights
    tied [k] : tied discs; tie [k, nodes] : their ``N``
    mesh, D, thickness : the FEM zone; gauss_weight [e, g] : its weight ``1 - alpha``
    is_fem_end : callable ``pieces [m, 2, 2] -> bool``: which edges of the FEM zone's
        boundary end inside the DEM region (:meth:`Bridging.is_fem_end`); the others are
        the union's outer boundary
    max_iter, attempts : minimum-norm steps per attempt, and attempts (each makes the
        unknowns that would soften a Gauss point or weaken a bond dearer)
    rotation_tie [k, 2 nodes] : the tied discs' rotations tied to the FE field's too
        (:func:`rotation_operator`); their moments then reach the nodes through it instead
        of having to balance disc by disc
    """
    from bemdem.fem.explicit import b_matrices

    n = len(x0)
    nn = mesh.nodes.shape[0]
    conn = mesh.elements
    nen = conn.shape[1]
    alpha0 = np.asarray(bond_alpha, float).copy()
    Bn, Bt, L = _bond_operators(x0, radius, bonds_i, bonds_j, n)
    fscale = float(np.max(kn * L)) if len(kn) else 1.0  # a bond's force at unit strain
    is_tied = np.zeros(n, bool)
    is_tied[tied] = True
    r_mean = float(np.mean(radius[tied]))
    if not _affine_equilibrium(x0, bonds_i, bonds_j, Bn, Bt, kn, kt, tied, is_tied,
                               fscale * 1e-8, r_mean):
        return _unchanged(alpha0, "overlap: the packing is not in equilibrium under a "
                                  "uniform strain (not a lattice); the bridging weights were "
                                  "not made consistent")

    gauss = [(a, b) for a in (-1 / np.sqrt(3), 1 / np.sqrt(3)) for b in
             (-1 / np.sqrt(3), 1 / np.sqrt(3))] if mesh.kind == "quad4" else [(1 / 3, 1 / 3)]
    B, detJ = b_matrices(mesh, gauss)
    V = detJ * thickness
    ng = B.shape[1]
    zone, elem_p = _correction_zone(mesh, x0[tied], gauss_weight)
    tie = sp.csr_matrix(tie)
    cons, near = _balanced_rows(mesh, zone, tie, x0[tied], radius[tied], is_fem_end)
    mcons = tied[~near[conn[elem_p]].any(axis=1)] if rotation_tie is None else tied[:0]
    adjustable = np.flatnonzero(is_tied[bonds_i] & is_tied[bonds_j])
    if not cons.any() or len(adjustable) == 0:
        return _unchanged(alpha0, "overlap: no node or bond to balance")

    S, keep = _dem_rows(tie, tied, mcons, cons, nn, n, r_mean, rotation_tie)
    ez = np.flatnonzero(zone)
    dofs = (2 * conn[:, :, None] + np.arange(2)).reshape(len(conn), 2 * nen)
    fem_rows, AF = _fem_columns(B, D, V, gauss_weight, ez, dofs, nn, len(mcons), keep)
    nF = len(ez) * ng * 6
    # weights of the minimum-norm step: relative to each part's share
    gwz = gauss_weight[ez].ravel()
    wF = np.repeat(gwz + 1e-2, 6) ** 2
    wB = 0.1 * (alpha0[adjustable] + 1e-2) ** 2
    # the residual is linear in the unknowns: its columns for the bond weights
    units = [_affine(x0, eps) for eps in _STRAINS]
    A = sp.hstack([sp.vstack(AF), sp.vstack([
        S @ (-(Bn.T @ sp.diags(kn * (Bn @ u)) + Bt.T @ sp.diags(kt * (Bt @ u)))).tocsc()[
            :, adjustable] for u in units])]).tocsr()
    steps = _MinNorm(A, S, AF, fem_rows, Bn, Bt, kn, kt, units, alpha0, adjustable, nF,
                     fscale, max_iter)
    fem = (B, V, D, gauss_weight, dofs, ez, ng)
    return _stable_correction(steps, wF, wB, attempts, fem, Bn, Bt, kn, kt, tied, tie,
                              n, nn, len(conn), rotation_tie)


def _unchanged(alpha0: np.ndarray, note: str) -> Consistency:
    """The weights as they are, not applied, with the note why."""
    return Consistency(alpha0, None, np.nan, np.nan, False, note)


def _affine_equilibrium(x0, bonds_i, bonds_j, Bn, Bt, kn, kt, tied, is_tied, ftol,
                        r_mean) -> bool:
    """Whether the unit-weight DEM balances its interior tied discs (those of the largest
    coordination) under the three unit strains: forces within ``ftol``, moments within
    ``ftol r_mean``."""
    n = len(x0)
    K1 = (Bn.T @ sp.diags(kn) @ Bn + Bt.T @ sp.diags(kt) @ Bt).tocsr()
    coord = np.bincount(np.concatenate([bonds_i, bonds_j]), minlength=n)
    interior = np.flatnonzero(is_tied & (coord == coord[tied].max()))
    for eps in _STRAINS:
        u = _affine(x0, eps)
        F = (K1 @ u).reshape(-1, 3)[interior]
        if np.abs(F[:, :2]).max(initial=0) > ftol or \
                np.abs(F[:, 2]).max(initial=0) > ftol * r_mean:
            return False
    return True


def _correction_zone(mesh: FemMesh, x_tied: np.ndarray, gauss_weight: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Elements whose Gauss points get a correction [e] bool: those holding tied discs or
    of FEM weight below one, and the ring of elements around them; also the element of
    each tied disc."""
    nn = mesh.nodes.shape[0]
    conn = mesh.elements
    elem_p, _ = shape_functions(mesh, x_tied)
    zone = np.zeros(len(conn), bool)
    zone[elem_p] = True
    zone |= (gauss_weight < 1.0 - 1e-12).any(axis=1)
    # and the elements around them, where the FEM's weight is large: room for a
    # correction that keeps it positive (some inclined overlaps have no stable correction
    # without this ring: benchmarks/README.md, "Figures quoted by docstrings")
    ring = np.zeros(nn, bool)
    ring[conn[zone].ravel()] = True
    zone |= ring[conn].any(axis=1)
    return zone, elem_p


def _balanced_rows(mesh: FemMesh, zone: np.ndarray, tie: sp.csr_matrix,
                   x_tied: np.ndarray, r_tied: np.ndarray, is_fem_end
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The FE nodes whose rows are balanced [nodes] bool (of the zone's elements or tied,
    not near the union's outer boundary), and the nodes near that boundary [nodes]
    bool: within one element of it, or reached by the tie of a disc whose cell touches
    it."""
    from bemdem.fem.mesh import boundary_edges

    nn = mesh.nodes.shape[0]
    X = mesh.nodes
    conn = mesh.elements
    be = boundary_edges(mesh)
    outer = ~np.asarray(is_fem_end(X[be]), bool)
    near = np.zeros(nn, bool)
    near[be[outer].ravel()] = True
    near[conn[near[conn].any(axis=1)].ravel()] = True
    if outer.any():
        # an edge disc's cell (a diameter deep) carries its share of the boundary traction
        # to the nodes it covers, past the first element when the elements are finer
        ends = _Ends(X[be[outer]], np.zeros(int(outer.sum())))
        edge = np.flatnonzero(ends.distance(x_tied) < 1.5 * r_tied)
        Te = tie[edge].tocoo()
        reach = ends.distance(X[Te.col]) < 2.5 * r_tied[edge][Te.row]
        near[Te.col[reach]] = True
    in_zone = np.zeros(nn, bool)
    in_zone[conn[zone].ravel()] = True
    in_zone[tie.indices] = True
    return in_zone & ~near, near


def _dem_rows(tie, tied, mcons, cons, nn, n, r_mean, rotation_tie
              ) -> tuple[sp.csr_matrix, np.ndarray]:
    """``S``: the DEM's forces on its dofs [3n] to the balanced rows (the nodes through
    ``N^T``, the balanced moments ``mcons`` divided by ``r_mean``, and with a rotation
    tie the tied moments through ``R^T``); and which of the ``2 nodes + len(mcons)`` rows
    are kept."""
    Nc = sp.csr_matrix(tie).tocoo()
    keep_n = np.repeat(cons, 2)
    S_rows = np.concatenate([2 * Nc.col, 2 * Nc.col + 1, 2 * nn + np.arange(len(mcons))])
    S_cols = np.concatenate([3 * tied[Nc.row], 3 * tied[Nc.row] + 1, 3 * mcons + 2])
    S_vals = np.concatenate([Nc.data, Nc.data, np.full(len(mcons), 1.0 / r_mean)])
    if rotation_tie is not None:  # a moment M_p on the nodes: R_p^T M_p
        Rc = sp.csr_matrix(rotation_tie).tocoo()
        S_rows = np.concatenate([S_rows, Rc.col])
        S_cols = np.concatenate([S_cols, 3 * tied[Rc.row] + 2])
        S_vals = np.concatenate([S_vals, Rc.data])
    keep = np.concatenate([keep_n, np.ones(len(mcons), bool)])
    S = sp.csr_matrix((S_vals, (S_rows, S_cols)), shape=(2 * nn + len(mcons), 3 * n))[keep]
    return S, keep


def _fem_columns(B, D, V, gauss_weight, ez, dofs, nn, n_moments, keep
                 ) -> tuple[list[np.ndarray], list[sp.csr_matrix]]:
    """For each unit strain: the weighted FEM's forces on the kept rows, and the matrix of
    the forces of a unit symmetric correction at each Gauss point of the elements ``ez``
    (six unknowns a point, in units of ``D[0, 0]``)."""
    ng = B.shape[1]
    nF = len(ez) * ng * 6
    fem_rows, AF = [], []
    for eps in _STRAINS:
        f_el = np.einsum("egia,ij,j,eg->ea", B, D, eps, V * gauss_weight)
        f = np.zeros(2 * nn)
        np.add.at(f, dofs, f_el)
        fem_rows.append(np.concatenate([-f, np.zeros(n_moments)])[keep])
        g = np.einsum("egia,mij,j,eg->egma", B[ez], _SYM, eps, V[ez])
        rows = np.broadcast_to(dofs[ez][:, None, None, :], g.shape)
        cols = np.broadcast_to(np.arange(nF).reshape(len(ez), ng, 6)[..., None], g.shape)
        M = sp.csr_matrix((-g.ravel(), (rows.ravel(), cols.ravel())),
                          shape=(2 * nn + n_moments, nF)).tocsr()[keep]
        AF.append(M * float(D[0, 0]))  # unknowns in units of the FEM's modulus
    return fem_rows, AF


class _MinNorm:
    """Minimum-norm steps on the residual ``r(alpha, x_F)`` of the three unit strains at
    the balanced rows: ``r = S (-K_D(alpha) u) + f_F + A_F x_F``, linear in the unknowns
    with the matrix ``A`` [rows, nF + nB] (FE corrections, then the adjustable bonds'
    weights)."""

    def __init__(self, A, S, AF, fem_rows, Bn, Bt, kn, kt, units, alpha0, adjustable, nF,
                 fscale, max_iter):
        self.A, self.S, self.AF, self.fem_rows = A, S, AF, fem_rows
        self.Bn, self.Bt, self.kn, self.kt, self.units = Bn, Bt, kn, kt, units
        self.alpha0, self.adjustable, self.nF = alpha0, adjustable, nF
        self.nB = len(adjustable)
        self.fscale, self.max_iter = fscale, max_iter

    def residual(self, alpha: np.ndarray, xF: np.ndarray) -> np.ndarray:
        """The residual of the three unit strains, stacked."""
        Bn, Bt = self.Bn, self.Bt
        KD = (Bn.T @ sp.diags(self.kn * alpha) @ Bn
              + Bt.T @ sp.diags(self.kt * alpha) @ Bt).tocsc()
        return np.concatenate([self.S @ (-(KD @ u)) + self.fem_rows[k] + self.AF[k] @ xF
                               for k, u in enumerate(self.units)])

    def solve(self, W: np.ndarray):
        """Minimum-norm steps with unknown weights ``W`` (a second one for round-off):
        ``(alpha, xF, first, last)``, the best iterate and its residual, relative to a
        bond's force, with the first one's."""
        A, nF = self.A, self.nF
        alpha = self.alpha0.copy()
        xF = np.zeros(nF)
        first = last = np.inf
        best = (alpha.copy(), xF.copy(), np.inf)
        cn = np.sqrt(np.asarray(A.multiply(A).sum(axis=0)).ravel())
        for lo, hi in ((0, nF), (nF, nF + self.nB)):
            if hi > lo:
                cn[lo:hi] = max(float(np.median(cn[lo:hi])), 1e-300)
        for _ in range(self.max_iter + 1):
            r = self.residual(alpha, xF)
            before, last = last, float(np.abs(r).max()) / self.fscale
            if first == np.inf:
                first = last
            if last < best[2]:
                best = (alpha.copy(), xF.copy(), last)
            if last < 1e-12 or last > 0.5 * before:
                break  # exact, or no longer improving: the rows are not all reachable
            # each kind of unknown in units of its typical effect (columns of one kind
            # differ in size by their geometry only; a column-wise scale would blow up
            # unknowns that barely act on the balanced rows)
            scale = np.sqrt(W) / cn
            An = A @ sp.diags(scale)
            AA = (An @ An.T).tocsc()
            mu = 1e-13 * float(AA.diagonal().mean())
            y = spsolve(AA + mu * sp.identity(AA.shape[0], format="csc"), -r)
            dx = scale * (An.T @ y)
            xF += dx[:nF]
            alpha[self.adjustable] += dx[nF:nF + self.nB]
        return best[0], best[1], first, best[2]


def _stable_correction(steps: _MinNorm, wF, wB, attempts, fem, Bn, Bt, kn, kt, tied, tie,
                       n, nn, n_elements, rotation_tie) -> Consistency:
    """Attempts of :meth:`_MinNorm.solve` until the correction keeps both parts stable:
    the minimum-norm correction may soften a Gauss point of small FEM weight below zero
    or a bond of small weight to nothing, and those unknowns are made dearer, and again."""
    B, V, D, gauss_weight, dofs, ez, ng = fem
    alpha0, adjustable, nB = steps.alpha0, steps.adjustable, steps.nB
    why = ""
    for _ in range(attempts):
        alpha, xF, first, last = steps.solve(np.concatenate([wF, wB]))
        if first < 1e-10:
            return Consistency(alpha0, None, first, last, False,
                               f"overlap: the bridging weights are consistent as they are "
                               f"(ghost forces of a uniform strain {first:.2e} of a bond "
                               f"force)")
        if not (last < 1e-6 * first or last < 1e-10):
            why = f"residual {first:.2e} -> {last:.2e} of a bond force"
            break
        extra = np.zeros((n_elements, ng, 3, 3))
        extra[ez] = np.einsum("egm,mij->egij", xF.reshape(len(ez), ng, 6), _SYM) * float(
            D[0, 0])
        d_min = np.linalg.eigvalsh(gauss_weight[ez][..., None, None] * D + extra[ez]).min(
            axis=-1) / float(D[0, 0])
        soft_g = d_min < 0.0
        weak_b = alpha[adjustable] < 0.2 * alpha0[adjustable]
        stable, stiffness = _stable(Bn, Bt, kn * alpha, kt * alpha, tied, tie, B, V, D,
                                    gauss_weight, extra, dofs, n, nn,
                                    rotation_tie=rotation_tie)
        if stable and not weak_b.any():
            return Consistency(alpha, extra, first, last, True,
                               f"overlap: bridging weights made consistent (ghost forces of a "
                               f"uniform strain {first:.2e} -> {last:.2e} of a bond force; "
                               f"{nB} bond weights adjusted, from {alpha[adjustable].min():.3g} "
                               f"to {alpha[adjustable].max():.3g}; FE stiffness corrected at "
                               f"{len(ez) * ng} Gauss points)")
        why = f"{stiffness}, smallest bond weight {alpha[adjustable].min():.3g}"
        if not (soft_g.any() or weak_b.any()):
            break
        wF = wF * np.repeat(np.where(soft_g.ravel(), 0.01, 1.0), 6)
        wB = wB * np.where(weak_b, 0.01, 1.0)
    return _unchanged(alpha0, f"overlap: no consistent bridging weights found that keep "
                              f"both parts stable ({why}); the weights are left as they are")


def _stable(Bn, Bt, kn, kt, tied, tie, B, V, D, gauss_weight, extra, dofs, n, nn,
            tol: float = 1e-9, rotation_tie=None) -> tuple[bool, str]:
    """Whether the coupled stiffness with the tied discs' translations eliminated (``u_p =
    N u``, and their rotations ``theta_p = R u`` with a ``rotation_tie``; free of supports,
    so its rigid modes are zeros) is positive semi-definite: no eigenvalue below ``-tol``
    of its largest diagonal entry (a correction must not make it indefinite).  Also says
    why, for the note.

    Cheap first: with every bond's stiffnesses and every Gauss point's ``w D + extra_d``
    positive semi-definite, the stiffness is a sum of positive semi-definite parts (the
    tie's elimination ``T^T K T`` keeps that).  Otherwise the coupled stiffness is built:
    up to 2500 dofs its lowest eigenvalue is computed densely; above, its inertia is
    counted (Sylvester) from the pivots of a symmetric sparse factorisation ``L D L^T``
    of ``K + tol I``: the number of negative pivots is the number of eigenvalues of ``K``
    below ``-tol``, in one sparse factorisation, about linear in the size for a 2D
    model.  A shift-invert ``eigsh`` for the lowest eigenvalues is not used: it needs
    thousands of iterations where the model's low modes cluster near zero (a large DEM;
    the timings are in benchmarks/README.md, "Figures quoted by docstrings").
    """
    from scipy.sparse.linalg import eigsh, splu

    d_gauss = np.linalg.eigvalsh(gauss_weight[..., None, None] * D + extra)
    if (kn >= 0).all() and (kt >= 0).all() and \
            (d_gauss.min(axis=-1) >= -tol * float(D[0, 0])).all():
        return True, "the coupled stiffness is a sum of positive semi-definite parts"
    KD = (Bn.T @ sp.diags(kn) @ Bn + Bt.T @ sp.diags(kt) @ Bt).tocsr()
    Nc = sp.csr_matrix(tie).tocoo()
    rows = [3 * tied[Nc.row], 3 * tied[Nc.row] + 1]
    cols = [2 * Nc.col, 2 * Nc.col + 1]
    vals = [Nc.data, Nc.data]
    own = np.ones((n, 3), bool)
    own[tied, :2] = False
    if rotation_tie is not None:
        own[tied, 2] = False
        Rc = sp.csr_matrix(rotation_tie).tocoo()
        rows.append(3 * tied[Rc.row] + 2)
        cols.append(Rc.col)
        vals.append(Rc.data)
    own = np.flatnonzero(own.ravel())
    rows.append(own)
    cols.append(2 * nn + own)
    vals.append(np.ones(len(own)))
    T = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(3 * n, 2 * nn + 3 * n))
    Ke = (np.einsum("egki,kl,eglj,eg->eij", B, D, B, V * gauss_weight)
          + np.einsum("egki,egkl,eglj,eg->eij", B, extra, B, V))
    m = dofs.shape[1]
    KF = sp.csr_matrix((Ke.ravel(), (np.repeat(dofs, m, axis=1).ravel(),
                                     np.tile(dofs, (1, m)).ravel())), shape=(2 * nn, 2 * nn))
    K = (T.T @ KD @ T + sp.block_diag([KF, sp.csr_matrix((3 * n, 3 * n))])).tocsr()
    used = np.flatnonzero(np.asarray(abs(K).sum(axis=1)).ravel() > 0)
    K = K[used][:, used]
    K = K / float(K.diagonal().max())
    if K.shape[0] <= 2500:
        lam = float(np.linalg.eigvalsh(K.toarray())[0])
        return lam >= -tol, f"lowest eigenvalue of the coupled stiffness {lam:.2e} of the largest"
    Ks = (K + tol * sp.identity(K.shape[0], format="csr")).tocsc()
    try:
        # diagonal pivots only (threshold 0) in a symmetric ordering: P K P^T = L U with
        # U = D L^T, so the signs of U's diagonal are the inertia of K + tol I
        lu = splu(Ks, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                  options=dict(SymmetricMode=True))
        symmetric = np.array_equal(lu.perm_r, lu.perm_c)
    except RuntimeError:  # an exactly zero pivot: K + tol I singular, so K is indefinite
        return False, f"the coupled stiffness has an eigenvalue {-tol:.0e} of the largest"
    if symmetric:
        neg = int((lu.U.diagonal() < 0).sum())
        return neg == 0, (f"{neg} eigenvalues of the coupled stiffness below {-tol:.0e} of "
                          f"the largest")
    lam = float(eigsh(K.tocsc(), k=6, sigma=-1e-6, which="LM",
                      return_eigenvectors=False).min())
    return lam >= -tol, f"lowest eigenvalue of the coupled stiffness {lam:.2e} of the largest"


def _affine(x0: np.ndarray, voigt: np.ndarray) -> np.ndarray:
    """Translations of the discs [3n] (theta = 0) under the Voigt strain (xx, yy, gamma)."""
    eps = np.array([[voigt[0], 0.5 * voigt[2]], [0.5 * voigt[2], voigt[1]]])
    u = np.zeros(3 * len(x0))
    ua = x0 @ eps.T
    u[0::3], u[1::3] = ua[:, 0], ua[:, 1]
    return u
