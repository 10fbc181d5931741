"""Staged excavation of a coupled model (the paper's future work, sections 1 and 6).

A ``dem_fem`` subdomain with an ``excavation`` stands first at the in-situ state: its
initial stresses and bond pre-strains are installed by the builder
(:mod:`bemdem.demfem.insitu`), the opening's discs are replaced by the support load, and
the subdomain is relaxed to equilibrium with its interface held at zero induced
displacement, which is then made its reference
(:meth:`~bemdem.demfem.partner.DemFemPartner.install`).  Each stage then releases support
(``s F_s``, ``s`` from the stage list), and the subdomains are iterated to the coupled
equilibrium of paper eq. 24 before the next stage goes on (or, with ``coupling.mode:
condensed``, the BEM's ``F = F0 + K u`` acts inside the explicit loop and one relaxation
per stage solves it).  The BEM works with induced displacements and total forces (its
``F0`` holds the in-situ tractions), the DEM/FEM with total forces and displacements from
the in-situ state, so the exchanged quantities agree as they are.

A first stage at full support is the installed state and is not iterated: the DEM/FEM is
relaxed with its interface at zero induced displacement, where the BEM's ``F0`` balances
it, and eq. 24, relative to a displacement near zero, would chase the relaxation's residue.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from bemdem.coupling import DIRICHLET, accelerator_from_config, couple, solving_sequence_of
from bemdem.demfem.partner import DemFemPartner
from bemdem.errors import ModelError, SolverError
from bemdem.runner import events as ev
from bemdem.runner.condensed import attach_condensed, solve_condensed

__all__ = ["excavated", "run_stages", "dirichlet_side", "StageLoop"]


def excavated(dems: dict) -> str | None:
    """Name of the one DEM/FEM subdomain with an excavation (None if there is none)."""
    names = [n for n, s in dems.items() if getattr(s, "excavation", None) is not None]
    if len(names) > 1:
        raise ModelError(f"subdomains {', '.join(names)}: only one subdomain may have an "
                         "excavation")
    return names[0] if names else None


def dirichlet_side(seq, key: str) -> str:
    """The subdomain that takes interface ``key``'s displacements."""
    for (k, name), kind in seq.kinds.items():
        if k == key and kind == DIRICHLET:
            return name
    raise ModelError(f"interface {key}: no Dirichlet side in the solving sequence")


@dataclass
class StageLoop:
    """The stage loop's settings and state.

    Attributes
    ----------
    model, name : the model and the excavated subdomain; setup : its DEM/FEM setup
    partners, ifaces : the coupling's partners and interfaces
    records : one dict per completed stage; install : what the installation did
    initial : the last stage's interface displacements (the next stage's start)
    """

    model: object
    name: str
    setup: object
    partners: dict
    ifaces: list
    records: list = field(default_factory=list)
    install: dict | None = None
    initial: dict | None = None
    sequence: object = None
    accelerator: object = None
    neighbours: dict | None = None

    @property
    def partner(self) -> DemFemPartner:
        return self.partners[self.name]

    def prepare(self) -> None:
        """The solving sequence and accelerator, or the condensed operators."""
        cs = self.model.coupling
        if cs.mode == "condensed":
            self.neighbours = attach_condensed(self.partners, self.ifaces, hold=True)
            return
        self.sequence = solving_sequence_of(self.partners, self.ifaces)
        try:
            self.accelerator = accelerator_from_config(cs.accelerator)
        except ModelError as exc:
            raise ModelError(f"coupling.accelerator: {exc}") from None

    def solve_stage(self, k: int, s_k: float, progress: Callable | None) -> dict:
        """Bring stage ``k`` (support ``s_k``, already applied) to equilibrium."""
        cs = self.model.coupling
        if k == 0 and s_k == 1.0:
            return {"converged": True, "iterations": 0, "installed": True}
        if self.neighbours is not None:
            res = solve_condensed(self.partners, self.neighbours)
            return {"converged": res["converged"], "iterations": 1,
                    "unbalanced_ratio": res["unbalanced_ratio"]}
        result = couple(self.partners, self.ifaces, self.sequence, self.accelerator,
                        tolerance=float(cs.tolerance), max_iterations=int(cs.max_iterations),
                        beta=float(cs.beta), progress=progress, initial=self.initial)
        self.initial = {key: st[dirichlet_side(self.sequence, key)].u.copy()
                        for key, st in result.states.items()}
        return {"converged": bool(result.converged), "iterations": int(result.iterations),
                "residuals": [float(r) for r in result.residuals],
                "force_residuals": [float(r) for r in result.force_residuals],
                "solves": dict(result.solves)}

    def failed(self, k: int, s_k: float, err: SolverError) -> SolverError:
        """The error of a failed stage, with the records so far attached."""
        c = self.partner.system.sim.bonds.counts()
        new = SolverError(
            f"stage {k} (support {s_k:g}): {err}. Bonds broken so far: "
            f"{c['broken_tension']} in tension, {c['broken_shear']} in shear; a "
            "progressive failure (a collapsing opening) finds no equilibrium. The "
            f"{len(self.records)} stage(s) completed are saved and can be resumed "
            "(bemdem run --resume DIR), e.g. with a larger quasi_static.max_steps")
        new.stages = self.records
        new.result = getattr(err, "result", None)
        return new


