"""The run pipeline: build, solve, probe, validate, write.

:func:`run` is ``bemdem.run``, and ``bemdem run`` is a thin wrapper of it
(:func:`run_model`).  Whatever happens, the summary is completed with the status
(``ok``, ``not_converged``, ``failed``, ``interrupted``) and, with an output folder,
written as ``summary.json`` beside everything computed before a failure.  The folder is
checked and locked first (:meth:`~bemdem.runner.outputs.Outputs.lock`, :func:`_claim`).
"""

from __future__ import annotations

import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bemdem import __version__
from bemdem.dem.driver import History
from bemdem.errors import BemdemError, ModelError
from bemdem.laboratory.auto import resolve_strengths
from bemdem.model.build import require_supported
from bemdem.model.schema import Model
from bemdem.runner import events as ev
from bemdem.runner.build import Built, build
from bemdem.runner.kinds import BEM, kind_of
from bemdem.runner.outputs import Outputs
from bemdem.runner.progress import ConsolePrinter, Reporter
from bemdem.runner.result import Result, SubdomainResult

__all__ = ["run", "run_model", "RunContext"]


def _versions() -> dict[str, str]:
    import matplotlib
    import meshio
    import numba
    import pydantic
    import scipy

    return {
        "bemdem": __version__, "python": platform.python_version(), "numpy": np.__version__,
        "scipy": scipy.__version__, "numba": numba.__version__,
        "pydantic": pydantic.__version__, "matplotlib": matplotlib.__version__,
        "meshio": meshio.__version__,
    }


@dataclass
class RunContext:
    """What the phases of one run share.

    Attributes
    ----------
    model, out (the writer), report (timings and events), summary (``summary.json``)
    resume : continue a staged excavation saved in ``out``
    force : go on when the model's estimated memory exceeds the machine's
    noted : how many of the summary's notes were printed (emitted as Note events)
    built : the subdomains (:class:`~bemdem.runner.build.Built`)
    solutions : BEM name -> boundary solution; histories : DEM name -> its History
    partners, ifaces : the coupling's, when the model is coupled
    probe_names, probe_points, probe_u, probe_s : the probes' values
    """

    model: Model
    out: Outputs
    report: Reporter
    summary: dict
    resume: bool = False
    force: bool = False
    noted: int = 0
    built: Built | None = None
    solutions: dict = field(default_factory=dict)
    histories: dict = field(default_factory=dict)
    partners: dict = field(default_factory=dict)
    ifaces: list = field(default_factory=list)
    probe_names: list = field(default_factory=list)
    probe_points: np.ndarray | None = None
    probe_u: np.ndarray | None = None
    probe_s: np.ndarray | None = None
    curves: dict | None = None
    fields: dict = field(default_factory=dict)
    stage_probes: dict = field(default_factory=dict)

    def subdomain_summary(self, name: str) -> dict:
        return self.summary["subdomains"].setdefault(name, {})

    def bems(self) -> dict:
        """BEM name -> (region, solution) of the solved regions."""
        return {n: (r, self.solutions[n]) for n, r in self.built.regions.items()
                if n in self.solutions}


# ------------------------------------------------------------------------- phases


def build_phase(ctx: RunContext) -> None:
    """``auto`` bond laws and strengths calibrated (or read from the cache), then meshes,
    packings, the overlap and the probes' owners."""
    if any(sub.bonds_spec() is not None and sub.bonds_spec().calibrated
           for sub in ctx.model.subdomains.values()):
        with ctx.report.phase("calibrate", "calibrating the bonds' strengths"):
            resolved = resolve_strengths(ctx.model)
        ctx.model = resolved.model
        ctx.summary["notes"] += resolved.notes
        ctx.summary["calibration"] = {
            name: {"cached": resolved.cached[name], "bonds": cal["bonds"],
                   "target": cal["target"], "achieved": cal["achieved"]}
            for name, cal in resolved.calibrations.items()}
    with ctx.report.phase("build", "building meshes and packings"):
        ctx.built = build(ctx.model, ctx.force)
    ctx.summary["notes"] += ctx.built.notes
    _emit_notes(ctx)
    for name, reg in ctx.built.regions.items():
        ctx.summary["subdomains"][name] = BEM.summary(reg)


