"""The kinds of subdomain a run knows, as a small registry of objects with one interface.

Each kind answers the same questions of its built object (a
:class:`~bemdem.bem.region.BemRegion`, a :class:`~bemdem.model.build_dem.DemSetup` or a
:class:`~bemdem.model.build_demfem.DemFemSetup`): where a point lies (``classify``), what
``summary.json`` says of it (``summary``), its probes (``probes``), its final outputs
(``write``) and its arrays for :attr:`bemdem.Result.subdomains` (``arrays``).
:func:`kind_of` dispatches on the object's type.
"""

from __future__ import annotations

import numpy as np

from bemdem.bem.interior import INSIDE, OUTSIDE, classify_points
from bemdem.bem.region import BemRegion
from bemdem.dem.driver import History
from bemdem.model.build_dem import DemSetup, dem_contains
from bemdem.model.build_demfem import DemFemSetup
from bemdem.runner.probes import dem_probes, demfem_probes

__all__ = ["BEM", "DEM", "DEM_FEM", "KINDS", "kind_of"]


def _bond_arrays(sim) -> dict[str, np.ndarray]:
    """The bond network as :func:`bemdem.dem.output.write_bonds_vtk` writes it."""
    from bemdem.dem.output import bond_normal_forces

    b = sim.bonds
    return {"bonds": np.column_stack([b.i, b.j]), "bond_state": b.state.copy(),
            "bond_normal_force": bond_normal_forces(sim),
            "bond_tangential_force": b.ft.copy()}


def _disc_arrays(sim, area: float, bond_weight=None) -> dict[str, np.ndarray]:
    from bemdem.dem.measure import disc_stress

    d = sim.discs
    return {"positions": d.positions.copy(), "reference_positions": d.x0.copy(),
            "radius": d.radius.copy(), "displacement": d.u.copy(), "velocity": d.v.copy(),
            "rotation": d.theta.copy(),
            "stress": disc_stress(sim, area, bond_weight=bond_weight),
            **_bond_arrays(sim)}


def _in_equilibrium(last: dict) -> bool:
    """At rest and balanced: the unbalanced-force ratio below 1e-3 and the kinetic energy
    below 1e-3 of the strain energy (an assembly still moving fast may pass through a
    small unbalanced ratio)."""
    return bool(last["unbalanced_ratio"] < 1e-3
                and last["kinetic_energy"] <= 1e-3 * abs(last["strain_energy"]))


class BemKind:
    """``type: bem``: a boundary element region."""

    type = "bem"

    def classify(self, region: BemRegion, points: np.ndarray) -> np.ndarray:
        return classify_points(region, points)

    def describe(self, region: BemRegion) -> list[str]:
        """Its size, for ``bemdem check``."""
        m = region.mesh
        return [f"{m.n_elements} elements, {m.n_nodes} nodes, {m.n_tnodes} traction nodes "
                f"({'infinite' if region.infinite else 'finite'} region)"]

    def summary(self, region: BemRegion) -> dict:
        m = region.mesh
        return {"type": "bem", "region": "infinite" if region.infinite else "finite",
                "elements": m.n_elements, "nodes": m.n_nodes, "traction_nodes": m.n_tnodes,
                "element_types": sorted({"linear" if k == 2 else "quadratic" for k in m.nen})}

    def arrays(self, region: BemRegion, solution) -> dict[str, np.ndarray]:
        """Mesh nodes and their induced displacement ``u``; traction nodes (one per side
        of a polygon corner) and the total traction there, Pa."""
        m = region.mesh
        return {"nodes": m.nodes.copy(), "u": solution.u.copy(),
                "traction_points": m.nodes[m.tnode_node].copy(),
                "traction": region.total_traction(solution)}


class DemKind:
    """``type: dem``: bonded discs alone."""

    type = "dem"

    def classify(self, setup: DemSetup, points: np.ndarray) -> np.ndarray:
        return np.where(dem_contains(setup, points), INSIDE, OUTSIDE)

    def probes(self, setup: DemSetup, points, radius):
        return dem_probes(setup, points, radius)

    def describe(self, setup: DemSetup) -> list[str]:
        """Its size and time step, for ``bemdem check``."""
        sim = setup.sim
        return [f"{sim.discs.n} discs, {sim.bonds.n} bonds, dt = {sim.dt:.3g} s (critical "
                f"{sim.dt_crit:.3g} s), kn = {sim.law.kn:.4g} N/m, kt = {sim.law.kt:.4g} N/m"]

    def summary(self, setup: DemSetup, hist: History) -> dict:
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
            "final": {k: last[k] for k in ("kinetic_energy", "strain_energy",
                                           "external_work", "unbalanced_ratio")},
            "in_equilibrium": _in_equilibrium(last),
            "notes": list(setup.notes),
        }

    def particle_fields(self, setup: DemSetup) -> dict:
        """Keyword arguments of :func:`bemdem.dem.output.write_particles_vtk` for the
        subdomain's discs: the area each stands for (its stress)."""
        return {"area": setup.area_per_particle}

    def write(self, out, setup: DemSetup, hist: History, figures: bool = True) -> None:
        out.dem(setup, hist, self.particle_fields(setup), figures=figures)

    def label(self, setup: DemSetup) -> str:
        """What the console says of a run of the subdomain alone."""
        return (f"running DEM '{setup.name}' ({setup.sim.discs.n} discs, "
                f"dt = {setup.sim.dt:.3g} s)")

    def run_alone(self, setup: DemSetup, out, progress=None) -> History:
        """The subdomain's protocol on its own conditions, with its particle snapshots."""
        from bemdem.dem.output import write_particles_vtk
        from bemdem.runner.single import run_dem

        kw = self.particle_fields(setup)

        def snapshot(k):
            out.write(f"{setup.name}_particles_{k:04d}.vtu",
                      lambda p: write_particles_vtk(p, setup.sim, **kw), "vtk")

        return run_dem(setup, progress, snapshot)

    def notes(self, setup: DemSetup, summary: dict) -> list[str]:
        """Remarks on a finished run alone: not in equilibrium at the end."""
        if summary["in_equilibrium"]:
            return []
        f = summary["final"]
        return [f"{setup.name}: not in equilibrium at the end (unbalanced-force ratio "
                f"{f['unbalanced_ratio']:.3g}, kinetic energy {f['kinetic_energy']:.3g} J "
                f"against strain energy {f['strain_energy']:.3g} J); under the loads the "
                "assembly may be failing or collapsing, or the protocol is too short; see "
                "the history and damage outputs"]

    def arrays(self, setup: DemSetup, solution=None) -> dict[str, np.ndarray]:
        """Discs (reference and current positions, radius, displacement, velocity,
        rotation, Love-Weber stress [n, 3] xx, yy, xy in Pa) and bonds (pairs, state,
        normal and tangential force, N)."""
        return _disc_arrays(setup.sim, setup.area_per_particle)


