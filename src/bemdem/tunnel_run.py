"""Running a staged excavation from a model: stages, per-stage outputs, Kirsch check.

The orchestration behind ``bemdem run`` for a model whose ``dem_fem`` subdomain has an
``excavation`` (see :mod:`bemdem.staged_run` for the method).  After each stage it records
the ground reaction curve (support left against the wall's radial displacement at the
crown, the springlines and the invert, :data:`bemdem.tunnel.POINTS`), the bonds broken, and
writes VTK and probes of that stage; at the end the damage by mode and stage and its
extent against the angle, and, for a circular opening and unbreakable bonds, the
comparison with Kirsch (wall displacements, stresses at ``1.5 a``, radial lines).

Stresses from the discs are Love-Weber means over a measurement circle; they are compared
with the mean of Kirsch's field over the same circle (polar Gauss quadrature), so that
both sides mean the same quantity.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from bemdem.analytic.kirsch import kirsch_stress
from bemdem.bem.interior import evaluate
from bemdem.bem.partner import BemPartner
from bemdem.staged_run import excavated, load_state, run_stages
from bemdem.tunnel import (
    POINTS,
    hoop_stress,
    kirsch_wall,
    points_at_angles,
    polar,
    wall_displacements,
)

__all__ = ["run_excavation", "wall_record", "kirsch_circle_mean", "damage_extent"]


def _circle(setup):
    """(center, radius) of a circular opening, or None."""
    reg = setup.excavation.region
    if reg.circle is None:
        return None
    cx, cy, _, r = reg.circle
    return np.array([cx, cy]), float(r)


def _center(setup) -> np.ndarray:
    reg = setup.excavation.region
    if reg.circle is not None:
        return np.array(reg.circle[:2])
    return reg.outer.mean(axis=0)


def _window(setup) -> float:
    """Half-width (degrees) of the arc a named wall point averages over: two disc
    diameters of the wall's mean radius, at least 3 degrees."""
    x = setup.sim.discs.x0[setup.excavation.wall]
    rho, _ = polar(x, _center(setup))
    r = float(np.mean(setup.sim.discs.radius[setup.excavation.wall]))
    return max(3.0, float(np.degrees(4 * r / rho.mean())))


def wall_record(setup) -> dict:
    """Radial wall displacement at the named points (mean over the wall discs within a
    window of two disc diameters of arc, at least 3 degrees)."""
    sim, exc = setup.sim, setup.excavation
    x = sim.discs.x0[exc.wall]
    u = sim.discs.u[exc.wall]
    c = _center(setup)
    ur = wall_displacements(x, u, c)
    out = {}
    for (name, ang), sel in zip(POINTS.items(), points_at_angles(x, c, POINTS.values(),
                                                                 _window(setup)), strict=True):
        out[name] = float(ur[sel].mean())
        out[f"{name}_angle"] = ang
    return out


def kirsch_circle_mean(centers: np.ndarray, radius: float, hole_center, a: float, insitu,
                       n_r: int = 6, n_t: int = 24) -> np.ndarray:
    """Mean of Kirsch's total stress [m, 3] (xx, yy, xy) over circles of ``radius`` about
    ``centers`` (Gauss-Legendre in r^2, uniform in angle: exact weights of the area)."""
    g, w = np.polynomial.legendre.leggauss(n_r)
    s = 0.5 * (g + 1.0)  # r^2 / R^2 in (0, 1): area-uniform
    rr = radius * np.sqrt(s)
    th = 2 * np.pi * (np.arange(n_t) + 0.5) / n_t
    offs = (rr[:, None, None] * np.stack([np.cos(th), np.sin(th)], axis=-1)[None]).reshape(-1, 2)
    wt = np.repeat(0.5 * w / n_t, n_t)
    out = np.zeros((len(centers), 3))
    for k, c in enumerate(np.atleast_2d(centers)):
        sxx, syy, sxy = kirsch_stress(c + offs, np.asarray(hole_center, float), a, *insitu)
        out[k] = [wt @ sxx, wt @ syy, wt @ sxy]
    return out