def _emit_notes(ctx: RunContext) -> None:
    """The summary's notes not yet emitted, as Note events (``note: ...`` on the console
    of a run that is not quiet)."""
    notes = ctx.summary["notes"]
    for text in notes[ctx.noted:]:
        ctx.report.note(f"note: {text}")
    ctx.noted = len(notes)


def solve_phase(ctx: RunContext) -> None:
    """The coupled subdomains together, then every other subdomain alone."""
    from bemdem.runner.coupled import solve_coupled

    if ctx.resume and not ctx.built.coupled:
        raise ModelError("--resume continues a staged excavation; this model has none")
    if ctx.built.coupled:
        solve_coupled(ctx)
    regions = ctx.built.regions
    require_supported({n: r for n, r in regions.items() if n not in ctx.partners})
    for name, reg in regions.items():
        if name not in ctx.solutions:
            _solve_bem(ctx, name, reg)
    for name, setup in ctx.built.dems.items():
        if name in ctx.partners:
            with ctx.report.phase("output", f"writing DEM/FEM outputs of '{name}'"):
                kind_of(setup).write(ctx.out, setup, ctx.histories[name],
                                     ctx.model.output.figures)
        else:
            _run_alone(ctx, name, setup)


def _solve_bem(ctx: RunContext, name: str, reg) -> None:
    from bemdem.runner.single import solve_bem

    with ctx.report.phase("solve", f"solving BEM region '{name}' ({reg.mesh.n_nodes} nodes)"):
        ctx.solutions[name] = solve_bem(reg)
    ctx.subdomain_summary(name)["timings"] = dict(reg.timings)


def _run_alone(ctx: RunContext, name: str, setup) -> None:
    """A DEM or DEM/FEM subdomain on its own conditions, with its summary and outputs."""
    kind = kind_of(setup)
    qs = setup.spec.quasi_static
    progress = ctx.report.dem_progress(None if qs.tolerance is None else float(qs.tolerance))
    with ctx.report.phase("dem", kind.label(setup)):
        try:
            hist = kind.run_alone(setup, ctx.out, progress)
        except BemdemError:
            ctx.summary["subdomains"][name] = kind.summary(setup, History())
            kind.write(ctx.out, setup, History(), figures=False)
            raise
    ctx.histories[name] = hist
    ctx.summary["subdomains"][name] = kind.summary(setup, hist)
    ctx.summary["notes"] += kind.notes(setup, ctx.summary["subdomains"][name])
    with ctx.report.phase("output", f"writing outputs of '{name}'"):
        kind.write(ctx.out, setup, hist, ctx.model.output.figures)


def probe_phase(ctx: RunContext) -> None:
    """Every probe point, measured by the subdomain that owns it."""
    from bemdem.output import write_probes_csv
    from bemdem.runner.probes import probe_values

    probes = ctx.built.probes
    if not probes:
        return
    with ctx.report.phase("probes", f"evaluating {len(probes)} probe points"):
        names = []
        for pr in ctx.model.output.probes:
            names += [pr.name] * len(pr.points)
        pts = np.array([p for _, p in probes])
        owners = np.array([o for o, _ in probes])
        u, s, radii = probe_values(owners, pts, ctx.bems(), ctx.built.dems,
                                   ctx.model.output.measure_radius)
        for name, rad in radii.items():
            ctx.subdomain_summary(name)["probe_measure_radius"] = rad
        ctx.probe_names, ctx.probe_points, ctx.probe_u, ctx.probe_s = names, pts, u, s
        ctx.out.write("probes.csv", lambda p: write_probes_csv(p, names, pts, u, s))


