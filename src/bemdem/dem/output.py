"""DEM output: particle and bond VTK files (meshio) and a damage picture (PNG)."""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

from bemdem.dem.bonds import BOND_STATES
from bemdem.dem.simulation import Simulation

__all__ = ["write_particles_vtk", "write_bonds_vtk", "bond_normal_forces", "plot_damage"]


def _xyz(p):
    return np.column_stack([p, np.zeros(len(p))])


def _flag(name: str, value, n: int) -> np.ndarray:
    """A boolean flag of the discs as int8 (0/1), checked for length."""
    a = np.asarray(value, bool).ravel()
    if a.shape != (n,):
        raise ValueError(f"flag '{name}' has {a.size} values for {n} discs")
    return a.astype(np.int8)


def write_particles_vtk(path: Path, sim: Simulation, *, area: float | np.ndarray | None = None,
                        bond_weight: np.ndarray | None = None,
                        tied: np.ndarray | None = None, anchor: np.ndarray | None = None,
                        wall: np.ndarray | None = None,
                        excavated: np.ndarray | None = None) -> Path:
    """Discs as VTK vertices with their state, stress and flags (point data).

    Use ParaView's Glyph filter (sphere or 2D disc, scale array ``radius``, factor 2) to
    draw the discs.

    Parameters
    ----------
    path : Path
        The ``.vtu`` file to write.
    sim : Simulation
        The assembly.
    area : float or ndarray of shape (n,), optional
        Area each disc stands for, m^2, for its stress (see
        :func:`bemdem.dem.measure.disc_stress`; default ``pi r^2 / packing fraction``).
    bond_weight : ndarray, shape (nb,), optional
        Bridging weights of the bonds (their forces are divided by it for the stress).
    tied, anchor, wall, excavated : ndarray of bool, shape (n,), optional
        Flags of the discs (tied to a FEM zone, anchor of a coupling, touching or forming
        a wall, removed by an excavation), each written as an int8 (0/1) array of that
        name when given.

    Returns
    -------
    Path
        ``path``.  Point data: ``displacement`` and ``velocity`` (3 components, m and
        m/s), ``rotation`` (rad), ``angular_velocity`` (rad/s), ``radius`` (m),
        ``unbalanced_force`` (magnitude, N), ``stress`` (9 components, the per-disc
        Love-Weber stress, Pa), ``stress_principal_max``, ``stress_principal_min`` (Pa)
        and the flags given.
    """
    from bemdem.dem.measure import disc_stress
    from bemdem.output.vtk import stress_point_data

    d = sim.discs
    data = {"displacement": _xyz(d.u), "velocity": _xyz(d.v), "rotation": d.theta,
            "angular_velocity": d.omega, "radius": d.radius,
            "unbalanced_force": sim.fres,
            **stress_point_data(disc_stress(sim, area, bond_weight))}
    for name, value in (("tied", tied), ("anchor", anchor), ("wall", wall),
                        ("excavated", excavated)):
        if value is not None:
            data[name] = _flag(name, value, d.n)
    m = meshio.Mesh(_xyz(d.positions), [("vertex", np.arange(d.n)[:, None])],
                    point_data=data)
    meshio.write(Path(path), m)
    return Path(path)


def bond_normal_forces(sim: Simulation) -> np.ndarray:
    """Normal force of each bond [b], N, tension positive: the force on its first disc
    projected on the unit vector from the first disc to the second."""
    b, x = sim.bonds, sim.discs.positions
    nrm = x[b.j] - x[b.i]
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1), 1e-300)[:, None]
    return np.sum(sim.bond_forces * nrm, axis=1)


def write_bonds_vtk(path: Path, sim: Simulation) -> Path:
    """The bond network as VTK lines between the disc centres (cell data).

    Parameters
    ----------
    path : Path
        The ``.vtu`` file to write.
    sim : Simulation
        The assembly.

    Returns
    -------
    Path
        ``path``.  Cell data: ``state`` (0 intact, 1 broken in tension, 2 broken in
        shear), ``normal_force`` (N, tension positive), ``tangential_force`` (N) and
        ``break_time`` (s; -1 for an intact bond).
    """
    d, b = sim.discs, sim.bonds
    x = d.positions
    fn = bond_normal_forces(sim)
    tb = np.asarray(b.t_break, float)
    tb = np.where(np.isfinite(tb) & (np.asarray(b.state) != 0), tb, -1.0)
    m = meshio.Mesh(
        _xyz(x), [("line", np.column_stack([b.i, b.j]))],
        cell_data={"state": [b.state.astype(np.int32)], "normal_force": [fn],
                   "tangential_force": [np.asarray(b.ft, float).copy()],
                   "break_time": [tb]},
    )
    meshio.write(Path(path), m)
    return Path(path)


def plot_damage(path: Path, sim: Simulation, title: str = "damage") -> Path:
    """Intact bonds in grey, broken ones coloured by mode (tension, shear).

    The legend stands outside the axes, right of the assembly.
    """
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
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return Path(path)
