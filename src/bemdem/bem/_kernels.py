"""Numba kernels of the 2D elastostatic BEM (private; plain arrays in and out).

Kelvin fundamental solutions for plane strain (plane stress through the effective
Poisson ratio), Brebbia, Telles & Wrobel, *Boundary Element Techniques* (1984), ch. 5:

    U_ij = 1 / (8 pi G (1 - nu)) [ -(3 - 4 nu) ln r d_ij + r,i r,j ]
    T_ij = -1 / (4 pi (1 - nu) r) { dr/dn [(1 - 2 nu) d_ij + 2 r,i r,j]
                                    - (1 - 2 nu) (r,i n_j - r,j n_i) }
    D_kij = 1 / (4 pi (1 - nu) r) [ (1 - 2 nu)(d_ki r,j + d_kj r,i - d_ij r,k) + 2 r,i r,j r,k ]
    S_kij = G / (2 pi (1 - nu) r^2) { 2 dr/dn [ (1 - 2 nu) d_ij r,k + nu (d_ik r,j + d_jk r,i)
            - 4 r,i r,j r,k ] + 2 nu (n_i r,j r,k + n_j r,i r,k)
            + (1 - 2 nu)(2 n_k r,i r,j + n_j d_ik + n_i d_jk) - (1 - 4 nu) n_k d_ij }

with ``r = x(Q) - x(P)``, ``n`` the outward normal at Q, so that the Somigliana identity
reads ``u_i(P) = int U_ij t_j - int T_ij u_j`` and
``sigma_ij(P) = int D_kij t_k - int S_kij u_k`` (paper eq. 1 with c = I).

Element integrals are by Gauss-Legendre rules on pieces of the element small enough for
their distance to P (adaptive bisection: a piece is split while its length exceeds its
distance to P), the weakly singular ``ln r`` by a Gauss rule for the weight ``-ln s``,
and the strongly singular part of T by the rigid-body identity written for each
collocation point: ``c + CPV int T = 0`` (finite region) or ``I`` (infinite region), so
that only ``int T (N_a - N_a(P))`` is integrated on the elements through P.
"""

import numpy as np
from numba import njit, prange

_MAXSTACK = 128
_MAXDEPTH = 40


@njit(cache=True, inline="always")
def shape(nen, xi):
    """Shape functions and derivatives (N0, N1, N2, dN0, dN1, dN2) of a 2- or 3-node element."""
    if nen == 2:
        return 0.5 * (1.0 - xi), 0.5 * (1.0 + xi), 0.0, -0.5, 0.5, 0.0
    return (
        0.5 * xi * (xi - 1.0),
        1.0 - xi * xi,
        0.5 * xi * (xi + 1.0),
        xi - 0.5,
        -2.0 * xi,
        xi + 0.5,
    )


@njit(cache=True, inline="always")
def geometry(X, conn, nen, e, xi):
    """Point, Jacobian and unit outward normal of element ``e`` at ``xi``."""
    N0, N1, N2, d0, d1, d2 = shape(nen[e], xi)
    i0, i1, i2 = conn[e, 0], conn[e, 1], conn[e, 2]
    x = N0 * X[i0, 0] + N1 * X[i1, 0]
    y = N0 * X[i0, 1] + N1 * X[i1, 1]
    dx = d0 * X[i0, 0] + d1 * X[i1, 0]
    dy = d0 * X[i0, 1] + d1 * X[i1, 1]
    if nen[e] == 3:
        x += N2 * X[i2, 0]
        y += N2 * X[i2, 1]
        dx += d2 * X[i2, 0]
        dy += d2 * X[i2, 1]
    J = np.sqrt(dx * dx + dy * dy)
    return x, y, J, dy / J, -dx / J


@njit(cache=True, inline="always")
def _seg_dist(px, py, ax, ay, bx, by):
    vx, vy = bx - ax, by - ay
    L2 = vx * vx + vy * vy
    s = ((px - ax) * vx + (py - ay) * vy) / L2 if L2 > 0 else 0.0
    s = min(1.0, max(0.0, s))
    qx, qy = ax + s * vx - px, ay + s * vy - py
    return np.sqrt(qx * qx + qy * qy)


