r"""Homogeneous states: uniform strain fields, Hooke's law in 2D and the uniaxial bar.

Hooke's law for plane strain, with Lamé constants ``lambda = 2 G nu / (1 - 2 nu)`` and
``G = E / (2 (1 + nu))`` and the tensorial shear strain ``e_xy = (du_x/dy + du_y/dx)/2``:

.. math::

    \sigma_{xx} = \lambda (e_{xx} + e_{yy}) + 2 G e_{xx}, \quad
    \sigma_{yy} = \lambda (e_{xx} + e_{yy}) + 2 G e_{yy}, \quad
    \sigma_{xy} = 2 G e_{xy}.

Plane stress uses the same expressions with ``nu`` replaced by ``nu* = nu / (1 + nu)`` at
unchanged ``G``, which gives ``sigma_xx = E / (1 - nu^2) (e_xx + nu e_yy)``.  The
out-of-plane stress (plane strain) or strain (plane stress) is not returned.

Source: S. P. Timoshenko and J. N. Goodier, *Theory of Elasticity*, 3rd ed., McGraw-Hill,
1970, chapters 1-2 (Hooke's law, plane stress and plane strain).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ._elastic import as_points, as_vector, elastic_constants

__all__ = [
    "uniform_strain_displacement",
    "hooke_stress",
    "hooke_strain",
    "BarSolution",
    "uniaxial_bar",
]


def uniform_strain_displacement(
    points: np.ndarray,
    strain_xx: float,
    strain_yy: float,
    strain_xy: float,
    rotation: float = 0.0,
    translation: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    r"""Displacement of a homogeneous deformation: ``u = (eps + W) x + u0``.

    .. math::

        u_x = e_{xx} x + e_{xy} y - \omega y + u_{0x}, \qquad
        u_y = e_{xy} x + e_{yy} y + \omega x + u_{0y}

    with ``eps`` the symmetric (tensorial) small strain and ``W = [[0, -omega],
    [omega, 0]]`` the infinitesimal rotation about the origin (counter-clockwise positive).

    Parameters
    ----------
    points : array_like, shape [n, 2]
        Points ``x`` [m], relative to the coordinate origin.
    strain_xx, strain_yy, strain_xy : float
        Strain components; ``strain_xy`` is the tensorial shear strain (half the
        engineering shear strain ``gamma_xy``).
    rotation : float, default 0
        Infinitesimal rigid rotation ``omega`` [rad].
    translation : array_like, shape [2], default (0, 0)
        Rigid translation ``u0`` [m].

    Returns
    -------
    u : ndarray, shape [n, 2]
        Displacement [m].
    """
    x = as_points(points)
    u0 = as_vector(translation, "translation")
    exx, eyy, exy, w = float(strain_xx), float(strain_yy), float(strain_xy), float(rotation)
    m = np.array([[exx, exy - w], [exy + w, eyy]])
    return x @ m.T + u0


def hooke_stress(
    exx: np.ndarray,
    eyy: np.ndarray,
    exy: np.ndarray,
    E: float,
    nu: float,
    plane: str = "strain",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""In-plane stress from in-plane strain by Hooke's law (isotropic, 2D).

    .. math::

        \sigma_{xx} = \lambda^* (e_{xx} + e_{yy}) + 2 G e_{xx}, \quad
        \sigma_{yy} = \lambda^* (e_{xx} + e_{yy}) + 2 G e_{yy}, \quad
        \sigma_{xy} = 2 G e_{xy},

    ``G = E / (2 (1 + nu))``, ``lambda* = 2 G nu* / (1 - 2 nu*)`` with ``nu* = nu`` (plane
    strain) or ``nu / (1 + nu)`` (plane stress).  Source: Timoshenko & Goodier, *Theory
    of Elasticity*, 3rd ed., 1970.

    Parameters
    ----------
    exx, eyy, exy : array_like
        Strain components (broadcast together); ``exy`` tensorial.
    E : float
        Young's modulus [Pa].
    nu : float
        Poisson's ratio.
    plane : {"strain", "stress"}, default "strain"
        Plane strain or plane stress.

    Returns
    -------
    sxx, syy, sxy : ndarray
        Stress [Pa], tension positive.
    """
    G, nu_eff, _ = elastic_constants(E, nu, plane)
    lam = 2.0 * G * nu_eff / (1.0 - 2.0 * nu_eff)
    exx, eyy, exy = np.broadcast_arrays(*(np.asarray(e, dtype=np.float64) for e in (exx, eyy, exy)))
    vol = lam * (exx + eyy)
    return vol + 2.0 * G * exx, vol + 2.0 * G * eyy, 2.0 * G * exy


