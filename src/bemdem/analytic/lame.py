r"""Lamé solution: thick-walled cylinder (annulus) under internal and external pressure.

An annulus ``a <= r <= b`` centred at ``c`` carries a uniform pressure ``p_inner`` on
``r = a`` and ``p_outer`` on ``r = b`` (pressures positive when compressive, pushing on the
surface; stresses tension positive).  The stress is axisymmetric,

.. math::

    \sigma_{rr} = A - \frac{B}{r^2}, \qquad \sigma_{\theta\theta} = A + \frac{B}{r^2},
    \qquad \sigma_{r\theta} = 0,

    A = \frac{p_{in} a^2 - p_{out} b^2}{b^2 - a^2}, \qquad
    B = \frac{(p_{in} - p_{out})\, a^2 b^2}{b^2 - a^2},

so that ``sigma_rr(a) = -p_inner`` and ``sigma_rr(b) = -p_outer``, and the displacement is
purely radial,

.. math::

    u_r = \frac{(1 - 2\nu^*)\, A\, r + B / r}{2 G},

with ``G = E / (2 (1 + nu))`` and ``nu* = nu`` (plane strain) or ``nu / (1 + nu)`` (plane
stress).  ``outer = inf`` gives the pressurised hole in an infinite medium with far-field
pressure ``p_outer`` (``A = -p_outer``, ``B = (p_inner - p_outer) a^2``).  The
displacement carries no rigid-body motion (``u`` vanishes at ``r = 0`` if extended).

Source: S. P. Timoshenko and J. N. Goodier, *Theory of Elasticity*, 3rd ed., McGraw-Hill,
1970, chapter 4 (stress distributions symmetrical about an axis; thick-walled cylinder
under uniform pressure).
"""

from __future__ import annotations

import numpy as np

from ._elastic import (
    as_points,
    as_vector,
    elastic_constants,
    polar,
    polar_to_cartesian_stress,
    polar_to_cartesian_vector,
)

__all__ = [
    "lame_polar_stress",
    "lame_stress",
    "lame_radial_displacement",
    "lame_displacement",
]

# Radii outside [inner (1 - tol), outer (1 + tol)] are outside the annulus.
_OUTSIDE_TOL = 1e-10


def _coefficients(inner: float, outer: float, p_inner: float, p_outer: float):
    a = float(inner)
    b = float(outer)
    if not np.isfinite(a) or a <= 0.0:
        raise ValueError(f"inner radius must be finite and > 0, got {inner!r}")
    if not b > a:
        raise ValueError(f"outer radius must exceed inner radius {a!r}, got {outer!r}")
    p_in = float(p_inner)
    p_out = float(p_outer)
    if np.isinf(b):
        return a, b, -p_out, (p_in - p_out) * a * a
    d = b * b - a * a
    A = (p_in * a * a - p_out * b * b) / d
    B = (p_in - p_out) * a * a * b * b / d
    return a, b, A, B


