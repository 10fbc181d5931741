"""Quasi-static driving of a DEM simulation: load ramps and equilibrium tests.

The paper's protocol (section 5) ramps the interface loads linearly from zero to their
value over 0.01 s and holds them to 0.02 s; alternatively a run continues until the
assembly is in equilibrium, judged by the mean unbalanced-force ratio (Itasca PFC's
"mechanical ratio") and, optionally, by the kinetic energy.  Each call continues from
the state where the last one ended.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from bemdem.dem.simulation import Simulation, keyboard_interrupts
from bemdem.errors import ModelError, SolverError

__all__ = ["History", "ramp_and_hold", "run_to_equilibrium", "SHORT_RAMP_STEPS"]

#: steps over which an equilibrium run (``quasi_static: {tolerance}``) moves prescribed
#: displacements first: the bonds' tangential springs are incremental and must see it
SHORT_RAMP_STEPS = 200


@dataclass
class History:
    """Diagnostics recorded at intervals (see :meth:`Simulation.diagnostics`)."""

    rows: list[dict] = field(default_factory=list)

    def column(self, key: str) -> np.ndarray:
        return np.array([r[key] for r in self.rows])


def _guard_runaway(sim: Simulation, diag: dict, e0: float) -> None:
    scale = abs(diag["external_work"]) + diag["strain_energy"] + e0
    if diag["kinetic_energy"] > 1e3 * scale + 1e-300 and diag["kinetic_energy"] > 0:
        raise SolverError(
            f"DEM runaway at step {sim.steps} (t = {sim.time:.6g} s): kinetic energy "
            f"{diag['kinetic_energy']:.3g} J exceeds a thousand times the work done "
            f"({scale:.3g} J); the time step or the loads are wrong. The state reached is kept"
        )


def ramp_and_hold(sim: Simulation, ramp: float, total: float, interval: int = 200,
                  progress: Callable[[dict], None] | None = None,
                  prescribed: tuple[np.ndarray, np.ndarray] | None = None) -> History:
    """Scale the external forces linearly from 0 to 1 over ``ramp`` s, hold to ``total`` s.

    Times count from the current time of ``sim``.  ``prescribed`` (for a
    :class:`Simulation`: ``(mask [n, 2] bool, target [n, 2])``) moves those degrees of
    freedom from where they are by ``target`` at a constant velocity over the ramp, then
    holds them (``sim.prescribe``, ``sim.hold``).  ``sim`` is a :class:`Simulation` or any
    object with the same ``step``, ``dt``, ``time``, ``steps``, ``diagnostics``,
    ``total_energy``, ``prescribe`` and ``hold`` (the DEM/FEM subdomain).  Returns the
    diagnostics recorded every ``interval`` steps; ``progress`` is called with each record.
    """
    if not (ramp >= 0 and total > 0 and total >= ramp):
        raise ModelError(f"need 0 <= ramp <= total, total > 0 (got ramp={ramp}, total={total})")
    t0 = sim.time
    hist = History()
    e0 = sim.total_energy()
    n_ramp = int(np.ceil(ramp / sim.dt - 1e-9))
    n_total = max(int(np.ceil(total / sim.dt - 1e-9)), n_ramp)
    if prescribed is not None:
        sim.prescribe(prescribed, n_ramp * sim.dt)

    def scale(t: float) -> float:
        return 1.0 if n_ramp == 0 else min(max((t - t0) / (n_ramp * sim.dt), 0.0), 1.0)

    done = 0
    while done < n_total:
        end = n_ramp if done < n_ramp else n_total
        k = min(interval, end - done)
        with keyboard_interrupts():  # a DEM/FEM system's kernels too
            sim.step(k, load=scale)
        done += k
        if done == n_ramp and prescribed is not None:
            sim.hold()
        diag = sim.diagnostics()
        diag["load_scale"] = scale(sim.time)
        hist.rows.append(diag)
        _guard_runaway(sim, diag, e0)
        if progress:
            progress(diag)
    return hist


def run_to_equilibrium(sim: Simulation, ratio: float = 1e-5, kinetic: float | None = None,
                       max_steps: int = 1_000_000, interval: int = 100, load: float = 1.0,
                       progress: Callable[[dict], None] | None = None) -> History:
    """Step until the mean unbalanced-force ratio falls below ``ratio`` (and, if given, the
    kinetic energy below ``kinetic`` J), checking every ``interval`` steps.

    Raises
    ------
    SolverError
        If ``max_steps`` pass without equilibrium (the state reached is kept).
    """
    if not ratio > 0:
        raise ModelError(f"equilibrium ratio must be positive (got {ratio})")
    hist = History()
    e0 = sim.total_energy()
    done = 0
    while True:
        with keyboard_interrupts():  # a DEM/FEM system's kernels too
            sim.step(interval, load=load)
        done += interval
        d = sim.diagnostics()
        hist.rows.append(d)
        _guard_runaway(sim, d, e0)
        if progress:
            progress(d)
        ok = d["unbalanced_ratio"] < ratio
        if kinetic is not None:
            ok = ok and d["kinetic_energy"] < kinetic
        if ok:
            return hist
        if done >= max_steps:
            raise SolverError(
                f"no equilibrium after {done} steps: unbalanced ratio "
                f"{d['unbalanced_ratio']:.3g} (asked {ratio:g}), kinetic energy "
                f"{d['kinetic_energy']:.3g} J; the state reached is kept"
            )
