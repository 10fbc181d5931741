r"""Kirsch solution: circular hole in an infinite plate under uniform far-field stress.

A traction-free circular hole of radius ``a`` centred at ``c`` is excavated in an infinite,
linear elastic, isotropic plate that carries a uniform in-situ stress
``(sxx, syy, sxy)`` (any values, shear included; tension positive).  With the mean and
deviatoric parts

.. math::

    p = \tfrac12 (s_{xx} + s_{yy}), \qquad q_c = \tfrac12 (s_{xx} - s_{yy}), \qquad
    q_s = s_{xy},

and ``theta`` measured counter-clockwise from the x axis about the centre, the total stress
at ``r >= a`` is

.. math::

    \sigma_{rr} &= p\,(1 - a^2/r^2)
        + (q_c \cos 2\theta + q_s \sin 2\theta)(1 - 4a^2/r^2 + 3a^4/r^4) \\
    \sigma_{\theta\theta} &= p\,(1 + a^2/r^2)
        - (q_c \cos 2\theta + q_s \sin 2\theta)(1 + 3a^4/r^4) \\
    \sigma_{r\theta} &= (-q_c \sin 2\theta + q_s \cos 2\theta)(1 + 2a^2/r^2 - 3a^4/r^4)

and the displacement induced by the excavation (the displacement of the pre-stressed,
uniformly strained plate removed, so that it decays like ``1/r``) is

.. math::

    u_r &= \frac{a^2}{4 G r}\Big[2p + 2\big((\kappa + 1) - a^2/r^2\big)
        (q_c \cos 2\theta + q_s \sin 2\theta)\Big] \\
    u_\theta &= -\frac{a^2}{4 G r}\big[(\kappa - 1) + a^2/r^2\big]\,
        2\,(q_c \sin 2\theta - q_s \cos 2\theta)

with ``G`` the shear modulus and ``kappa`` the Kolosov constant (``3 - 4 nu`` in plane
strain, ``(3 - nu)/(1 + nu)`` in plane stress).

Source: J. C. Jaeger, N. G. W. Cook and R. W. Zimmerman, *Fundamentals of Rock Mechanics*,
4th ed., Blackwell, 2007, chapter 8 (circular hole in a plate under biaxial far-field
stress; the displacements there carry ``4(1 - nu) = kappa + 1`` and
``2(1 - 2 nu) = kappa - 1``), rewritten here tension-positive and, by rotating the
principal-stress solution, for a far-field stress with a shear component.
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
    "kirsch_stress",
    "kirsch_polar_stress",
    "kirsch_displacement",
    "kirsch_polar_displacement",
]

# Points closer to the centre than radius * (1 - _INSIDE_TOL) are inside the hole.
_INSIDE_TOL = 1e-10


def _setup(points, center, radius):
    pts = as_points(points)
    c0 = as_vector(center, "center")
    a = float(radius)
    if not np.isfinite(a) or a <= 0.0:
        raise ValueError(f"radius must be finite and > 0, got {radius!r}")
    r, c, s = polar(pts, c0)
    inside = r < a * (1.0 - _INSIDE_TOL)
    r_safe = np.where(inside, a, r)
    # cos 2theta, sin 2theta
    c2 = c * c - s * s
    s2 = 2.0 * c * s
    return a, r_safe, c, s, c2, s2, inside


def kirsch_polar_stress(
    points: np.ndarray,
    center: np.ndarray,
    radius: float,
    sxx: float,
    syy: float,
    sxy: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Total polar stress around a traction-free circular hole (Kirsch).

    .. math::

        \sigma_{rr} &= p\,(1 - a^2/r^2)
            + (q_c \cos 2\theta + q_s \sin 2\theta)(1 - 4a^2/r^2 + 3a^4/r^4) \\
        \sigma_{\theta\theta} &= p\,(1 + a^2/r^2)
            - (q_c \cos 2\theta + q_s \sin 2\theta)(1 + 3a^4/r^4) \\
        \sigma_{r\theta} &= (-q_c \sin 2\theta + q_s \cos 2\theta)(1 + 2a^2/r^2 - 3a^4/r^4)

    with ``p = (sxx + syy)/2``, ``q_c = (sxx - syy)/2``, ``q_s = sxy``
    (Jaeger, Cook & Zimmerman, *Fundamentals of Rock Mechanics*, 4th ed., 2007, ch. 8).

    Parameters
    ----------
    points : array_like, shape [n, 2]
        Field points [m].
    center : array_like, shape [2]
        Centre of the hole [m].
    radius : float
        Hole radius ``a`` [m].
    sxx, syy, sxy : float
        Uniform far-field (in-situ) stress [Pa], tension positive.

    Returns
    -------
    srr, stt, srt : ndarray, shape [n]
        Radial, hoop and shear stress about the centre, ``theta`` counter-clockwise from
        the x axis.  NaN at points inside the hole (``r < a``).
    """
    a, r, _, _, c2, s2, inside = _setup(points, center, radius)
    p = 0.5 * (float(sxx) + float(syy))
    qc = 0.5 * (float(sxx) - float(syy))
    qs = float(sxy)
    rho2 = (a / r) ** 2
    rho4 = rho2 * rho2
    dev = qc * c2 + qs * s2
    dev_t = -qc * s2 + qs * c2
    srr = p * (1.0 - rho2) + dev * (1.0 - 4.0 * rho2 + 3.0 * rho4)
    stt = p * (1.0 + rho2) - dev * (1.0 + 3.0 * rho4)
    srt = dev_t * (1.0 + 2.0 * rho2 - 3.0 * rho4)
    for comp in (srr, stt, srt):
        comp[inside] = np.nan
    return srr, stt, srt


