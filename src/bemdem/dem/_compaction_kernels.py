"""Numba kernels of the compaction generator (private; plain arrays in and out).

Discs in a periodic box ``[0, Lx) x [0, Ly)`` (minimum image), radii ``g r_i`` scaled by
one growth factor ``g``, repulsive frictionless harmonic contacts of unit stiffness
(force ``g (r_i + r_j) - d`` along the line of centres where positive), unit masses.
Energy minimisation by FIRE (Bitzek, Koskinen, Gaehler, Moseler & Gumbsch, PRL 97 (2006)
170201) with the semi-implicit Euler step and the half-step correction of FIRE 2.0
(Guenole et al., Comput. Mater. Sci. 175 (2020) 109584).  Pairs come from a Verlet list
(pairs within ``g (r_i + r_j) + skin``) built over a periodic cell list and rebuilt when
the largest displacement since the build, plus the growth of the largest radius, could
bring a pair from outside the list into contact.  Everything runs on one thread in a
fixed order, so a run is reproducible bit for bit.
"""

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _periodic_cell(a, n, length):
    """Cell index ``a`` wrapped into ``[0, n)`` and the image shift it takes (``-length``,
    0 or ``length``)."""
    if a < 0:
        return a + n, -length
    if a >= n:
        return a - n, length
    return a, 0.0


@njit(cache=True, inline="always")
def _branch(pos, pi, pj, sx, sy, k):
    """Pair ``k``'s discs and the branch from i to j's nearest image."""
    i = pi[k]
    j = pj[k]
    return i, j, pos[j, 0] + sx[k] - pos[i, 0], pos[j, 1] + sy[k] - pos[i, 1]


@njit(cache=True)
def verlet_pairs(pos, rad, g, Lx, Ly, ncx, ncy, skin):
    """Pairs ``i < j`` at centre distance below ``g (r_i + r_j) + skin`` (minimum image).

    ``pos`` must lie in the box.  Cells of ``Lx / ncx`` by ``Ly / ncy`` (``ncx, ncy >= 3``
    and cells at least ``2 g r_max + skin`` wide, so that the 9 cells about a disc's hold
    all its partners, each once).  Returns ``(pi, pj, sx, sy)``: the pairs in the order of
    i, then of the cells, then of j, and the image shift of j (``x_j + sx`` is the image
    nearest ``x_i``).
    """
    n = pos.shape[0]
    start, items, cx, cy = _cells_of(pos, Lx, Ly, ncx, ncy)
    count = np.zeros(n + 1, np.int64)
    pi = np.empty(0, np.int64)
    pj = np.empty(0, np.int64)
    sx = np.empty(0)
    sy = np.empty(0)
    for sweep in range(2):
        if sweep == 1:
            for i in range(n):
                count[i + 1] += count[i]
            pi = np.empty(count[n], np.int64)
            pj = np.empty(count[n], np.int64)
            sx = np.empty(count[n])
            sy = np.empty(count[n])
        for i in range(n):
            k = count[i]
            xi = pos[i, 0]
            yi = pos[i, 1]
            for dyc in range(-1, 2):
                b, oy = _periodic_cell(cy[i] + dyc, ncy, Ly)
                for dxc in range(-1, 2):
                    a, ox = _periodic_cell(cx[i] + dxc, ncx, Lx)
                    c = b * ncx + a
                    for q in range(start[c], start[c + 1]):
                        j = items[q]
                        if j <= i:
                            continue
                        dx = pos[j, 0] + ox - xi
                        dy = pos[j, 1] + oy - yi
                        cut = g * (rad[i] + rad[j]) + skin
                        if dx * dx + dy * dy < cut * cut:
                            if sweep == 0:
                                count[i + 1] += 1
                            else:
                                pi[k] = i
                                pj[k] = j
                                sx[k] = ox
                                sy[k] = oy
                                k += 1
    return pi, pj, sx, sy


@njit(cache=True)
def forces(pos, rad, g, pi, pj, sx, sy, F):
    """Contact forces into ``F`` [n, 2] (pairs and image shifts of :func:`verlet_pairs`);
    returns ``(energy, virial, contacts, max_overlap)`` with ``virial = sum_c f_c d_c``
    (the pressure is ``virial / (2 Lx Ly)``)."""
    F[:, :] = 0.0
    energy = 0.0
    virial = 0.0
    ncont = 0
    maxov = 0.0
    for k in range(pi.shape[0]):
        i, j, dx, dy = _branch(pos, pi, pj, sx, sy, k)
        s = g * (rad[i] + rad[j])
        d2 = dx * dx + dy * dy
        if d2 >= s * s:
            continue
        d = np.sqrt(d2)
        ov = s - d
        if d > 0.0:
            ux = dx / d
            uy = dy / d
        else:
            ux = 1.0
            uy = 0.0
        F[i, 0] -= ov * ux
        F[i, 1] -= ov * uy
        F[j, 0] += ov * ux
        F[j, 1] += ov * uy
        energy += 0.5 * ov * ov
        virial += ov * d
        ncont += 1
        if ov > maxov:
            maxov = ov
    return energy, virial, ncont, maxov


