"""The DEM/FEM subdomain as a coupling partner (paper sections 4.2-4.3, 5).

Each request gives, on the interface nodes of the FEM zone, displacements (Dirichlet) or
nodal forces (Neumann).  They are ramped in from where the last request left them,
linearly over ``ramp`` s and held to ``total`` s (the paper's protocol), or applied and
relaxed until the unbalanced-force ratio is below ``tolerance``.  The subdomain's own
loads and displacements are ramped in with the first request.  The state (particles,
bonds, FE field) is kept: the next request starts from it.  The answer is the interface
displacement and the nodal force on the subdomain there (for a Dirichlet request, the
reaction).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from bemdem.coupling.protocol import Condition, State
from bemdem.dem.driver import SHORT_RAMP_STEPS, ramp_and_hold, run_to_equilibrium
from bemdem.demfem.system import DemFemSystem
from bemdem.errors import ModelError

__all__ = ["DemFemRegion"]


class DemFemRegion:
    """Coupling partner wrapping a :class:`DemFemSystem`.

    Parameters
    ----------
    name : subdomain name; system : the explicit system
    edges : interface key -> FE node ids on it, in the order the neighbour lists them
    supported : whether its own displacement conditions hold it
    prescribed : its own displacement conditions, applied with the first request
    ramp, total : the protocol (s); or ``tolerance`` (unbalanced ratio) with ``max_steps``
    progress : called with the diagnostics during each solve
    """

    def __init__(self, name: str, system: DemFemSystem, edges: dict[str, np.ndarray],
                 supported: bool, prescribed: dict | None = None, ramp: float | None = 0.01,
                 total: float | None = 0.02, tolerance: float | None = None,
                 max_steps: int = 2_000_000, progress: Callable[[dict], None] | None = None):
        self.name, self.system = name, system
        self.edges = {k: np.asarray(v, dtype=np.int64) for k, v in edges.items()}
        self._supported = bool(supported)
        self._own = prescribed
        self.ramp, self.total, self.tolerance, self.max_steps = ramp, total, tolerance, max_steps
        self.progress = progress
        self._applied = {k: np.zeros((len(v), 2)) for k, v in self.edges.items()}
        self._cost: dict = {}
        self.history: list[dict] = []
        self.solves = 0
        self._pending: list[tuple[np.ndarray, np.ndarray]] = []

    def add_load(self, particles: np.ndarray, forces: np.ndarray) -> None:
        """Add forces [k, 2] on ``particles`` [k], ramped in by the next solve like the
        interface loads (e.g. a stage of support released), then held."""
        self._pending.append((np.asarray(particles, np.int64), np.asarray(forces, float)))

    def is_supported(self) -> bool:
        return self._supported

    def interface_nodes(self, key: str) -> np.ndarray:
        return self.system.fem.mesh.nodes[self.edges[key]]

    def _fold_loads(self):
        """Loads ramped by the last request are now held at full value."""
        s, f = self.system, self.system.fem
        s.base_n += f.f_ext
        s.base_p += s.sim.discs.f_ext
        f.f_ext[:] = 0.0
        s.sim.discs.f_ext[:] = 0.0

    def solve(self, conditions: dict[str, Condition]) -> dict[str, State]:
        t0 = time.perf_counter()
        s, fem = self.system, self.system.fem
        steps0 = s.steps
        if self.solves:
            self._fold_loads()
        for ids, f in self._pending:
            np.add.at(s.sim.discs.f_ext, ids, f)
        self._pending = []
        prescribed = {"dem": None, "fem": None}
        if self._own is not None and self.solves == 0:
            prescribed = {k: (None if v is None else (v[0].copy(), v[1].copy()))
                          for k, v in self._own.items()}
        fmask = np.zeros_like(fem.fix)
        ftarget = np.zeros_like(fem.u)
        if prescribed.get("fem") is not None:
            fmask |= prescribed["fem"][0]
            ftarget += prescribed["fem"][1]
        for key, c in conditions.items():
            ids = self.edges[key]
            if c.values.shape != (len(ids), 2):
                raise ModelError(f"subdomain '{self.name}', interface '{key}': expected "
                                 f"{len(ids)} x 2 values, got {c.values.shape}")
            if c.kind == "dirichlet":
                fmask[ids] = True
                ftarget[ids] = c.values - fem.u[ids]
            else:
                fem.fix[ids] = False
                fem.vpres[ids] = 0.0
                fem.f_ext[ids] += c.values - self._applied[key]
                self._applied[key] = c.values.copy()
        prescribed["fem"] = (fmask, ftarget)
        if self.tolerance is None:
            hist = ramp_and_hold(s, float(self.ramp), float(self.total), progress=self.progress,
                                 prescribed=prescribed)
        else:
            # moved over a short ramp: the bonds' incremental shear springs must see it
            short = SHORT_RAMP_STEPS * s.dt
            first = ramp_and_hold(s, short, short, prescribed=prescribed)
            hist = run_to_equilibrium(s, float(self.tolerance), max_steps=self.max_steps,
                                      progress=self.progress)
            hist.rows = first.rows + hist.rows
        self.history += hist.rows
        self.solves += 1
        _, r_n = s.residuals(include_fixed=True)
        out = {}
        for key, ids in self.edges.items():
            kind = conditions[key].kind if key in conditions else "neumann"
            if kind == "dirichlet":
                f = -r_n[ids]  # the reaction: what the neighbour exerts on the subdomain
            else:
                f = self._applied[key].copy()
            out[key] = State(fem.u[ids].copy(), f)
        last = hist.rows[-1] if hist.rows else {}
        self._cost = {"steps": s.steps - steps0, "seconds": time.perf_counter() - t0,
                      "unbalanced_ratio": last.get("unbalanced_ratio")}
        return out

    def last_cost(self) -> dict:
        return dict(self._cost)
