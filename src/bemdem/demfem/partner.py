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

from bemdem.coupling.protocol import DIRICHLET, Condition, State
from bemdem.dem.driver import SHORT_RAMP_STEPS, ramp_and_hold, run_to_equilibrium
from bemdem.demfem.insitu import rebase
from bemdem.demfem.system import DemFemSystem
from bemdem.errors import ModelError

__all__ = ["DemFemPartner"]


class DemFemPartner:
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
            if c.kind == DIRICHLET:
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
            if key in conditions and conditions[key].kind == DIRICHLET:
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

    def install(self, tolerance: float, max_steps: int,
                progress: Callable[[dict], None] | None = None) -> dict:
        """Relax the subdomain with its interface nodes held at zero displacement, then
        make that state the reference (:func:`bemdem.demfem.insitu.rebase`): the in-situ
        state of a staged excavation, installed rather than relaxed into.  Returns the
        steps, seconds, final unbalanced ratio and the largest displacement the relaxation
        made (m)."""
        s = self.system
        fem = s.fem
        ids = self.interface_node_ids()
        fix0, vp0 = fem.fix.copy(), fem.vpres.copy()
        fem.fix[ids] = True
        fem.vpres[ids] = 0.0
        t0 = time.perf_counter()
        steps0 = s.steps
        try:
            hist = run_to_equilibrium(s, float(tolerance), max_steps=max_steps,
                                      progress=progress)
        finally:
            fem.fix[:], fem.vpres[:] = fix0, vp0
        moved = rebase(s)
        return {"steps": s.steps - steps0, "seconds": time.perf_counter() - t0,
                "unbalanced_ratio": hist.rows[-1]["unbalanced_ratio"] if hist.rows else None,
                "max_displacement": moved}

    def interface_node_ids(self) -> np.ndarray:
        """The FE node ids of every interface of the subdomain (sorted, unique)."""
        return np.unique(np.concatenate(list(self.edges.values())))

    def save_state(self) -> dict[str, np.ndarray]:
        """Everything a restored partner needs to continue as this one: the system's state
        (:meth:`DemFemSystem.save_state`), the interface loads applied so far and the number
        of solves.  Flat keys, arrays only (for ``numpy.savez``)."""
        out = {f"system.{k}": v for k, v in self.system.save_state().items()}
        out["solves"] = np.array([self.solves])
        for key, v in self._applied.items():
            out[f"applied.{key}"] = v.copy()
        return out

    def restore_state(self, arrays: dict[str, np.ndarray]) -> None:
        """Put back a state from :meth:`save_state` (into a partner built from the same
        model)."""
        self.system.restore_state({k[len("system."):]: v for k, v in arrays.items()
                                   if k.startswith("system.")})
        self.solves = int(np.asarray(arrays["solves"]).ravel()[0])
        for key in self._applied:
            self._applied[key] = np.asarray(arrays[f"applied.{key}"], float).copy()