@njit(cache=True, inline="always")
def _piece_size(X, conn, nen, e, a, b, px, py):
    """Length of the element piece [a, b] and the distance from P to it (3-point chord)."""
    xa, ya, _, _, _ = geometry(X, conn, nen, e, a)
    xm, ym, _, _, _ = geometry(X, conn, nen, e, 0.5 * (a + b))
    xb, yb, _, _, _ = geometry(X, conn, nen, e, b)
    L = np.hypot(xm - xa, ym - ya) + np.hypot(xb - xm, yb - ym)
    d = min(_seg_dist(px, py, xa, ya, xm, ym), _seg_dist(px, py, xm, ym, xb, yb))
    return L, d


@njit(cache=True, inline="always")
def _order(L, d):
    if d <= 0.0:
        return 10
    q = L / d
    if q <= 0.25:
        return 4
    if q <= 0.5:
        return 6
    if q <= 1.0:
        return 8
    return 10


@njit(cache=True, inline="always")
def _kelvin_UT(rx, ry, nx, ny, cu, ct, k34, k12, ell):
    r2 = rx * rx + ry * ry
    r = np.sqrt(r2)
    r1, r2_ = rx / r, ry / r
    lnr = np.log(r / ell)
    U11 = cu * (-k34 * lnr + r1 * r1)
    U12 = cu * (r1 * r2_)
    U22 = cu * (-k34 * lnr + r2_ * r2_)
    drdn = r1 * nx + r2_ * ny
    f = ct / r
    T11 = f * drdn * (k12 + 2.0 * r1 * r1)
    T22 = f * drdn * (k12 + 2.0 * r2_ * r2_)
    T12 = f * (drdn * 2.0 * r1 * r2_ - k12 * (r1 * ny - r2_ * nx))
    T21 = f * (drdn * 2.0 * r1 * r2_ - k12 * (r2_ * nx - r1 * ny))
    return U11, U12, U22, T11, T12, T21, T22


@njit(cache=True)
def _regular(X, conn, nen, e, px, py, cu, ct, k34, k12, ell, glx, glw, Ue, Te, stack):
    """Add int U N_a dS and int T N_a dS over element e (P not on it) into Ue, Te [3,2,2]."""
    top = 0
    stack[0, 0], stack[0, 1], stack[0, 2] = -1.0, 1.0, 0.0
    top = 1
    ne = nen[e]
    while top > 0:
        top -= 1
        a, b, depth = stack[top, 0], stack[top, 1], stack[top, 2]
        L, d = _piece_size(X, conn, nen, e, a, b, px, py)
        if L > d and depth < _MAXDEPTH and top + 2 < _MAXSTACK:
            m = 0.5 * (a + b)
            stack[top, 0], stack[top, 1], stack[top, 2] = a, m, depth + 1
            stack[top + 1, 0], stack[top + 1, 1], stack[top + 1, 2] = m, b, depth + 1
            top += 2
            continue
        n = _order(L, d)
        h = 0.5 * (b - a)
        for g in range(n):
            xi = 0.5 * (a + b) + h * glx[n, g]
            x, y, J, nx, ny = geometry(X, conn, nen, e, xi)
            U11, U12, U22, T11, T12, T21, T22 = _kelvin_UT(
                x - px, y - py, nx, ny, cu, ct, k34, k12, ell
            )
            N0, N1, N2, _, _, _ = shape(ne, xi)
            w = glw[n, g] * h * J
            for s in range(ne):
                Na = N0 if s == 0 else (N1 if s == 1 else N2)
                wa = w * Na
                Ue[s, 0, 0] += U11 * wa
                Ue[s, 0, 1] += U12 * wa
                Ue[s, 1, 0] += U12 * wa
                Ue[s, 1, 1] += U22 * wa
                Te[s, 0, 0] += T11 * wa
                Te[s, 0, 1] += T12 * wa
                Te[s, 1, 0] += T21 * wa
                Te[s, 1, 1] += T22 * wa


