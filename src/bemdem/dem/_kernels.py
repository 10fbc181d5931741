"""Numba kernels of the bonded-disc DEM (private; plain arrays in and out).

Contact kinematics of discs i, j (radii r_i, r_j) at distance d along the unit normal
``n = (x_j - x_i) / d`` with tangent ``t = (-n_y, n_x)``, the contact point dividing the
centre line in the ratio of the radii (levers ``l_i = d r_i / (r_i + r_j)``,
``l_j = d - l_i``):

    v_n = (v_j - v_i) . n
    v_t = (v_j - v_i) . t - (omega_i l_i + omega_j l_j)

Forces are stored as scalars in the (n, t) frame of the contact, ``f_n`` tension
positive and ``f_t`` the tangential spring force; the force on i is ``f_n n + f_t t``
and on j its opposite; the moments are ``M_i = l_i f_t``, ``M_j = l_j f_t`` (Onate &
Rojek 2004, section 3; paper section 3).  With the levers summing to d, a rigid rotation
of the pair makes no tangential motion and the contact conserves angular momentum
exactly, also for bonds across a gap.

Bonded (intact) contact, elastic and perfectly brittle::

    f_n = k_n (d - d_0),   f_t <- f_t + k_t v_t dt,   broken if f_n > R_n (tension)
    or |f_t| > R_t + tan(phi_b) max(-f_n, 0) (shear)

with per-bond strengths ``R_n``, ``R_t`` and ``tan(phi_b)`` (0 for Onate & Rojek's
contact bond; the ``mohr_coulomb`` law's friction angle otherwise).

Unbonded (never bonded, or broken): compression-only normal spring and Coulomb friction
with an incremental tangential spring (``c_0``: the overlap a broken bond keeps from an
installed compressive pre-strain, 0 otherwise)::

    f_n = -k_n max(r_i + r_j + c_0 - d, 0),   f_t <- clip(f_t + k_t v_t dt, -mu |f_n|, mu |f_n|)

Time integration is the central-difference scheme of paper eqs. 7-12 (half-step
velocities) with optional Cundall local damping ``F <- F - alpha |F| sign(v)`` applied per
degree of freedom (Cundall 1987; Potyondy & Cundall 2004, eq. 4).
"""

import numpy as np
from numba import njit, prange

INTACT = 0
BROKEN_TENSION = 1
BROKEN_SHEAR = 2


@njit(cache=True, inline="always")
def _frame(x0, u, i, j):
    dx = (x0[j, 0] + u[j, 0]) - (x0[i, 0] + u[i, 0])
    dy = (x0[j, 1] + u[j, 1]) - (x0[i, 1] + u[i, 1])
    d = np.sqrt(dx * dx + dy * dy)
    return d, dx / d, dy / d


@njit(cache=True, inline="always")
def _kinematics(x0, u, v, om, r, i, j):
    """Distance, unit normal, normal and tangential relative velocity and the levers."""
    d, nx, ny = _frame(x0, u, i, j)
    dvx = v[j, 0] - v[i, 0]
    dvy = v[j, 1] - v[i, 1]
    li = d * r[i] / (r[i] + r[j])
    lj = d - li
    vn = dvx * nx + dvy * ny
    vt = -dvx * ny + dvy * nx - (om[i] * li + om[j] * lj)
    return d, nx, ny, vn, vt, li, lj


@njit(cache=True, inline="always")
def _frictional(fn_el, ft, kt, vt, dt, mu):
    """Coulomb-limited incremental tangential spring for a compressive normal force."""
    ft = ft + kt * vt * dt
    lim = mu * abs(fn_el)
    if ft > lim:
        ft = lim
    elif ft < -lim:
        ft = -lim
    return ft


