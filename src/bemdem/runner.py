"""Run a model end to end: build, solve, evaluate, write.

The orchestration behind ``bemdem run``.  Whatever happens, ``summary.json`` is written
with the status, and everything computed before a failure is kept.
"""

from __future__ import annotations

import platform
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from bemdem import __version__
from bemdem.errors import BemdemError, ModelError
from bemdem.model.schema import Model

__all__ = ["run_model"]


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


class _Progress:
    """Rich status lines for the run's stages (silent when quiet)."""

    def __init__(self, quiet: bool):
        self.quiet = quiet
        self.timings: dict[str, float] = {}
        if not quiet:
            from rich.console import Console

            self.console = Console(stderr=True, highlight=False)

    @contextmanager
    def stage(self, key: str, text: str):
        t0 = time.perf_counter()
        if self.quiet:
            yield
        else:
            with self.console.status(text) as st:
                self._status, self._text = st, text
                yield
            self._status = None
            self.console.print(f"[green]done[/] {text} ({time.perf_counter() - t0:.2f} s)")
        self.timings[key] = self.timings.get(key, 0.0) + time.perf_counter() - t0

    def note(self, text: str) -> None:
        if not self.quiet:
            self.console.print(text)

    def update(self, text: str) -> None:
        """Show ``text`` beside the running stage's title."""
        st = getattr(self, "_status", None)
        if st is not None:
            st.update(f"{self._text}: {text}")


