"""Assembly of a DEM/FEM system from its parts: weights, tie, time step."""

from __future__ import annotations

import numpy as np

from bemdem.dem.bonds import Bonds, ContactLaw
from bemdem.dem.simulation import Damping, Simulation
from bemdem.dem.state import Discs
from bemdem.demfem.overlap import (
    Bridging,
    affine_consistency,
    particle_cells,
    rotation_operator,
    shape_functions,
    tie_operator,
)
from bemdem.demfem.system import DemFemSystem
from bemdem.elastic import Elastic
from bemdem.errors import ModelError
from bemdem.fem.explicit import FemModel, d_matrix
from bemdem.fem.mesh import FemMesh

__all__ = ["weighted_system"]

_CELL_TIE_BELOW = 2.0  # element side / particle diameter below which the cell tie is used


def weighted_system(discs: Discs, bonds: Bonds, law: ContactLaw, damping: Damping,
                    mesh: FemMesh, material: Elastic, density: float, bridging: Bridging,
                    constraint: str = "penalty", penalty: float = 1.0,
                    dt: float | None = None, safety: float = 0.8,
                    untied: np.ndarray | None = None, consistent: bool = True
                    ) -> DemFemSystem:
    """Weight the two models by the bridging weights and tie them.

    Particle masses and inertias are multiplied by ``alpha`` at their centres, bond
    stiffnesses by ``alpha`` at the bond's midpoint, the FEM zone's stiffness integrand
    and masses by ``1 - alpha`` (Xiao & Belytschko 2004).  Particles whose centre lies in
    the FEM zone are tied to it (except those flagged ``untied``, e.g. fixed anchors): at
    their centres, or where the elements are finer than two particle spacings (median
    element side below two mean diameters) to the FE field's mean over their cells
    (:func:`bemdem.demfem.overlap.tie_operator`).
    The FEM zone takes the DEM's local damping.

    A bond with an untied end keeps its full stiffness.  With ``consistent`` the weights
    are then made consistent (:func:`bemdem.demfem.overlap.affine_consistency`): the bonds
    between tied discs are reweighted and the FEM integrand corrected at its Gauss points
    so that a uniform strain passes the overlap without ghost forces.  If that finds no
    stable correction and the tie is a multiplier, the tied particles' rotations are tied
    to the FE field's rotation too (:func:`bemdem.demfem.overlap.rotation_operator`), and
    the weights made consistent with that tie; failing both, the weights stay as they
    are (the system's notes say which).
    """
    x = discs.x0
    a_p, tie_me, tied = _weigh_particles(discs, bridging, untied)
    ties = _candidate_ties(mesh, discs, tied, untied, bridging)
    a_b = _bond_weights(bonds, x, bridging, tie_me)
    choice = _TieChoice(discs, bonds, mesh, material, density, bridging, tied, ties, a_b)
    tie, c, chosen, rot_tie = choice.choose(constraint,
                                            bool(bonds.n and consistent
                                                 and bridging.kind != "none"))
    local = damping.coefficient if damping.kind == "local" else 0.0
    fem_kw = dict(damping=local, weight=bridging.fem_weight)
    notes = choice.notes
    if len(ties) > 1:
        notes.append("overlap: elements finer than two particle diameters; particles tied "
                     + ("to the FE field's mean over their cells" if chosen is not None else
                        "at their centres (only that tie let the weights be made consistent)"))
    if c is not None:
        notes.append(c.note)
        if c.applied:
            a_b = c.bond_alpha
            fem_kw["extra_d"] = c.extra_d
    if bonds.n:
        bonds.kn = np.ascontiguousarray(bonds.kn * a_b)
        bonds.kt = np.ascontiguousarray(bonds.kt * a_b)
    fem = FemModel(mesh, material, density, discs.thickness, **fem_kw)
    sim = Simulation(discs, bonds, law, damping, skin=0.1 * float(np.mean(discs.radius)))
    system = DemFemSystem(sim, fem, tie, tied, a_p[tied], constraint, penalty, dt, safety,
                          bond_alpha=a_b, rotation_tie=rot_tie)
    system.notes += notes
    return system


