"""Measures of an excavated opening: wall displacements, the ground reaction curve, damage.

Displacements of the wall are those of the wall discs (the discs that were bonded to the
ones removed), radial ``u_r = u . (x - c) / |x - c|`` at each disc's centre, compared with
Kirsch's solution at the same points (the opening taken as the circle of the model).  The
error of a set of points is given relative to the largest Kirsch value among them
(``max |u - u_K| / max |u_K|``), so that points where the analytic value is small (the
springline under a vertical major stress with ``K0 = 0.5``) do not inflate it; the
per-point relative errors are reported beside it.
"""

from __future__ import annotations

import numpy as np

from bemdem.analytic import cartesian_to_polar_stress, cartesian_to_polar_vector
from bemdem.analytic import polar as _polar
from bemdem.analytic.kirsch import kirsch_polar_displacement

__all__ = ["POINTS", "polar", "wall_displacements", "hoop_stress", "kirsch_wall", "wall_error",
           "points_at_angles"]

#: the named wall points of a tunnel and their angle from +x, degrees
POINTS = {"springline_right": 0.0, "crown": 90.0, "springline_left": 180.0, "invert": 270.0}


def polar(points: np.ndarray, center) -> tuple[np.ndarray, np.ndarray]:
    """Radius and angle (rad, from +x) of ``points`` [n, 2] about ``center``."""
    r, c, s = _polar(np.asarray(points, float), np.asarray(center, float))
    return r, np.arctan2(s, c)


def wall_displacements(positions: np.ndarray, u: np.ndarray, center) -> np.ndarray:
    """Radial displacement [n] of points ``positions`` with displacements ``u``, positive
    away from ``center``."""
    _, c, s = _polar(np.asarray(positions, float), np.asarray(center, float))
    return cartesian_to_polar_vector(np.asarray(u, float), c, s)[0]


def hoop_stress(stress: np.ndarray, points: np.ndarray, center) -> np.ndarray:
    """``sigma_tt`` [n] of stresses [n, 3] (xx, yy, xy) at ``points`` about ``center``."""
    _, c, s = _polar(np.asarray(points, float), np.asarray(center, float))
    return cartesian_to_polar_stress(np.asarray(stress, float), c, s)[1]


def kirsch_wall(positions: np.ndarray, center, radius: float, insitu, E: float, nu: float,
                plane: str = "strain") -> np.ndarray:
    """Kirsch's radial displacement [n] at ``positions`` (induced by the excavation); a
    point inside the opening's circle (a wall disc's centre can be, see
    :func:`bemdem.demfem.insitu.wall_offset`) takes the wall's value at its angle."""
    sxx, syy, sxy = (float(v) for v in insitu)
    c = np.asarray(center, float)
    p = np.asarray(positions, float)
    d = p - c
    rho = np.hypot(d[:, 0], d[:, 1])
    p = c + d * (np.maximum(rho, float(radius)) / rho)[:, None]
    ur, _ = kirsch_polar_displacement(p, c, float(radius), sxx, syy, sxy, E, nu, plane)
    return ur


def wall_error(ur: np.ndarray, ur_ref: np.ndarray) -> float:
    """``max |u_r - u_K| / max |u_K|`` over the points."""
    return float(np.abs(ur - ur_ref).max() / np.abs(ur_ref).max())


def points_at_angles(positions: np.ndarray, center, angles_deg, window_deg: float
                     ) -> list[np.ndarray]:
    """For each angle, the indices of ``positions`` within ``window_deg`` of it."""
    _, th = polar(positions, center)
    out = []
    for ang in angles_deg:
        dth = np.angle(np.exp(1j * (th - np.radians(ang))))
        sel = np.flatnonzero(np.abs(dth) <= np.radians(window_deg))
        if sel.size == 0:
            sel = np.array([int(np.argmin(np.abs(dth)))])
        out.append(sel)
    return out
