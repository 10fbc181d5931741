"""Staged excavation of a coupled model (the paper's future work, sections 1 and 6).

A ``dem_fem`` subdomain with an ``excavation`` stands first at the in-situ state: its
initial stresses and bond pre-strains are installed by the builder
(:mod:`bemdem.demfem.insitu`), the opening's discs are replaced by the support load, and
the subdomain is relaxed to equilibrium with its interface held at zero induced
displacement, which is then made its reference (:func:`install`).  Each stage then
releases support (``s F_s``, ``s`` from the stage list), and the subdomains are iterated
to the coupled equilibrium of paper eq. 24 before the next stage goes on (or, with
``coupling.mode: condensed``, the BEM's ``F = F0 + K u`` acts inside the explicit loop and
one relaxation per stage solves it).  The BEM works with induced displacements and total
forces (its ``F0`` holds the in-situ tractions), the DEM/FEM with total forces and
displacements from the in-situ state, so the exchanged quantities agree as they are.

After every stage the whole mutable state is written to ``state/`` in the output folder, so
that ``bemdem run --resume DIR`` continues from the last completed stage.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bemdem.bem.partner import BemPartner
from bemdem.coupled_run import attach_condensed, solve_condensed
from bemdem.coupling import accelerator_from_config, couple, solving_sequence_of
from bemdem.dem.driver import run_to_equilibrium
from bemdem.demfem.insitu import rebase
from bemdem.demfem.region import DemFemRegion
from bemdem.errors import ModelError, SolverError

__all__ = ["excavated", "install", "run_stages", "save_state", "load_state", "saved_model"]

STATE_DIR = "state"


def excavated(dems: dict) -> str | None:
    """Name of the one DEM/FEM subdomain with an excavation (None if there is none)."""
    names = [n for n, s in dems.items() if getattr(s, "excavation", None) is not None]
    if len(names) > 1:
        raise ModelError(f"subdomains {', '.join(names)}: only one subdomain may have an "
                         "excavation")
    return names[0] if names else None


def install(region: DemFemRegion, tolerance: float, max_steps: int,
            progress: Callable | None = None) -> dict:
    """Relax the subdomain at full support with its interface nodes held, then make that
    state the reference (zero induced displacement).  Returns what was done: steps, the
    unbalanced ratio, the largest displacement the relaxation made (m) and its ratio to the
    in-situ strain times the subdomain's size (how far from equilibrium the installed
    stress was)."""
    s = region.system
    fem = s.fem
    ids = np.unique(np.concatenate(list(region.edges.values())))
    fix0, vp0 = fem.fix.copy(), fem.vpres.copy()
    fem.fix[ids] = True
    fem.vpres[ids] = 0.0
    t0 = time.perf_counter()
    steps0 = s.steps
    try:
        hist = run_to_equilibrium(s, float(tolerance), max_steps=max_steps, progress=progress)
    finally:
        fem.fix[:], fem.vpres[:] = fix0, vp0
    moved = rebase(s)
    return {"steps": s.steps - steps0, "seconds": time.perf_counter() - t0,
            "unbalanced_ratio": hist.rows[-1]["unbalanced_ratio"] if hist.rows else None,
            "max_displacement": moved}


def run_stages(model, name: str, setup, partners: dict, ifaces: list, out_dir: Path,
               progress: Callable | None = None, dem_progress: Callable | None = None,
               on_stage: Callable | None = None, resume: dict | None = None) -> dict:
    """Install the in-situ state (unless resuming) and run every stage of the excavation.

    ``on_stage(k, record)`` is called after each completed stage (outputs); ``resume`` is
    what :func:`load_state` returned.  Returns ``{"install": ..., "stages": [...],
    "sequence": ...}``; a stage that fails raises with the records so far attached as
    ``err.stages``.
    """
    region: DemFemRegion = partners[name]
    exc = setup.excavation
    qs = setup.spec.quasi_static
    tol = float(qs.tolerance) if qs.tolerance is not None else 1e-5
    cs = model.coupling
    condensed = cs.mode == "condensed"
    records: list[dict] = []
    first = 0
    if resume is None:
        info = install(region, tol, int(qs.max_steps), dem_progress)
    else:
        info = resume["install"]
        records = resume["stages"]
        first = len(records)
    out = {"install": info, "stages": records, "mode": cs.mode}
    nb = attach_condensed(partners, ifaces, hold=True) if condensed else None
    if not condensed:
        seq = solving_sequence_of(partners, ifaces)
        out["sequence"] = seq.to_dict()
        try:
            acc = accelerator_from_config(cs.accelerator)
        except ModelError as exc_:
            raise ModelError(f"coupling.accelerator: {exc_}") from None
    prev = 1.0 if first == 0 else float(exc.stages[first - 1])
    initial = resume.get("initial") if resume else None
    for k in range(first, len(exc.stages)):
        s_k = float(exc.stages[k])
        if s_k != prev:
            region.add_load(exc.wall, (s_k - prev) * exc.support)
        t0 = time.perf_counter()
        steps0 = region.system.steps
        rec = {"stage": k, "support": s_k}
        try:
            if k == 0 and s_k == 1.0:
                # nothing released yet: the installed state is this stage's equilibrium (the
                # DEM/FEM relaxed with its interface at zero induced displacement, where the
                # BEM's F0 balances it); iterating it would chase the relaxation's residue,
                # eq. 24 being relative to a displacement near zero (15 to 43 iterations
                # for an induced displacement of 1e-3 of the final one, measured)
                rec.update(converged=True, iterations=0, installed=True)
            elif condensed:
                res = solve_condensed(partners, nb)
                rec.update(converged=res["converged"], iterations=1,
                           unbalanced_ratio=res["unbalanced_ratio"])
            else:
                result = couple(partners, ifaces, seq, acc, tolerance=float(cs.tolerance),
                                max_iterations=int(cs.max_iterations), beta=float(cs.beta),
                                progress=progress, initial=initial)
                initial = {key: st[seq_dirichlet(seq, key)].u.copy()
                           for key, st in result.states.items()}
                rec.update(converged=bool(result.converged), iterations=int(result.iterations),
                           residuals=[float(r) for r in result.residuals],
                           force_residuals=[float(r) for r in result.force_residuals],
                           solves=dict(result.solves))
        except SolverError as err:
            c = region.system.sim.bonds.counts()
            new = SolverError(
                f"stage {k} (support {s_k:g}): {err}. Bonds broken so far: "
                f"{c['broken_tension']} in tension, {c['broken_shear']} in shear; a "
                "progressive failure (a collapsing opening) finds no equilibrium. The "
                f"{len(records)} stage(s) completed are saved and can be resumed "
                "(bemdem run --resume DIR), e.g. with a larger quasi_static.max_steps")
            new.stages = records
            new.result = getattr(err, "result", None)
            raise new from None
        rec["seconds"] = time.perf_counter() - t0
        rec["steps"] = region.system.steps - steps0
        rec["bonds"] = region.system.sim.bonds.counts()
        if on_stage is not None:  # completes the record (and writes the stage's outputs)
            on_stage(k, rec)
        records.append(rec)
        prev = s_k
        save_state(Path(out_dir) / STATE_DIR, model, partners, out, initial)
    return out


def seq_dirichlet(seq, key: str) -> str:
    """The subdomain that takes interface ``key``'s displacements."""
    for (k, name), kind in seq.kinds.items():
        if k == key and kind == "dirichlet":
            return name
    raise ModelError(f"interface {key}: no Dirichlet side in the solving sequence")