def run_model(model: Model, out_dir: Path, quiet: bool = False, resume: bool = False) -> dict:
    """Build, solve and post-process ``model``; write results into ``out_dir``.

    Returns
    -------
    dict
        The summary (also written as ``summary.json``); ``status`` is "ok" or "failed".

    Raises
    ------
    ModelError
        For input problems found while building (after the summary is written).

    ``resume``: continue a staged excavation from the last stage completed in ``out_dir``.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ModelError(f"--out {out_dir}: exists and is not a folder")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ModelError(f"--out {out_dir}: cannot create the folder ({exc.strerror})") from None
    from bemdem.output import write_json

    prog = _Progress(quiet)
    summary: dict = {
        "name": model.name, "status": "running", "message": None,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "plane": model.plane,
        "versions": _versions(), "timings": prog.timings, "subdomains": {}, "notes": [],
        "files": [],
    }
    t_start = time.perf_counter()
    try:
        _run(model, out_dir, prog, summary, resume)
        summary["status"] = "ok"
    except ModelError as exc:
        summary["status"] = "failed"
        summary["message"] = str(exc)
        _finish(summary, t_start, out_dir, write_json)
        raise
    except BemdemError as exc:
        summary["status"] = "failed"
        summary["message"] = str(exc)
    except Exception as exc:
        summary["status"] = "failed"
        summary["message"] = f"internal error: {type(exc).__name__}: {exc}"
        _finish(summary, t_start, out_dir, write_json)
        raise
    _finish(summary, t_start, out_dir, write_json)
    return summary


def _finish(summary, t_start, out_dir, write_json):
    summary["timings"]["total"] = time.perf_counter() - t_start
    write_json(out_dir / "summary.json", summary)


def _run(model: Model, out_dir: Path, prog: _Progress, summary: dict,
         resume: bool = False) -> None:
    from bemdem.bem.interior import evaluate
    from bemdem.errors import SolverError
    from bemdem.model.build import build_dems, build_regions, locate_probes, require_supported

    coupled = bool(model.interfaces)
    with prog.stage("build", "building meshes and packings"):
        divisions = None
        if coupled:
            from bemdem.coupled_run import interface_divisions, lattice_divisions

            bem_div, div_notes = lattice_divisions(model)
            summary["notes"] += div_notes
            regions = build_regions(model, bem_div)
            divisions = interface_divisions(model, regions)
        else:
            regions = build_regions(model)
        _check_insitu(model)
        dems = build_dems(model, divisions)
        probes = locate_probes(model, regions, dems)
    for name, reg in regions.items():
        m = reg.mesh
        summary["subdomains"][name] = {
            "type": "bem", "region": "infinite" if reg.infinite else "finite",
            "elements": m.n_elements, "nodes": m.n_nodes, "traction_nodes": m.n_tnodes,
            "element_types": sorted({"linear" if k == 2 else "quadratic" for k in m.nen}),
        }
        summary["notes"] += [f"{name}: {n}" for n in m.notes]
    solutions = {}
    dem_results = {}
    partners = {}
    if resume and not coupled:
        raise ModelError("--resume continues a staged excavation; this model has none")
    if coupled:
        partners = _run_coupled(model, regions, dems, prog, summary, out_dir, resume)
        for name, p in partners.items():
            if name in regions:
                solutions[name] = p.solution()
            else:
                dem_results[name] = dems[name]
    require_supported({n: r for n, r in regions.items() if n not in partners})
    for name, reg in regions.items():
        if name in solutions:
            continue
        with prog.stage("solve", f"solving BEM region '{name}' ({reg.mesh.n_nodes} nodes)"):
            solutions[name] = reg.solve()
        summary["subdomains"][name]["timings"] = dict(reg.timings)
        if not np.all(np.isfinite(solutions[name].u)):
            raise SolverError(f"subdomain '{name}': non-finite boundary solution")
    files = summary["files"]
    from bemdem.output import write_boundary_vtk, write_probes_csv
    from bemdem.probing import probe_values

    if dems:
        from bemdem import dem_run

        for name, setup in dems.items():
            if name in partners:
                from bemdem.demfem_run import History, write_demfem_outputs

                with prog.stage("output", f"writing DEM/FEM outputs of '{name}'"):
                    files += write_demfem_outputs(setup, History(partners[name].history),
                                                  out_dir, model.output.vtk,
                                                  model.output.figures)
                continue
            if hasattr(setup, "mesh"):
                _run_demfem(name, setup, model, out_dir, prog, summary)
                dem_results[name] = setup
                continue
            summary["subdomains"][name] = {"type": "dem", "particles": setup.sim.discs.n,
                                           "bonds": setup.sim.bonds.n}
            with prog.stage("dem", f"running DEM '{name}' ({setup.sim.discs.n} discs, "
                            f"dt = {setup.sim.dt:.3g} s)"):
                try:
                    hist, snap = dem_run.run_dem(setup, out_dir, model.output.vtk)
                except BemdemError:
                    files += dem_run.write_dem_outputs(setup, dem_run.History(), out_dir,
                                                       model.output.vtk, False)
                    summary["subdomains"][name] = dem_run.dem_summary(setup, dem_run.History())
                    raise
            files += snap
            summary["subdomains"][name] = dem_run.dem_summary(setup, hist)
            ratio = summary["subdomains"][name]["final"]["unbalanced_ratio"]
            if not ratio < 1e-3:
                summary["notes"].append(
                    f"{name}: not in equilibrium at the end (unbalanced-force ratio "
                    f"{ratio:.3g}); under the loads the assembly may be failing or collapsing, "
                    "or the protocol is too short; see the history and damage outputs"
                )
            with prog.stage("output", f"writing DEM outputs of '{name}'"):
                files += dem_run.write_dem_outputs(setup, hist, out_dir, model.output.vtk,
                                                   model.output.figures)
            dem_results[name] = setup

    if probes:
        with prog.stage("probes", f"evaluating {len(probes)} probe points"):
            names = []
            for pr in model.output.probes:
                names += [pr.name] * len(pr.points)
            pts = np.array([p for _, p in probes])
            owners = np.array([o for o, _ in probes])
            u, s, radii = probe_values(
                owners, pts, {n: (reg, solutions[n]) for n, reg in regions.items()},
                dem_results, model.output.measure_radius)
            for name, rad in radii.items():
                summary["subdomains"][name]["probe_measure_radius"] = rad
            files.append(write_probes_csv(out_dir / "probes.csv", names, pts, u, s).name)
    curves = None
    if model.reference is not None and model.reference.kind == "uniaxial":
        from bemdem.validation import compare_uniaxial

        if probes:
            summary["validation"] = compare_uniaxial(model, pts, u)
    elif model.reference is not None:
        from bemdem.validation import compare

        with prog.stage("validation", f"comparing with the {model.reference.kind} solution"):
            summary["validation"], curves = compare(model, regions, solutions)
    fields = {}
    if model.output.field and (model.output.vtk or model.output.figures):
        from bemdem.bem.sampling import field_grid

        for name, reg in regions.items():
            with prog.stage("field", f"sampling the field of '{name}'"):
                gp, tri = field_grid(reg, model.output.field_points)
                gu, gs, _ = evaluate(reg, solutions[name], gp, check=False)
                fields[name] = (gp, tri, gu, gs)
    if model.output.vtk:
        from bemdem.output import write_field_vtk

        with prog.stage("output", "writing VTK"):
            for name, reg in regions.items():
                sol = solutions[name]
                f = write_boundary_vtk(out_dir / f"{name}_boundary.vtu", reg.mesh, sol.u,
                                       reg.total_traction(sol))
                files.append(f.name)
                if name in fields:
                    gp, tri, gu, gs = fields[name]
                    files.append(write_field_vtk(out_dir / f"{name}_field.vtu", gp, tri, gu,
                                                 gs).name)
    if model.output.figures:
        from bemdem.output import figures

        with prog.stage("figures", "drawing figures"):
            demfem = {n: st for n, st in dem_results.items() if hasattr(st, "mesh")}
            if regions or demfem:
                files.append(figures.plot_model(out_dir / "model.png", model.name, regions,
                                                probes, demfem).name)
            if "coupling" in summary and "residuals" in summary["coupling"]:
                c = summary["coupling"]
                files.append(figures.plot_convergence(
                    out_dir / "convergence.png", c["residuals"], c["force_residuals"],
                    float(model.coupling.tolerance), f"{model.name}: coupling "
                    f"({model.coupling.accelerator.get('type')})").name)
            if (model.reference is not None and model.reference.kind == "uniaxial"
                    and probes):
                from bemdem.validation import uniaxial_profile

                y, uy, yr, ur = uniaxial_profile(model, pts, u)
                files.append(figures.plot_profile(
                    out_dir / "uniaxial.png", y, uy, yr, ur,
                    f"{model.name}: vertical displacement along the probes").name)
            for name, (gp, tri, gu, gs) in fields.items():
                files.append(figures.plot_field(out_dir / f"{name}_field.png", name,
                                                regions[name], solutions[name], gp, tri, gu,
                                                gs).name)
            if probes:
                f = figures.plot_probes(out_dir / "probes.png", names, pts, u, s)
                if f is not None:
                    files.append(f.name)
            if curves:
                ref = model.reference
                a = ref.radius if ref.kind == "kirsch" else ref.inner
                files.append(figures.plot_reference(out_dir / f"{ref.kind}.png", ref.kind,
                                                    curves, a).name)


def _run_demfem(name, setup, model: Model, out_dir: Path, prog: _Progress, summary: dict):
    """Run a DEM/FEM subdomain alone on its own conditions and write its outputs."""
    from bemdem import demfem_run

    sim = setup.system.sim
    summary["subdomains"][name] = {"type": "dem_fem", "particles": setup.n_real}
    with prog.stage("dem", f"running DEM/FEM '{name}' ({setup.n_real} discs, "
                    f"{len(setup.mesh.elements)} elements, dt = {sim.dt:.3g} s)"):
        try:
            hist = demfem_run.run_demfem(setup)
        except BemdemError:
            summary["subdomains"][name] = demfem_run.demfem_summary(setup, demfem_run.History())
            summary["files"] += demfem_run.write_demfem_outputs(
                setup, demfem_run.History(), out_dir, model.output.vtk, False)
            raise
    summary["subdomains"][name] = demfem_run.demfem_summary(setup, hist)
    summary["notes"] += [f"{name}: {n}" for n in setup.system.notes]
    with prog.stage("output", f"writing DEM/FEM outputs of '{name}'"):
        summary["files"] += demfem_run.write_demfem_outputs(setup, hist, out_dir,
                                                            model.output.vtk,
                                                            model.output.figures)


def _check_insitu(model: Model) -> None:
    """An in-situ stress is the state of an unbounded rock mass before excavation: the BEM
    carries it to infinity; a DEM/FEM subdomain takes it only as the neighbour of an
    infinite region, and a ``dem`` subdomain (no FEM zone to couple through) not at all."""
    s = model.insitu_stress
    stressed = any(abs(float(v)) > 0 for v in (s.sxx, s.syy, s.sxy))
    subs = model.subdomains
    infinite = {n for n, sd in subs.items() if sd.type == "bem" and sd.region == "infinite"}
    for name, sd in subs.items():
        if sd.type == "dem" and stressed:
            raise ModelError(
                f"insitu_stress: subdomain {name!r} is of type dem; an in-situ stress is "
                "installed in `dem_fem` subdomains coupled to an infinite BEM region only; "
                "set it to zero, or load the discs through their boundary conditions")
        if sd.type != "dem_fem":
            continue
        neighbours = {s_ for i in model.interfaces if name in i.between for s_ in i.between}
        if stressed and not (neighbours & infinite):
            raise ModelError(
                f"insitu_stress: subdomain {name!r} is not coupled to an infinite BEM region. "
                "The in-situ stress is the stress of a rock mass without bounds; a model that "
                "ends at finite boundaries would need them loaded by it (give those loads as "
                "tractions instead, and set insitu_stress to zero), or add an infinite BEM "
                "region around the DEM/FEM subdomain")
        if sd.excavation is not None and not stressed:
            raise ModelError(
                f"subdomains.{name}.excavation: the model has no insitu_stress, so the "
                "excavation would release nothing; give insitu_stress")


def _run_coupled(model: Model, regions, dems, prog: _Progress, summary: dict,
                 out_dir: Path, resume: bool = False) -> dict:
    """Condense, sequence and iterate the coupled subdomains; record it in the summary."""
    from bemdem.coupled_run import build_partners, run_coupling
    from bemdem.errors import SolverError

    def progress(ev):
        if ev.get("event") == "iteration" or ("residual" in ev and "partner" not in ev):
            r = ev.get("residual")
            prog.note(f"  iteration {ev.get('iteration')}: residual (eq. 24) "
                      f"{r if r is None else format(r, '.3g')}")
        elif "partner" in ev:
            prog.note(f"  iteration {ev.get('iteration')}: solved '{ev['partner']}' "
                      f"({ev.get('seconds', 0.0):.2f} s)")

    def dem_progress(diag):
        prog.update(f"DEM/FEM t = {diag['time']:.4g} s, step {diag['step']}, unbalanced "
                    f"ratio {diag['unbalanced_ratio']:.2g}")

    with prog.stage("condense", "condensing the BEM regions onto their interfaces"):
        partners, ifaces = build_partners(model, regions, dems, progress=dem_progress)
    for name, p in partners.items():
        if hasattr(p, "condense_seconds"):
            summary["subdomains"].setdefault(name, {})["condense_seconds"] = p.condense_seconds
    from bemdem.staged_run import excavated

    if excavated(dems) is not None:
        from bemdem.dem.driver import History
        from bemdem.demfem_run import demfem_summary, write_demfem_outputs
        from bemdem.tunnel_run import run_excavation

        try:
            run_excavation(model, partners, ifaces, dems, prog, summary, out_dir, resume,
                           progress=progress, dem_progress=dem_progress)
        except SolverError:
            for name, p in partners.items():  # the state reached, for a look in ParaView
                if name in dems:
                    summary["files"] += write_demfem_outputs(
                        dems[name], History(p.history), out_dir, model.output.vtk, False)
            raise
        for name, p in partners.items():
            if name in dems:
                summary["subdomains"][name] = demfem_summary(dems[name], History(p.history))
                summary["subdomains"][name]["solves"] = p.solves
        return partners
    if resume:
        raise ModelError("--resume continues a staged excavation; this model has none")
    if model.coupling.mode == "condensed":
        from bemdem.coupled_run import run_condensed

        with prog.stage("coupling", "solving with the BEM condensed into the DEM/FEM loop"):
            info = run_condensed(model, partners, ifaces)
        summary["coupling"] = info
        summary["converged"] = info["converged"]
        summary["iterations"] = 0
        for name, p in partners.items():
            if name in dems:
                from bemdem.dem.driver import History
                from bemdem.demfem_run import demfem_summary

                summary["subdomains"][name] = demfem_summary(dems[name], History(p.history))
        if not info["converged"]:
            summary["notes"].append("condensed run ended out of equilibrium (unbalanced ratio "
                                    f"{info['unbalanced_ratio']:.3g})")
        return partners
    try:
        with prog.stage("coupling", f"iterating {len(partners)} subdomains "
                        f"({model.coupling.accelerator.get('type', '?')})"):
            result, seq = run_coupling(model, partners, ifaces, progress=progress)
    except SolverError as exc:
        res = getattr(exc, "result", None)
        if res is not None:
            summary["coupling"] = res.to_dict()
        from bemdem.dem.driver import History
        from bemdem.demfem_run import write_demfem_outputs

        for name, p in partners.items():  # the state reached, for a look in ParaView
            if name in dems:
                summary["files"] += write_demfem_outputs(dems[name], History(p.history),
                                                         out_dir, model.output.vtk, False)
        raise
    summary["coupling"] = result.to_dict()
    summary["converged"] = bool(result.converged)
    summary["iterations"] = int(result.iterations)
    summary["residuals"] = [float(r) for r in result.residuals]
    summary["sequence"] = seq.to_dict()
    summary["accelerator"] = dict(model.coupling.accelerator)
    for name, p in partners.items():
        if name in dems:
            from bemdem.dem.driver import History
            from bemdem.demfem_run import demfem_summary

            summary["subdomains"][name] = demfem_summary(dems[name], History(p.history))
            summary["subdomains"][name]["solves"] = p.solves
    if not result.converged:
        summary["notes"].append(f"coupling did not converge in {result.iterations} iterations "
                                f"(last residual {result.residuals[-1]:.3g})")
    return partners
