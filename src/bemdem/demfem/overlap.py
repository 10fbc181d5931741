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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from bemdem.dem.packing import Region2D
from bemdem.errors import ModelError
from bemdem.fem.mesh import FemMesh

__all__ = ["Bridging", "natural_coordinates", "shape_functions", "tie_operator"]


def _boundary_pieces(region: Region2D, spacing: float) -> np.ndarray:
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
        scale = max(self.dem._scale(), self.fem._scale())
        h = self.spacing or 1e-3 * scale
        tol = 1e-7 * scale
        sd = _boundary_pieces(self.dem, h)
        sf = _boundary_pieces(self.fem, h)
        dem_end = sd[self.fem.contains(sd.mean(axis=1), margin=tol)]
        fem_end = sf[self.dem.contains(sf.mean(axis=1), margin=tol)]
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


def tie_operator(mesh: FemMesh, points) -> sp.csr_matrix:
    """``N`` [m, nodes] with ``(N u)_p = sum_I N_I(x_p) u_I``; every point must lie in the
    mesh (ModelError naming the first that does not)."""
    elem, N = shape_functions(mesh, points)
    bad = np.flatnonzero(elem < 0)
    if bad.size:
        raise ModelError(f"point {np.asarray(points)[bad[0]].tolist()} of the overlap lies "
                         f"outside the FEM mesh ({bad.size} point(s))")
    m, nen = N.shape
    rows = np.repeat(np.arange(m), nen)
    return sp.csr_matrix((N.ravel(), (rows, mesh.elements[elem].ravel())),
                         shape=(m, mesh.nodes.shape[0]))
