r"""Kelvin solution: point force in an infinite elastic plane (2D fundamental solution).

A force ``f`` (per unit thickness, [N/m]) acts at the source point ``xi`` of an infinite,
linear elastic, isotropic plane.  With ``r = |x - xi|`` and ``r_{,i} = (x_i - xi_i)/r``
(the direction from the source to the field point ``x``), the displacement is
``u_i = U_ij f_j`` with

.. math::

    U_{ij} = \frac{1}{8 \pi G (1 - \nu)}
        \left[ -(3 - 4\nu) \ln r \, \delta_{ij} + r_{,i} r_{,j} \right]

and the stress ``sigma_ij = S_kij f_k`` with

.. math::

    \sigma_{ij} = -\frac{f_k}{4 \pi (1 - \nu) r}
        \left[ (1 - 2\nu)(\delta_{ki} r_{,j} + \delta_{kj} r_{,i} - \delta_{ij} r_{,k})
        + 2 r_{,i} r_{,j} r_{,k} \right].

The sign of the stress is the one obtained by applying Hooke's law to the gradient of
``U_ij f_j`` (the field stress of a force acting *on* the body at ``xi``): the tractions
``sigma n`` on a circle about the source, with the normal pointing away from it, sum to
``-f``, balancing the applied force.  The additive constant of ``ln r`` (here ``r`` in
metres) is arbitrary; changing it adds a rigid translation.  Plane stress replaces ``nu``
by ``nu / (1 + nu)`` at unchanged ``G`` (so ``3 - 4 nu`` becomes the plane-stress
Kolosov constant ``(3 - nu)/(1 + nu)``).

Source: C. A. Brebbia, J. C. F. Telles and L. C. Wrobel, *Boundary Element Techniques:
Theory and Applications in Engineering*, Springer, 1984, chapter 5 (elastostatics:
fundamental solution ``u*`` and the stress kernel ``D``).
"""

from __future__ import annotations

import numpy as np

from ._elastic import as_points, as_vector, elastic_constants

__all__ = ["kelvin_displacement", "kelvin_stress"]


def _geometry(points, source):
    d = as_points(points) - as_vector(source, "source")
    r = np.hypot(d[:, 0], d[:, 1])
    at_source = r == 0.0
    r_safe = np.where(at_source, 1.0, r)
    return r_safe, d[:, 0] / r_safe, d[:, 1] / r_safe, at_source


def kelvin_displacement(
    points: np.ndarray,
    source: np.ndarray,
    force: np.ndarray,
    E: float,
    nu: float,
    plane: str = "strain",
) -> np.ndarray:
    r"""Displacement due to a point force in an infinite plane (Kelvin).

    .. math::

        u_i = \frac{1}{8 \pi G (1 - \nu)}
            \left[ -(3 - 4\nu) \ln r \, f_i + r_{,i} \, r_{,j} f_j \right]

    with ``r_{,i} = (x_i - xi_i) / r`` and ``nu`` replaced by ``nu / (1 + nu)`` in plane
    stress.  Source: Brebbia, Telles & Wrobel, *Boundary Element Techniques*, 1984, ch. 5.

    Parameters
    ----------
    points : array_like, shape [n, 2]
        Field points ``x`` [m].
    source : array_like, shape [2]
        Load point ``xi`` [m].
    force : array_like, shape [2]
        Point force ``f`` [N/m] (per unit thickness).
    E : float
        Young's modulus [Pa].
    nu : float
        Poisson's ratio.
    plane : {"strain", "stress"}, default "strain"
        Plane strain or plane stress.

    Returns
    -------
    u : ndarray, shape [n, 2]
        Displacement [m]; the additive constant of ``ln r`` (``r`` in metres) is a rigid
        translation.  NaN at the source point, where the solution is singular.
    """
    G, nu_eff, kappa = elastic_constants(E, nu, plane)
    f = as_vector(force, "force")
    r, rx, ry, at_source = _geometry(points, source)
    c1 = 1.0 / (8.0 * np.pi * G * (1.0 - nu_eff))
    log_r = np.log(r)
    rf = rx * f[0] + ry * f[1]
    u = c1 * np.column_stack((-kappa * log_r * f[0] + rx * rf, -kappa * log_r * f[1] + ry * rf))
    u[at_source] = np.nan
    return u


def kelvin_stress(
    points: np.ndarray,
    source: np.ndarray,
    force: np.ndarray,
    E: float,
    nu: float,
    plane: str = "strain",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Stress due to a point force in an infinite plane (Kelvin).

    .. math::

        \sigma_{ij} = -\frac{1}{4 \pi (1 - \nu) r}
            \left[ (1 - 2\nu)(f_i r_{,j} + f_j r_{,i} - \delta_{ij} r_{,k} f_k)
            + 2 r_{,i} r_{,j} r_{,k} f_k \right]

    i.e. Hooke's law applied to the gradient of :func:`kelvin_displacement` (``nu``
    replaced by ``nu / (1 + nu)`` in plane stress; ``E`` does not enter).  Source:
    Brebbia, Telles & Wrobel, *Boundary Element Techniques*, 1984, ch. 5 (kernel ``D``).

    Parameters
    ----------
    points : array_like, shape [n, 2]
        Field points ``x`` [m].
    source : array_like, shape [2]
        Load point ``xi`` [m].
    force : array_like, shape [2]
        Point force ``f`` [N/m] (per unit thickness).
    E : float
        Young's modulus [Pa] (checked, not used: the stress depends on ``nu`` only).
    nu : float
        Poisson's ratio.
    plane : {"strain", "stress"}, default "strain"
        Plane strain or plane stress.

    Returns
    -------
    sxx, syy, sxy : ndarray, shape [n]
        Stress [Pa], tension positive.  NaN at the source point.
    """
    _, nu_eff, _ = elastic_constants(E, nu, plane)
    f = as_vector(force, "force")
    r, rx, ry, at_source = _geometry(points, source)
    c2 = -1.0 / (4.0 * np.pi * (1.0 - nu_eff) * r)
    m = 1.0 - 2.0 * nu_eff
    rf = rx * f[0] + ry * f[1]
    sxx = c2 * (m * (2.0 * f[0] * rx - rf) + 2.0 * rx * rx * rf)
    syy = c2 * (m * (2.0 * f[1] * ry - rf) + 2.0 * ry * ry * rf)
    sxy = c2 * (m * (f[0] * ry + f[1] * rx) + 2.0 * rx * ry * rf)
    for comp in (sxx, syy, sxy):
        comp[at_source] = np.nan
    return sxx, syy, sxy
