"""Tests of the coupling accelerators on linear fixed-point problems ``x = A x + b``.

Known answers: the fixed point ``x* = (I - A)^-1 b``; constant relaxation of the scalar map
``x = a x + b`` contracts the residual by exactly ``|1 - alpha (1 - a)|`` per iteration;
Aitken's factor after one secant step on a scalar linear map is ``1 / (1 - a)``, which lands
on the answer; IQN-ILS on an affine map in ``n`` unknowns is exact once it has ``n``
independent secant columns, i.e. after ``n + 1`` updates.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from bemdem.coupling import (
    IQNILS,
    Aitken,
    Constant,
    accelerator_from_config,
    relative_change,
)
from bemdem.errors import ModelError, SolverError


def solve(acc, A, b, x0=None, tol=1e-10, max_iter=200):
    """Drive ``acc`` on ``x = A x + b``; return (number of evaluations, x, absolute residuals).

    The count is the number of evaluations of the map until eq. 24 holds, as in the loop."""
    A = np.atleast_2d(np.asarray(A, float))
    b = np.atleast_1d(np.asarray(b, float))
    x = np.zeros_like(b) if x0 is None else np.asarray(x0, float)
    res = []
    for k in range(1, max_iter + 1):
        xt = A @ x + b
        res.append(float(np.linalg.norm(xt - x)))
        if relative_change(xt, x) < tol:
            return k, xt, res
        x = acc.update(x, xt)
    return max_iter + 1, x, res


def fixed_point(A, b):
    A = np.atleast_2d(A)
    return np.linalg.solve(np.eye(A.shape[0]) - A, b)


def random_map(n, seed, radius=None):
    """A random non-symmetric affine map; scaled to spectral radius ``radius`` if given."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    if radius is not None:
        A *= radius / np.max(np.abs(np.linalg.eigvals(A)))
    return A, rng.standard_normal(n)