def validate_phase(ctx: RunContext) -> None:
    """The model's ``reference``: errors against its closed form."""
    ref = ctx.model.reference
    if ref is None:
        return
    if ref.kind == "uniaxial":
        from bemdem.runner.validation import compare_uniaxial

        if ctx.probe_points is not None:
            ctx.summary["validation"] = compare_uniaxial(ctx.model, ctx.probe_points,
                                                         ctx.probe_u)
        return
    from bemdem.runner.validation import compare

    with ctx.report.phase("validation", f"comparing with the {ref.kind} solution"):
        ctx.summary["validation"], ctx.curves = compare(ctx.model, ctx.built.regions,
                                                        ctx.solutions)


def write_phase(ctx: RunContext) -> None:
    """The BEM regions' field samples, VTK files and the figures."""
    from bemdem.bem.interior import evaluate
    from bemdem.bem.sampling import field_grid
    from bemdem.output import write_boundary_vtk, write_field_vtk

    o = ctx.model.output
    if o.field and (ctx.out.vtk or ctx.out.figures):
        for name, reg in ctx.built.regions.items():
            with ctx.report.phase("field", f"sampling the field of '{name}'"):
                gp, tri = field_grid(reg, o.field_points)
                gu, gs, _ = evaluate(reg, ctx.solutions[name], gp, check=False)
                ctx.fields[name] = (gp, tri, gu, gs)
    if ctx.out.vtk:
        with ctx.report.phase("output", "writing VTK"):
            for name, (reg, sol) in ctx.bems().items():
                ctx.out.write(f"{name}_boundary.vtu", lambda p, reg=reg, sol=sol:
                              write_boundary_vtk(p, reg.mesh, sol.u, reg.total_traction(sol)),
                              "vtk")
                if name in ctx.fields:
                    gp, tri, gu, gs = ctx.fields[name]
                    ctx.out.write(f"{name}_field.vtu", lambda p, f=ctx.fields[name]:
                                  write_field_vtk(p, *f), "vtk")
    if ctx.out.figures:
        from bemdem.runner.figures import draw_figures

        with ctx.report.phase("figures", "drawing figures"):
            draw_figures(ctx)


PHASES = (build_phase, solve_phase, probe_phase, validate_phase, write_phase)


# ------------------------------------------------------------------------- results


def _result(ctx: RunContext) -> Result:
    """The in-memory :class:`~bemdem.runner.result.Result` of a finished (or stopped) run."""
    from bemdem.runner.probes import probe_table

    probes = None
    if ctx.probe_points is not None:
        probes = probe_table(ctx.probe_names, ctx.probe_points, ctx.probe_u, ctx.probe_s)
    stages = []
    for rec in (ctx.summary.get("excavation") or {}).get("stages", []):
        stages.append({**rec, "probes": ctx.stage_probes.get(rec["stage"])})
    subs = {}
    evaluate = None
    if ctx.built is not None:
        for name, obj in ctx.built.subdomains().items():
            kind = kind_of(obj)
            if kind.type == "bem" and name not in ctx.solutions:
                continue
            subs[name] = SubdomainResult(kind.type, kind.arrays(obj, ctx.solutions.get(name)))
        if len(ctx.solutions) == len(ctx.built.regions):
            evaluate = _evaluator(ctx)
    return Result(ctx.summary, probes, stages, subs, ctx.out.folder, evaluate)


def _evaluator(ctx: RunContext):
    from bemdem.runner.build import owners_of
    from bemdem.runner.probes import probe_values

    bems, dems = ctx.bems(), dict(ctx.built.dems)
    radius = ctx.model.output.measure_radius

    def evaluate(points):
        owners = owners_of(points, ctx.built.regions, dems)
        u, s, _ = probe_values(owners, points, bems, dems, radius)
        return u, s

    return evaluate


