"""Running a ``type: dem_fem`` subdomain from a model: protocol, probes and outputs."""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

from bemdem.dem.driver import SHORT_RAMP_STEPS, History, ramp_and_hold, run_to_equilibrium
from bemdem.dem.measure import mean_displacement, mean_stress_circle
from bemdem.dem.output import plot_damage, write_bonds_vtk, write_particles_vtk
from bemdem.dem_run import plot_history, write_history
from bemdem.demfem.overlap import natural_coordinates, shape_functions
from bemdem.model.build_demfem import DemFemSetup

__all__ = ["run_demfem", "demfem_probes", "demfem_summary", "write_demfem_outputs"]


def run_demfem(setup: DemFemSetup, progress=None) -> History:
    """The subdomain's quasi-static protocol on its own conditions: loads and
    displacements ramped over ``ramp`` and held to ``total`` (paper section 5), or, with
    ``quasi_static.tolerance``, applied at once and relaxed to that unbalanced ratio."""
    system, qs = setup.system, setup.spec.quasi_static
    if qs.tolerance is None:
        return ramp_and_hold(system, float(qs.ramp), float(qs.total), progress=progress,
                             prescribed=setup.prescribed)
    short = SHORT_RAMP_STEPS * system.dt  # the bonds' shear springs must see the motion
    ramp_and_hold(system, short, short, prescribed=setup.prescribed)
    return run_to_equilibrium(system, float(qs.tolerance), max_steps=qs.max_steps,
                              progress=progress)


def fem_field(setup: DemFemSetup, points: np.ndarray):
    """FE displacement [m, 2] and stress [m, 3] (xx, yy, xy) at points of the FEM zone
    (NaN outside the mesh)."""
    mesh, fem = setup.mesh, setup.system.fem
    elem, N = shape_functions(mesh, points)
    u = np.full((len(points), 2), np.nan)
    s = np.full((len(points), 3), np.nan)
    ok = elem >= 0
    if not np.any(ok):
        return u, s
    conn = mesh.elements[elem[ok]]
    u[ok] = np.einsum("ma,maj->mj", N[ok], fem.u[conn])
    nat = natural_coordinates(mesh, elem[ok], points[ok])
    s[ok] = fem.stress_at(elem[ok], nat)
    return u, s


def demfem_probes(setup: DemFemSetup, points: np.ndarray, radius: float | None):
    """Probes: in the FEM zone the FE field where the measurement circle would reach out of
    the discs' region (the FEM-only part and the overlap's edge); elsewhere the mean
    displacement of the discs near the point and the Love-Weber stress over a
    circle (default three mean diameters), bond forces divided by their bridging weight so
    that the measure is the DEM's full stress.  In the overlap the FE nodes near the
    zone's end weigh little and are held only through the tie; the discs, tied to the same
    field, measure it without their local scatter."""
    pts = np.atleast_2d(np.asarray(points, float))
    sim = setup.system.sim
    rad = radius if radius is not None else 6.0 * float(np.mean(sim.discs.radius[:setup.n_real]))
    # the FE field wherever the measurement circle would leave the discs' region
    use_fem = setup.bridging.in_fem(pts) & ~setup.dem_region.contains(pts, margin=rad)
    u, s = fem_field(setup, pts)
    dem = np.flatnonzero(~use_fem)
    if dem.size:
        real = np.arange(sim.discs.n) < setup.n_real
        ud = np.array([mean_displacement(sim, p, rad, real) for p in pts[dem]]).reshape(-1, 2)
        a = setup.area_per_particle
        w = setup.system.bond_alpha
        sd = np.array([mean_stress_circle(sim, p, rad, a, w, real)
                       for p in pts[dem]]).reshape(-1, 2, 2)
        u[dem] = ud
        s[dem] = np.column_stack([sd[:, 0, 0], sd[:, 1, 1], sd[:, 0, 1]])
    return u, s, rad


def demfem_summary(setup: DemFemSetup, hist: History) -> dict:
    """What ``summary.json`` records of a DEM/FEM subdomain."""
    system = setup.system
    sim, fem = system.sim, system.fem
    last = hist.rows[-1] if hist.rows else system.diagnostics()
    cal = setup.calibration
    return {
        "type": "dem_fem", "packing": setup.packing.kind, "particles": setup.n_real,
        "anchors": sim.discs.n - setup.n_real, "bonds": sim.bonds.n,
        "coordination": setup.coordination, "kn": sim.law.kn, "kt": sim.law.kt,
        "calibration": None if cal is None else {
            "method": cal.method, "achieved_E": float(cal.achieved[0]),
            "achieved_nu": float(cal.achieved[1])},
        "fem": {"elements": int(setup.mesh.elements.shape[0]),
                "nodes": int(setup.mesh.nodes.shape[0]), "element": setup.mesh.kind,
                "dt_crit": fem.dt_crit},
        "overlap": {"tied_particles": int(len(system.tied)),
                    "constraint": system.constraint, "weighting": setup.bridging.kind,
                    "penalty": system.penalty, "max_tie_gap": last.get("max_tie_gap")},
        "dt": system.dt, "dt_crit": system.dt_crit, "dt_crit_dem": sim.dt_crit,
        "steps": system.steps, "time": system.time, "bonds_by_state": sim.bonds.counts(),
        "final": {k: last[k] for k in ("kinetic_energy", "strain_energy", "unbalanced_ratio")},
        "in_equilibrium": bool(last["unbalanced_ratio"] < 1e-3),
        "notes": list(system.notes),
    }


def write_fem_vtk(path: Path, setup: DemFemSetup) -> Path:
    """The FEM zone with nodal displacement and weight, element stress."""
    mesh, fem = setup.mesh, setup.system.fem
    xyz = np.column_stack([mesh.nodes, np.zeros(len(mesh.nodes))])
    cell = "quad" if mesh.kind == "quad4" else "triangle"
    sig = fem.stresses()
    m = meshio.Mesh(xyz, [(cell, mesh.elements)],
                    point_data={"displacement": np.column_stack([fem.u, np.zeros(len(fem.u))]),
                                "fem_weight": setup.bridging.fem_weight(mesh.nodes)},
                    cell_data={"stress_xx": [sig[:, 0]], "stress_yy": [sig[:, 1]],
                               "stress_xy": [sig[:, 2]]})
    meshio.write(Path(path), m)
    return Path(path)


def write_demfem_outputs(setup: DemFemSetup, hist: History, out_dir: Path, vtk: bool,
                         figures: bool) -> list[str]:
    """Particles, bonds and FEM zone VTK, history CSV, damage and history figures."""
    sim = setup.system.sim
    files = [write_history(out_dir / f"{setup.name}_history.csv", hist).name]
    if vtk:
        files.append(write_particles_vtk(out_dir / f"{setup.name}_particles.vtu", sim).name)
        files.append(write_bonds_vtk(out_dir / f"{setup.name}_bonds.vtu", sim).name)
        files.append(write_fem_vtk(out_dir / f"{setup.name}_fem.vtu", setup).name)
    if figures:
        files.append(plot_damage(out_dir / f"{setup.name}_damage.png", sim, setup.name).name)
        if hist.rows:
            files.append(plot_history(out_dir / f"{setup.name}_history.png", setup.name,
                                      hist).name)
    return files