def hooke_strain(
    sxx: np.ndarray,
    syy: np.ndarray,
    sxy: np.ndarray,
    E: float,
    nu: float,
    plane: str = "strain",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""In-plane strain from in-plane stress: the inverse of :func:`hooke_stress`.

    .. math::

        e_{xx} = \frac{\sigma_{xx} - \nu^* (\sigma_{xx} + \sigma_{yy})}{2 G}, \quad
        e_{yy} = \frac{\sigma_{yy} - \nu^* (\sigma_{xx} + \sigma_{yy})}{2 G}, \quad
        e_{xy} = \frac{\sigma_{xy}}{2 G},

    ``nu* = nu`` (plane strain) or ``nu / (1 + nu)`` (plane stress, where this is
    ``e_xx = (sigma_xx - nu sigma_yy) / E``).  Source: Timoshenko & Goodier, *Theory of
    Elasticity*, 3rd ed., 1970.

    Parameters
    ----------
    sxx, syy, sxy : array_like
        Stress components [Pa] (broadcast together), tension positive.
    E : float
        Young's modulus [Pa].
    nu : float
        Poisson's ratio.
    plane : {"strain", "stress"}, default "strain"
        Plane strain or plane stress.

    Returns
    -------
    exx, eyy, exy : ndarray
        Strain; ``exy`` tensorial.
    """
    G, nu_eff, _ = elastic_constants(E, nu, plane)
    sxx, syy, sxy = np.broadcast_arrays(*(np.asarray(s, dtype=np.float64) for s in (sxx, syy, sxy)))
    mean = nu_eff * (sxx + syy)
    return (sxx - mean) / (2.0 * G), (syy - mean) / (2.0 * G), sxy / (2.0 * G)


class BarSolution(NamedTuple):
    """Uniaxial bar solution returned by :func:`uniaxial_bar`."""

    tip_displacement: float
    """Axial displacement of the loaded end, ``F L / (E A)`` [m]."""
    stress: float
    """Uniform axial stress ``F / A`` [Pa]."""
    strain: float
    """Uniform axial strain ``F / (E A)``."""
    displacement: Callable[[np.ndarray], np.ndarray]
    """Axial displacement ``u(x) = F x / (E A)`` at positions ``x`` from the fixed end."""


def uniaxial_bar(length: float, area: float, E: float, force: float) -> BarSolution:
    r"""Prismatic bar fixed at ``x = 0`` and pulled by an axial end force at ``x = L``.

    .. math::

        \sigma = \frac{F}{A}, \qquad u(x) = \frac{F x}{E A}, \qquad
        u(L) = \frac{F L}{E A}

    (uniaxial stress, so only ``E`` enters).  For a 2D model per unit thickness pass the
    bar height as ``area`` and the force per unit thickness as ``force``.  Source:
    Timoshenko & Goodier, *Theory of Elasticity*, 3rd ed., 1970, ch. 1.

    Parameters
    ----------
    length : float
        Bar length ``L`` [m], > 0.
    area : float
        Cross-section area ``A`` [m^2] (or height [m] per unit thickness), > 0.
    E : float
        Young's modulus [Pa], > 0.
    force : float
        Axial end force ``F`` [N] (or [N/m] per unit thickness), tension positive.

    Returns
    -------
    BarSolution
        ``(tip_displacement, stress, strain, displacement)`` with ``displacement`` a
        vectorised function of ``x``.
    """
    L, A, E, F = float(length), float(area), float(E), float(force)
    for name, value in (("length", L), ("area", A), ("E", E)):
        if not np.isfinite(value) or value <= 0.0:
            raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    strain = F / (E * A)

    def displacement(x: np.ndarray) -> np.ndarray:
        return strain * np.asarray(x, dtype=np.float64)

    return BarSolution(
        tip_displacement=strain * L, stress=F / A, strain=strain, displacement=displacement
    )
