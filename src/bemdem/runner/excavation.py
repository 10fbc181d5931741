"""Running a staged excavation from a model: per-stage records, outputs and measures.

After each stage (:mod:`bemdem.runner.staged`) it records the ground reaction curve (support
left against the wall's radial displacement at the crown, the springlines and the invert,
:data:`bemdem.runner.opening.POINTS`) and the bonds broken, and writes the stage's VTK and
probes; at the end the damage by mode and stage and its extent against the angle, and,
for a circular opening and unbreakable bonds, the comparison with Kirsch
(:func:`bemdem.runner.opening.kirsch_validation`).
"""

from __future__ import annotations

import numpy as np

from bemdem.bem.partner import BemPartner
from bemdem.dem.output import write_bonds_vtk, write_particles_vtk
from bemdem.output import write_boundary_vtk, write_probes_csv
from bemdem.runner import events as ev
from bemdem.runner.kinds import DEM_FEM
from bemdem.runner.opening import (
    POINTS,
    damage_extent,
    kirsch_validation,
    opening_circle,
    unbreakable,
    wall_record,
)
from bemdem.runner.outputs import write_fem_vtk
from bemdem.runner.probes import probe_table, probe_values
from bemdem.runner.staged import StageLoop, excavated, run_stages
from bemdem.runner.state import STATE_DIR, load_state, save_state

__all__ = ["run_excavation", "StageRecorder"]


def _grc_row(rec: dict) -> dict:
    """A stage's row of the ground reaction curve: its support and the wall's radial
    displacement at the named points."""
    return {"stage": rec["stage"], "support": rec["support"],
            **{p: rec["wall"][p] for p in POINTS}}


class StageRecorder:
    """Completes each stage's record and writes its outputs (the ``on_stage`` of
    :func:`~bemdem.runner.staged.run_stages`)."""

    def __init__(self, ctx, name: str):
        self.ctx, self.name = ctx, name
        self.setup = ctx.built.dems[name]
        self.grc: list[dict] = []
        self.broken = [0, 0]
        model = ctx.model
        self.probe_names = [pr.name for pr in model.output.probes for _ in pr.points]
        self.owners = np.array([o for o, _ in ctx.built.probes]) if ctx.built.probes else None
        self.points = (np.array([p for _, p in ctx.built.probes]) if ctx.built.probes
                       else None)

    def resumed(self, records: list[dict]) -> None:
        """Take the records of stages done before a resume."""
        for rec in records:
            self.grc.append(_grc_row(rec))
        if records:
            b = records[-1]["bonds"]
            self.broken = [b["broken_tension"], b["broken_shear"]]

    def __call__(self, k: int, rec: dict) -> None:
        setup = self.setup
        rec["wall"] = wall_record(setup)
        counts = setup.sim.bonds.counts()
        rec["new_broken"] = {"tension": counts["broken_tension"] - self.broken[0],
                             "shear": counts["broken_shear"] - self.broken[1]}
        self.broken = [counts["broken_tension"], counts["broken_shear"]]
        self.grc.append(_grc_row(rec))
        self._write_parts(k)
        self._probe(k)
        n = len(setup.excavation.stages)
        self.ctx.report.emit(ev.StageFinished(
            k, n, rec["support"], bool(rec["converged"]), int(rec["iterations"]),
            float(rec["seconds"]), dict(rec["wall"]), counts["broken_tension"],
            counts["broken_shear"]))

    def _bems(self):
        return {n: p for n, p in self.ctx.partners.items() if isinstance(p, BemPartner)}

    def _write_parts(self, k: int) -> None:
        out, setup, name, tag = self.ctx.out, self.setup, self.name, f"stage{k}"
        sim, kw = setup.sim, DEM_FEM.particle_fields(setup)
        out.write(f"{name}_particles_{tag}.vtu", lambda p: write_particles_vtk(p, sim, **kw),
                  "vtk")
        out.write(f"{name}_bonds_{tag}.vtu", lambda p: write_bonds_vtk(p, sim), "vtk")
        out.write(f"{name}_fem_{tag}.vtu", lambda p: write_fem_vtk(p, setup), "vtk")
        for bname, p in self._bems().items():
            sol = p.solution()
            out.write(f"{bname}_boundary_{tag}.vtu", lambda f, p=p, sol=sol: write_boundary_vtk(
                f, p.region.mesh, sol.u, p.region.total_traction(sol)), "vtk")

    def parts(self) -> list[str]:
        """The stems of the per-stage VTK files (one ParaView collection each)."""
        return [f"{self.name}_particles", f"{self.name}_bonds", f"{self.name}_fem",
                *(f"{b}_boundary" for b in self._bems())]

    def _probe(self, k: int) -> None:
        if self.points is None:
            return
        bems = {n: (p.region, p.solution()) for n, p in self._bems().items()
                if np.any(self.owners == n)}
        u, s, _ = probe_values(self.owners, self.points, bems, {self.name: self.setup},
                               self.ctx.model.output.measure_radius)
        self.ctx.stage_probes[k] = probe_table(self.probe_names, self.points, u, s)
        self.ctx.out.write(f"probes_stage{k}.csv", lambda p: write_probes_csv(
            p, self.probe_names, self.points, u, s))


