"""Subdomains solved alone on their own conditions: a BEM region, a DEM, a DEM/FEM.

The DEM and DEM/FEM follow the subdomain's quasi-static protocol: loads and
displacements ramped over ``ramp`` s and held to ``total`` s (paper section 5), or, with
``quasi_static.tolerance``, displacements moved over a short ramp (the bonds' tangential
springs are incremental, ``f_t += k_t v_t dt``, and would not see a jump), loads applied,
and the assembly relaxed to that unbalanced-force ratio.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from bemdem.dem.driver import SHORT_RAMP_STEPS, History, ramp_and_hold, run_to_equilibrium
from bemdem.errors import SolverError

__all__ = ["solve_bem", "run_protocol", "run_dem", "run_demfem"]


def solve_bem(region):
    """The boundary solution of a BEM region (paper eq. 3); a non-finite one is an
    error."""
    sol = region.solve()
    if not np.all(np.isfinite(sol.u)):
        raise SolverError(f"subdomain '{region.name}': non-finite boundary solution")
    return sol


def run_protocol(system, qs, prescribed, progress: Callable[[dict], None] | None = None
                 ) -> History:
    """Run ``system`` (a :class:`~bemdem.dem.simulation.Simulation` or a
    :class:`~bemdem.demfem.system.DemFemSystem`) through the quasi-static protocol ``qs``
    (the subdomain's ``quasi_static`` block) with its ``prescribed`` displacements."""
    if qs.tolerance is None:
        return ramp_and_hold(system, float(qs.ramp), float(qs.total), progress=progress,
                             prescribed=prescribed)
    short = SHORT_RAMP_STEPS * system.dt
    ramp_and_hold(system, short, short, prescribed=prescribed)
    return run_to_equilibrium(system, float(qs.tolerance), max_steps=qs.max_steps,
                              progress=progress)


def run_dem(setup, progress: Callable[[dict], None] | None = None,
            snapshot: Callable[[int], None] | None = None) -> History:
    """A ``type: dem`` subdomain's protocol; ``snapshot(k)`` is called when the ``k``-th of
    ``snapshots`` evenly spaced moments is reached (k = 1 .. snapshots - 1; the final
    state is the last).  Returns the diagnostics history."""
    qs, n_snap = setup.spec.quasi_static, setup.spec.snapshots
    state = {"next": 1}

    def watch(diag):
        if progress is not None:
            progress(diag)
        if snapshot is None or n_snap <= 1:
            return
        frac = diag["time"] / qs.total if qs.tolerance is None else diag["step"] / qs.max_steps
        while state["next"] < n_snap and frac >= state["next"] / n_snap:
            snapshot(state["next"])
            state["next"] += 1

    return run_protocol(setup.sim, qs, setup.prescribed, watch)


def run_demfem(setup, progress: Callable[[dict], None] | None = None) -> History:
    """A ``type: dem_fem`` subdomain's protocol on its own conditions."""
    return run_protocol(setup.system, setup.spec.quasi_static, setup.prescribed, progress)