@njit(cache=True)
def wrap(pos, Lx, Ly):
    """Bring the centres back into the box, in place."""
    for q in range(pos.shape[0]):
        x = pos[q, 0] - Lx * np.floor(pos[q, 0] / Lx)
        y = pos[q, 1] - Ly * np.floor(pos[q, 1] / Ly)
        pos[q, 0] = x if 0.0 <= x < Lx else 0.0
        pos[q, 1] = y if 0.0 <= y < Ly else 0.0


@njit(cache=True)
def _between(g_lo, p_lo, g_hi, p_hi, p_target, same):
    """The next ``g`` in the bracket: regula falsi (the pressure is nearly linear in g
    above jamming) within the bracket's inner 80%, or its middle when the same end moved
    twice running (Illinois' remedy of a one-sided convergence, by bisection)."""
    t = 0.5 if same else (p_target - p_lo) / (p_hi - p_lo)
    return g_lo + min(max(t, 0.1), 0.9) * (g_hi - g_lo)


@njit(cache=True)
def compact(pos, rad, Lx, Ly, g, ncx, ncy, skin, p_target, ftol, dg, max_steps, trace):
    """Grow the radii by one factor ``g`` to the pressure ``p_target`` by FIRE minimisations.

    From ``g``: minimise; while the pressure ``P = virial / (2 Lx Ly)`` of the minimum is
    below ``p_target / 2``, grow ``g`` by the factor ``1 + dg`` (once an overshoot is
    known, between the last ``g`` below and the last above, :func:`_between`) and minimise
    again; above ``2 p_target``, back between them.  A minimisation ends when the largest
    force on a disc is below ``ftol``, or as soon as the pressure is below ``p_target /
    4`` (it falls as the overlaps relax, so that the minimum would be below the band),
    or after ``max_steps`` FIRE steps in all.  ``pos`` is updated in place (and
    left in the box); ``trace [m, 3]`` receives ``(g, P, steps)`` of the first ``m``
    minimisations.

    Returns ``(g, pressure, minimisations, steps, status, builds)``; status 0 reached, 1
    the step budget ran out, 2 the bisection closed without reaching the band.
    """
    n = pos.shape[0]
    vel = np.zeros((n, 2))
    F = np.zeros((n, 2))
    disp = np.zeros((n, 2))  # displacement of each disc since the last list build
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, rad[i])
    wrap(pos, Lx, Ly)
    pi, pj, sx, sy = verlet_pairs(pos, rad, g, Lx, Ly, ncx, ncy, skin)
    g_build = g
    dmax = 0.0
    builds = 1
    steps = 0
    mins = 0
    g_lo = 0.0
    g_hi = -1.0
    p_lo = 0.0
    p_hi = 0.0
    last = 0  # which end of the bracket moved last: -1 the lower, 1 the upper
    status = 1
    P = 0.0
    # FIRE parameters (Bitzek et al. 2006, Table I; FIRE 2.0's delay and dt_min)
    dt_max = 0.5
    dt_min = 0.002
    n_delay = 5
    f_inc = 1.1
    f_dec = 0.5
    a_start = 0.1
    f_a = 0.99
    while steps < max_steps:
        # ---- minimise at g
        s0 = steps
        dt = 0.1
        alpha = a_start
        npos = 0
        vel[:, :] = 0.0
        virial = 0.0
        while steps < max_steps:
            # list still valid? twice the largest displacement since the build (a pair)
            # plus the growth of the contact distance must stay within the skin
            if 2.0 * np.sqrt(dmax) + 2.0 * rmax * (g - g_build) > skin:
                wrap(pos, Lx, Ly)
                pi, pj, sx, sy = verlet_pairs(pos, rad, g, Lx, Ly, ncx, ncy, skin)
                g_build = g
                builds += 1
                disp[:, :] = 0.0
                dmax = 0.0
            energy, virial, ncont, maxov = forces(pos, rad, g, pi, pj, sx, sy, F)
            fmax = 0.0
            fv = 0.0
            ff = 0.0
            for q in range(n):
                f2 = F[q, 0] * F[q, 0] + F[q, 1] * F[q, 1]
                if f2 > fmax:
                    fmax = f2
                ff += f2
                fv += F[q, 0] * vel[q, 0] + F[q, 1] * vel[q, 1]
            if np.sqrt(fmax) < ftol:
                break
            # the pressure falls as the overlaps relax: one already a quarter of the target
            # ends below the band, and the minimum is not needed
            if virial < 0.5 * p_target * Lx * Ly:
                break
            steps += 1
            if fv > 0.0:
                npos += 1
                if npos > n_delay:
                    dt = min(dt * f_inc, dt_max)
                    alpha *= f_a
            else:
                npos = 0
                dt = max(dt * f_dec, dt_min)
                alpha = a_start
                for q in range(n):
                    pos[q, 0] -= 0.5 * dt * vel[q, 0]
                    pos[q, 1] -= 0.5 * dt * vel[q, 1]
                    disp[q, 0] -= 0.5 * dt * vel[q, 0]
                    disp[q, 1] -= 0.5 * dt * vel[q, 1]
                    vel[q, 0] = 0.0
                    vel[q, 1] = 0.0
            # semi-implicit Euler with FIRE's mixing of v towards F
            vv = 0.0
            for q in range(n):
                vel[q, 0] += dt * F[q, 0]
                vel[q, 1] += dt * F[q, 1]
                vv += vel[q, 0] * vel[q, 0] + vel[q, 1] * vel[q, 1]
            mix = alpha * np.sqrt(vv / ff) if ff > 0.0 else 0.0
            dmax = 0.0
            for q in range(n):
                vx = (1.0 - alpha) * vel[q, 0] + mix * F[q, 0]
                vy = (1.0 - alpha) * vel[q, 1] + mix * F[q, 1]
                vel[q, 0] = vx
                vel[q, 1] = vy
                pos[q, 0] += dt * vx
                pos[q, 1] += dt * vy
                ex = disp[q, 0] + dt * vx
                ey = disp[q, 1] + dt * vy
                disp[q, 0] = ex
                disp[q, 1] = ey
                d2 = ex * ex + ey * ey
                if d2 > dmax:
                    dmax = d2
        if steps >= max_steps:
            status = 1
            break
        P = virial / (2.0 * Lx * Ly)
        if mins < trace.shape[0]:
            trace[mins, 0] = g
            trace[mins, 1] = P
            trace[mins, 2] = steps - s0
        mins += 1
        if P < 0.5 * p_target:
            g_lo = g
            p_lo = P
            if g_hi > 0.0:
                g = _between(g_lo, p_lo, g_hi, p_hi, p_target, last == -1)
            else:
                g = g * (1.0 + dg)
            last = -1
        elif P > 2.0 * p_target:
            g_hi = g
            p_hi = P
            g = _between(g_lo, p_lo, g_hi, p_hi, p_target, last == 1)
            last = 1
        else:
            status = 0
            break
        if g_hi > 0.0 and g_hi - g_lo < 1e-12 * g_hi:
            status = 2
            break
    wrap(pos, Lx, Ly)
    return g, P, mins, steps, status, builds


