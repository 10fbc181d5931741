"""The patch test of a DEM/FEM block: a uniform strain in through its outer boundary, the
same uniform strain out everywhere (the check of the overlap's ghost forces)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from bemdem.dem.driver import ramp_and_hold, run_to_equilibrium
from bemdem.dem.packing import Region2D

__all__ = ["uniform_strain_patch"]


def uniform_strain_patch(setup, strain, band: float, ratio: float = 1e-10,
                         max_steps: int = 100_000) -> tuple[float, float, float]:
    """Impose ``u = strain x`` on everything within ``band`` of the convex hull of the
    DEM region and the FEM zone (FE nodes; untied discs, their rotations held at zero;
    tied discs there keep zero rotation and follow their nodes), ramped over 200 steps so
    that the bonds' incremental shear springs see it, then relax to the unbalanced ratio
    ``ratio``.

    Parameters
    ----------
    setup : a built DEM/FEM subdomain (:func:`bemdem.model.build_demfem.build_demfem`)
    strain [2, 2] : the displacement gradient (symmetric for a pure strain)
    band : width of the held band, m

    Returns
    -------
    The largest displacement errors of the discs and of the FE nodes, relative to the
    largest nodal ``|u|``, and that ``|u|``.
    """
    strain = np.asarray(strain, float)
    system = setup.system
    d = system.sim.discs
    X = setup.mesh.nodes
    n = setup.n_real
    pts = np.vstack([setup.dem_region.outer, setup.fem_region.outer])
    hull = Region2D(pts[ConvexHull(pts).vertices])
    on_n = ~hull.contains(X, margin=band)
    on_p = ~hull.contains(d.x0, margin=band)
    on_p[n:] = False
    d.fix[on_p, 2] = 1
    on_p[system.tied] = False
    prescribed = {"dem": (np.repeat(on_p[:, None], 2, 1), d.x0 @ strain.T),
                  "fem": (np.repeat(on_n[:, None], 2, 1), X @ strain.T)}
    ramp = 200 * system.dt
    ramp_and_hold(system, ramp, ramp, prescribed=prescribed)
    run_to_equilibrium(system, ratio, max_steps=max_steps)
    exact_p, exact_n = d.x0[:n] @ strain.T, X @ strain.T
    scale = float(np.abs(exact_n).max())
    return (float(np.abs(d.u[:n] - exact_p).max() / scale),
            float(np.abs(system.fem.u - exact_n).max() / scale), scale)
