"""Quadrature rules of the BEM: Gauss-Legendre and the Gauss rule for the weight -ln s.

Every expected value is a closed form: the moments of the two weights, the exact error
of an n-point Gauss rule on the first monomial it misses (the norm of the monic
orthogonal polynomial), and the 2-point log rule from its orthogonal polynomial.
"""

from fractions import Fraction
from math import factorial

import numpy as np
import pytest

from bemdem.bem.quadrature import gauss_legendre, gauss_log, gauss_table


def _legendre_moment(k: int) -> float:
    """int_{-1}^{1} x^k dx."""
    return 0.0 if k % 2 else 2.0 / (k + 1)


def _log_moment(k: int) -> Fraction:
    """int_0^1 s^k (-ln s) ds = 1 / (k + 1)^2  (i.e. int s^k ln s = -1/(k+1)^2)."""
    return Fraction(1, (k + 1) ** 2)


def _hankel_det(n: int) -> Fraction:
    """det [m_{i+j}]_{i,j<n} of the -ln s moments, exactly (fraction Gaussian elimination)."""
    if n == 0:
        return Fraction(1)
    a = [[_log_moment(i + j) for j in range(n)] for i in range(n)]
    det = Fraction(1)
    for c in range(n):
        piv = next(r for r in range(c, n) if a[r][c] != 0)
        if piv != c:
            a[c], a[piv] = a[piv], a[c]
            det = -det
        det *= a[c][c]
        for r in range(c + 1, n):
            f = a[r][c] / a[c][c]
            a[r] = [a[r][j] - f * a[c][j] for j in range(n)]
    return det


@pytest.mark.parametrize("n", range(1, 17))
def test_gauss_legendre_points_and_weights(n):
    x, w = gauss_legendre(n)
    assert x.shape == w.shape == (n,)
    assert np.all(np.abs(x) < 1.0)
    assert np.all(np.diff(x) > 0)
    assert np.allclose(x, -x[::-1], rtol=0, atol=1e-15)  # symmetric about 0
    assert np.all(w > 0)
    assert np.allclose(w, w[::-1], rtol=0, atol=1e-14)
    assert abs(w.sum() - 2.0) < 1e-14  # int_{-1}^{1} 1 dx


@pytest.mark.parametrize("n", range(1, 17))
def test_gauss_legendre_degree_of_exactness(n):
    """Exact for x^k, k <= 2n - 1; x^(2n) misses by exactly
    2^(2n+1) (n!)^4 / ((2n+1) ((2n)!)^2), the norm of the monic Legendre polynomial."""
    x, w = gauss_legendre(n)
    for k in range(2 * n):
        assert abs(np.sum(w * x**k) - _legendre_moment(k)) < 1e-14, k
    err = _legendre_moment(2 * n) - np.sum(w * x ** (2 * n))
    closed = 2.0 ** (2 * n + 1) * factorial(n) ** 4 / ((2 * n + 1) * factorial(2 * n) ** 2)
    assert abs(err - closed) <= 1e-13 + 1e-8 * closed
    assert err > 1e-10  # really not exact at degree 2n


def test_gauss_table_rows_are_the_rules():
    xs, ws = gauss_table(16)
    assert xs.shape == ws.shape == (17, 16)
    assert not xs[0].any() and not ws[0].any()
    for n in range(1, 17):
        x, w = gauss_legendre(n)
        assert np.array_equal(xs[n, :n], x) and np.array_equal(ws[n, :n], w)
        assert not xs[n, n:].any() and not ws[n, n:].any()  # zero padding


@pytest.mark.parametrize("n", range(1, 17))
def test_gauss_log_points_and_weights(n):
    s, w = gauss_log(n)
    assert s.shape == w.shape == (n,)
    assert np.all((s > 0) & (s < 1))
    assert np.all(np.diff(s) > 0)
    assert np.all(w > 0)
    assert abs(w.sum() - 1.0) < 1e-14  # int_0^1 -ln s ds = 1


@pytest.mark.parametrize("n", range(1, 17))
def test_gauss_log_degree_of_exactness(n):
    """sum w s^k = int_0^1 s^k (-ln s) ds = 1/(k+1)^2 for k <= 2n - 1."""
    s, w = gauss_log(n)
    for k in range(2 * n):
        assert abs(np.sum(w * s**k) - 1.0 / (k + 1) ** 2) < 1e-14, k


@pytest.mark.parametrize("n", range(1, 11))
def test_gauss_log_error_at_degree_2n(n):
    """The first monomial missed, s^(2n), is under-integrated by exactly the squared norm
    of the monic orthogonal polynomial, ||p_n||^2 = D_(n+1) / D_n (Hankel determinants of
    the moments 1/(k+1)^2).  Beyond n = 10 that error is below round-off."""
    s, w = gauss_log(n)
    err = 1.0 / (2 * n + 1) ** 2 - np.sum(w * s ** (2 * n))
    closed = float(_hankel_det(n + 1) / _hankel_det(n))
    assert closed > 1e-13
    assert abs(err - closed) <= 2e-15 + 1e-6 * closed


def test_gauss_log_two_point_rule_closed_form():
    """p_2(s) = s^2 - 5/7 s + 17/252 is orthogonal to 1 and s under -ln s; its roots are
    the nodes, the weights follow from the first two moments (Stroud & Secrest table:
    0.112008806166976, 0.602276908118738; 0.718539319030384, 0.281460680969616)."""
    disc = np.sqrt((5 / 7) ** 2 - 4 * 17 / 252)
    nodes = np.array([(5 / 7 - disc) / 2, (5 / 7 + disc) / 2])
    w2 = (0.25 - nodes[0]) / (nodes[1] - nodes[0])
    weights = np.array([1 - w2, w2])
    s, w = gauss_log(2)
    assert np.allclose(s, nodes, rtol=0, atol=1e-15)
    assert np.allclose(w, weights, rtol=0, atol=1e-15)
    assert np.allclose(s, [0.112008806166976, 0.602276908118738], rtol=0, atol=1e-14)
    assert np.allclose(w, [0.718539319030384, 0.281460680969616], rtol=0, atol=1e-14)


def test_gauss_log_integrates_a_log_singular_function():
    """int_0^1 cos(s) ln(s) ds = -Si(1) (by parts), to 1e-13 with 8 points: the rule the
    kernels use for ln r on an element."""
    from scipy.special import sici

    s, w = gauss_log(8)
    assert abs(-np.sum(w * np.cos(s)) - (-sici(1.0)[0])) < 1e-13