@njit(cache=True, inline="always")
def _dashpot_unbonded(fn, f_t, vn, vt, meff, kn, kt, damp_n, damp_t, mu):
    """Add the contact dashpots of an unbonded contact, keeping it compression-only and
    within the Coulomb limit."""
    fn = min(fn + 2.0 * damp_n * np.sqrt(meff * kn) * vn, 0.0)
    f_t = f_t + 2.0 * damp_t * np.sqrt(meff * kt) * vt
    lim = mu * abs(fn)
    return fn, min(max(f_t, -lim), lim)


@njit(parallel=True, cache=True)
def bond_forces(x0, u, v, om, r, m, bi, bj, kn, kt, d0, c0, ft, state, rn, rt, tanphi, mu,
                damp_n, damp_t, t_now, dt, out_f, out_mi, out_mj, t_break, x_break):
    """Forces of every bond (intact or broken) on its first particle ``[b, 2]`` and moments.

    ``rn``, ``rt`` [b] are the tensile strength and the shear strength at zero normal
    force (forces; ``inf`` never breaks), ``tanphi`` [b] the growth of the shear
    strength with compression,
    ``damp_n``, ``damp_t`` viscous contact damping ratios (0 for none):
    ``c = 2 xi sqrt(m_i m_j / (m_i + m_j) k)``.  Breaks are recorded in ``state``,
    ``t_break`` and ``x_break`` (the contact point).
    """
    nb = bi.shape[0]
    for b in prange(nb):
        i = bi[b]
        j = bj[b]
        d, nx, ny, vn, vt, li, lj = _kinematics(x0, u, v, om, r, i, j)
        tx, ty = -ny, nx
        f_t = ft[b]
        if state[b] == INTACT:
            fn = kn[b] * (d - d0[b])
            f_t = f_t + kt[b] * vt * dt
            if fn > rn[b]:
                state[b] = BROKEN_TENSION
            elif abs(f_t) > rt[b] + tanphi[b] * max(-fn, 0.0):
                state[b] = BROKEN_SHEAR
            if state[b] != INTACT:
                t_break[b] = t_now
                x_break[b, 0] = x0[i, 0] + u[i, 0] + r[i] * nx
                x_break[b, 1] = x0[i, 1] + u[i, 1] + r[i] * ny
                f_t = ft[b]
        if state[b] != INTACT:
            ov = r[i] + r[j] + c0[b] - d
            if ov > 0.0:
                fn = -kn[b] * ov
                f_t = _frictional(fn, f_t, kt[b], vt, dt, mu)
            else:
                fn = 0.0
                f_t = 0.0
        ft[b] = f_t
        if damp_n > 0.0 or damp_t > 0.0:
            meff = m[i] * m[j] / (m[i] + m[j])
            if state[b] == INTACT:
                fn += 2.0 * damp_n * np.sqrt(meff * kn[b]) * vn
                f_t += 2.0 * damp_t * np.sqrt(meff * kt[b]) * vt
            elif r[i] + r[j] + c0[b] - d > 0.0:
                fn, f_t = _dashpot_unbonded(fn, f_t, vn, vt, meff, kn[b], kt[b], damp_n,
                                            damp_t, mu)
        out_f[b, 0] = fn * nx + f_t * tx
        out_f[b, 1] = fn * ny + f_t * ty
        out_mi[b] = li * f_t
        out_mj[b] = lj * f_t


@njit(cache=True, inline="always")
def _element_offset(e, ne, half):
    """Centre of element ``e`` of ``ne`` along a face of half-width ``half``."""
    return -half + (2.0 * e + 1.0) * half / ne