# ------------------------------------------------------------------------- entry points


def _new_summary(model: Model, report: Reporter, out: Outputs) -> dict:
    return {
        "name": model.name, "status": "running", "message": None,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "plane": model.plane,
        "versions": _versions(), "timings": report.timings, "subdomains": {}, "notes": [],
        "files": out.files,
    }


def run(model: Model, out: Path | str | None = None, quiet: bool = True, on_event=None,
        resume: bool = False, overwrite: bool = False, force: bool = False) -> Result:
    """Run ``model``; return its :class:`~bemdem.runner.result.Result`.

    Parameters
    ----------
    model : a :class:`bemdem.Model` (``bemdem.load_model``)
    out : output folder, written exactly as ``bemdem run --out`` writes it; None writes
        nothing (no folder, no lock)
    quiet : print nothing (default); otherwise the console shows the run's progress
    on_event : called with every :mod:`bemdem.runner.events` event; raising
        :class:`~bemdem.runner.events.StopRun` stops the run (status ``interrupted``)
    resume : continue the staged excavation saved in ``out`` from its last completed stage;
        a run that finished (every stage, status ``ok``) is left as it is and its stored
        summary returned
    overwrite : replace the results of another run in ``out`` (what its ``summary.json``
        lists in ``files``, the summary and ``state/``; nothing else); without it a folder
        holding a ``summary.json`` is refused
    force : go on when the memory the model is estimated to need exceeds the machine's
        available memory (otherwise refused with a ModelError before anything is built)

    The folder is locked while the run writes (``.bemdem.lock``), and ``summary.json`` is
    written with ``status: running`` at the start and completed at the end: ``ok``,
    ``not_converged`` (a coupled run or an excavation stage that did not converge: its
    ``message`` says which), ``failed`` or ``interrupted``.

    Raises
    ------
    ModelError
        For bad input found while building (the summary is written first), and for a
        folder refused (another run's results, another run writing there, nothing to
        resume), before anything is written.  A failed solve does not raise: its result has
        ``status`` ``failed`` and the ``message``.
    KeyboardInterrupt
        After the summary is written with ``status`` ``interrupted`` (a staged run keeps
        its saved state for ``resume``).
    """
    outputs = Outputs(out, model.output.vtk, model.output.figures)
    if resume and not outputs.enabled:
        raise ModelError("resume: give the output folder of the run to continue (out=...)")
    report = Reporter([on_event, None if quiet else ConsolePrinter()])
    try:
        outputs.lock()
        try:
            finished = _claim(outputs, model, resume, overwrite)
            if finished is not None:
                report.note(finished[1])
                return finished[0]
            ctx = RunContext(model, outputs, report, _new_summary(model, report, outputs),
                             resume, force)
            outputs.json("summary.json", ctx.summary)  # status: running
            return _run_phases(ctx)
        finally:
            outputs.unlock()
    finally:
        report.close()


def _claim(outputs: Outputs, model: Model, resume: bool, overwrite: bool):
    """Check the output folder against the policy (README, *Outputs*) before anything is
    written; returns ``(result, message)`` for a resumed run that had finished, else None.
    """
    if not outputs.enabled:
        return None
    if resume and overwrite:
        raise ModelError("--resume continues the run in its folder and --overwrite replaces "
                         "it: give one of them")
    prev = outputs.previous()
    if resume:
        from bemdem.runner.state import saved_stages, stage_count

        saved, n = saved_stages(outputs.folder, model), stage_count(model)
        if len(saved) >= n:
            if prev is not None and prev.get("status") == "ok":
                return (_stored_result(outputs, prev),
                        f"{outputs.folder}: the run is finished (all {n} stages done, "
                        "status ok); nothing to resume, its files are left as they are")
            raise ModelError(
                f"--resume {outputs.folder}: every stage is saved but the run stopped "
                f"before its outputs were complete (summary status "
                f"{(prev or {}).get('status', 'missing')}); run it again with --overwrite")
        if prev:
            outputs.adopt(prev.get("files"))
        return None
    if prev is None:
        return None
    if not overwrite:
        what = "" if not prev else (f" (model {prev.get('name', '?')!r}, status "
                                    f"{prev.get('status', '?')})")
        hint = ""
        if prev.get("status") in ("interrupted", "running", "not_converged", "failed") and \
                (outputs.folder / "state" / "stages.json").is_file():
            hint = f", or continue it with bemdem run --resume {outputs.folder}"
        raise ModelError(
            f"--out {outputs.folder}: holds the results of another run{what}; give "
            f"--overwrite to replace them (only the files its summary.json lists are "
            f"removed), choose another folder{hint}")
    outputs.clear(prev)
    return None