@njit(cache=True)
def _singular(X, conn, nen, e, xiP, px, py, cu, ct, k34, k12, ell, glx, glw, lgx, lgw, Ue,
              Te):
    """Integrals over element e through P = x(xiP).

    Adds ``int T (N_a - N_a(xiP)) dS`` (bounded integrand) into Te and
    ``int U N_a dS`` into Ue, the ``ln |xi - xiP|`` part by the Gauss-log rule.
    """
    ne = nen[e]
    P0, P1, P2, _, _, _ = shape(ne, xiP)
    ng = 12
    nl = lgx.shape[0]
    for side in range(2):
        hside = (1.0 - xiP) if side == 0 else (xiP + 1.0)
        if hside <= 1e-14:
            continue
        sgn = 1.0 if side == 0 else -1.0
        # regular part: xi = xiP + sgn * hside * s, s in (0, 1), Gauss-Legendre mapped
        for g in range(ng):
            s = 0.5 * (glx[ng, g] + 1.0)
            ws = 0.5 * glw[ng, g]
            xi = xiP + sgn * hside * s
            x, y, J, nx, ny = geometry(X, conn, nen, e, xi)
            rx, ry = x - px, y - py
            U11, U12, U22, T11, T12, T21, T22 = _kelvin_UT(
                rx, ry, nx, ny, cu, ct, k34, k12, ell
            )
            # remove the singular ln r, keeping -(3-4nu) cu ln(r / (hside s)) as regular
            lnq = np.log(hside * s / ell)
            U11 += cu * k34 * lnq
            U22 += cu * k34 * lnq
            N0, N1, N2, _, _, _ = shape(ne, xi)
            w = ws * hside * J
            for a in range(ne):
                Na = N0 if a == 0 else (N1 if a == 1 else N2)
                NaP = P0 if a == 0 else (P1 if a == 1 else P2)
                wa = w * Na
                Ue[a, 0, 0] += U11 * wa
                Ue[a, 0, 1] += U12 * wa
                Ue[a, 1, 0] += U12 * wa
                Ue[a, 1, 1] += U22 * wa
                wt = w * (Na - NaP)
                Te[a, 0, 0] += T11 * wt
                Te[a, 0, 1] += T12 * wt
                Te[a, 1, 0] += T21 * wt
                Te[a, 1, 1] += T22 * wt
        # singular part: -(3-4nu) cu ln(hside s), the ln s by the Gauss-log rule
        for g in range(nl):
            s = lgx[g]
            xi = xiP + sgn * hside * s
            _, _, J, _, _ = geometry(X, conn, nen, e, xi)
            N0, N1, N2, _, _, _ = shape(ne, xi)
            w = lgw[g] * hside * J * cu * k34  # -ln s weight times -(3-4nu) cu ln s -> +
            for a in range(ne):
                Na = N0 if a == 0 else (N1 if a == 1 else N2)
                Ue[a, 0, 0] += w * Na
                Ue[a, 1, 1] += w * Na
        for g in range(ng):
            s = 0.5 * (glx[ng, g] + 1.0)
            ws = 0.5 * glw[ng, g]
            xi = xiP + sgn * hside * s
            _, _, J, _, _ = geometry(X, conn, nen, e, xi)
            N0, N1, N2, _, _, _ = shape(ne, xi)
            w = -ws * hside * J * cu * k34 * np.log(hside / ell)
            for a in range(ne):
                Na = N0 if a == 0 else (N1 if a == 1 else N2)
                Ue[a, 0, 0] += w * Na
                Ue[a, 1, 1] += w * Na


