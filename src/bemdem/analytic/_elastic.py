"""Private helpers shared by the closed-form solutions: argument checks and elastic constants.

Plane stress is handled by the usual substitution of an effective Poisson ratio
``nu* = nu / (1 + nu)`` at unchanged shear modulus ``G = E / (2 (1 + nu))``, so that every
formula can be written once in its plane-strain form.
"""

from __future__ import annotations

import numpy as np

__all__: list[str] = []

_PLANES = ("strain", "stress")


def check_plane(plane: str) -> str:
    """Return ``plane`` if it is ``"strain"`` or ``"stress"``, else raise ``ValueError``."""
    if plane not in _PLANES:
        raise ValueError(f"plane must be 'strain' or 'stress', got {plane!r}")
    return plane


def elastic_constants(E: float, nu: float, plane: str = "strain") -> tuple[float, float, float]:
    """Shear modulus, effective Poisson ratio and Kolosov constant.

    Parameters
    ----------
    E : float
        Young's modulus [Pa], > 0.
    nu : float
        Poisson's ratio, -1 < nu < 0.5.
    plane : {"strain", "stress"}
        Plane strain or plane stress.

    Returns
    -------
    G : float
        Shear modulus ``E / (2 (1 + nu))`` (the same in both cases).
    nu_eff : float
        ``nu`` (plane strain) or ``nu / (1 + nu)`` (plane stress).
    kappa : float
        Kolosov constant ``3 - 4 nu_eff``, i.e. ``3 - 4 nu`` (plane strain) or
        ``(3 - nu) / (1 + nu)`` (plane stress).
    """
    check_plane(plane)
    E = float(E)
    nu = float(nu)
    if not np.isfinite(E) or E <= 0.0:
        raise ValueError(f"Young's modulus E must be finite and > 0, got {E!r}")
    if not (-1.0 < nu < 0.5):
        raise ValueError(f"Poisson's ratio nu must satisfy -1 < nu < 0.5, got {nu!r}")
    G = E / (2.0 * (1.0 + nu))
    nu_eff = nu if plane == "strain" else nu / (1.0 + nu)
    kappa = 3.0 - 4.0 * nu_eff
    return G, nu_eff, kappa


def as_points(points: object) -> np.ndarray:
    """Points as a float64 array of shape [n, 2]; a single point [2] becomes [1, 2]."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim == 1:
        pts = pts.reshape(1, -1)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape [n, 2], got {np.shape(points)}")
    return pts


def as_vector(value: object, name: str) -> np.ndarray:
    """A 2-vector (centre, source, force, translation) as a float64 array of shape [2]."""
    vec = np.asarray(value, dtype=np.float64)
    if vec.shape != (2,):
        raise ValueError(f"{name} must have shape [2], got {np.shape(value)}")
    return vec


def polar(points: np.ndarray, center: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance ``r`` and ``cos(theta)``, ``sin(theta)`` of ``points`` about ``center``.

    ``theta`` is measured from the x axis, counter-clockwise.  At ``r == 0`` the direction
    is undefined and ``(cos, sin) = (1, 0)`` is returned.
    """
    d = points - center
    r = np.hypot(d[:, 0], d[:, 1])
    safe = np.where(r > 0.0, r, 1.0)
    c = np.where(r > 0.0, d[:, 0] / safe, 1.0)
    s = np.where(r > 0.0, d[:, 1] / safe, 0.0)
    return r, c, s


def polar_to_cartesian_stress(
    srr: np.ndarray, stt: np.ndarray, srt: np.ndarray, c: np.ndarray, s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotate polar stress components (about an angle with cosine ``c``, sine ``s``)."""
    cc, ss, cs = c * c, s * s, c * s
    sxx = srr * cc + stt * ss - 2.0 * srt * cs
    syy = srr * ss + stt * cc + 2.0 * srt * cs
    sxy = (srr - stt) * cs + srt * (cc - ss)
    return sxx, syy, sxy


def polar_to_cartesian_vector(
    ur: np.ndarray, ut: np.ndarray, c: np.ndarray, s: np.ndarray
) -> np.ndarray:
    """Cartesian [n, 2] vector from its radial and hoop components."""
    return np.column_stack((ur * c - ut * s, ur * s + ut * c))


def cartesian_to_polar_vector(u: np.ndarray, c: np.ndarray, s: np.ndarray
                              ) -> tuple[np.ndarray, np.ndarray]:
    """Radial and hoop components of vectors ``u`` [n, 2] at angles (cos ``c``, sin ``s``)."""
    return u[:, 0] * c + u[:, 1] * s, -u[:, 0] * s + u[:, 1] * c


def cartesian_to_polar_stress(stress: np.ndarray, c: np.ndarray, s: np.ndarray
                              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``sigma_rr, sigma_tt, sigma_rt`` of stresses [n, 3] (xx, yy, xy) at angles (cos ``c``,
    sin ``s``); the inverse of :func:`polar_to_cartesian_stress`."""
    sxx, syy, sxy = stress[:, 0], stress[:, 1], stress[:, 2]
    cc, ss, cs = c * c, s * s, c * s
    return (sxx * cc + syy * ss + 2.0 * sxy * cs, sxx * ss + syy * cc - 2.0 * sxy * cs,
            (syy - sxx) * cs + sxy * (cc - ss))