@njit(parallel=True, cache=True)
def flat_joint_forces(x0, u, v, om, r, m, bi, bj, kn, kt, d0, state, rn, rt, tanphi, mu,
                      damp_n, damp_t, t_now, dt, width, es, eft, rot, out_f, out_mi, out_mj,
                      t_break, x_break):
    """Forces and moments of flat-jointed bonds (Potyondy 2012, in 2D).

    Each bond is a face of half-width ``h = width min(r_i, r_j)`` across the contact
    point, cut into ``N`` elements (``es``, ``eft`` [b, N]) at offsets
    ``s_e = -h + (2 e + 1) h / N`` along ``t``.  With the relative rotation
    ``phi = theta_j - theta_i`` since bonding (``rot`` [b], advanced here by
    ``(omega_j - omega_i) dt``), element e opens by ``g_e = (d - d_0) - s_e phi`` and
    carries, with ``k_e = k_n / N``::

        intact:  f_e = k_e g_e,            t_e <- t_e + (k_t / N) v_t dt
        broken:  f_e = k_e min(g_e, 0),    t_e <- clip(t_e + (k_t / N) v_t dt, +-mu |f_e|)

    An intact element breaks in tension when ``f_e > R_n / N``, in shear when
    ``|t_e| > R_t / N + tan(phi_b) max(-f_e, 0)``.  A broken element keeps its face: it
    resists closing (and the rotation that closes it) but not opening, so a fully broken
    joint under compression still carries a moment up to ``|F| h`` (the interlocking of
    flat faces).  The bond carries ``F = sum f_e`` along ``n``, ``T = sum t_e`` along ``t``
    and the moment ``M = sum f_e s_e``: on i ``(F n + T t, l_i T - M)``, on j
    ``(-F n - T t, l_j T + M)``, the work-conjugates of ``E = sum k_e g_e^2 / 2``.  The
    bond's ``state``, ``t_break`` and ``x_break`` record its first element's break.
    """
    nb = bi.shape[0]
    ne = es.shape[1]
    for b in prange(nb):
        i = bi[b]
        j = bj[b]
        d, nx, ny, vn, vt, li, lj = _kinematics(x0, u, v, om, r, i, j)
        tx, ty = -ny, nx
        rot[b] += (om[j] - om[i]) * dt
        phi = rot[b]
        half = width * min(r[i], r[j])
        delta = d - d0[b]
        k_e = kn[b] / ne
        kt_e = kt[b] / ne
        rn_e = rn[b] / ne
        rt_e = rt[b] / ne
        fn = 0.0
        f_t = 0.0
        mom = 0.0
        n_intact = 0
        for e in range(ne):
            s = _element_offset(e, ne, half)
            g = delta - s * phi
            t_old = eft[b, e]
            if es[b, e] == INTACT:
                f = k_e * g
                t_e = t_old + kt_e * vt * dt
                if f > rn_e:
                    es[b, e] = BROKEN_TENSION
                elif abs(t_e) > rt_e + tanphi[b] * max(-f, 0.0):
                    es[b, e] = BROKEN_SHEAR
                if es[b, e] != INTACT:
                    if state[b] == INTACT:
                        state[b] = es[b, e]
                        t_break[b] = t_now
                        x_break[b, 0] = x0[i, 0] + u[i, 0] + r[i] * nx + s * tx
                        x_break[b, 1] = x0[i, 1] + u[i, 1] + r[i] * ny + s * ty
                else:
                    n_intact += 1
            if es[b, e] != INTACT:
                f = min(k_e * g, 0.0)
                t_e = _frictional(f, t_old, kt_e, vt, dt, mu) if f < 0.0 else 0.0
            eft[b, e] = t_e
            fn += f
            f_t += t_e
            mom += f * s
        if damp_n > 0.0 or damp_t > 0.0:
            meff = m[i] * m[j] / (m[i] + m[j])
            if n_intact > 0:
                fn += 2.0 * damp_n * np.sqrt(meff * kn[b]) * vn
                f_t += 2.0 * damp_t * np.sqrt(meff * kt[b]) * vt
            elif fn < 0.0:
                fn, f_t = _dashpot_unbonded(fn, f_t, vn, vt, meff, kn[b], kt[b], damp_n,
                                            damp_t, mu)
        out_f[b, 0] = fn * nx + f_t * tx
        out_f[b, 1] = fn * ny + f_t * ty
        out_mi[b] = li * f_t - mom
        out_mj[b] = lj * f_t + mom