def _weigh_particles(discs: Discs, bridging: Bridging, untied: np.ndarray | None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scale the particles' masses and inertias by ``alpha`` at their centres; returns
    ``alpha`` [n], which are tied [n] bool and their indices."""
    x = discs.x0
    a_p = bridging.alpha(x)
    bad = np.flatnonzero(~(a_p > 0))
    if bad.size:
        raise ModelError(f"particle {int(bad[0])} at {x[bad[0]].tolist()} has zero weight "
                         "(its centre is at the end of the DEM region inside the FEM zone)")
    discs.mass = discs.mass * a_p
    discs.inertia = discs.inertia * a_p
    tie_me = bridging.in_fem(x)
    if untied is not None:
        tie_me &= ~untied
    tied = np.flatnonzero(tie_me)
    if tied.size == 0:
        raise ModelError("no particle centre lies in the overlap of the DEM region and the "
                         "FEM zone; widen the overlap to a few particle diameters")
    return a_p, tie_me, tied


def _candidate_ties(mesh: FemMesh, discs: Discs, tied: np.ndarray,
                    untied: np.ndarray | None, bridging: Bridging) -> list:
    """The ties to try, in order: the cells of :func:`particle_cells` where the elements
    are finer than two particle spacings, then the point tie (None)."""
    x = discs.x0
    ties = [None]
    holding, _ = shape_functions(mesh, x[tied])  # the elements the tied particles lie in
    h = float(np.sqrt(np.median(np.abs(mesh.areas()[holding[holding >= 0]]))))
    if h < _CELL_TIE_BELOW * 2.0 * float(np.mean(discs.radius[tied])):
        # elements finer than two particle spacings: the cell tie first (the point tie
        # leaves FE modes between the particles to the FEM's weight alone: a square column
        # with elements of one radius read 1.9% too compliant, of 0.7 and 1.5 diameters
        # 1.4e-3 and 1.5e-3, against 2e-6 and 2e-5 with the cells), the point tie if only
        # it lets the weights be made consistent (a flush hexagonal column with elements
        # of one diameter: 3e-4 against 8e-4); coarser elements keep the point tie (on the
        # tunnel, elements of five diameters, the cell tie made the correction stall)
        real = np.ones(len(x), bool) if untied is None else ~untied
        centres = np.flatnonzero(real)
        own = np.searchsorted(centres, tied)
        ties.insert(0, particle_cells(x[tied], discs.radius[tied], x[centres], own,
                                      inside=bridging.in_dem))
    return ties


def _bond_weights(bonds: Bonds, x: np.ndarray, bridging: Bridging, tie_me: np.ndarray
                  ) -> np.ndarray:
    """``alpha`` at each bond's midpoint [b], 1 for a bond with an untied end."""
    a_b = np.ones(bonds.n)
    if bonds.n:
        mid = 0.5 * (x[bonds.i] + x[bonds.j])
        a_b = bridging.alpha(mid)
        if bridging.kind != "none":
            # a bond with an untied end keeps its full stiffness: the untied discs, all of
            # whose bonds then have weight 1, balance under a uniform strain by themselves
            a_b[~tie_me[bonds.i] | ~tie_me[bonds.j]] = 1.0
    return a_b


class _TieChoice:
    """The choice of tie and consistent weights among the candidate ties, each tie
    operator and the FEM's Gauss weights built once, when first needed."""

    def __init__(self, discs, bonds, mesh, material, density, bridging, tied, ties, a_b):
        self.discs, self.bonds, self.mesh = discs, bonds, mesh
        self.material, self.density, self.bridging = material, density, bridging
        self.tied, self.ties, self.a_b = tied, ties, a_b
        self._tie_ops: dict = {}
        self._gauss_weight = None
        self.notes: list[str] = []

    def tie_of(self, k: int):
        """The tie operator of candidate ``k``."""
        if k not in self._tie_ops:
            self._tie_ops[k] = tie_operator(self.mesh, self.discs.x0[self.tied], self.ties[k])
        return self._tie_ops[k]

    def consistency(self, k: int, attempts: int, rotation_tie=None):
        """:func:`affine_consistency` with candidate ``k``'s tie."""
        d, b = self.discs, self.bonds
        if self._gauss_weight is None:
            self._gauss_weight = FemModel(self.mesh, self.material, self.density, d.thickness,
                                          weight=self.bridging.fem_weight).gauss_weight
        return affine_consistency(d.x0, d.radius, b.i, b.j, b.kn, b.kt, self.a_b, self.tied,
                                  self.tie_of(k), self.mesh, d_matrix(self.material),
                                  d.thickness, self._gauss_weight, self.bridging.is_fem_end,
                                  attempts=attempts, rotation_tie=rotation_tie)

    def choose(self, constraint: str, correct: bool):
        """``(tie, consistency or None, cells or None, rotation tie or None)``: the first
        candidate whose weights are made consistent (the translation tie, then with a
        multiplier the rotation tie too), else the last tried; with ``correct`` false the
        first candidate, uncorrected."""
        ties = self.ties
        tie, c, chosen = None, None, None
        for k, cells in enumerate(ties):
            tie_k = self.tie_of(k)
            if not correct:
                tie, chosen = tie_k, cells
                break
            # a first of two ties is a trial: one attempt (a failing one on a fine
            # hexagonal column took 55 s with all six); so is the translation tie when the
            # rotation tie can follow (the tunnel's six failing attempts took 5.5 s; over
            # 64 patch blocks none that failed its first attempt passed a later one)
            last = k == len(ties) - 1 and constraint != "lagrange"
            c_k = self.consistency(k, 6 if last else 1)
            if tie is None or c_k.consistent:
                tie, c, chosen = tie_k, c_k, cells
            if c_k.consistent:
                break
        rot_tie = None
        if c is not None and not c.consistent and constraint == "lagrange":
            # the discs' moments must then balance disc by disc, which the bond weights may
            # not manage (a square lattice at 45 degrees to the overlap): tie the rotations
            # too, and the moments reach the nodes through the FE field's rotation
            R = rotation_operator(self.mesh, self.discs.x0[self.tied])
            for k, cells in enumerate(ties):
                c_k = self.consistency(k, 1 if k < len(ties) - 1 else 6, rotation_tie=R)
                if c_k.consistent:
                    tie, c, chosen, rot_tie = self.tie_of(k), c_k, cells, R
                    self.notes.append("overlap: the tied particles' rotations follow the FE "
                                      "field's (with their translations alone no stable "
                                      "consistent weights were found)")
                    break
        return tie, c, chosen, rot_tie