class DemFemKind(DemKind):
    """``type: dem_fem``: bonded discs under an overlapping explicit FEM zone."""

    type = "dem_fem"

    def classify(self, setup: DemFemSetup, points: np.ndarray) -> np.ndarray:
        return setup.classify(points)

    def probes(self, setup: DemFemSetup, points, radius):
        return demfem_probes(setup, points, radius)

    def describe(self, setup: DemFemSetup) -> list[str]:
        out = [f"FEM zone of {len(setup.mesh.elements)} {setup.mesh.kind} elements, "
               f"{len(setup.system.tied)} discs tied"]
        ex = setup.excavation
        if ex is not None:
            out.append(f"excavation '{ex.name}': {ex.removed} discs removed (cut "
                       f"{ex.offset:.3g} m inside the opening), {len(ex.wall)} wall discs "
                       f"carry the support, released in stages {ex.stages}")
        return out + super().describe(setup)

    def summary(self, setup: DemFemSetup, hist: History) -> dict:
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
            "final": {k: last[k] for k in ("kinetic_energy", "strain_energy",
                                           "unbalanced_ratio")},
            "in_equilibrium": _in_equilibrium(last),
            "notes": list(system.notes),
        }

    def particle_fields(self, setup: DemFemSetup) -> dict:
        """As for ``dem``, with the bonds' bridging weights (the discs' full stress) and
        the flags ``tied`` (to the FE field), ``anchor`` (a foot of a displacement
        condition) and ``wall`` (carries an opening's support)."""
        n, system = setup.sim.discs.n, setup.system
        tied = np.zeros(n, bool)
        tied[system.tied] = True
        out = {"area": setup.area_per_particle, "bond_weight": system.bond_alpha,
               "tied": tied, "anchor": np.arange(n) >= setup.n_real}
        if setup.excavation is not None:
            wall = np.zeros(n, bool)
            wall[setup.excavation.wall] = True
            out["wall"] = wall
        return out

    def write(self, out, setup: DemFemSetup, hist: History, figures: bool = True) -> None:
        out.dem(setup, hist, self.particle_fields(setup), figures=figures, fem=True)

    def label(self, setup: DemFemSetup) -> str:
        return (f"running DEM/FEM '{setup.name}' ({setup.n_real} discs, "
                f"{len(setup.mesh.elements)} elements, dt = {setup.system.dt:.3g} s)")

    def run_alone(self, setup: DemFemSetup, out, progress=None) -> History:
        from bemdem.runner.single import run_demfem

        return run_demfem(setup, progress)

    def notes(self, setup: DemFemSetup, summary: dict) -> list[str]:
        """The system's notes (the overlap's choices)."""
        return [f"{setup.name}: {n}" for n in setup.system.notes]

    def arrays(self, setup: DemFemSetup, solution=None) -> dict[str, np.ndarray]:
        """As for ``dem`` (bond forces as they act, the discs' stress with the bond forces
        divided by their bridging weights), plus the FEM zone: ``fem_nodes``,
        ``fem_elements``, ``fem_displacement`` and element ``fem_stress`` [e, 3]."""
        sim, fem = setup.sim, setup.system.fem
        out = _disc_arrays(sim, setup.area_per_particle, setup.system.bond_alpha)
        out.update(fem_nodes=setup.mesh.nodes.copy(), fem_elements=setup.mesh.elements.copy(),
                   fem_displacement=fem.u.copy(), fem_stress=fem.stresses())
        return out


BEM, DEM, DEM_FEM = BemKind(), DemKind(), DemFemKind()

#: the subdomain kinds by the model file's ``type``
KINDS = {k.type: k for k in (BEM, DEM, DEM_FEM)}

_BY_CLASS = {BemRegion: BEM, DemSetup: DEM, DemFemSetup: DEM_FEM}


def kind_of(obj):
    """The kind of a built subdomain, by its type."""
    try:
        return _BY_CLASS[type(obj)]
    except KeyError:
        raise TypeError(f"not a built subdomain: {type(obj).__name__}") from None