@njit(cache=True)
def flat_joint_energy(x0, u, v, om, r, bi, bj, kn, kt, d0, mu, dt, width, es, eft, rot):
    """Elastic energy of flat-jointed bonds, ``sum_e f_e^2 / (2 k_e) + t_e^2 / (2 k_t,e)``,
    at the current configuration (the stored element shear forces and ``rot`` advanced by
    one step of the half-step velocities, as :func:`strain_energy` does)."""
    e_tot = 0.0
    ne = es.shape[1]
    for b in range(bi.shape[0]):
        i = bi[b]
        j = bj[b]
        d, _, _, _, vt, _, _ = _kinematics(x0, u, v, om, r, i, j)
        phi = rot[b] + (om[j] - om[i]) * dt
        half = width * min(r[i], r[j])
        k_e = kn[b] / ne
        kt_e = kt[b] / ne
        for e in range(ne):
            g = d - d0[b] - _element_offset(e, ne, half) * phi
            if es[b, e] == INTACT:
                f = k_e * g
                t_e = eft[b, e] + kt_e * vt * dt
            else:
                f = min(k_e * g, 0.0)
                t_e = _frictional(f, eft[b, e], kt_e, vt, dt, mu) if f < 0.0 else 0.0
            if k_e > 0.0:
                e_tot += 0.5 * f * f / k_e
            if kt_e > 0.0:
                e_tot += 0.5 * t_e * t_e / kt_e
    return e_tot


@njit(parallel=True, cache=True)
def pair_forces(x0, u, v, om, r, m, ci, cj, kn, kt, ft, mu, damp_n, damp_t, dt,
                out_f, out_mi, out_mj):
    """Forces of unbonded neighbour pairs (compression only, Coulomb friction)."""
    nc = ci.shape[0]
    for c in prange(nc):
        i = ci[c]
        j = cj[c]
        d, nx, ny, vn, vt, li, lj = _kinematics(x0, u, v, om, r, i, j)
        ov = r[i] + r[j] - d
        if ov <= 0.0:
            ft[c] = 0.0
            out_f[c, 0] = 0.0
            out_f[c, 1] = 0.0
            out_mi[c] = 0.0
            out_mj[c] = 0.0
            continue
        tx, ty = -ny, nx
        fn = -kn * ov
        f_t = _frictional(fn, ft[c], kt, vt, dt, mu)
        ft[c] = f_t
        if damp_n > 0.0 or damp_t > 0.0:
            meff = m[i] * m[j] / (m[i] + m[j])
            fn, f_t = _dashpot_unbonded(fn, f_t, vn, vt, meff, kn, kt, damp_n, damp_t, mu)
        out_f[c, 0] = fn * nx + f_t * tx
        out_f[c, 1] = fn * ny + f_t * ty
        out_mi[c] = li * f_t
        out_mj[c] = lj * f_t


@njit(cache=True, inline="always")
def _gather(i, ptr, ids, sgn, f, mi, mj):
    """Force and moment on particle i from the pairs of its CSR incidence."""
    fx = 0.0
    fy = 0.0
    mz = 0.0
    for k in range(ptr[i], ptr[i + 1]):
        c = ids[k]
        if sgn[k] > 0:
            fx += f[c, 0]
            fy += f[c, 1]
            mz += mi[c]
        else:
            fx -= f[c, 0]
            fy -= f[c, 1]
            mz += mj[c]
    return fx, fy, mz


