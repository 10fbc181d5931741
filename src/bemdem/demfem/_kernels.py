"""Numba kernels of the DEM/FEM overlap (private; plain arrays in and out)."""

from numba import njit


@njit(cache=True, inline="always")
def _gap(k, u_p, tied, ptr, idx, val, u_n):
    """Gap of tie ``k``: ``u_p[tied[k]] - sum_I N_kI u_n[I]`` (``N`` in CSR ptr, idx, val)."""
    gx = u_p[tied[k], 0]
    gy = u_p[tied[k], 1]
    for q in range(ptr[k], ptr[k + 1]):
        gx -= val[q] * u_n[idx[q], 0]
        gy -= val[q] * u_n[idx[q], 1]
    return gx, gy


@njit(cache=True)
def tie_gaps(u_p, tied, ptr, idx, val, u_n, out):
    """``out[k]`` = the gap of every tie [k, 2]."""
    for k in range(tied.shape[0]):
        out[k, 0], out[k, 1] = _gap(k, u_p, tied, ptr, idx, val, u_n)


@njit(cache=True)
def penalty_forces(u_p, tied, ptr, idx, val, u_n, k_pen, base_p, base_n, out_p, out_n):
    """Penalty tie ``f_p = -k g``, ``f_I = sum_p N_pI k g`` (equal and opposite, so the
    momentum is kept), added to the base forces: ``out = base + f``."""
    out_p[:, :] = base_p
    out_n[:, :] = base_n
    for k in range(tied.shape[0]):
        p = tied[k]
        gx, gy = _gap(k, u_p, tied, ptr, idx, val, u_n)
        fx = k_pen[k] * gx
        fy = k_pen[k] * gy
        out_p[p, 0] -= fx
        out_p[p, 1] -= fy
        for q in range(ptr[k], ptr[k + 1]):
            out_n[idx[q], 0] += val[q] * fx
            out_n[idx[q], 1] += val[q] * fy


@njit(cache=True)
def apply_impulses(mu, tied, ptr, idx, val, inv_mp, inv_mn, dt, v_p, u_p, v_n, u_n, f_p, f_n):
    """Velocity projection of the tie (Lagrange multipliers): impulses ``mu`` [k, 2] give
    ``v_p -= mu / m_p``, ``v_I += sum_p N_pI mu / m_I`` and the same times ``dt`` on the
    displacements (already advanced with the trial velocities); the constraint forces
    ``-mu / dt`` and ``N^T mu / dt`` are added to ``f_p`` [k, 2] and ``f_n`` [nodes, 2]."""
    for k in range(tied.shape[0]):
        p = tied[k]
        for c in range(2):
            dv = mu[k, c] * inv_mp[k, c]
            v_p[p, c] -= dv
            u_p[p, c] -= dv * dt
            f_p[k, c] -= mu[k, c] / dt
        for q in range(ptr[k], ptr[k + 1]):
            i = idx[q]
            for c in range(2):
                dv = val[q] * mu[k, c] * inv_mn[i, c]
                v_n[i, c] += dv
                u_n[i, c] += dv * dt
                f_n[i, c] += val[q] * mu[k, c] / dt


@njit(cache=True)
def penalty_energy(u_p, tied, ptr, idx, val, u_n, k_pen):
    """``sum_p k_p |g_p|^2 / 2``, J."""
    e = 0.0
    for k in range(tied.shape[0]):
        gx, gy = _gap(k, u_p, tied, ptr, idx, val, u_n)
        e += 0.5 * k_pen[k] * (gx * gx + gy * gy)
    return e



@njit(cache=True)
def predictor(base_p, tied, fc_p, out_p, base_n, fc_n, out_n):
    """``out_p = base_p`` plus the last tie forces ``fc_p`` on the tied particles;
    ``out_n = base_n + fc_n``."""
    out_p[:, :] = base_p
    for k in range(tied.shape[0]):
        out_p[tied[k], 0] += fc_p[k, 0]
        out_p[tied[k], 1] += fc_p[k, 1]
    out_n[:, :] = base_n
    out_n += fc_n


@njit(cache=True)
def boundary_operator(ids, F0, Kc, u, scale, out):
    """A condensed neighbour on nodes ``ids``: ``out[ids] -= scale F0 + K u_ids``, the
    force the neighbour exerts when its own force is ``F = F0 + K u`` (``F0`` [2m],
    ``K`` [2m, 2m], x and y interleaved)."""
    m2 = F0.shape[0]
    for a in range(m2):
        f = scale * F0[a]
        for b in range(m2):
            f += Kc[a, b] * u[ids[b // 2], b % 2]
        out[ids[a // 2], a % 2] -= f
