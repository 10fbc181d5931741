"""The fused kernels of the explicit DEM/FEM step compute what the separate calls they
replace computed, number for number: the FEM zone's step (element forces, nodal gather,
initial forces, central differences), the Lagrange tie's dense projection (gaps, the
multiplier mat-vecs with dead rows taking no gap, impulses) and the Sherman-Morrison-
Woodbury solve of the multiplier system against its numpy/scipy form."""

import numpy as np
import scipy.sparse as sp

from bemdem.demfem import _kernels as DK
from bemdem.fem import _kernels as FK

RNG = np.random.default_rng(11)


def test_fused_fem_step_is_the_four_calls():
    ne, nen, nn = 30, 4, 60
    conn = RNG.integers(0, nn, size=(ne, nen)).astype(np.int64)
    Ke = RNG.normal(size=(ne, 2 * nen, 2 * nen))
    slots = [[] for _ in range(nn)]
    for e in range(ne):
        for a in range(nen):
            slots[conn[e, a]].append(e * nen + a)
    ptr = np.concatenate([[0], np.cumsum([len(s) for s in slots])]).astype(np.int64)
    slot = np.array([x for s in slots for x in s], np.int64)
    f0, f_ext, f_add = (RNG.normal(size=(nn, 2)) for _ in range(3))
    mass = RNG.uniform(1, 2, nn)
    fix = RNG.random((nn, 2)) < 0.2
    vpres = RNG.normal(size=(nn, 2))
    u0, v0 = RNG.normal(size=(nn, 2)), RNG.normal(size=(nn, 2))
    for alpha in (0.0, 0.7):
        u, v = u0.copy(), v0.copy()
        fe, f_int = np.zeros((ne, 2 * nen)), np.zeros((nn, 2))
        for _ in range(3):
            FK.element_forces(Ke, conn, u, fe)
            FK.gather_nodal(fe, ptr, slot, f_int)
            f_int += f0
            FK.step(u, v, mass, fix, vpres, f_ext, 0.8, f_int, f_add, alpha, 1e-3)
        u2, v2 = u0.copy(), v0.copy()
        fe2, f_int2 = np.zeros((ne, 2 * nen)), np.zeros((nn, 2))
        for _ in range(3):
            FK.full_step(Ke, conn, ptr, slot, f0, u2, v2, mass, fix, vpres, f_ext, 0.8, f_add,
                         alpha, 1e-3, fe2, f_int2)
        assert np.array_equal(u, u2) and np.array_equal(v, v2)
        assert np.array_equal(f_int, f_int2)


def _tie(k=25, nodes=40, n=50):
    tied = RNG.choice(n, size=k, replace=False).astype(np.int64)
    N = sp.random(k, nodes, density=0.1, random_state=3, format="csr") + sp.eye(
        k, nodes, format="csr")
    N = N.tocsr()
    return (tied, N.indptr.astype(np.int64), N.indices.astype(np.int64), N.data.copy(), N,
            RNG.normal(size=(n, 2)), RNG.normal(size=(n, 2)), RNG.normal(size=(nodes, 2)),
            RNG.normal(size=(nodes, 2)))


def test_dense_projection_is_gaps_matvecs_and_impulses():
    tied, ptr, idx, val, N, v_p, u_p, v_n, u_n = _tie()
    k, nodes = len(tied), v_n.shape[0]
    A = [RNG.normal(size=(k, k)) for _ in range(2)]
    live = [np.ones(k, bool), RNG.random(k) < 0.8]
    inv_mp, inv_mn = RNG.uniform(0, 1, (k, 2)), RNG.uniform(0, 1, (nodes, 2))
    f_p, f_n = np.zeros((k, 2)), np.zeros((nodes, 2))
    ref = [a.copy() for a in (v_p, u_p, v_n, u_n, f_p, f_n)]
    gap, mu = np.zeros((k, 2)), np.zeros((k, 2))
    DK.tie_gaps(ref[0], tied, ptr, idx, val, ref[2], gap)
    for c in range(2):
        mu[:, c] = A[c] @ np.where(live[c], gap[:, c], 0.0)
    DK.apply_impulses(mu, tied, ptr, idx, val, inv_mp, inv_mn, 1e-3, *ref)
    got = [a.copy() for a in (v_p, u_p, v_n, u_n, f_p, f_n)]
    mu2 = np.zeros((k, 2))
    DK.project_dense(got[0], got[1], tied, ptr, idx, val, got[2], got[3], A[0], A[1],
                     live[0], live[1], inv_mp, inv_mn, 1e-3, got[4], got[5], np.zeros(k),
                     np.zeros(k), mu2)
    np.testing.assert_array_equal(mu2, mu)
    for a, b in zip(ref, got, strict=True):
        np.testing.assert_array_equal(a, b)


def test_woodbury_kernel_is_the_numpy_form():
    n, m = 30, 12
    Nf = sp.random(n, m, density=0.2, random_state=5, format="csr")
    NfT = Nf.T.tocsr()
    Cinv = RNG.normal(size=(m, m))
    inv_mp = RNG.uniform(0.5, 2.0, n)
    g = RNG.normal(size=n)
    y = g / inv_mp
    want = y - (Nf @ (Cinv @ (NfT @ y))) / inv_mp
    out = np.empty(n)
    csr = [a for M in (Nf, NfT) for a in (M.indptr.astype(np.int64),
                                          M.indices.astype(np.int64), M.data)]
    DK.woodbury_solve(g, inv_mp, *csr, Cinv, out)
    np.testing.assert_allclose(out, want, rtol=1e-13, atol=1e-13 * np.abs(want).max())