@njit(parallel=True, cache=True)
def integrate(x0, u, v, th, om, r, m, inertia, fix, vpres, f_ext, m_ext, scale, f_add,
              m_add, bptr, bid, bsgn, bf, bmi, bmj, cptr, cid, csgn, cf, cmi, cmj,
              walls, wall_ft, kn_w, kt_w, mu_w, alpha, dt, x_build,
              out_fres, out_mres, out_work, out_drift):
    """Sum the forces on every particle and advance it one step (paper eqs. 7-12).

    Parameters
    ----------
    fix : [n, 3] int8, 1 where x, y or the rotation is prescribed (velocity ``vpres``
        [n, 3]: vx, vy, omega)
    f_ext, m_ext : external force [n, 2] and moment [n], multiplied by ``scale``
    f_add, m_add : [n, 2] further forces and [n] moments, not scaled (constraint forces of
        an overlap)
    bptr, bid, bsgn : CSR incidence of particles in bonds (sign +1 for the bond's first
        particle, -1 for its second); ``bf`` [b, 2], ``bmi``, ``bmj`` bond forces on the
        first particle and moments; likewise ``c*`` for unbonded pairs
    walls : [w, 5] rows (px, py, nx, ny, vt) of straight walls through p with unit normal
        n into the domain; ``wall_ft`` [n, w] their tangential spring forces
    alpha : Cundall local damping coefficient
    x_build : [n, 2] displacement at the last neighbour-list build
    out_fres : [n, 2] the unbalanced force (zero on prescribed degrees of freedom)
    out_mres : [n] the unbalanced moment (likewise)
    out_work : [n] accumulated work of the external forces
    out_drift : [n] distance moved since the last neighbour-list build
    """
    n = x0.shape[0]
    nw = walls.shape[0]
    for i in prange(n):
        fx = scale * f_ext[i, 0] + f_add[i, 0]
        fy = scale * f_ext[i, 1] + f_add[i, 1]
        mz = scale * m_ext[i] + m_add[i]
        gx, gy, gm = _gather(i, bptr, bid, bsgn, bf, bmi, bmj)
        hx, hy, hm = _gather(i, cptr, cid, csgn, cf, cmi, cmj)
        fx += gx + hx
        fy += gy + hy
        mz += gm + hm
        px = x0[i, 0] + u[i, 0]
        py = x0[i, 1] + u[i, 1]
        for w in range(nw):
            wnx, wny = walls[w, 2], walls[w, 3]
            ov = r[i] - ((px - walls[w, 0]) * wnx + (py - walls[w, 1]) * wny)
            if ov > 0.0:
                fn = kn_w * ov
                wtx, wty = -wny, wnx
                # slip of the contact point, at -r n from the centre
                vt = (v[i, 0] * wtx + v[i, 1] * wty) - om[i] * r[i] - walls[w, 4]
                f_t = _frictional(fn, wall_ft[i, w], kt_w, -vt, dt, mu_w)
                wall_ft[i, w] = f_t
                fx += fn * wnx + f_t * wtx
                fy += fn * wny + f_t * wty
                mz -= r[i] * f_t
            else:
                wall_ft[i, w] = 0.0
        out_fres[i, 0] = fx if fix[i, 0] == 0 else 0.0
        out_fres[i, 1] = fy if fix[i, 1] == 0 else 0.0
        out_mres[i] = mz if fix[i, 2] == 0 else 0.0
        if alpha > 0.0:
            fx -= alpha * abs(fx) * np.sign(v[i, 0])
            fy -= alpha * abs(fy) * np.sign(v[i, 1])
            mz -= alpha * abs(mz) * np.sign(om[i])
        if fix[i, 0] == 0:
            v[i, 0] += fx / m[i] * dt
        else:
            v[i, 0] = vpres[i, 0]
        if fix[i, 1] == 0:
            v[i, 1] += fy / m[i] * dt
        else:
            v[i, 1] = vpres[i, 1]
        if fix[i, 2] == 0:
            om[i] += mz / inertia[i] * dt
        else:
            om[i] = vpres[i, 2]
        dux = v[i, 0] * dt
        duy = v[i, 1] * dt
        out_work[i] += scale * (f_ext[i, 0] * dux + f_ext[i, 1] * duy + m_ext[i] * om[i] * dt)
        u[i, 0] += dux
        u[i, 1] += duy
        th[i] += om[i] * dt
        ddx = u[i, 0] - x_build[i, 0]
        ddy = u[i, 1] - x_build[i, 1]
        out_drift[i] = np.sqrt(ddx * ddx + ddy * ddy)


