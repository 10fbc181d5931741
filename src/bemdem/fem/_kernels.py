"""Numba kernels of the explicit FEM zone (private; plain arrays in and out)."""

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def _element_force(Ke, conn, u, e, out):
    """``out[e] = Ke[e] u_e`` for element ``e``."""
    nen = conn.shape[1]
    for a in range(2 * nen):
        acc = 0.0
        for b in range(nen):
            node = conn[e, b]
            acc += Ke[e, a, 2 * b] * u[node, 0] + Ke[e, a, 2 * b + 1] * u[node, 1]
        out[e, a] = acc


@njit(cache=True, inline="always")
def _node_sum(fe, ptr, slot, nen, i):
    """Node ``i``'s sum of its elements' forces ``fe`` (CSR ``ptr``/``slot`` of node ->
    ``e * nen + a``)."""
    fx = 0.0
    fy = 0.0
    for k in range(ptr[i], ptr[i + 1]):
        s = slot[k]
        e = s // nen
        a = s - e * nen
        fx += fe[e, 2 * a]
        fy += fe[e, 2 * a + 1]
    return fx, fy


@njit(cache=True, inline="always")
def _advance(i, u, v, mass, fix, vpres, f_ext, scale, f_int, f_add, alpha, dt):
    """Central differences at node ``i`` (see :func:`step`)."""
    for c in range(2):
        if fix[i, c]:
            v[i, c] = vpres[i, c]
        else:
            f = scale * f_ext[i, c] - f_int[i, c] + f_add[i, c]
            if alpha > 0.0:
                f -= alpha * abs(f) * np.sign(v[i, c])
            v[i, c] += f / mass[i] * dt
        u[i, c] += v[i, c] * dt


@njit(parallel=True, cache=True)
def element_forces(Ke, conn, u, out):
    """Internal forces of every element ``out[e] = Ke[e] u_e`` ([e, 2 nen])."""
    for e in prange(conn.shape[0]):
        _element_force(Ke, conn, u, e, out)


@njit(parallel=True, cache=True)
def gather_nodal(fe, ptr, slot, out):
    """Nodal sums of the element forces ``fe`` [e, 2 nen] through the CSR ``ptr``/``slot``
    of node -> ``e * nen + a`` (no write conflicts, so parallel over nodes)."""
    nen = fe.shape[1] // 2
    for i in prange(out.shape[0]):
        out[i, 0], out[i, 1] = _node_sum(fe, ptr, slot, nen, i)


@njit(parallel=True, cache=True)
def step(u, v, mass, fix, vpres, f_ext, scale, f_int, f_add, alpha, dt):
    """Central differences (paper eq. 23 with eqs. 8-9): ``v += (f_ext - f_int) / m dt``,
    ``u += v dt``, Cundall local damping ``alpha`` per degree of freedom; ``f_add`` are
    unscaled further forces (overlap constraints)."""
    for i in prange(u.shape[0]):
        _advance(i, u, v, mass, fix, vpres, f_ext, scale, f_int, f_add, alpha, dt)


@njit(parallel=True, cache=True)
def full_step(Ke, conn, ptr, slot, f0, u, v, mass, fix, vpres, f_ext, scale, f_add, alpha,
              dt, fe, f_int):
    """One central-difference step of the zone in one call: :func:`element_forces`,
    :func:`gather_nodal`, ``f_int += f0`` and :func:`step`, the same arithmetic in the same
    order (so the same numbers), in two parallel loops and without four dispatches from
    Python."""
    for e in prange(conn.shape[0]):
        _element_force(Ke, conn, u, e, fe)
    nen = conn.shape[1]
    for i in prange(u.shape[0]):
        fx, fy = _node_sum(fe, ptr, slot, nen, i)
        f_int[i, 0] = fx + f0[i, 0]
        f_int[i, 1] = fy + f0[i, 1]
        _advance(i, u, v, mass, fix, vpres, f_ext, scale, f_int, f_add, alpha, dt)
