"""The figures of a run (PNG): the model, the coupling's convergence, the reference's
comparison, the BEM fields and the probes' profiles."""

from __future__ import annotations

from bemdem.output import figures
from bemdem.runner.kinds import DEM_FEM, kind_of

__all__ = ["draw_figures"]


def draw_figures(ctx) -> None:
    """Every figure the model's outputs call for, into ``ctx.out``."""
    model, out, regions = ctx.model, ctx.out, ctx.built.regions
    demfem = {n: s for n, s in ctx.built.dems.items() if kind_of(s) is DEM_FEM}
    if regions or demfem:
        out.write("model.png", lambda p: figures.plot_model(
            p, model.name, regions, ctx.built.probes, demfem), "figure")
    c = ctx.summary.get("coupling") or {}
    if "residuals" in c:
        out.write("convergence.png", lambda p: figures.plot_convergence(
            p, c["residuals"], c["force_residuals"], float(model.coupling.tolerance),
            f"{model.name}: coupling ({model.coupling.accelerator.get('type')})"), "figure")
    ref = model.reference
    if ref is not None and ref.kind == "uniaxial" and ctx.probe_points is not None:
        from bemdem.runner.validation import uniaxial_profile

        y, uy, yr, ur = uniaxial_profile(model, ctx.probe_points, ctx.probe_u)
        out.write("uniaxial.png", lambda p: figures.plot_profile(
            p, y, uy, yr, ur, f"{model.name}: vertical displacement along the probes"),
            "figure")
    for name, (gp, tri, gu, gs) in ctx.fields.items():
        out.write(f"{name}_field.png", lambda p, name=name, f=(gp, tri, gu, gs):
                  figures.plot_field(p, name, regions[name], ctx.solutions[name], *f),
                  "figure")
    if ctx.probe_points is not None:
        out.write("probes.png", lambda p: figures.plot_probes(
            p, ctx.probe_names, ctx.probe_points, ctx.probe_u, ctx.probe_s), "figure")
    if ctx.curves:
        a = ref.radius if ref.kind == "kirsch" else ref.inner
        out.write(f"{ref.kind}.png", lambda p: figures.plot_reference(
            p, ref.kind, ctx.curves, a), "figure")