# ---------------------------------------------------------------- neighbour search
@njit(cache=True)
def _cells(pos, cell):
    """Counting sort of the particles into square cells of side >= ``cell``.

    The grid covers the bulk of the particles, the box between their 1st and 99th
    percentiles of each coordinate (all of them when there are fewer than 200), and its side
    grows when the bulk spreads out, so that there are never more than ``4 n + 16`` cells.
    Particles outside the box (discs that fly off) go to its border cells: the index is
    clamped, which keeps any two particles closer than ``cell`` in the same or adjacent
    cells.  Without the box, one disc far away made the cells so large that the whole
    assembly fell into one and each neighbour rebuild cost ``n^2`` (1.2 s for 20 000 discs
    with one 10 km away, at every step while it flew).
    """
    n = pos.shape[0]
    if n < 200:
        lo_x = pos[:, 0].min()
        lo_y = pos[:, 1].min()
        hi_x = pos[:, 0].max()
        hi_y = pos[:, 1].max()
    else:
        qx = np.quantile(pos[:, 0], np.array([0.01, 0.99]))
        qy = np.quantile(pos[:, 1], np.array([0.01, 0.99]))
        lo_x, hi_x, lo_y, hi_y = qx[0], qx[1], qy[0], qy[1]
    ext_x = hi_x - lo_x
    ext_y = hi_y - lo_y
    cells = 4.0 * n + 16.0
    cell = max(cell, np.sqrt(ext_x * ext_y / cells), max(ext_x, ext_y) / cells)
    cell *= 1.0 + 1e-12
    nx = int(ext_x / cell) + 1
    ny = int(ext_y / cell) + 1
    cid = np.empty(n, dtype=np.int64)
    for i in range(n):
        fx = min(max((pos[i, 0] - lo_x) / cell, 0.0), nx - 1.0)
        fy = min(max((pos[i, 1] - lo_y) / cell, 0.0), ny - 1.0)
        cid[i] = int(fy) * nx + int(fx)
    count = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(n):
        count[cid[i] + 1] += 1
    for k in range(nx * ny):
        count[k + 1] += count[k]
    order = np.empty(n, dtype=np.int64)
    fill = count[:-1].copy()
    for i in range(n):
        order[fill[cid[i]]] = i
        fill[cid[i]] += 1
    return lo_x, lo_y, nx, ny, cid, count, order


@njit(cache=True, inline="always")
def _scan_pairs(i, pos, r, skin, cid, nx, ny, start, order, bptr, bpartner, fill, slot0,
                ci, cj, ft, old_ptr, old_j, old_ft):
    """Count (``fill`` False) or write (``fill`` True, from ``slot0``) the pairs of i."""
    c = cid[i]
    cx = c % nx
    cy = c // nx
    cnt = 0
    for oy in range(-1, 2):
        yy = cy + oy
        if yy < 0 or yy >= ny:
            continue
        for ox in range(-1, 2):
            xx = cx + ox
            if xx < 0 or xx >= nx:
                continue
            cc = yy * nx + xx
            for k in range(start[cc], start[cc + 1]):
                j = order[k]
                if j <= i:
                    continue
                dx = pos[j, 0] - pos[i, 0]
                dy = pos[j, 1] - pos[i, 1]
                lim = r[i] + r[j] + skin
                if dx * dx + dy * dy >= lim * lim:
                    continue
                bonded = False
                for q in range(bptr[i], bptr[i + 1]):
                    if bpartner[q] == j:
                        bonded = True
                        break
                if bonded:
                    continue
                if fill:
                    slot = slot0 + cnt
                    ci[slot] = i
                    cj[slot] = j
                    ft[slot] = 0.0
                    for q in range(old_ptr[i], old_ptr[i + 1]):
                        if old_j[q] == j:
                            ft[slot] = old_ft[q]
                            break
                cnt += 1
    return cnt


