"""Running a ``type: dem`` subdomain from a model: protocol, probes and outputs."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from bemdem.dem.driver import SHORT_RAMP_STEPS, History, ramp_and_hold, run_to_equilibrium
from bemdem.dem.measure import mean_displacement, mean_stress_circle
from bemdem.dem.output import plot_damage, write_bonds_vtk, write_particles_vtk
from bemdem.model.build_dem import DemSetup

__all__ = ["run_dem", "dem_probes", "write_history"]


def run_dem(setup: DemSetup, out_dir: Path, vtk: bool = True) -> tuple[History, list[str]]:
    """Run the subdomain's quasi-static protocol; write VTK snapshots on the way.

    With ``quasi_static.tolerance`` the prescribed displacements are applied at once and
    the assembly is relaxed to that unbalanced-force ratio under the full loads; otherwise
    loads and displacements are ramped over ``ramp`` and held to ``total`` (paper
    section 5).  Returns the diagnostics history and the files written.
    """
    sim, qs = setup.sim, setup.spec.quasi_static
    files: list[str] = []
    n_snap = setup.spec.snapshots
    state = {"next": 1}

    def snapshot(diag):
        if not vtk or n_snap <= 1:
            return
        frac = diag["time"] / qs.total if qs.tolerance is None else diag["step"] / qs.max_steps
        while state["next"] < n_snap and frac >= state["next"] / n_snap:
            f = write_particles_vtk(out_dir / f"{setup.name}_particles_{state['next']:04d}.vtu",
                                    sim)
            files.append(f.name)
            state["next"] += 1

    if qs.tolerance is None:
        hist = ramp_and_hold(sim, float(qs.ramp), float(qs.total), progress=snapshot,
                             prescribed=setup.prescribed)
    else:
        # displacements moved over a short ramp, not jumped: the bonds' tangential springs
        # are incremental (f_t += k_t v_t dt) and would not see a jump
        short = SHORT_RAMP_STEPS * sim.dt
        ramp_and_hold(sim, short, short, prescribed=setup.prescribed)
        hist = run_to_equilibrium(sim, float(qs.tolerance), max_steps=qs.max_steps,
                                  progress=snapshot)
    return hist, files


def dem_probes(setup: DemSetup, points: np.ndarray, radius: float | None):
    """Mean displacement of the discs near each point and the Love-Weber stress of the
    discs in a measurement circle (default radius: three mean diameters), each disc
    standing for its lattice cell (random packings: region area / number of discs)."""
    sim = setup.sim
    rad = radius if radius is not None else 6.0 * float(np.mean(sim.discs.radius))
    u = np.array([mean_displacement(sim, p, rad) for p in points]).reshape(-1, 2)
    a = setup.area_per_particle
    s = np.array([mean_stress_circle(sim, p, rad, a) for p in points]).reshape(-1, 2, 2)
    return u, np.column_stack([s[:, 0, 0], s[:, 1, 1], s[:, 0, 1]]), rad


def write_history(path: Path, hist: History) -> Path:
    """Diagnostics over time as CSV."""
    cols = ["time", "step", "kinetic_energy", "strain_energy", "external_work",
            "unbalanced_ratio", "load_scale", "intact", "broken_tension", "broken_shear"]
    with Path(path).open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in hist.rows:
            b = r["bonds"]
            w.writerow([f"{r['time']:.8g}", r["step"], f"{r['kinetic_energy']:.8g}",
                        f"{r['strain_energy']:.8g}", f"{r['external_work']:.8g}",
                        f"{r['unbalanced_ratio']:.6g}", f"{r.get('load_scale', 1.0):.6g}",
                        b["intact"], b["broken_tension"], b["broken_shear"]])
    return Path(path)


def plot_history(path: Path, name: str, hist: History) -> Path:
    """Energies, work and unbalanced-force ratio against time (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = hist.column("time")
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    for key, lab in (("kinetic_energy", "kinetic"), ("strain_energy", "strain"),
                     ("external_work", "external work")):
        a.plot(t, hist.column(key), label=lab)
    a.set_xlabel("time (s)")
    a.set_ylabel("energy (J)")
    a.legend()
    b.semilogy(t, np.maximum(hist.column("unbalanced_ratio"), 1e-16))
    b.set_xlabel("time (s)")
    b.set_ylabel("mean unbalanced-force ratio")
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.suptitle(f"{name}: DEM diagnostics")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def dem_summary(setup: DemSetup, hist: History) -> dict:
    """What ``summary.json`` records of a DEM subdomain."""
    sim = setup.sim
    last = hist.rows[-1] if hist.rows else sim.diagnostics()
    cal = setup.calibration
    return {
        "type": "dem", "packing": setup.packing.kind, "particles": sim.discs.n,
        "bonds": sim.bonds.n,
        "packing_fraction": float(setup.packing.packing_fraction(setup.region)),
        "coordination": setup.coordination, "kn": sim.law.kn, "kt": sim.law.kt,
        "calibration": None if cal is None else {
            "method": cal.method, "achieved_E": float(cal.achieved[0]),
            "achieved_nu": float(cal.achieved[1]), "nu_range": list(cal.nu_range)},
        "dt": sim.dt, "dt_crit": sim.dt_crit, "steps": sim.steps, "time": sim.time,
        "neighbour_rebuilds": sim.rebuilds, "bonds_by_state": sim.bonds.counts(),
        "final": {k: last[k] for k in ("kinetic_energy", "strain_energy", "external_work",
                                       "unbalanced_ratio")},
        "in_equilibrium": bool(last["unbalanced_ratio"] < 1e-3),
        "notes": list(setup.notes),
    }


def write_dem_outputs(setup: DemSetup, hist: History, out_dir: Path, vtk: bool,
                      figures: bool) -> list[str]:
    """Final particle and bond VTK, history CSV, damage and history figures."""
    files = [write_history(out_dir / f"{setup.name}_history.csv", hist).name]
    if vtk:
        files.append(write_particles_vtk(out_dir / f"{setup.name}_particles.vtu", setup.sim).name)
        files.append(write_bonds_vtk(out_dir / f"{setup.name}_bonds.vtu", setup.sim).name)
    if figures:
        files.append(plot_damage(out_dir / f"{setup.name}_damage.png", setup.sim,
                                 setup.name).name)
        if hist.rows:
            files.append(plot_history(out_dir / f"{setup.name}_history.png", setup.name,
                                      hist).name)
    return files
