"""Measures of an excavated opening: wall displacements, damage, and Kirsch's solution.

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
from bemdem.analytic.kirsch import kirsch_polar_displacement, kirsch_stress
from bemdem.bem.interior import evaluate
from bemdem.bem.partner import BemPartner
from bemdem.runner.probes import demfem_probes

__all__ = ["POINTS", "polar", "wall_displacements", "hoop_stress", "kirsch_wall", "wall_error",
           "points_at_angles", "opening_circle", "opening_center", "wall_record",
           "kirsch_circle_mean", "damage_extent", "unbreakable", "kirsch_validation"]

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


def opening_circle(setup):
    """(center, radius) of a circular opening, or None."""
    reg = setup.excavation.region
    if reg.circle is None:
        return None
    cx, cy, _, r = reg.circle
    return np.array([cx, cy]), float(r)


def opening_center(setup) -> np.ndarray:
    """Centre of the opening: the circle's, or the outline's vertex mean."""
    reg = setup.excavation.region
    if reg.circle is not None:
        return np.array(reg.circle[:2])
    return reg.outer.mean(axis=0)


def _window(setup) -> float:
    """Half-width (degrees) of the arc a named wall point averages over: two disc
    diameters of the wall's mean radius, at least 3 degrees."""
    x = setup.sim.discs.x0[setup.excavation.wall]
    rho, _ = polar(x, opening_center(setup))
    r = float(np.mean(setup.sim.discs.radius[setup.excavation.wall]))
    return max(3.0, float(np.degrees(4 * r / rho.mean())))


def wall_record(setup) -> dict:
    """Radial wall displacement at the named points (mean over the wall discs within a
    window of two disc diameters of arc, at least 3 degrees)."""
    sim, exc = setup.sim, setup.excavation
    x = sim.discs.x0[exc.wall]
    u = sim.discs.u[exc.wall]
    c = opening_center(setup)
    ur = wall_displacements(x, u, c)
    out = {}
    for (name, ang), sel in zip(POINTS.items(), points_at_angles(x, c, POINTS.values(),
                                                                 _window(setup)), strict=True):
        out[name] = float(ur[sel].mean())
        out[f"{name}_angle"] = ang
    return out


def kirsch_circle_mean(centers: np.ndarray, radius: float, hole_center, a: float, insitu,
                       n_r: int = 6, n_t: int = 24) -> np.ndarray:
    """Mean of Kirsch's total stress [m, 3] (xx, yy, xy) over circles of ``radius`` about
    ``centers`` (Gauss-Legendre in r^2, uniform in angle: exact weights of the area)."""
    g, w = np.polynomial.legendre.leggauss(n_r)
    s = 0.5 * (g + 1.0)  # r^2 / R^2 in (0, 1): area-uniform
    rr = radius * np.sqrt(s)
    th = 2 * np.pi * (np.arange(n_t) + 0.5) / n_t
    offs = (rr[:, None, None] * np.stack([np.cos(th), np.sin(th)], axis=-1)[None]).reshape(-1, 2)
    wt = np.repeat(0.5 * w / n_t, n_t)
    out = np.zeros((len(centers), 3))
    for k, c in enumerate(np.atleast_2d(centers)):
        sxx, syy, sxy = kirsch_stress(c + offs, np.asarray(hole_center, float), a, *insitu)
        out[k] = [wt @ sxx, wt @ syy, wt @ sxy]
    return out


def damage_extent(setup, bins: int = 36) -> list[dict]:
    """Per angular bin: bonds broken in tension and in shear, and the damaged zone's depth
    (largest distance of a break from the opening's centre, less the wall's mean radius)."""
    b = setup.sim.bonds
    c = opening_center(setup)
    wall_r = float(polar(setup.sim.discs.x0[setup.excavation.wall], c)[0].mean())
    broken = b.state != 0
    rows = []
    edges = np.linspace(-180, 180, bins + 1)
    if np.any(broken):
        r, th = polar(b.x_break[broken], c)
        th = np.degrees(th)
        st = b.state[broken]
    for k in range(bins):
        row = {"angle_from": float(edges[k]), "angle_to": float(edges[k + 1]),
               "broken_tension": 0, "broken_shear": 0, "depth": 0.0}
        if np.any(broken):
            sel = (th >= edges[k]) & (th < edges[k + 1])
            row["broken_tension"] = int(np.count_nonzero(st[sel] == 1))
            row["broken_shear"] = int(np.count_nonzero(st[sel] == 2))
            if np.any(sel):
                row["depth"] = float(max(r[sel].max() - wall_r, 0.0))
        rows.append(row)
    return rows


def unbreakable(setup) -> bool:
    """True when the subdomain's bonds cannot break (no finite strength)."""
    b = setup.sim.bonds
    return not (np.any(np.isfinite(b.tensile)) or np.any(np.isfinite(b.cohesion)))