@njit(parallel=True, cache=True)
def assemble(X, conn, nen, tconn, col_x, col_e, col_xi, Gmod, nu, infinite, ell,
             glx, glw, lgx, lgw, H, G):
    """Collocation rows ``H u = G t`` for every collocation point (paper eqs. 2-3).

    Parameters
    ----------
    X : [N, 2] node coordinates; conn, tconn : [E, 3]; nen : [E]
    col_x : [R, 2] collocation points; col_e, col_xi : [R, 2] the (up to two) elements
        through each point and its local coordinate on them (-1 where unused)
    Gmod, nu : shear modulus and (effective) Poisson ratio
    infinite : 1 for an infinite region, 0 for a finite one
    ell : length scale of the logarithm, ``ln(r / ell)`` (the region's size, so that the
        result does not depend on the unit of length and no degenerate scale is met)
    H : [2R, 2N], G : [2R, 2Nt] output, zero on entry
    """
    R = col_x.shape[0]
    E = conn.shape[0]
    cu = 1.0 / (8.0 * np.pi * Gmod * (1.0 - nu))
    ct = -1.0 / (4.0 * np.pi * (1.0 - nu))
    k34 = 3.0 - 4.0 * nu
    k12 = 1.0 - 2.0 * nu
    for p in prange(R):
        px, py = col_x[p, 0], col_x[p, 1]
        Ue = np.zeros((3, 2, 2))
        Te = np.zeros((3, 2, 2))
        stack = np.zeros((_MAXSTACK, 3))
        s00 = 0.0
        s01 = 0.0
        s10 = 0.0
        s11 = 0.0
        for e in range(E):
            if e == col_e[p, 0] or e == col_e[p, 1]:
                continue
            Ue[:] = 0.0
            Te[:] = 0.0
            _regular(X, conn, nen, e, px, py, cu, ct, k34, k12, ell, glx, glw, Ue, Te, stack)
            for a in range(nen[e]):
                n = conn[e, a]
                t = tconn[e, a]
                for i in range(2):
                    for j in range(2):
                        H[2 * p + i, 2 * n + j] += Te[a, i, j]
                        G[2 * p + i, 2 * t + j] += Ue[a, i, j]
                s00 += Te[a, 0, 0]
                s01 += Te[a, 0, 1]
                s10 += Te[a, 1, 0]
                s11 += Te[a, 1, 1]
        for k in range(2):
            e = col_e[p, k]
            if e < 0:
                continue
            Ue[:] = 0.0
            Te[:] = 0.0
            _singular(X, conn, nen, e, col_xi[p, k], px, py, cu, ct, k34, k12, ell,
                      glx, glw, lgx, lgw, Ue, Te)
            for a in range(nen[e]):
                n = conn[e, a]
                t = tconn[e, a]
                for i in range(2):
                    for j in range(2):
                        H[2 * p + i, 2 * n + j] += Te[a, i, j]
                        G[2 * p + i, 2 * t + j] += Ue[a, i, j]
        e0 = col_e[p, 0]
        P0, P1, P2, _, _, _ = shape(nen[e0], col_xi[p, 0])
        b00 = infinite - s00
        b01 = -s01
        b10 = -s10
        b11 = infinite - s11
        for a in range(nen[e0]):
            Na = P0 if a == 0 else (P1 if a == 1 else P2)
            n = conn[e0, a]
            H[2 * p, 2 * n] += Na * b00
            H[2 * p, 2 * n + 1] += Na * b01
            H[2 * p + 1, 2 * n] += Na * b10
            H[2 * p + 1, 2 * n + 1] += Na * b11


@njit(cache=True, inline="always")
def _kron(i, j):
    return 1.0 if i == j else 0.0