# ----------------------------------------------------------------------------- state

#: what changes while a DEM/FEM subdomain runs: (part of the subdomain, attributes)
_STATE = (("discs", ("x0", "u", "v", "theta", "omega", "fix", "vpres", "f_ext", "m_ext")),
          ("bonds", ("d0", "ft", "state", "t_break", "x_break", "c0")),
          ("fem", ("u", "v", "f0", "sigma0", "fix", "vpres", "f_ext")),
          ("system", ("base_p", "base_n", "_fc_p", "_fc_n", "_fc_m")))


def _parts(p) -> dict:
    s = p.system
    return {"discs": s.sim.discs, "bonds": s.sim.bonds, "fem": s.fem, "system": s}

def _arrays(partners: dict) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for name, p in partners.items():
        if isinstance(p, BemPartner):
            out[f"{name}.u"] = p._u
            continue
        s, parts = p.system, _parts(p)
        for part, attrs in _STATE:
            for attr in attrs:
                out[f"{name}.{part}.{attr}"] = getattr(parts[part], attr)
        out[f"{name}.clock"] = np.array([s.sim.time, s.sim.steps, s.fem.time, p.solves],
                                        float)
        out[f"{name}.sim.work"] = s.sim.work
        for key, v in p._applied.items():
            out[f"{name}.applied.{key}"] = v
    return out