def _radii(r: np.ndarray, a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    outside = (r < a * (1.0 - _OUTSIDE_TOL)) | (r > b * (1.0 + _OUTSIDE_TOL))
    return np.where(outside, a, r), outside


def lame_polar_stress(
    r: np.ndarray,
    inner: float,
    outer: float,
    p_inner: float,
    p_outer: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Polar stress in a thick-walled cylinder under pressure (Lamé).

    .. math::

        \sigma_{rr} = A - B/r^2, \quad \sigma_{\theta\theta} = A + B/r^2, \quad
        \sigma_{r\theta} = 0, \qquad
        A = \frac{p_{in} a^2 - p_{out} b^2}{b^2 - a^2}, \quad
        B = \frac{(p_{in} - p_{out}) a^2 b^2}{b^2 - a^2}

    Source: Timoshenko & Goodier, *Theory of Elasticity*, 3rd ed., 1970, ch. 4.

    Parameters
    ----------
    r : array_like, shape [n]
        Radii [m], ``inner <= r <= outer``.
    inner, outer : float
        Inner radius ``a`` and outer radius ``b > a`` [m]; ``outer`` may be ``inf``.
    p_inner, p_outer : float
        Pressure on ``r = a`` and on ``r = b`` (or at infinity) [Pa], compressive positive.

    Returns
    -------
    srr, stt, srt : ndarray, shape [n]
        Radial, hoop and shear stress [Pa], tension positive.  NaN outside the annulus.
    """
    a, b, A, B = _coefficients(inner, outer, p_inner, p_outer)
    rr = np.atleast_1d(np.asarray(r, dtype=np.float64))
    if rr.ndim != 1:
        raise ValueError(f"r must have shape [n], got {np.shape(r)}")
    rs, outside = _radii(rr, a, b)
    srr = A - B / rs**2
    stt = A + B / rs**2
    srt = np.zeros_like(rs)
    for comp in (srr, stt, srt):
        comp[outside] = np.nan
    return srr, stt, srt


def lame_stress(
    points: np.ndarray,
    center: np.ndarray,
    inner: float,
    outer: float,
    p_inner: float,
    p_outer: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Cartesian stress in a thick-walled cylinder under pressure (Lamé).

    :func:`lame_polar_stress` rotated to x, y:
    ``sxx = srr cos^2 + stt sin^2``, ``syy = srr sin^2 + stt cos^2``,
    ``sxy = (srr - stt) sin cos``.  Source: Timoshenko & Goodier, *Theory of Elasticity*,
    3rd ed., 1970, ch. 4.

    Parameters
    ----------
    points : array_like, shape [n, 2]
        Field points [m].
    center : array_like, shape [2]
        Centre of the annulus [m].
    inner, outer : float
        Inner radius ``a`` and outer radius ``b > a`` [m]; ``outer`` may be ``inf``.
    p_inner, p_outer : float
        Pressure on ``r = a`` and on ``r = b`` [Pa], compressive positive.

    Returns
    -------
    sxx, syy, sxy : ndarray, shape [n]
        Stress [Pa], tension positive.  NaN outside the annulus.
    """
    r, c, s = polar(as_points(points), as_vector(center, "center"))
    srr, stt, srt = lame_polar_stress(r, inner, outer, p_inner, p_outer)
    return polar_to_cartesian_stress(srr, stt, srt, c, s)


def lame_radial_displacement(
    r: np.ndarray,
    inner: float,
    outer: float,
    p_inner: float,
    p_outer: float,
    E: float,
    nu: float,
    plane: str = "strain",
) -> np.ndarray:
    r"""Radial displacement of a thick-walled cylinder under pressure (Lamé).

    .. math::

        u_r = \frac{(1 - 2\nu^*) A r + B / r}{2 G}

    with ``A``, ``B`` as in :func:`lame_polar_stress`, ``G = E / (2 (1 + nu))`` and
    ``nu* = nu`` (plane strain) or ``nu / (1 + nu)`` (plane stress).  Source: Timoshenko
    & Goodier, *Theory of Elasticity*, 3rd ed., 1970, ch. 4.

    Parameters
    ----------
    r : array_like, shape [n]
        Radii [m], ``inner <= r <= outer``.
    inner, outer : float
        Inner radius ``a`` and outer radius ``b > a`` [m]; ``outer`` may be ``inf``.
    p_inner, p_outer : float
        Pressure on ``r = a`` and on ``r = b`` [Pa], compressive positive.
    E : float
        Young's modulus [Pa].
    nu : float
        Poisson's ratio.
    plane : {"strain", "stress"}, default "strain"
        Plane strain or plane stress.

    Returns
    -------
    u_r : ndarray, shape [n]
        Radial displacement [m], outward positive.  NaN outside the annulus.
    """
    G, nu_eff, _ = elastic_constants(E, nu, plane)
    a, b, A, B = _coefficients(inner, outer, p_inner, p_outer)
    rr = np.atleast_1d(np.asarray(r, dtype=np.float64))
    if rr.ndim != 1:
        raise ValueError(f"r must have shape [n], got {np.shape(r)}")
    rs, outside = _radii(rr, a, b)
    u_r = ((1.0 - 2.0 * nu_eff) * A * rs + B / rs) / (2.0 * G)
    u_r[outside] = np.nan
    return u_r


def lame_displacement(
    points: np.ndarray,
    center: np.ndarray,
    inner: float,
    outer: float,
    p_inner: float,
    p_outer: float,
    E: float,
    nu: float,
    plane: str = "strain",
) -> np.ndarray:
    r"""Cartesian displacement of a thick-walled cylinder under pressure (Lamé).

    ``u = u_r(r) (cos(theta), sin(theta))`` with ``u_r`` from
    :func:`lame_radial_displacement`.  Source: Timoshenko & Goodier, *Theory of
    Elasticity*, 3rd ed., 1970, ch. 4.

    Parameters
    ----------
    points : array_like, shape [n, 2]
        Field points [m].
    center : array_like, shape [2]
        Centre of the annulus [m].
    inner, outer : float
        Inner radius ``a`` and outer radius ``b > a`` [m]; ``outer`` may be ``inf``.
    p_inner, p_outer : float
        Pressure on ``r = a`` and on ``r = b`` [Pa], compressive positive.
    E : float
        Young's modulus [Pa].
    nu : float
        Poisson's ratio.
    plane : {"strain", "stress"}, default "strain"
        Plane strain or plane stress.

    Returns
    -------
    u : ndarray, shape [n, 2]
        Displacement [m].  NaN outside the annulus.
    """
    r, c, s = polar(as_points(points), as_vector(center, "center"))
    u_r = lame_radial_displacement(r, inner, outer, p_inner, p_outer, E, nu, plane)
    return polar_to_cartesian_vector(u_r, np.zeros_like(u_r), c, s)
