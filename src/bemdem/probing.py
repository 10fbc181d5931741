"""Probe values: each point from the subdomain that owns it."""

from __future__ import annotations

import numpy as np

__all__ = ["probe_values"]


def probe_values(owners, points, bems: dict, dems: dict, measure_radius=None):
    """Displacement [n, 2] and stress [n, 3] (xx, yy, xy) at probe points.

    ``owners`` [n]: the subdomain of each point (:func:`bemdem.model.build.locate_probes`);
    ``bems``: name -> (region, boundary solution), evaluated by the interior formulas
    (:func:`bemdem.bem.interior.evaluate`); ``dems``: name -> a DEM or DEM/FEM setup,
    measured by :func:`bemdem.dem_run.dem_probes` or :func:`bemdem.demfem_run.demfem_probes`
    (displacements fitted to the particles near the point, Love-Weber stresses over a
    measurement circle, or the FE field).  Points owned by neither stay NaN.  Returns
    ``(u, stress, {dem name: measurement radius used})``.
    """
    from bemdem import dem_run
    from bemdem.bem.interior import evaluate
    from bemdem.demfem_run import demfem_probes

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
            fn = demfem_probes if hasattr(setup, "mesh") else dem_run.dem_probes
            u[sel], s[sel], radii[name] = fn(setup, pts[sel], measure_radius)
    return u, s, radii