def save_state(folder: Path, model, partners: dict, out: dict, initial) -> None:
    """Everything a resumed run needs after the last completed stage."""
    folder.mkdir(parents=True, exist_ok=True)
    arrays = _arrays(partners)
    if initial:
        for key, v in initial.items():
            arrays[f"initial.{key}"] = v
    tmp = folder / "state.tmp.npz"
    np.savez(tmp, **arrays)
    tmp.replace(folder / "state.npz")
    meta = {"model": model.model_dump(mode="json"), "install": out["install"],
            "stages": out["stages"]}
    (folder / "stages.json").write_text(json.dumps(meta, indent=1, default=float))


def _physics(dump: dict) -> dict:
    """A model's dump less what a resumed run may change: the outputs and step limits."""
    d = json.loads(json.dumps(dump))
    d.pop("output", None)
    d.get("coupling", {}).pop("max_iterations", None)
    for sub in d.get("subdomains", {}).values():
        if isinstance(sub.get("quasi_static"), dict):
            sub["quasi_static"].pop("max_steps", None)
    return d


def saved_model(folder: Path):
    """The model a staged run saved in ``folder`` (for ``bemdem run --resume DIR``)."""
    from bemdem.model.schema import Model

    meta = Path(folder) / STATE_DIR / "stages.json"
    if not meta.is_file():
        raise ModelError(f"--resume {folder}: no saved stage there (expected "
                         f"{STATE_DIR}/stages.json); was it the output folder of a staged "
                         "excavation?")
    return Model.model_validate(json.loads(meta.read_text())["model"])


def load_state(folder: Path, model, partners: dict) -> dict:
    """Put the state saved in ``folder`` back into ``partners`` (built afresh from the same
    model); returns ``{"install", "stages", "initial"}`` for :func:`run_stages`."""
    folder = Path(folder) / STATE_DIR
    meta_path, arr_path = folder / "stages.json", folder / "state.npz"
    if not (meta_path.is_file() and arr_path.is_file()):
        raise ModelError(f"--resume: no saved stage in {folder.parent} (expected "
                         f"{STATE_DIR}/state.npz and {STATE_DIR}/stages.json)")
    meta = json.loads(meta_path.read_text())
    if _physics(meta["model"]) != _physics(model.model_dump(mode="json")):
        raise ModelError(f"--resume: the model differs from the one that ran in "
                         f"{folder.parent}; resume with the same model file and --set options "
                         "(only output, coupling.max_iterations and quasi_static.max_steps "
                         "may change)")
    z = np.load(arr_path)
    for name, p in partners.items():
        if isinstance(p, BemPartner):
            p._u = z[f"{name}.u"].copy()
            continue
        s, parts = p.system, _parts(p)
        for part, attrs in _STATE:
            for attr in attrs:
                key = f"{name}.{part}.{attr}"
                if attr == "_fc_m" and key not in z.files:
                    continue  # saved before the rotation tie: none were accumulated
                setattr(parts[part], attr, np.ascontiguousarray(z[key]))
        t_sim, steps, t_fem, solves = z[f"{name}.clock"]
        s.sim.time, s.sim.steps, s.fem.time = float(t_sim), int(steps), float(t_fem)
        p.solves = int(solves)
        s.sim.work = np.ascontiguousarray(z[f"{name}.sim.work"])
        for key in p._applied:
            p._applied[key] = z[f"{name}.applied.{key}"].copy()
        s.sim._rebuild()
    initial = {k[len("initial."):]: z[k].copy() for k in z.files if k.startswith("initial.")}
    return {"install": meta["install"], "stages": meta["stages"], "initial": initial or None}