def kirsch_stress(
    points: np.ndarray,
    center: np.ndarray,
    radius: float,
    sxx: float,
    syy: float,
    sxy: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Total cartesian stress around a traction-free circular hole (Kirsch).

    The polar components of :func:`kirsch_polar_stress` rotated to x, y:

    .. math::

        \sigma_{xx} &= \sigma_{rr}\cos^2\theta + \sigma_{\theta\theta}\sin^2\theta
            - 2\sigma_{r\theta}\sin\theta\cos\theta \\
        \sigma_{yy} &= \sigma_{rr}\sin^2\theta + \sigma_{\theta\theta}\cos^2\theta
            + 2\sigma_{r\theta}\sin\theta\cos\theta \\
        \sigma_{xy} &= (\sigma_{rr} - \sigma_{\theta\theta})\sin\theta\cos\theta
            + \sigma_{r\theta}(\cos^2\theta - \sin^2\theta)

    Source: Jaeger, Cook & Zimmerman, *Fundamentals of Rock Mechanics*, 4th ed., 2007,
    ch. 8.

    Parameters
    ----------
    points : array_like, shape [n, 2]
        Field points [m].
    center : array_like, shape [2]
        Centre of the hole [m].
    radius : float
        Hole radius ``a`` [m].
    sxx, syy, sxy : float
        Uniform far-field (in-situ) stress [Pa], tension positive.

    Returns
    -------
    sxx, syy, sxy : ndarray, shape [n]
        Total stress (in-situ plus induced) [Pa].  NaN inside the hole (``r < a``).
    """
    srr, stt, srt = kirsch_polar_stress(points, center, radius, sxx, syy, sxy)
    _, _, c, s, _, _, _ = _setup(points, center, radius)
    return polar_to_cartesian_stress(srr, stt, srt, c, s)


def kirsch_polar_displacement(
    points: np.ndarray,
    center: np.ndarray,
    radius: float,
    sxx: float,
    syy: float,
    sxy: float,
    E: float,
    nu: float,
    plane: str = "strain",
) -> tuple[np.ndarray, np.ndarray]:
    r"""Displacement induced by excavating a circular hole in a pre-stressed plate (Kirsch).

    .. math::

        u_r &= \frac{a^2}{4 G r}\Big[2p + 2\big((\kappa + 1) - a^2/r^2\big)
            (q_c \cos 2\theta + q_s \sin 2\theta)\Big] \\
        u_\theta &= -\frac{a^2}{4 G r}\big[(\kappa - 1) + a^2/r^2\big]\,
            2\,(q_c \sin 2\theta - q_s \cos 2\theta)

    with ``p = (sxx + syy)/2``, ``q_c = (sxx - syy)/2``, ``q_s = sxy``,
    ``G = E / (2 (1 + nu))`` and ``kappa = 3 - 4 nu`` (plane strain) or
    ``(3 - nu)/(1 + nu)`` (plane stress).  This is the total displacement minus that of
    the uniformly stressed plate without the hole, so it decays like ``1/r`` and carries
    no rigid-body motion.  Source: Jaeger, Cook & Zimmerman, *Fundamentals of Rock
    Mechanics*, 4th ed., 2007, ch. 8 (compression positive there).

    Parameters
    ----------
    points : array_like, shape [n, 2]
        Field points [m].
    center : array_like, shape [2]
        Centre of the hole [m].
    radius : float
        Hole radius ``a`` [m].
    sxx, syy, sxy : float
        Uniform far-field (in-situ) stress [Pa], tension positive.
    E : float
        Young's modulus [Pa].
    nu : float
        Poisson's ratio.
    plane : {"strain", "stress"}, default "strain"
        Plane strain or plane stress.

    Returns
    -------
    u_r, u_t : ndarray, shape [n]
        Radial and hoop induced displacement [m].  NaN inside the hole (``r < a``).
    """
    G, _, kappa = elastic_constants(E, nu, plane)
    a, r, _, _, c2, s2, inside = _setup(points, center, radius)
    p = 0.5 * (float(sxx) + float(syy))
    qc = 0.5 * (float(sxx) - float(syy))
    qs = float(sxy)
    rho2 = (a / r) ** 2
    pre = a * a / (4.0 * G * r)
    u_r = pre * (2.0 * p + 2.0 * ((kappa + 1.0) - rho2) * (qc * c2 + qs * s2))
    u_t = -pre * ((kappa - 1.0) + rho2) * 2.0 * (qc * s2 - qs * c2)
    u_r[inside] = np.nan
    u_t[inside] = np.nan
    return u_r, u_t


def kirsch_displacement(
    points: np.ndarray,
    center: np.ndarray,
    radius: float,
    sxx: float,
    syy: float,
    sxy: float,
    E: float,
    nu: float,
    plane: str = "strain",
) -> np.ndarray:
    r"""Cartesian displacement induced by excavating a circular hole (Kirsch).

    The polar components of :func:`kirsch_polar_displacement` rotated to x, y:
    ``u_x = u_r cos(theta) - u_t sin(theta)``, ``u_y = u_r sin(theta) + u_t cos(theta)``.
    Adding the displacement of the uniform in-situ field (the strain
    ``hooke_strain(sxx, syy, sxy, E, nu, plane)`` times position) gives a displacement
    whose stress is :func:`kirsch_stress`.  Source: Jaeger, Cook & Zimmerman,
    *Fundamentals of Rock Mechanics*, 4th ed., 2007, ch. 8.

    Parameters
    ----------
    points : array_like, shape [n, 2]
        Field points [m].
    center : array_like, shape [2]
        Centre of the hole [m].
    radius : float
        Hole radius ``a`` [m].
    sxx, syy, sxy : float
        Uniform far-field (in-situ) stress [Pa], tension positive.
    E : float
        Young's modulus [Pa].
    nu : float
        Poisson's ratio.
    plane : {"strain", "stress"}, default "strain"
        Plane strain or plane stress.

    Returns
    -------
    u : ndarray, shape [n, 2]
        Induced displacement [m].  NaN inside the hole (``r < a``).
    """
    u_r, u_t = kirsch_polar_displacement(points, center, radius, sxx, syy, sxy, E, nu, plane)
    _, _, c, s, _, _, _ = _setup(points, center, radius)
    return polar_to_cartesian_vector(u_r, u_t, c, s)