def damage_extent(setup, bins: int = 36) -> list[dict]:
    """Per angular bin: bonds broken in tension and in shear, and the damaged zone's depth
    (largest distance of a break from the opening's centre, less the wall's mean radius)."""
    b = setup.sim.bonds
    c = _center(setup)
    wall_r = float(polar(setup.sim.discs.x0[setup.excavation.wall], c)[0].mean())
    broken = b.state != 0
    rows = []
    edges = np.linspace(-180, 180, bins + 1)
    if np.any(broken):
        r, th = polar(b.x_break[broken], c)
        th = np.degrees(th)
        st = b.state[broken]
    for k in range(bins):
        row = {"angle_from": float(edges[k]), "angle_to": float(edges[k + 1]),
               "broken_tension": 0, "broken_shear": 0, "depth": 0.0}
        if np.any(broken):
            sel = (th >= edges[k]) & (th < edges[k + 1])
            row["broken_tension"] = int(np.count_nonzero(st[sel] == 1))
            row["broken_shear"] = int(np.count_nonzero(st[sel] == 2))
            if np.any(sel):
                row["depth"] = float(max(r[sel].max() - wall_r, 0.0))
        rows.append(row)
    return rows


def _write_csv(path: Path, rows: list[dict]) -> Path:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    return path


def _elastic(setup) -> bool:
    law = setup.sim.law
    return not (np.isfinite(law.tensile_strength) or np.isfinite(law.shear_strength))


def _radial_lines(setup, model, partners: dict, c, a, s0, E, nu, rm0, rd) -> dict:
    """u_r and sigma_tt along the rays of the named wall points, from the wall out to 8 a:
    discs (Love-Weber) in the DEM region, the FE field in the FEM-only part, the BEM
    beyond, each against Kirsch (circle means where the discs measure)."""
    from bemdem.demfem_run import demfem_probes

    bems = [(p.region, p.solution()) for p in partners.values() if isinstance(p, BemPartner)]
    radii = a * np.concatenate([np.linspace(1.0 + (rm0 + 2 * rd) / a, 3.0, 9)[:-1],
                                np.array([3.0, 3.5, 4.0, 5.0, 6.0, 8.0])])
    out = {}
    for name, ang in POINTS.items():
        th = np.radians(ang)
        pts = c + radii[:, None] * np.array([np.cos(th), np.sin(th)])
        u = np.full((len(pts), 2), np.nan)
        s = np.full((len(pts), 3), np.nan)
        mine = setup.contains(pts)
        ref = kirsch_stress(pts, c, a, *s0)
        ref = np.column_stack(ref)
        if np.any(mine):
            u[mine], s[mine], rm = demfem_probes(setup, pts[mine], model.output.measure_radius)
            sel = mine & setup.dem_region.contains(pts, margin=rm)
            if np.any(sel):
                ref[sel] = kirsch_circle_mean(pts[sel], rm, c, a, s0)
        for region, sol in bems:
            left = np.flatnonzero(~mine & np.isnan(u[:, 0]))
            if left.size:
                ub, sb, _ = evaluate(region, sol, pts[left], check=False)
                ok = np.isfinite(ub[:, 0])
                u[left[ok]], s[left[ok]] = ub[ok], sb[ok]
        urk = kirsch_wall(pts, c, a, s0, E, nu, model.plane)
        out[name] = {"r": radii.tolist(), "u_r": wall_displacements(pts, u, c).tolist(),
                     "u_r_kirsch": urk.tolist(), "sigma_tt": hoop_stress(s, pts, c).tolist(),
                     "sigma_tt_kirsch": hoop_stress(ref, pts, c).tolist()}
    return out