@njit(parallel=True, cache=True)
def neighbour_pairs(pos, r, skin, bptr, bpartner, old_ptr, old_j, old_ft):
    """Unbonded pairs ``i < j`` with gap ``d - r_i - r_j < skin`` by a cell list.

    Bonded partners (``bpartner`` in CSR ``bptr``) are left out; the tangential spring
    force of a pair present in the previous list (CSR ``old_ptr`` by first particle,
    second particles ``old_j``, forces ``old_ft``) is carried over.

    Returns
    -------
    ci, cj [c] int64 (grouped by ci, ascending), ft [c], ptr [n + 1] (CSR by ci)
    """
    n = pos.shape[0]
    cell = 2.0 * r.max() + skin
    lo_x, lo_y, nx, ny, cid, start, order = _cells(pos, cell)
    deg = np.zeros(n + 1, dtype=np.int64)
    e_i = np.zeros(0, dtype=np.int64)
    e_f = np.zeros(0)
    for i in prange(n):
        deg[i + 1] = _scan_pairs(i, pos, r, skin, cid, nx, ny, start, order, bptr, bpartner,
                                 False, 0, e_i, e_i, e_f, old_ptr, old_j, old_ft)
    for k in range(n):
        deg[k + 1] += deg[k]
    total = deg[n]
    ci = np.empty(total, dtype=np.int64)
    cj = np.empty(total, dtype=np.int64)
    ft = np.zeros(total)
    for i in prange(n):
        _scan_pairs(i, pos, r, skin, cid, nx, ny, start, order, bptr, bpartner, True, deg[i],
                    ci, cj, ft, old_ptr, old_j, old_ft)
    return ci, cj, ft, deg


@njit(cache=True)
def incidence(n, ci, cj):
    """CSR of the pairs each particle takes part in: ptr [n+1], ids, signs (+1 first)."""
    deg = np.zeros(n + 1, dtype=np.int64)
    for c in range(ci.shape[0]):
        deg[ci[c] + 1] += 1
        deg[cj[c] + 1] += 1
    for k in range(n):
        deg[k + 1] += deg[k]
    fill = deg[:-1].copy()
    ids = np.empty(2 * ci.shape[0], dtype=np.int64)
    sgn = np.empty(2 * ci.shape[0], dtype=np.int8)
    for c in range(ci.shape[0]):
        a = ci[c]
        ids[fill[a]] = c
        sgn[fill[a]] = 1
        fill[a] += 1
        b = cj[c]
        ids[fill[b]] = c
        sgn[fill[b]] = -1
        fill[b] += 1
    return deg, ids, sgn


@njit(cache=True)
def partners(n, ptr, ids, sgn, ci, cj):
    """For each particle, its partner in every pair of the incidence CSR."""
    out = np.empty(ids.shape[0], dtype=np.int64)
    for i in range(n):
        for k in range(ptr[i], ptr[i + 1]):
            c = ids[k]
            out[k] = cj[c] if sgn[k] > 0 else ci[c]
    return out


