"""Probe values: each point measured by the subdomain that owns it.

A BEM region evaluates its interior formulas (:func:`bemdem.bem.interior.evaluate`); discs
give the displacement of a linear fit to the discs near the point and the Love-Weber
stress over a measurement circle (default radius three mean diameters); a DEM/FEM
subdomain gives the FE field where that circle would leave the discs' region.
"""

from __future__ import annotations

import numpy as np

from bemdem.bem.interior import evaluate
from bemdem.dem.measure import mean_displacement, mean_stress_circle
from bemdem.demfem.overlap import natural_coordinates, shape_functions

__all__ = ["probe_values", "dem_probes", "demfem_probes", "fem_field", "probe_table"]

#: the columns of ``probes.csv`` and of :attr:`bemdem.Result.probes`
PROBE_COLUMNS = ("probe", "x", "y", "ux", "uy", "sxx", "syy", "sxy")


def _disc_measures(sim, pts, rad, area, weight=None, real=None):
    u = np.array([mean_displacement(sim, p, rad, real) if real is not None
                  else mean_displacement(sim, p, rad) for p in pts]).reshape(-1, 2)
    s = np.array([mean_stress_circle(sim, p, rad, area, weight, real) if real is not None
                  else mean_stress_circle(sim, p, rad, area) for p in pts]).reshape(-1, 2, 2)
    return u, np.column_stack([s[:, 0, 0], s[:, 1, 1], s[:, 0, 1]])


def dem_probes(setup, points: np.ndarray, radius: float | None):
    """Mean displacement of the discs near each point and the Love-Weber stress of the
    discs in a measurement circle (default radius: three mean diameters), each disc
    standing for its lattice cell (random packings: region area / number of discs).
    Returns ``(u [m, 2], stress [m, 3], radius used)``."""
    sim = setup.sim
    rad = radius if radius is not None else 6.0 * float(np.mean(sim.discs.radius))
    u, s = _disc_measures(sim, points, rad, setup.area_per_particle)
    return u, s, rad


def fem_field(setup, points: np.ndarray):
    """FE displacement [m, 2] and stress [m, 3] (xx, yy, xy) at points of a DEM/FEM
    subdomain's FEM zone (NaN outside the mesh)."""
    mesh, fem = setup.mesh, setup.system.fem
    elem, N = shape_functions(mesh, points)
    u = np.full((len(points), 2), np.nan)
    s = np.full((len(points), 3), np.nan)
    ok = elem >= 0
    if not np.any(ok):
        return u, s
    conn = mesh.elements[elem[ok]]
    u[ok] = np.einsum("ma,maj->mj", N[ok], fem.u[conn])
    nat = natural_coordinates(mesh, elem[ok], points[ok])
    s[ok] = fem.stress_at(elem[ok], nat)
    return u, s


def demfem_probes(setup, points: np.ndarray, radius: float | None):
    """Probes of a DEM/FEM subdomain: the FE field where the measurement circle would reach
    out of the discs' region (the FEM-only part and the overlap's edge); elsewhere the
    discs' measures, bond forces divided by their bridging weight so that the measure is
    the DEM's full stress.  In the overlap the FE nodes near the zone's end weigh little
    and are held only through the tie; the discs, tied to the same field, measure it
    without their local scatter.  Returns ``(u, stress, radius used)``."""
    pts = np.atleast_2d(np.asarray(points, float))
    sim = setup.system.sim
    rad = radius if radius is not None else 6.0 * float(np.mean(sim.discs.radius[:setup.n_real]))
    use_fem = setup.bridging.in_fem(pts) & ~setup.dem_region.contains(pts, margin=rad)
    u, s = fem_field(setup, pts)
    dem = np.flatnonzero(~use_fem)
    if dem.size:
        real = np.arange(sim.discs.n) < setup.n_real
        u[dem], s[dem] = _disc_measures(sim, pts[dem], rad, setup.area_per_particle,
                                        setup.system.bond_alpha, real)
    return u, s, rad


def probe_values(owners, points, bems: dict, dems: dict, measure_radius=None):
    """Displacement [n, 2] and stress [n, 3] (xx, yy, xy) at probe points.

    ``owners`` [n]: the subdomain of each point (:func:`bemdem.model.build.locate_probes`);
    ``bems``: name -> (region, boundary solution); ``dems``: name -> a DEM or DEM/FEM
    setup, measured by its kind's probes (:mod:`bemdem.runner.kinds`).  Points owned by
    neither stay NaN.  Returns ``(u, stress, {dem name: measurement radius used})``.
    """
    from bemdem.runner.kinds import kind_of

    owners = np.asarray(owners)
    pts = np.asarray(points, float)
    u = np.full((len(pts), 2), np.nan)
    s = np.full((len(pts), 3), np.nan)
    radii = {}
    for name, (region, sol) in bems.items():
        sel = owners == name
        if np.any(sel):
            u[sel], s[sel], _ = evaluate(region, sol, pts[sel])
    for name, setup in dems.items():
        sel = owners == name
        if np.any(sel):
            u[sel], s[sel], radii[name] = kind_of(setup).probes(setup, pts[sel],
                                                                measure_radius)
    return u, s, radii


def probe_table(names, points, u, stress):
    """The probes as a :class:`pandas.DataFrame` with ``probes.csv``'s columns."""
    import pandas as pd

    pts = np.asarray(points, float).reshape(-1, 2)
    return pd.DataFrame({
        "probe": list(names), "x": pts[:, 0], "y": pts[:, 1], "ux": u[:, 0], "uy": u[:, 1],
        "sxx": stress[:, 0], "syy": stress[:, 1], "sxy": stress[:, 2]})