@njit(cache=True)
def _interior_one(X, conn, nen, tconn, Ub, Tb, px, py, sub, u0, gd, s0, p0,
                  Gmod, nu, ell, glx, glw, out_u, out_s, stack):
    """Somigliana displacement and stress at one interior point (densities Ub [N,2], Tb [Nt,2]).

    With ``sub`` the linear field ``u_L = u0 + gd (x - p0)``, ``t_L = s0 n`` is subtracted
    from the densities (near-boundary points); the caller adds its contribution back.
    """
    cu = 1.0 / (8.0 * np.pi * Gmod * (1.0 - nu))
    ct = -1.0 / (4.0 * np.pi * (1.0 - nu))
    cd = 1.0 / (4.0 * np.pi * (1.0 - nu))
    cs = Gmod / (2.0 * np.pi * (1.0 - nu))
    k34 = 3.0 - 4.0 * nu
    k12 = 1.0 - 2.0 * nu
    k14 = 1.0 - 4.0 * nu
    E = conn.shape[0]
    ux = 0.0
    uy = 0.0
    sig = np.zeros((2, 2))
    rr = np.zeros(2)
    nn = np.zeros(2)
    tt = np.zeros(2)
    uu = np.zeros(2)
    for e in range(E):
        ne = nen[e]
        stack[0, 0], stack[0, 1], stack[0, 2] = -1.0, 1.0, 0.0
        top = 1
        while top > 0:
            top -= 1
            a, b, depth = stack[top, 0], stack[top, 1], stack[top, 2]
            L, d = _piece_size(X, conn, nen, e, a, b, px, py)
            if L > d and depth < _MAXDEPTH and top + 2 < _MAXSTACK:
                m = 0.5 * (a + b)
                stack[top, 0], stack[top, 1], stack[top, 2] = a, m, depth + 1
                stack[top + 1, 0], stack[top + 1, 1], stack[top + 1, 2] = m, b, depth + 1
                top += 2
                continue
            n = _order(L, d)
            h = 0.5 * (b - a)
            for g in range(n):
                xi = 0.5 * (a + b) + h * glx[n, g]
                x, y, J, nx, ny = geometry(X, conn, nen, e, xi)
                N0, N1, N2, _, _, _ = shape(ne, xi)
                uu[0] = N0 * Ub[conn[e, 0], 0] + N1 * Ub[conn[e, 1], 0]
                uu[1] = N0 * Ub[conn[e, 0], 1] + N1 * Ub[conn[e, 1], 1]
                tt[0] = N0 * Tb[tconn[e, 0], 0] + N1 * Tb[tconn[e, 1], 0]
                tt[1] = N0 * Tb[tconn[e, 0], 1] + N1 * Tb[tconn[e, 1], 1]
                if ne == 3:
                    uu[0] += N2 * Ub[conn[e, 2], 0]
                    uu[1] += N2 * Ub[conn[e, 2], 1]
                    tt[0] += N2 * Tb[tconn[e, 2], 0]
                    tt[1] += N2 * Tb[tconn[e, 2], 1]
                if sub:
                    dx, dy = x - p0[0], y - p0[1]
                    uu[0] -= u0[0] + gd[0, 0] * dx + gd[0, 1] * dy
                    uu[1] -= u0[1] + gd[1, 0] * dx + gd[1, 1] * dy
                    tt[0] -= s0[0, 0] * nx + s0[0, 1] * ny
                    tt[1] -= s0[1, 0] * nx + s0[1, 1] * ny
                rx, ry = x - px, y - py
                U11, U12, U22, T11, T12, T21, T22 = _kelvin_UT(
                    rx, ry, nx, ny, cu, ct, k34, k12, ell
                )
                w = glw[n, g] * h * J
                ux += w * (U11 * tt[0] + U12 * tt[1] - T11 * uu[0] - T12 * uu[1])
                uy += w * (U12 * tt[0] + U22 * tt[1] - T21 * uu[0] - T22 * uu[1])
                r = np.sqrt(rx * rx + ry * ry)
                rr[0] = rx / r
                rr[1] = ry / r
                nn[0] = nx
                nn[1] = ny
                drdn = rr[0] * nx + rr[1] * ny
                fd = cd / r
                fs = cs / (r * r)
                for i in range(2):
                    for j in range(i, 2):
                        acc = 0.0
                        for k in range(2):
                            D = fd * (k12 * (_kron(k, i) * rr[j] + _kron(k, j) * rr[i]
                                             - _kron(i, j) * rr[k]) + 2.0 * rr[i] * rr[j] * rr[k])
                            S = fs * (
                                2.0 * drdn * (k12 * _kron(i, j) * rr[k]
                                              + nu * (_kron(i, k) * rr[j] + _kron(j, k) * rr[i])
                                              - 4.0 * rr[i] * rr[j] * rr[k])
                                + 2.0 * nu * (nn[i] * rr[j] * rr[k] + nn[j] * rr[i] * rr[k])
                                + k12 * (2.0 * nn[k] * rr[i] * rr[j] + nn[j] * _kron(i, k)
                                         + nn[i] * _kron(j, k))
                                - k14 * nn[k] * _kron(i, j)
                            )
                            acc += D * tt[k] - S * uu[k]
                        sig[i, j] += w * acc
    out_u[0] = ux
    out_u[1] = uy
    out_s[0] = sig[0, 0]
    out_s[1] = sig[1, 1]
    out_s[2] = sig[0, 1]