# ---------------------------------------------------------------- diagnostics
@njit(cache=True)
def critical_step_bound(x0, u, r, m, inertia, bi, bj, kn, kt, kr, state, ci, cj, kn_c, kt_c,
                        kn_w, kt_w, n_walls):
    """Largest eigenvalue bound of ``M^-1 K`` (Gershgorin, symmetric scaling).

    Each contact contributes ``k g g^T`` with ``g_n = (-n, n, 0, 0)`` and
    ``g_t = (-t, t, -r_i, -r_j)`` on (u_i, u_j, theta_i, theta_j), and a bond with a
    bending stiffness ``kr`` [b] (N m per radian; 0 for none) ``kr g_r g_r^T`` with
    ``g_r = (0, 0, -1, 1)``; the row sums of
    ``|D^-1/2 K D^-1/2|`` bound the squared angular frequency, so
    ``dt_crit = 2 / sqrt(max row sum)``.
    """
    n = x0.shape[0]
    rows = np.zeros((n, 3))
    for p in range(2):
        nb = bi.shape[0] if p == 0 else ci.shape[0]
        for b in range(nb):
            i = bi[b] if p == 0 else ci[b]
            j = bj[b] if p == 0 else cj[b]
            k_n = kn[b] if p == 0 else kn_c
            k_t = kt[b] if p == 0 else kt_c
            d, nx, ny = _frame(x0, u, i, j)
            tx, ty = -ny, nx
            s = np.array([np.sqrt(m[i]), np.sqrt(m[i]), np.sqrt(m[j]), np.sqrt(m[j]),
                          np.sqrt(inertia[i]), np.sqrt(inertia[j])])
            gn = np.array([-nx, -ny, nx, ny, 0.0, 0.0]) / s
            gt = np.array([-tx, -ty, tx, ty, -r[i], -r[j]]) / s
            an = np.abs(gn).sum()
            at = np.abs(gt).sum()
            dofs = ((i, 0), (i, 1), (j, 0), (j, 1), (i, 2), (j, 2))
            for a in range(6):
                pi, pd = dofs[a]
                rows[pi, pd] += k_n * abs(gn[a]) * an + k_t * abs(gt[a]) * at
            if p == 0 and kr[b] > 0.0:
                ar = 1.0 / s[4] + 1.0 / s[5]
                rows[i, 2] += kr[b] * ar / s[4]
                rows[j, 2] += kr[b] * ar / s[5]
    lam = 0.0
    for i in range(n):
        if n_walls > 0:
            # a wall: normal spring on (u) and tangential spring on (u . t, -r theta),
            # bounded for any wall direction (|t_x| + |t_y| <= sqrt 2)
            sm = np.sqrt(m[i])
            si = np.sqrt(inertia[i])
            s_t = np.sqrt(2.0) / sm + r[i] / si
            rows[i, 0] += n_walls * (2.0 * kn_w / m[i] + kt_w * s_t / sm)
            rows[i, 1] += n_walls * (2.0 * kn_w / m[i] + kt_w * s_t / sm)
            rows[i, 2] += n_walls * kt_w * (r[i] / si) * s_t
        for a in range(3):
            lam = max(lam, rows[i, a])
    return lam


@njit(cache=True)
def strain_energy(x0, u, v, om, r, bi, bj, kn, kt, d0, c0, ft, state, ci, cj, kn_c, kt_c, ftc,
                  mu, dt):
    """Elastic energy of the springs, ``f_n^2 / (2 k_n) + f_t^2 / (2 k_t)`` summed.

    The stored tangential forces belong to the last force evaluation (one step behind the
    positions); they are advanced here by ``k_t v_t dt`` with the current half-step
    velocities (and the Coulomb limit for unbonded contacts), so that the energy is that
    of the current configuration, as the leapfrog scheme pairs them.
    """
    e = 0.0
    for p in range(2):
        nb = bi.shape[0] if p == 0 else ci.shape[0]
        for b in range(nb):
            i = bi[b] if p == 0 else ci[b]
            j = bj[b] if p == 0 else cj[b]
            k_n = kn[b] if p == 0 else kn_c
            k_t = kt[b] if p == 0 else kt_c
            f_t = ft[b] if p == 0 else ftc[b]
            d, _, _, _, vt, _, _ = _kinematics(x0, u, v, om, r, i, j)
            if p == 0 and state[b] == INTACT:
                fn = k_n * (d - d0[b])
                f_t = f_t + k_t * vt * dt
            else:
                ov = r[i] + r[j] - d + (c0[b] if p == 0 else 0.0)
                if ov <= 0.0:
                    continue
                fn = -k_n * ov
                f_t = _frictional(fn, f_t, k_t, vt, dt, mu)
            if k_n > 0.0:
                e += 0.5 * fn * fn / k_n
            if k_t > 0.0:
                e += 0.5 * f_t * f_t / k_t
    return e