def validation(setup, model, partners: dict | None = None) -> dict:
    """The final state against Kirsch (circular opening): wall u_r, stresses at 1.5 a
    and near the wall, radial lines at the crown and the springline."""
    from bemdem.demfem_run import demfem_probes

    c, a = _circle(setup)
    mat = model.materials[setup.spec.material]
    s0 = (float(model.insitu_stress.sxx), float(model.insitu_stress.syy),
          float(model.insitu_stress.sxy))
    E, nu = float(mat.E), float(mat.nu)
    sim, exc = setup.sim, setup.excavation
    x, u = sim.discs.x0[exc.wall], sim.discs.u[exc.wall]
    ur = wall_displacements(x, u, c)
    urk = kirsch_wall(x, c, a, s0, E, nu, model.plane)
    scale = float(np.abs(urk).max())
    out = {"kind": "kirsch", "radius": a, "wall": {
        "points": int(len(x)), "u_r_max_rel_error": float(np.abs(ur - urk).max() / scale),
        "u_r_mean_rel_error": float(np.abs(ur - urk).mean() / scale)}}
    for (name, _), sel in zip(POINTS.items(), points_at_angles(x, c, POINTS.values(),
                                                               _window(setup)), strict=True):
        m, k = float(ur[sel].mean()), float(urk[sel].mean())
        out["wall"][name] = {"u_r": m, "kirsch": k, "rel_error": (m - k) / k,
                             "error_of_max": (m - k) / scale}
    rd = float(np.mean(sim.discs.radius[:setup.n_real]))
    rm0 = model.output.measure_radius
    rm0 = 6.0 * rd if rm0 is None else float(rm0)
    rings = {}
    # near the wall: the measurement circle clear of the opening by a disc diameter
    for label, rho in (("r=1.5a", 1.5 * a), ("near_wall", a + rm0 + 2 * rd)):
        ang = np.radians(np.arange(0, 360, 15.0))
        pts = c + rho * np.column_stack([np.cos(ang), np.sin(ang)])
        if not np.all(setup.contains(pts)):
            continue
        uu, ss, rm = demfem_probes(setup, pts, model.output.measure_radius)
        ref = kirsch_circle_mean(pts, rm, c, a, s0)
        urk_p = kirsch_wall(pts, c, a, s0, E, nu, model.plane)
        ur_p = wall_displacements(pts, uu, c)
        tt, ttk = hoop_stress(ss, pts, c), hoop_stress(ref, pts, c)
        rings[label] = {"radius": float(rho), "measure_radius": float(rm),
                        "u_r_max_rel_error": float(np.abs(ur_p - urk_p).max()
                                                   / np.abs(urk_p).max()),
                        "sigma_tt_max_rel_error": float(np.abs(tt - ttk).max()
                                                        / np.abs(ttk).max()),
                        "angles": np.degrees(ang).tolist(), "u_r": ur_p.tolist(),
                        "u_r_kirsch": urk_p.tolist(), "sigma_tt": tt.tolist(),
                        "sigma_tt_kirsch": ttk.tolist()}
    out.update(rings)
    if partners is not None:
        out["radial"] = _radial_lines(setup, model, partners, c, a, s0, E, nu, rm0, rd)
    return out