def run_stages(loop: StageLoop, emit: Callable[[ev.Event], None] | None = None,
               progress: Callable | None = None, dem_progress: Callable | None = None,
               on_stage: Callable | None = None, save: Callable | None = None) -> dict:
    """Install the in-situ state (unless ``loop.records`` holds resumed stages) and run
    every stage left.

    ``on_stage(k, record)`` completes each stage's record (measures, outputs); ``save(loop)``
    is called after each completed stage (the state for ``--resume``); ``emit`` receives
    :class:`~bemdem.runner.events.StageStarted`.  Returns ``{"install", "stages", "mode"}``
    (and ``"sequence"``); a stage that fails raises with the records so far attached as
    ``err.stages``.  A stage that does not converge ends the loop: its record is the last
    of ``stages`` (``converged`` false), ``"not_converged"`` is its number, and it is not
    saved, so that ``--resume`` starts again from the last converged stage.
    """
    exc = loop.setup.excavation
    qs = loop.setup.spec.quasi_static
    if loop.install is None:
        tol = float(qs.tolerance) if qs.tolerance is not None else 1e-5
        loop.install = loop.partner.install(tol, int(qs.max_steps), dem_progress)
    loop.prepare()
    out = {"install": loop.install, "stages": loop.records, "mode": loop.model.coupling.mode}
    if loop.sequence is not None:
        out["sequence"] = loop.sequence.to_dict()
    first = len(loop.records)
    prev = 1.0 if first == 0 else float(exc.stages[first - 1])
    n = len(exc.stages)
    for k in range(first, n):
        s_k = float(exc.stages[k])
        if emit is not None:
            emit(ev.StageStarted(k, n, s_k))
        if s_k != prev:
            loop.partner.add_load(exc.wall, (s_k - prev) * exc.support)
        t0 = time.perf_counter()
        steps0 = loop.partner.system.steps
        rec = {"stage": k, "support": s_k}
        try:
            rec.update(loop.solve_stage(k, s_k, progress))
        except SolverError as err:
            raise loop.failed(k, s_k, err) from None
        rec["seconds"] = time.perf_counter() - t0
        rec["steps"] = loop.partner.system.steps - steps0
        rec["bonds"] = loop.partner.system.sim.bonds.counts()
        if on_stage is not None:
            on_stage(k, rec)
        loop.records.append(rec)
        if not rec["converged"]:  # the next stages would start from a wrong state
            out["not_converged"] = k
            break  # the state saved is the last converged stage's, for --resume
        prev = s_k
        if save is not None:
            save(loop)
    return out
