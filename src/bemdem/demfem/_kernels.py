"""Numba kernels of the DEM/FEM overlap (private; plain arrays in and out)."""

import numpy as np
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


@njit(cache=True)
def project_dense(v_p, u_p, tied, ptr, idx, val, v_n, u_n, A_x, A_y, live_x, live_y, inv_mp,
                  inv_mn, dt, f_p, f_n, g_x, g_y, mu):
    """The Lagrange tie's velocity projection with dense inverse multiplier matrices, in
    one call: the gaps ``g = v_p - N v_n`` (:func:`tie_gaps`), the impulses ``mu_c = A_c^-1
    g_c`` per component (``A_x``, ``A_y`` [k, k] the inverses, rows where ``live`` is false
    taking no gap; ``np.dot``, the BLAS ``dgemv`` that numpy's ``@`` calls, so the same
    numbers) and :func:`apply_impulses`."""
    k = tied.shape[0]
    for q in range(k):
        gx, gy = _gap(q, v_p, tied, ptr, idx, val, v_n)
        g_x[q] = gx if live_x[q] else 0.0
        g_y[q] = gy if live_y[q] else 0.0
    m_x = np.dot(A_x, g_x)
    m_y = np.dot(A_y, g_y)
    for q in range(k):
        mu[q, 0] = m_x[q]
        mu[q, 1] = m_y[q]
    apply_impulses(mu, tied, ptr, idx, val, inv_mp, inv_mn, dt, v_p, u_p, v_n, u_n, f_p, f_n)


@njit(cache=True, inline="always")
def _csr_matvec(ptr, idx, val, x, out):
    """``out = A x`` for CSR ``A`` (each row summed in stored order, from zero, as scipy's
    ``csr_matvec`` does)."""
    for i in range(ptr.shape[0] - 1):
        acc = 0.0
        for q in range(ptr[i], ptr[i + 1]):
            acc += val[q] * x[idx[q]]
        out[i] = acc


@njit(cache=True)
def woodbury_solve(g, inv_mp, nf_ptr, nf_idx, nf_val, nft_ptr, nft_idx, nft_val, Cinv, out):
    """``out = A^-1 g`` by Sherman-Morrison-Woodbury (``demfem.system._Woodbury``):
    ``y = D_p^-1 g``, ``out = y - D_p^-1 N_f C^-1 N_f^T y`` (``D_p^-1`` is the division by
    ``inv_mp``; ``N_f`` and ``N_f^T`` in CSR, ``C^-1`` dense, through BLAS ``dgemv`` as
    numpy's ``@``), the arithmetic of the numpy/scipy form in its order."""
    n = g.shape[0]
    y = np.empty(n)
    for i in range(n):
        y[i] = g[i] / inv_mp[i]
    z = np.empty(nft_ptr.shape[0] - 1)
    _csr_matvec(nft_ptr, nft_idx, nft_val, y, z)
    w = np.dot(Cinv, z)
    t = np.empty(n)
    _csr_matvec(nf_ptr, nf_idx, nf_val, w, t)
    for i in range(n):
        out[i] = y[i] - t[i] / inv_mp[i]