def dirichlet_neumann_map(n, seed, lo, hi):
    """``A = -K_A^-1 K_B``-like map: symmetric, eigenvalues in ``[-hi, -lo]``."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    A = -(Q * np.linspace(lo, hi, n)) @ Q.T
    return A, rng.standard_normal(n)


# --- constant relaxation (eq. 25) -----------------------------------------------------------


@pytest.mark.parametrize(
    ("a", "alpha"), [(0.5, 1.0), (0.5, 0.3), (-3.0, 0.25), (-3.0, 0.1), (0.8, 1.0), (-0.5, 0.8)]
)
def test_constant_contraction_rate_scalar(a, alpha):
    k, x, res = solve(Constant(alpha), a, 2.0, tol=1e-12)
    rate = abs(1.0 - alpha * (1.0 - a))
    observed = np.array(res[1:]) / np.array(res[:-1])
    np.testing.assert_allclose(observed[:6], rate, rtol=1e-8)
    assert x == pytest.approx(2.0 / (1.0 - a), rel=1e-10)


def test_constant_converges_in_n_dimensions():
    A, b = dirichlet_neumann_map(8, 1, 0.2, 2.0)
    alpha = 2.0 / (2.0 + 0.2 + 2.0)  # optimal: eigenvalues 1 - alpha (1 + lambda)
    k, x, _ = solve(Constant(alpha), A, b, tol=1e-12)
    assert k < 200
    np.testing.assert_allclose(x, fixed_point(A, b), rtol=1e-9, atol=1e-11)


def test_constant_alpha_one_is_plain_substitution():
    acc = Constant(1.0)
    x, xt = np.array([1.0, 2.0]), np.array([3.0, -1.0])
    np.testing.assert_array_equal(acc.update(x, xt), xt)


@pytest.mark.parametrize("alpha", [0.0, -0.1, 1.5, float("nan"), True, "0.5"])
def test_constant_rejects_inadmissible_alpha(alpha):
    with pytest.raises(ModelError, match="alpha"):
        Constant(alpha)


def test_constant_message_names_the_value():
    with pytest.raises(ModelError, match="1.5"):
        Constant(1.5)


# --- Aitken ---------------------------------------------------------------------------------


@pytest.mark.parametrize("a", [0.9, 0.5, -0.5, -2.0, -10.0, 1.5])
def test_aitken_scalar_linear_in_three_evaluations(a):
    k, x, _ = solve(Aitken(initial=0.5), a, 1.0, tol=1e-12)
    assert k <= 3
    assert x == pytest.approx(1.0 / (1.0 - a), rel=1e-12)


def test_aitken_factor_is_the_secant_optimum():
    a, b = -3.0, 1.0
    acc = Aitken(initial=0.5)
    x = np.zeros(1)
    for _ in range(2):
        x = acc.update(x, a * x + b)
    assert acc.omega == pytest.approx(1.0 / (1.0 - a))


def test_aitken_converges_in_n_dimensions():
    A, b = dirichlet_neumann_map(10, 2, 0.3, 3.0)
    k, x, _ = solve(Aitken(initial=0.2), A, b, tol=1e-10)
    assert k < 100
    np.testing.assert_allclose(x, fixed_point(A, b), rtol=1e-8, atol=1e-9)


def test_aitken_new_step_restarts_from_a_capped_factor():
    acc = Aitken(initial=0.5)
    x = np.zeros(1)
    for _ in range(2):
        x = acc.update(x, 0.9 * x + 1.0)  # omega -> 10
    assert acc.omega == pytest.approx(10.0)
    acc.new_step()
    x = np.zeros(1)
    np.testing.assert_allclose(acc.update(x, x + 1.0), 0.5)  # capped at initial
    acc, x = Aitken(initial=0.5), np.zeros(1)
    for _ in range(2):
        x = acc.update(x, -3.0 * x + 1.0)  # omega -> 0.25 < initial
    acc.new_step()
    np.testing.assert_allclose(acc.update(np.zeros(1), np.ones(1)), 0.25)


def test_aitken_max_omega_clips():
    acc = Aitken(initial=0.5, max_omega=2.0)
    x = np.zeros(1)
    for _ in range(2):
        x = acc.update(x, 0.9 * x + 1.0)
    assert acc.omega == pytest.approx(2.0)


def test_aitken_rejects_bad_parameters():
    with pytest.raises(ModelError, match="initial"):
        Aitken(initial=0.0)
    with pytest.raises(ModelError, match="max_omega"):
        Aitken(max_omega=-1.0)


# --- IQN-ILS --------------------------------------------------------------------------------


@pytest.mark.parametrize(("n", "seed"), [(1, 0), (2, 1), (5, 2), (12, 3)])
def test_iqnils_exact_after_n_plus_one_updates(n, seed):
    A, b = random_map(n, seed, radius=3.0)  # plain substitution would diverge
    acc = IQNILS(initial_relaxation=0.1)
    x = np.zeros(n)
    for _ in range(n + 1):
        x = acc.update(x, A @ x + b)
    np.testing.assert_allclose(x, fixed_point(A, b), rtol=1e-9, atol=1e-9)
    k, _, _ = solve(IQNILS(initial_relaxation=0.1), A, b, tol=1e-9)
    assert k <= n + 2


def test_iqnils_dirichlet_neumann_map():
    A, b = dirichlet_neumann_map(20, 4, 0.5, 50.0)
    k, x, _ = solve(IQNILS(), A, b, tol=1e-10)
    assert k <= 22
    np.testing.assert_allclose(x, fixed_point(A, b), rtol=1e-8, atol=1e-9)


def test_iqnils_reuse_speeds_up_the_next_load_step():
    A, b = random_map(6, 5, radius=2.0)
    counts = {}
    for reuse in (0, 1):
        acc = IQNILS(reuse=reuse)
        first, x1, _ = solve(acc, A, b, tol=1e-10)
        acc.new_step()
        second, x2, _ = solve(acc, A, 2.5 * b, x0=x1, tol=1e-10)
        np.testing.assert_allclose(x2, fixed_point(A, 2.5 * b), rtol=1e-8)
        counts[reuse] = (first, second)
    assert counts[1][1] < counts[1][0]
    assert counts[1][1] < counts[0][1]
    assert counts[1][1] <= 3  # the kept columns already span the space


def test_iqnils_without_reuse_forgets_columns():
    A, b = random_map(4, 6, radius=2.0)
    acc = IQNILS(reuse=0, initial_relaxation=0.2)
    solve(acc, A, b)
    assert acc.columns > 0
    acc.new_step()
    assert acc.columns == 0
    x = np.ones(4)
    np.testing.assert_allclose(acc.update(x, 3 * x), x + 0.2 * 2 * x)


def test_iqnils_reuse_keeps_only_the_last_steps():
    A, b = random_map(30, 7, radius=0.5)
    acc = IQNILS(reuse=1)
    solve(acc, A, b, tol=1e-3)
    kept = acc.columns
    assert kept > 0
    acc.new_step()
    assert acc.columns == kept  # reuse=1: the previous step's columns stay
    acc.new_step()
    assert acc.columns == kept  # a step without updates does not count
    A2, b2 = random_map(30, 8, radius=0.5)
    k2, _, _ = solve(acc, A2, b2, tol=1e-3)
    acc.new_step()
    assert acc.columns <= k2 - 2  # only the columns made in the second step remain
    assert acc.to_dict()["columns"] == acc.columns


def test_iqnils_filter_drops_dependent_columns():
    n = 6
    A, b = random_map(n, 8, radius=2.0)
    acc = IQNILS(filter_eps=1e-8)
    rng = np.random.default_rng(0)
    x0, x1, x2 = rng.standard_normal((3, n))
    x3 = x2 + (x1 - x0)  # third secant column equals the first one
    for x in (x0, x1, x2):
        acc.update(x, A @ x + b)
    out = acc.update(x3, A @ x3 + b)
    assert np.all(np.isfinite(out))
    assert acc.columns == 2
    assert acc.filtered == 1


def test_iqnils_filter_survives_repeated_and_converged_iterates():
    A, b = random_map(3, 9, radius=1.5)
    acc = IQNILS()
    x = np.zeros(3)
    for _ in range(15):  # far past the exact answer: columns become roundoff noise
        x = acc.update(x, A @ x + b)
        assert np.all(np.isfinite(x))
    np.testing.assert_allclose(x, fixed_point(A, b), rtol=1e-8, atol=1e-10)
    acc = IQNILS(initial_relaxation=0.5)
    x, xt = np.ones(3), 2 * np.ones(3)
    acc.update(x, xt)
    np.testing.assert_allclose(acc.update(x, xt), 1.5)  # zero column: dropped, relaxation
    assert acc.columns == 0


def test_iqnils_max_columns():
    A, b = dirichlet_neumann_map(40, 10, 0.5, 5.0)
    acc = IQNILS(max_columns=5)
    k, x, _ = solve(acc, A, b, tol=1e-8)
    assert acc.columns <= 5
    np.testing.assert_allclose(x, fixed_point(A, b), rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"initial_relaxation": 0.0}, "initial_relaxation"),
        ({"initial_relaxation": 2.0}, "initial_relaxation"),
        ({"reuse": -1}, "reuse"),
        ({"reuse": 1.5}, "reuse"),
        ({"filter_eps": -1e-3}, "filter_eps"),
        ({"max_columns": 0}, "max_columns"),
    ],
)
def test_iqnils_rejects_bad_parameters(kwargs, name):
    with pytest.raises(ModelError, match=name):
        IQNILS(**kwargs)


# --- common interface -----------------------------------------------------------------------


@pytest.mark.parametrize("acc", [Constant(0.5), Aitken(), IQNILS()])
def test_update_checks_shapes_and_values(acc):
    with pytest.raises(ModelError, match="shape"):
        acc.update(np.zeros(3), np.zeros(4))
    with pytest.raises(SolverError, match="non-finite"):
        acc.update(np.zeros(2), np.array([1.0, np.nan]))


@pytest.mark.parametrize("acc", [Constant(0.5), Aitken(), IQNILS(reuse=2)])
def test_to_dict_is_json(acc):
    data = json.loads(json.dumps(acc.to_dict()))
    assert data["type"] in ("constant", "aitken", "iqn-ils")


def test_accelerator_from_config():
    assert isinstance(accelerator_from_config({"type": "constant", "alpha": 0.3}), Constant)
    acc = accelerator_from_config({"type": "iqn-ils", "reuse": 2})
    assert isinstance(acc, IQNILS) and acc.reuse == 2
    assert isinstance(accelerator_from_config({"type": "aitken"}), Aitken)
    with pytest.raises(ModelError, match="'bogus'"):
        accelerator_from_config({"type": "aitken", "bogus": 1})
    with pytest.raises(ModelError, match="'newton'"):
        accelerator_from_config({"type": "newton"})
    with pytest.raises(ModelError, match="type"):
        accelerator_from_config({"alpha": 0.5})