@njit(parallel=True, cache=True)
def interior(X, conn, nen, tconn, Ub, Tb, pts, sub, u0, gd, s0, p0, Gmod, nu, ell, glx, glw,
             out_u, out_s):
    """Displacements [n, 2] and stresses [n, 3] (xx, yy, xy) at interior points ``pts``.

    ``sub[i]`` selects the near-boundary subtraction for point i with the linear field
    given by ``u0[i]`` [2], ``gd[i]`` [2, 2], ``s0[i]`` [2, 2] about ``p0[i]`` [2].
    """
    n = pts.shape[0]
    for i in prange(n):
        stack = np.zeros((_MAXSTACK, 3))
        _interior_one(X, conn, nen, tconn, Ub, Tb, pts[i, 0], pts[i, 1], sub[i], u0[i], gd[i],
                      s0[i], p0[i], Gmod, nu, ell, glx, glw, out_u[i], out_s[i], stack)


@njit(cache=True)
def _project(X, conn, nen, e, px, py, xi):
    """Local coordinate of the point of element e nearest to P (Newton from ``xi``)."""
    for _ in range(40):
        x, y, J, nx, ny = geometry(X, conn, nen, e, xi)
        tx, ty = -ny * J, nx * J  # dx/dxi
        step = ((px - x) * tx + (py - y) * ty) / (J * J)
        new = min(1.0, max(-1.0, xi + step))
        if abs(new - xi) < 1e-15:
            break
        xi = new
    x, y, _, _, _ = geometry(X, conn, nen, e, xi)
    return xi, np.sqrt((x - px) ** 2 + (y - py) ** 2)


@njit(parallel=True, cache=True)
def nearest(X, conn, nen, pts, out_e, out_xi, out_d):
    """Nearest point of the element mesh to each point: element, local coordinate, distance.

    Every element is sampled at 21 points; each element whose sampled distance is within
    a fifth of its length of the best one is then refined by Newton's method.
    """
    E = conn.shape[0]
    for i in prange(pts.shape[0]):
        px, py = pts[i, 0], pts[i, 1]
        dmin = np.empty(E)
        ximin = np.empty(E)
        lens = np.empty(E)
        best = np.inf
        for e in range(E):
            de = np.inf
            xa, ya, _, _, _ = geometry(X, conn, nen, e, -1.0)
            xb, yb, _, _, _ = geometry(X, conn, nen, e, 1.0)
            lens[e] = np.hypot(xb - xa, yb - ya)
            for k in range(21):
                xi = -1.0 + 0.1 * k
                x, y, _, _, _ = geometry(X, conn, nen, e, xi)
                d = np.sqrt((x - px) ** 2 + (y - py) ** 2)
                if d < de:
                    de = d
                    ximin[e] = xi
            dmin[e] = de
            best = min(best, de)
        bd = np.inf
        for e in range(E):
            if dmin[e] <= best + 0.2 * lens[e]:
                xi, d = _project(X, conn, nen, e, px, py, ximin[e])
                if d < bd:
                    bd = d
                    out_e[i] = e
                    out_xi[i] = xi
        out_d[i] = bd