def run_excavation(model, partners: dict, ifaces: list, dems: dict, prog, summary: dict,
                   out_dir: Path, resume: bool = False, progress=None,
                   dem_progress=None) -> None:
    """Install, run the stages (recording each), and evaluate; fills ``summary``."""
    from bemdem.dem.output import write_bonds_vtk, write_particles_vtk
    from bemdem.demfem_run import write_fem_vtk
    from bemdem.output import write_boundary_vtk, write_probes_csv
    from bemdem.probing import probe_values

    name = excavated(dems)
    setup = dems[name]
    exc = setup.excavation
    out_dir = Path(out_dir)
    files = summary["files"]
    probes = [(pr.name, p) for pr in model.output.probes for p in pr.points]
    probe_pts = np.array([p for _, p in probes]) if probes else None
    owners = None
    if probes:
        from bemdem.model.build import locate_probes

        bems = {n: p.region for n, p in partners.items() if isinstance(p, BemPartner)}
        owners = np.array([o for o, _ in locate_probes(model, bems, dems)])  # as probes.csv
    grc: list[dict] = []
    broken_before = [0, 0]

    def on_stage(k, rec):
        rec["wall"] = wall_record(setup)
        counts = setup.sim.bonds.counts()
        rec["new_broken"] = {"tension": counts["broken_tension"] - broken_before[0],
                             "shear": counts["broken_shear"] - broken_before[1]}
        broken_before[:] = [counts["broken_tension"], counts["broken_shear"]]
        grc.append({"stage": k, "support": rec["support"], **{
            p: rec["wall"][p] for p in POINTS}})
        tag = f"stage{k}"
        if model.output.vtk:
            sim = setup.sim
            files.append(write_particles_vtk(out_dir / f"{name}_particles_{tag}.vtu",
                                             sim).name)
            files.append(write_bonds_vtk(out_dir / f"{name}_bonds_{tag}.vtu", sim).name)
            files.append(write_fem_vtk(out_dir / f"{name}_fem_{tag}.vtu", setup).name)
            for bname, p in partners.items():
                if isinstance(p, BemPartner):  # its boundary at this stage
                    sol = p.solution()
                    files.append(write_boundary_vtk(
                        out_dir / f"{bname}_boundary_{tag}.vtu", p.region.mesh, sol.u,
                        p.region.total_traction(sol)).name)
        if probes:
            bem_sols = {n: (p.region, p.solution()) for n, p in partners.items()
                        if isinstance(p, BemPartner) and np.any(owners == n)}
            u, s, _ = probe_values(owners, probe_pts, bem_sols, {name: setup},
                                   model.output.measure_radius)
            files.append(write_probes_csv(out_dir / f"probes_{tag}.csv",
                                          [n for n, _ in probes], probe_pts, u, s).name)
        prog.note(f"  stage {k}: support {rec['support']:.3g}, "
                  f"{'converged' if rec['converged'] else 'NOT converged'} in "
                  f"{rec['iterations']} iteration(s), {rec['seconds']:.1f} s; crown u_r "
                  f"{rec['wall']['crown']:.4g} m, springline {rec['wall']['springline_right']:.4g}"
                  f" m; bonds broken {counts['broken_tension']} (tension) "
                  f"{counts['broken_shear']} (shear)")

    state = None
    if resume:
        state = load_state(out_dir, model, partners)
        prog.note(f"resuming after stage {len(state['stages']) - 1} of {len(exc.stages)}")
        for rec in state["stages"]:
            grc.append({"stage": rec["stage"], "support": rec["support"],
                        **{p: rec["wall"][p] for p in POINTS}})
        if state["stages"]:
            last = state["stages"][-1]
            broken_before[:] = [last["bonds"]["broken_tension"], last["bonds"]["broken_shear"]]
    err = None
    try:
        with prog.stage("coupling", f"excavating in {len(exc.stages)} stages "
                        f"({exc.removed} discs removed, {len(exc.wall)} wall discs)"):
            res = run_stages(model, name, setup, partners, ifaces, out_dir, progress=progress,
                             dem_progress=dem_progress, on_stage=on_stage, resume=state)
    except Exception as e:  # record what was done, then let the runner report it
        err = e
        res = {"stages": getattr(e, "stages", []), "install": None}
    stages = res["stages"]
    summary["excavation"] = {
        "subdomain": name, "removed": exc.removed, "wall_discs": int(len(exc.wall)),
        "support_resultant": np.abs(exc.support).sum(axis=0).tolist(),
        "install": res.get("install"), "mode": model.coupling.mode, "stages": stages,
        "iterations_per_stage": [s["iterations"] for s in stages]}
    summary["converged"] = bool(stages) and all(s["converged"] for s in stages) and \
        len(stages) == len(exc.stages)
    summary["iterations"] = int(sum(s["iterations"] for s in stages))
    if grc:
        files.append(_write_csv(out_dir / "ground_reaction.csv", grc).name)
    if err is not None:
        raise err
    rows = damage_extent(setup)
    files.append(_write_csv(out_dir / "damage_extent.csv", rows).name)
    summary["excavation"]["damage"] = {
        "bonds": setup.sim.bonds.counts(),
        "max_depth": max(r["depth"] for r in rows),
        "by_stage": [{"stage": s["stage"], **s["new_broken"]} for s in stages]}
    if _circle(setup) is not None and _elastic(setup) and float(exc.stages[-1]) == 0.0:
        summary["validation"] = validation(setup, model, partners)
    summary["excavation"]["grc"] = grc
    if model.output.figures:
        from bemdem.output.tunnel_figures import plot_tunnel

        with prog.stage("figures", "drawing the excavation's figures"):
            files += [p.name for p in plot_tunnel(out_dir, setup, summary, model.name)]
