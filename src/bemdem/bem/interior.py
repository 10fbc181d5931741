"""Displacements and stresses anywhere in a BEM region's domain or on its boundary.

Interior points use the Somigliana identity and its stress form (paper eq. 1 with
``c = I``; Brebbia, Telles & Wrobel 1984, eqs. 5.29-5.31).  Close to the boundary the
integrals are nearly singular: the element pieces are bisected toward the point, and
the linear elastic field ``u_L = u(p0) + grad u(p0) (x - p0)``, ``t_L = sigma(p0) n``
of the nearest boundary point ``p0`` is subtracted from the densities.  Its own
Somigliana integrals are known in closed form (``u_L(p)``, ``sigma(p0)`` in a finite
region; zero in an infinite one, the field being regular inside the holes), so the
stress tends smoothly to the boundary stress as ``p -> p0`` (singularity subtraction,
e.g. Ghosh & Mukherjee 1984; Beer et al. 2008, section 6.4).

Points on the exact boundary curves (within a relative tolerance) are evaluated from the
boundary solution itself: tractions and the tangential derivative of the displacement.
"""

from __future__ import annotations

import numpy as np

from bemdem.bem import _kernels as K
from bemdem.bem.region import BemRegion, BoundarySolution, boundary_state, element_geometry
from bemdem.errors import ModelError

__all__ = ["classify_points", "dist_to_boundary", "evaluate"]

INSIDE, ON_BOUNDARY, OUTSIDE = 0, 1, 2


def dist_to_boundary(region: BemRegion, pts: np.ndarray) -> np.ndarray:
    """Distance ``[n]`` from each point to the exact boundary curves of the region."""
    d = np.full(pts.shape[0], np.inf)
    for pc in region.mesh.exact:
        if pc.kind == "circle":
            dd = np.abs(np.linalg.norm(pts - pc.center, axis=1) - pc.radius)
        else:
            v = pc.b - pc.a
            s = np.clip((pts - pc.a) @ v / (v @ v), 0.0, 1.0)
            dd = np.linalg.norm(pts - (pc.a + s[:, None] * v), axis=1)
        d = np.minimum(d, dd)
    return d


