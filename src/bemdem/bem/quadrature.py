"""Quadrature rules for boundary integrals.

Gauss-Legendre rules integrate the regular kernels; a Gauss rule for the weight
``-ln(s)`` on (0, 1) integrates the weakly singular ``ln r`` part of the Kelvin
displacement kernel exactly for polynomial densities (Stroud & Secrest, *Gaussian
Quadrature Formulas*, 1966, table 5).  The Gauss-log rule is built here from the
recurrence of its orthogonal polynomials, computed by a discretised Stieltjes
procedure (Gautschi, *Orthogonal Polynomials: Computation and Approximation*, 2004,
section 2.2), so that no table is copied in.
"""

from functools import cache

import numpy as np
from scipy.linalg import eigh_tridiagonal

__all__ = ["gauss_legendre", "gauss_log", "gauss_table"]


@cache
def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points and weights of the ``n``-point Gauss-Legendre rule on [-1, 1]."""
    x, w = np.polynomial.legendre.leggauss(n)
    return x, w


@cache
def gauss_log(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points ``s_k`` and weights ``w_k`` with ``sum w_k f(s_k) = int_0^1 f(s) (-ln s) ds``.

    Exact for polynomials ``f`` of degree ``2n - 1``.  The weight is discretised by
    Gauss-Legendre rules on the dyadic intervals ``[2^-(j+1), 2^-j]`` (on each of which
    ``ln s`` is analytic), then the three-term recurrence of the orthogonal polynomials
    is found by the Stieltjes procedure and the rule by Golub-Welsch.
    """
    xg, wg = gauss_legendre(30)
    s_parts, w_parts = [], []
    for j in range(80):
        lo, hi = 2.0 ** -(j + 1), 2.0**-j
        s = 0.5 * (hi - lo) * xg + 0.5 * (hi + lo)
        s_parts.append(s)
        w_parts.append(0.5 * (hi - lo) * wg * -np.log(s))
    s = np.concatenate(s_parts)
    w = np.concatenate(w_parts)
    alpha = np.zeros(n)
    beta = np.zeros(n)
    p_prev = np.zeros_like(s)
    p = np.ones_like(s)
    norm_prev = 1.0
    for k in range(n):
        norm = np.sum(w * p * p)
        alpha[k] = np.sum(w * s * p * p) / norm
        beta[k] = norm / norm_prev if k > 0 else norm
        p_next = (s - alpha[k]) * p - (beta[k] if k > 0 else 0.0) * p_prev
        p_prev, p, norm_prev = p, p_next, norm
    nodes, vecs = eigh_tridiagonal(alpha, np.sqrt(beta[1:]))
    weights = beta[0] * vecs[0, :] ** 2
    return nodes, weights


@cache
def gauss_table(nmax: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre rules of 1..nmax points packed as rows ``[nmax + 1, nmax]``.

    Row ``n`` holds the ``n``-point rule, padded with zeros; the kernels pick a row by
    the distance-to-length ratio of the element piece they integrate.
    """
    xs = np.zeros((nmax + 1, nmax))
    ws = np.zeros((nmax + 1, nmax))
    for n in range(1, nmax + 1):
        x, w = gauss_legendre(n)
        xs[n, :n] = x
        ws[n, :n] = w
    return xs, ws