@njit(cache=True)
def min_ratio(pos, rad, pi, pj, sx, sy):
    """``min_c d_c / (r_i + r_j)`` over the pairs; 1e300 without pairs."""
    m = 1e300
    for k in range(pi.shape[0]):
        i, j, dx, dy = _branch(pos, pi, pj, sx, sy, k)
        q = np.sqrt(dx * dx + dy * dy) / (rad[i] + rad[j])
        if q < m:
            m = q
    return m


@njit(cache=True)
def _cells_of(pos, Lx, Ly, ncx, ncy):
    """Counting sort of the discs into ``ncx x ncy`` cells: ``(start, items, cx, cy)``."""
    n = pos.shape[0]
    hx = Lx / ncx
    hy = Ly / ncy
    cx = np.empty(n, np.int64)
    cy = np.empty(n, np.int64)
    start = np.zeros(ncx * ncy + 1, np.int64)
    for i in range(n):
        a = min(max(int(pos[i, 0] / hx), 0), ncx - 1)
        b = min(max(int(pos[i, 1] / hy), 0), ncy - 1)
        cx[i] = a
        cy[i] = b
        start[b * ncx + a + 1] += 1
    for c in range(ncx * ncy):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    items = np.empty(n, np.int64)
    for i in range(n):
        c = cy[i] * ncx + cx[i]
        items[fill[c]] = i
        fill[c] += 1
    return start, items, cx, cy


