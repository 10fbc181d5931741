"""The tie's multiplier solve through the nodes (Woodbury) against the direct solve."""

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from bemdem.demfem.system import _Woodbury


def _tie(k=400, nodes=60, seed=0):  # 60 nodes < 400 / 4
    """Each of k particles on 4 of the nodes, weights summing to one (shape functions)."""
    rng = np.random.default_rng(seed)
    cols = np.array([rng.choice(nodes, 4, replace=False) for _ in range(k)])
    w = rng.random((k, 4))
    w /= w.sum(axis=1, keepdims=True)
    return sp.csr_matrix((w.ravel(), (np.repeat(np.arange(k), 4), cols.ravel())),
                         shape=(k, nodes)), rng


def test_woodbury_solve_is_the_direct_one():
    """``(D_p + N D_n N^T)^-1 g`` through the nodes equals the direct sparse solve to
    round-off, fixed nodes (inverse mass 0) included."""
    N, rng = _tie()
    inv_mp = 1.0 / rng.uniform(1.0, 3.0, N.shape[0])
    inv_mn = 1.0 / rng.uniform(5.0, 20.0, N.shape[1])
    inv_mn[:7] = 0.0  # fixed nodes
    A = (sp.diags(inv_mp) + N @ sp.diags(inv_mn) @ N.T).tocsc()
    g = rng.normal(size=N.shape[0])
    w = _Woodbury.build(N, inv_mp, inv_mn)
    assert w is not None
    x = spsolve(A, g)
    assert np.abs(w.solve(g) - x).max() < 1e-12 * np.abs(x).max()


def test_woodbury_is_not_used_for_fixed_particles_or_many_nodes():
    """A fixed tied particle (inverse mass 0) has no ``D_p^-1``; nodes as many as a quarter
    of the particles make the direct solve the cheaper one: both fall back (None)."""
    N, rng = _tie()
    inv_mp = np.ones(N.shape[0])
    inv_mn = np.ones(N.shape[1])
    inv_mp[3] = 0.0
    assert _Woodbury.build(N, inv_mp, inv_mn) is None
    N2, _ = _tie(k=100, nodes=60)
    assert _Woodbury.build(N2, np.ones(100), np.ones(60)) is None
