"""DEM output: particle and bond VTK files (meshio) and a damage picture (PNG)."""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

from bemdem.dem.bonds import BOND_STATES
from bemdem.dem.simulation import Simulation

__all__ = ["write_particles_vtk", "write_bonds_vtk", "plot_damage"]


def _xyz(p):
    return np.column_stack([p, np.zeros(len(p))])


def write_particles_vtk(path: Path, sim: Simulation) -> Path:
    """Discs as VTK vertices with displacement, velocity, rotation, angular velocity and
    radius (use ParaView's Glyph filter with ``radius`` for discs)."""
    d = sim.discs
    m = meshio.Mesh(
        _xyz(d.positions), [("vertex", np.arange(d.n)[:, None])],
        point_data={"displacement": _xyz(d.u), "velocity": _xyz(d.v), "rotation": d.theta,
                    "angular_velocity": d.omega, "radius": d.radius,
                    "unbalanced_force": sim.fres},
    )
    meshio.write(Path(path), m)
    return Path(path)


def write_bonds_vtk(path: Path, sim: Simulation) -> Path:
    """The bond network as VTK lines with per-bond ``state`` (0 intact, 1 broken in
    tension, 2 broken in shear), normal and tangential force and break time."""
    d, b = sim.discs, sim.bonds
    x = d.positions
    nrm = x[b.j] - x[b.i]
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    fn = np.sum(sim._bf * nrm, axis=1)
    m = meshio.Mesh(
        _xyz(x), [("line", np.column_stack([b.i, b.j]))],
        cell_data={"state": [b.state.astype(np.int32)], "normal_force": [fn],
                   "tangential_force": [b.ft.copy()], "break_time": [b.t_break.copy()]},
    )
    meshio.write(Path(path), m)
    return Path(path)


def plot_damage(path: Path, sim: Simulation, title: str = "damage") -> Path:
    """Intact bonds in grey, broken ones coloured by mode (tension, shear)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    d, b = sim.discs, sim.bonds
    x = d.positions
    seg = np.stack([x[b.i], x[b.j]], axis=1)
    fig, ax = plt.subplots(figsize=(7, 6))
    styles = {0: ("0.75", 0.4), 1: ("tab:red", 1.6), 2: ("tab:blue", 1.6)}
    for k, name in enumerate(BOND_STATES):
        sel = b.state == k
        col, lw = styles[k]
        ax.add_collection(LineCollection(seg[sel], colors=col, linewidths=lw,
                                         label=f"{name.replace('_', ' ')} ({sel.sum()})"))
    ax.autoscale()
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{title}: t = {sim.time:.4g} s")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