@njit(cache=True)
def seat_rattlers(pos, rad, Lx, Ly, gap, reach):
    """Move each disc with fewer than two partners (gap below ``gap``) to touch two.

    For such a disc i (in index order) every position touching two of the discs within
    ``reach`` of contact is tried (the two apexes of the triangle with sides
    ``|x_j - x_k|``, ``r_i + r_j``, ``r_i + r_k``); of those within ``reach`` of ``x_i``
    that overlap no disc (by more than ``gap * 1e-6``), the nearest is taken: the disc moves
    inside its cage and keeps its radius.  A disc without such a position stays.
    Periodic box, minimum image; ``pos`` is updated in place (and kept in the box).

    Returns ``(partners [n], moved)``: the partners of every disc afterwards.
    """
    n = pos.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, rad[i])
    # partners of each disc
    c0 = 2.0 * rmax + gap
    ncx = int(Lx // c0)
    ncy = int(Ly // c0)
    pi, pj, sx, sy = verlet_pairs(pos, rad, 1.0, Lx, Ly, ncx, ncy, gap)
    deg = np.zeros(n, np.int64)
    for k in range(pi.shape[0]):
        deg[pi[k]] += 1
        deg[pj[k]] += 1
    # wide cells for the candidates
    cut = 2.0 * rmax + reach
    wx = max(int(Lx // cut), 1)
    wy = max(int(Ly // cut), 1)
    if wx < 3:
        wx = 1
    if wy < 3:
        wy = 1
    start, items, cx, cy = _cells_of(pos, Lx, Ly, wx, wy)
    cand = np.empty(n, np.int64)
    cdx = np.empty(n)
    cdy = np.empty(n)
    moved = 0
    for i in range(n):
        if deg[i] >= 2:
            continue
        m = 0
        for oy in range(-1, 2) if wy >= 3 else range(1):
            for ox in range(-1, 2) if wx >= 3 else range(1):
                a = (cx[i] + ox) % wx
                b = (cy[i] + oy) % wy
                c = b * wx + a
                for q in range(start[c], start[c + 1]):
                    j = items[q]
                    if j == i:
                        continue
                    dx = pos[j, 0] - pos[i, 0]
                    dy = pos[j, 1] - pos[i, 1]
                    dx -= Lx * np.floor(dx / Lx + 0.5)
                    dy -= Ly * np.floor(dy / Ly + 0.5)
                    lim = rad[i] + rad[j] + reach
                    if dx * dx + dy * dy < lim * lim:
                        cand[m] = j
                        cdx[m] = dx
                        cdy[m] = dy
                        m += 1
        best = 1e300
        bx = 0.0
        by = 0.0
        for p in range(m):
            j = cand[p]
            for p2 in range(p + 1, m):
                k = cand[p2]
                ex = cdx[p2] - cdx[p]
                ey = cdy[p2] - cdy[p]
                d2 = ex * ex + ey * ey
                d = np.sqrt(d2)
                a1 = rad[i] + rad[j]
                a2 = rad[i] + rad[k]
                if d <= 0.0 or d > a1 + a2 or d < abs(a1 - a2):
                    continue
                t = (a1 * a1 - a2 * a2 + d2) / (2.0 * d)
                h2 = a1 * a1 - t * t
                if h2 < 0.0:
                    continue
                h = np.sqrt(h2)
                ux = ex / d
                uy = ey / d
                for sgn in (-1.0, 1.0):
                    px = cdx[p] + t * ux - sgn * h * uy
                    py = cdy[p] + t * uy + sgn * h * ux
                    dist2 = px * px + py * py
                    if dist2 >= best or dist2 > reach * reach:
                        continue
                    ok = True
                    for p3 in range(m):
                        if p3 == p or p3 == p2:
                            continue
                        q3 = cand[p3]
                        fx = cdx[p3] - px
                        fy = cdy[p3] - py
                        lim = rad[i] + rad[q3] - 1e-6 * gap
                        if fx * fx + fy * fy < lim * lim:
                            ok = False
                            break
                    if ok:
                        best = dist2
                        bx = px
                        by = py
        if best < 1e300:
            x = pos[i, 0] + bx
            y = pos[i, 1] + by
            pos[i, 0] = x - Lx * np.floor(x / Lx)
            pos[i, 1] = y - Ly * np.floor(y / Ly)
            if not 0.0 <= pos[i, 0] < Lx:
                pos[i, 0] = 0.0
            if not 0.0 <= pos[i, 1] < Ly:
                pos[i, 1] = 0.0
            moved += 1
    pi, pj, sx, sy = verlet_pairs(pos, rad, 1.0, Lx, Ly, ncx, ncy, gap)
    deg[:] = 0
    for k in range(pi.shape[0]):
        deg[pi[k]] += 1
        deg[pj[k]] += 1
    return deg, moved