def _stored_result(outputs: Outputs, summary: dict) -> Result:
    """The result of a finished run read back from its folder: its summary and probe
    tables (no arrays: the subdomains are not rebuilt)."""
    import pandas as pd

    def table(name):
        path = outputs.folder / name
        return pd.read_csv(path) if path.is_file() else None

    stages = [{**rec, "probes": table(f"probes_stage{rec['stage']}.csv")}
              for rec in (summary.get("excavation") or {}).get("stages", [])]
    return Result(summary, table("probes.csv"), stages, {}, outputs.folder, None)


def _run_phases(ctx: RunContext) -> Result:
    """The phases, with the summary completed (and written) whatever happens."""
    t0 = time.perf_counter()
    try:
        for phase in PHASES:
            phase(ctx)
        _completed(ctx)
    except ev.StopRun as exc:
        _stopped(ctx, str(exc) or "stopped by the caller")
    except KeyboardInterrupt:
        _stopped(ctx, "interrupted (Ctrl-C)")
        _finish(ctx, t0)
        raise
    except BemdemError as exc:
        _failed(ctx, str(exc))
        if isinstance(exc, ModelError):
            _finish(ctx, t0)
            raise
    except Exception as exc:
        _failed(ctx, f"internal error: {type(exc).__name__}: {exc}")
        _finish(ctx, t0)
        raise
    _finish(ctx, t0)
    return _result(ctx)


def _completed(ctx: RunContext) -> None:
    """Status ``ok``, or ``not_converged`` with a message saying what did not converge."""
    s = ctx.summary
    if s.get("converged") is not False:
        s["status"] = "ok"
        return
    s["status"] = "not_converged"
    if s.get("message"):
        return
    cs = ctx.model.coupling
    if cs.mode == "condensed":
        ratio = (s.get("coupling") or {}).get("unbalanced_ratio")
        s["message"] = ("the condensed run ended out of equilibrium (unbalanced ratio "
                        f"{'?' if ratio is None else f'{ratio:.3g}'})")
    else:
        s["message"] = (f"the coupling did not converge in {s.get('iterations')} "
                        f"iterations (limit {int(cs.max_iterations)})")


def _stopped(ctx: RunContext, message: str) -> None:
    ctx.summary["status"] = "interrupted"
    ctx.summary["message"] = message


def _failed(ctx: RunContext, message: str) -> None:
    ctx.summary["status"] = "failed"
    ctx.summary["message"] = message


def _finish(ctx: RunContext, t0: float) -> None:
    ctx.summary["timings"]["total"] = time.perf_counter() - t0
    ctx.out.json("summary.json", ctx.summary)
    try:  # the notes added after the build (solves, excavation, coupling), once written
        _emit_notes(ctx)
    except ev.StopRun:
        pass


def run_model(model: Model, out_dir: Path, quiet: bool = False, resume: bool = False,
              overwrite: bool = False, force: bool = False) -> dict:
    """``bemdem run``: :func:`run` into ``out_dir``; returns the summary."""
    return run(model, out=out_dir, quiet=quiet, resume=resume, overwrite=overwrite,
               force=force).summary