def _radial_lines(setup, model, partners: dict, c, a, s0, E, nu, rm0, rd) -> dict:
    """u_r and sigma_tt along the rays of the named wall points, from the wall out to 8 a:
    discs (Love-Weber) in the DEM region, the FE field in the FEM-only part, the BEM
    beyond, each against Kirsch (circle means where the discs measure)."""
    bems = [(p.region, p.solution()) for p in partners.values() if isinstance(p, BemPartner)]
    radii = a * np.concatenate([np.linspace(1.0 + (rm0 + 2 * rd) / a, 3.0, 9)[:-1],
                                np.array([3.0, 3.5, 4.0, 5.0, 6.0, 8.0])])
    out = {}
    for name, ang in POINTS.items():
        th = np.radians(ang)
        pts = c + radii[:, None] * np.array([np.cos(th), np.sin(th)])
        u = np.full((len(pts), 2), np.nan)
        s = np.full((len(pts), 3), np.nan)
        mine = setup.contains(pts)
        ref = kirsch_stress(pts, c, a, *s0)
        ref = np.column_stack(ref)
        if np.any(mine):
            u[mine], s[mine], rm = demfem_probes(setup, pts[mine], model.output.measure_radius)
            sel = mine & setup.dem_region.contains(pts, margin=rm)
            if np.any(sel):
                ref[sel] = kirsch_circle_mean(pts[sel], rm, c, a, s0)
        for region, sol in bems:
            left = np.flatnonzero(~mine & np.isnan(u[:, 0]))
            if left.size:
                ub, sb, _ = evaluate(region, sol, pts[left], check=False)
                ok = np.isfinite(ub[:, 0])
                u[left[ok]], s[left[ok]] = ub[ok], sb[ok]
        urk = kirsch_wall(pts, c, a, s0, E, nu, model.plane)
        out[name] = {"r": radii.tolist(), "u_r": wall_displacements(pts, u, c).tolist(),
                     "u_r_kirsch": urk.tolist(), "sigma_tt": hoop_stress(s, pts, c).tolist(),
                     "sigma_tt_kirsch": hoop_stress(ref, pts, c).tolist()}
    return out


def kirsch_validation(setup, model, partners: dict | None = None) -> dict:
    """The final state against Kirsch (circular opening): wall u_r, stresses at 1.5 a
    and near the wall, radial lines at the crown and the springline."""
    c, a = opening_circle(setup)
    mat = model.materials[setup.spec.material]
    s0 = (float(model.insitu_stress.sxx), float(model.insitu_stress.syy),
          float(model.insitu_stress.sxy))
    E, nu = float(mat.E), float(mat.nu)
    sim, exc = setup.sim, setup.excavation
    x, u = sim.discs.x0[exc.wall], sim.discs.u[exc.wall]
    ur = wall_displacements(x, u, c)
    urk = kirsch_wall(x, c, a, s0, E, nu, model.plane)
    scale = float(np.abs(urk).max())
    out = {"kind": "kirsch", "radius": a, "wall": {
        "points": int(len(x)), "u_r_max_rel_error": float(np.abs(ur - urk).max() / scale),
        "u_r_mean_rel_error": float(np.abs(ur - urk).mean() / scale)}}
    for (name, _), sel in zip(POINTS.items(), points_at_angles(x, c, POINTS.values(),
                                                               _window(setup)), strict=True):
        m, k = float(ur[sel].mean()), float(urk[sel].mean())
        out["wall"][name] = {"u_r": m, "kirsch": k, "rel_error": (m - k) / k,
                             "error_of_max": (m - k) / scale}
    rd = float(np.mean(sim.discs.radius[:setup.n_real]))
    rm0 = model.output.measure_radius
    rm0 = 6.0 * rd if rm0 is None else float(rm0)
    rings = {}
    # near the wall: the measurement circle clear of the opening by a disc diameter
    for label, rho in (("r=1.5a", 1.5 * a), ("near_wall", a + rm0 + 2 * rd)):
        ang = np.radians(np.arange(0, 360, 15.0))
        pts = c + rho * np.column_stack([np.cos(ang), np.sin(ang)])
        if not np.all(setup.contains(pts)):
            continue
        uu, ss, rm = demfem_probes(setup, pts, model.output.measure_radius)
        ref = kirsch_circle_mean(pts, rm, c, a, s0)
        urk_p = kirsch_wall(pts, c, a, s0, E, nu, model.plane)
        ur_p = wall_displacements(pts, uu, c)
        tt, ttk = hoop_stress(ss, pts, c), hoop_stress(ref, pts, c)
        rings[label] = {"radius": float(rho), "measure_radius": float(rm),
                        "u_r_max_rel_error": float(np.abs(ur_p - urk_p).max()
                                                   / np.abs(urk_p).max()),
                        "sigma_tt_max_rel_error": float(np.abs(tt - ttk).max()
                                                        / np.abs(ttk).max()),
                        "angles": np.degrees(ang).tolist(), "u_r": ur_p.tolist(),
                        "u_r_kirsch": urk_p.tolist(), "sigma_tt": tt.tolist(),
                        "sigma_tt_kirsch": ttk.tolist()}
    out.update(rings)
    if partners is not None:
        out["radial"] = _radial_lines(setup, model, partners, c, a, s0, E, nu, rm0, rd)
    return out