def _inside_curve(region: BemRegion, curve: int, pts: np.ndarray) -> np.ndarray:
    pieces = [pc for pc in region.mesh.exact if pc.curve == curve]
    if pieces[0].kind == "circle":
        return np.linalg.norm(pts - pieces[0].center, axis=1) < pieces[0].radius
    poly = np.array([pc.a for pc in pieces])
    xs, ys = poly[:, 0], poly[:, 1]
    xe, ye = np.roll(xs, -1), np.roll(ys, -1)
    x, y = pts[:, 0:1], pts[:, 1:2]
    crosses = (ys[None, :] > y) != (ye[None, :] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xint = xs[None, :] + (y - ys[None, :]) * (xe - xs)[None, :] / (ye - ys)[None, :]
    return (np.count_nonzero(crosses & (x < xint), axis=1) % 2).astype(bool)


def boundary_tolerance(region: BemRegion) -> float:
    """Distance within which a point counts as on the exact boundary (1e-9 of the size)."""
    ext = np.ptp(region.mesh.nodes, axis=0)
    return 1e-9 * float(np.hypot(*ext))


def classify_points(region: BemRegion, pts: np.ndarray) -> np.ndarray:
    """``INSIDE`` (0), ``ON_BOUNDARY`` (1) or ``OUTSIDE`` (2) of the exact region, per point."""
    pts = np.atleast_2d(np.asarray(pts, float))
    on = dist_to_boundary(region, pts) <= boundary_tolerance(region)
    m = region.mesh
    if region.infinite:
        inside = np.ones(pts.shape[0], bool)
        for c in range(len(m.curve_labels)):
            inside &= ~_inside_curve(region, c, pts)
    else:
        inside = np.ones(pts.shape[0], bool)
        for c in range(len(m.curve_labels)):
            inc = _inside_curve(region, c, pts)
            inside &= inc if m.curve_outer[c] else ~inc
    return np.where(on, ON_BOUNDARY, np.where(inside, INSIDE, OUTSIDE))


def evaluate(region: BemRegion, sol: BoundarySolution, points, check: bool | None = True):
    """Induced displacement ``[n, 2]`` and total stress ``[n, 3]`` (xx, yy, xy) at points.

    Parameters
    ----------
    region, sol : the region and its boundary solution
    points : [n, 2] points inside the region or on its boundary
    check : raise for points outside the region (else they come back as NaN); None is
        for the internal second pass of :func:`_linear_near_stress`

    Returns
    -------
    u : [n, 2] m; stress : [n, 3] Pa (in-situ stress included); where : [n] codes
    """
    pts = np.atleast_2d(np.asarray(points, float))
    n = pts.shape[0]
    where = classify_points(region, pts)
    if check and np.any(where == OUTSIDE):  # None and False skip the check
        bad = pts[where == OUTSIDE][:5].tolist()
        raise ModelError(f"point(s) {bad} lie outside subdomain '{region.name}'")
    m = region.mesh
    u = np.full((n, 2), np.nan)
    sig = np.full((n, 2, 2), np.nan)
    active = np.flatnonzero(where != OUTSIDE)
    if active.size == 0:
        return u, _voigt(sig), where
    pa = np.ascontiguousarray(pts[active])
    ne = np.zeros(active.size, dtype=np.int64)
    nxi = np.zeros(active.size)
    nd = np.zeros(active.size)
    K.nearest(m.nodes, m.conn, m.nen, pa, ne, nxi, nd)
    x0, u0, g0, s0 = boundary_state(region, sol, ne, nxi)
    _, _, _, nrm = element_geometry(m, ne, nxi)
    L = m.element_lengths()[ne]
    outward = np.sum((pa - x0) * nrm, axis=1) > 0
    on = (where[active] == ON_BOUNDARY) | (nd <= 1e-6 * L) | outward
    near = ~on & (nd < 2.0 * L)
    far = ~on & ~near
    # points on (or within round-off of) the boundary: boundary values, first-order Taylor
    dx = pa - x0
    ua = u0 + np.einsum("nij,nj->ni", g0, dx)
    sa = s0.copy()
    idx = np.flatnonzero(near | far)
    if idx.size:
        q = np.ascontiguousarray(pa[idx])
        sub = near[idx].astype(np.bool_)
        out_u = np.zeros((idx.size, 2))
        out_s = np.zeros((idx.size, 3))
        glx, glw = region.gauss_rules
        K.interior(
            m.nodes, m.conn, m.nen, m.tconn, sol.u, sol.t, q, sub,
            np.ascontiguousarray(u0[idx]), np.ascontiguousarray(g0[idx]),
            np.ascontiguousarray(s0[idx]), np.ascontiguousarray(x0[idx]),
            region.material.G, region.material.nu_eff, region.ell, glx, glw, out_u, out_s,
        )
        s_int = np.empty((idx.size, 2, 2))
        s_int[:, 0, 0], s_int[:, 1, 1] = out_s[:, 0], out_s[:, 1]
        s_int[:, 0, 1] = s_int[:, 1, 0] = out_s[:, 2]
        if region.infinite:
            out_u += sol.u_inf[None, :]
        else:
            lin = u0[idx] + np.einsum("nij,nj->ni", g0[idx], q - x0[idx])
            out_u[sub] += lin[sub]
            s_int[sub] += s0[idx][sub]
        ua[idx] = out_u
        sa[idx] = s_int
    lin_near = np.flatnonzero(near & (m.nen[ne] == 2))
    if lin_near.size and check is not None:
        sa[lin_near] = _linear_near_stress(region, sol, pa[lin_near], x0[lin_near],
                                           nrm[lin_near], L[lin_near], s0[lin_near],
                                           sa[lin_near])
    u[active] = ua
    sig[active] = sa + region.insitu[None, :, :]
    return u, _voigt(sig), where


def _linear_near_stress(region, sol, p, x0, nrm, L, s0, fallback):
    """Stress near linear elements by interpolation along the inward normal.

    The displacement of linear elements kinks at the nodes, so the subtracted linear field
    cannot match it on both sides and the hypersingular kernel leaves a ``ln(L / d)``
    error as ``d -> 0``.  Instead the stress is interpolated, quadratically in the
    distance d from the boundary point ``p0``, between the boundary stress at ``p0`` and
    Somigliana values at ``L`` and ``2 L`` along the inward normal (``L`` the element
    length), where the integrals are accurate.  Points whose normal line leaves the
    region keep ``fallback``.
    """
    d = np.sum((p - x0) * -nrm, axis=1)
    q1 = x0 - nrm * L[:, None]
    q2 = x0 - nrm * 2 * L[:, None]
    q = np.vstack([q1, q2])
    ok = classify_points(region, q) == INSIDE
    ok = ok[: len(p)] & ok[len(p):]
    out = fallback.copy()
    if not np.any(ok):
        return out
    _, sq, _ = evaluate(region, sol, np.vstack([q1[ok], q2[ok]]), check=None)
    sq = _tensor(sq) - region.insitu[None, :, :]
    k = int(np.count_nonzero(ok))
    s1, s2 = sq[:k], sq[k:]
    t = (d[ok] / L[ok])[:, None, None]
    # Lagrange interpolation through t = 0, 1, 2
    out[ok] = (s0[ok] * (t - 1) * (t - 2) / 2 - s1 * t * (t - 2) + s2 * t * (t - 1) / 2)
    return out


def _tensor(v: np.ndarray) -> np.ndarray:
    t = np.empty((v.shape[0], 2, 2))
    t[:, 0, 0], t[:, 1, 1] = v[:, 0], v[:, 1]
    t[:, 0, 1] = t[:, 1, 0] = v[:, 2]
    return t


def _voigt(sig: np.ndarray) -> np.ndarray:
    return np.column_stack([sig[:, 0, 0], sig[:, 1, 1], sig[:, 0, 1]])