def run_excavation(ctx, progress=None, dem_progress=None) -> None:
    """Install, run the stages (recording each), and evaluate; fills ``ctx.summary``."""
    name = excavated(ctx.built.dems)
    setup = ctx.built.dems[name]
    exc = setup.excavation
    loop = StageLoop(ctx.model, name, setup, ctx.partners, ctx.ifaces)
    recorder = StageRecorder(ctx, name)
    if ctx.resume:
        load_state(ctx.out.folder, ctx.model, loop)
        ctx.report.note(f"resuming after stage {len(loop.records) - 1} of {len(exc.stages)}")
        recorder.resumed(loop.records)
    save = None
    if ctx.out.enabled:
        def save(lp):
            save_state(ctx.out.folder / STATE_DIR, ctx.model, lp)
    err = None
    try:
        with ctx.report.phase("coupling", f"excavating in {len(exc.stages)} stages "
                              f"({exc.removed} discs removed, {len(exc.wall)} wall discs)"):
            res = run_stages(loop, ctx.report.emit, progress, dem_progress, recorder, save)
    except BaseException as e:  # a failure or Ctrl-C: record what was done, then let the
        err = e                 # pipeline report it
        res = {"stages": getattr(e, "stages", loop.records), "install": loop.install}
    _record(ctx, setup, res, recorder)
    if err is not None:
        raise err
    if res.get("not_converged") is not None:
        ctx.summary["message"] = _not_converged(ctx, res)
    _finish(ctx, setup, res, recorder)


def _not_converged(ctx, res: dict) -> str:
    """What ``summary.json`` ``message`` says of a stage that did not converge: that
    stage's own iterations against the limit per stage, and how to go on."""
    k, rec = res["not_converged"], res["stages"][-1]
    if ctx.model.coupling.mode == "condensed":
        ratio = rec.get("unbalanced_ratio")
        what = (f"stage {k} did not reach equilibrium in condensed mode (unbalanced ratio "
                f"{'?' if ratio is None else f'{ratio:.3g}'})")
    else:
        what = (f"stage {k} did not converge in {rec['iterations']} iterations (limit "
                f"{int(ctx.model.coupling.max_iterations)} per stage)")
    what += "; the run stopped there"
    if ctx.out.enabled and k > 0:
        what += (f"; the state after stage {k - 1} is saved: bemdem run --resume "
                 f"{ctx.out.folder} goes on from stage {k} (give the model and --set "
                 "coupling.max_iterations=N to allow more iterations)")
    return what


def _record(ctx, setup, res: dict, recorder: StageRecorder) -> None:
    """The excavation's entry of ``summary.json`` and the ground reaction table."""
    exc, stages = setup.excavation, res["stages"]
    ctx.summary["excavation"] = {
        "subdomain": setup.name, "removed": exc.removed, "wall_discs": int(len(exc.wall)),
        "support_resultant": np.abs(exc.support).sum(axis=0).tolist(),
        "install": res.get("install"), "mode": ctx.model.coupling.mode, "stages": stages,
        "iterations_per_stage": [s["iterations"] for s in stages]}
    ctx.summary["converged"] = bool(stages) and all(s["converged"] for s in stages) and \
        len(stages) == len(exc.stages)
    ctx.summary["iterations"] = int(sum(s["iterations"] for s in stages))
    ctx.out.rows("ground_reaction.csv", recorder.grc)
    ctx.out.collections({part: [(float(r["stage"]), f"{part}_stage{r['stage']}.vtu")
                                for r in stages] for part in recorder.parts()})


def _finish(ctx, setup, res: dict, recorder: StageRecorder) -> None:
    """Damage, Kirsch validation and the excavation's figures."""
    exc, stages = setup.excavation, res["stages"]
    rows = damage_extent(setup)
    ctx.out.rows("damage_extent.csv", rows)
    ctx.summary["excavation"]["damage"] = {
        "bonds": setup.sim.bonds.counts(),
        "max_depth": max(r["depth"] for r in rows),
        "by_stage": [{"stage": s["stage"], **s["new_broken"]} for s in stages]}
    complete = res.get("not_converged") is None and len(stages) == len(exc.stages)
    if complete and opening_circle(setup) is not None and unbreakable(setup) and \
            float(exc.stages[-1]) == 0.0:
        ctx.summary["validation"] = kirsch_validation(setup, ctx.model, ctx.partners)
    ctx.summary["excavation"]["grc"] = recorder.grc
    if ctx.out.figures:
        from bemdem.output.tunnel_figures import plot_tunnel

        with ctx.report.phase("figures", "drawing the excavation's figures"):
            for p in plot_tunnel(ctx.out.folder, setup, ctx.summary, ctx.model.name):
                ctx.out.record(p.name)
