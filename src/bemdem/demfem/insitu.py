"""In-situ stress in a DEM/FEM subdomain, and the excavation of an opening in it.

The rock stood under a uniform in-situ stress ``sigma_0`` before anything was dug
(tension positive).  The subdomain is brought to that state with zero displacement:

- the FEM zone carries ``sigma_0`` as an initial stress (:meth:`FemModel.add_initial_stress`);
- every bond is given the pre-strain of the uniform strain ``eps_0 = D^-1 sigma_0``: its
  normal and tangential springs carry what the affine motion ``delta = eps_0 l`` of its
  branch vector ``l`` would have loaded them with, ``f_n = k_n n . delta``, ``f_t = k_t t .
  delta`` (through the rest length ``d_0`` and the stored tangential force, so that the
  bond law and its strengths act on the total forces).  On a calibrated lattice the
  Love-Weber stress of those forces is ``sigma_0`` exactly (the lattice's affine stiffness is
  ``D``, :mod:`bemdem.dem.calibrate`), and they balance at every disc;
- an opening is excavated by removing the discs whose centres lie in it; the bonds it cuts
  pulled or pushed on the wall discs with their pre-strain forces, which become the support
  load ``F_s`` (the convergence-confinement method: the support pressure is the action of
  the removed rock, Panet 1995).  At full support the wall stands as before; the stages
  release it, ``s F_s`` with ``s`` from 1 to 0.

The cut bonds' moments (from their tangential forces, nil under an isotropic stress) are
not carried by the support: the relaxation at full support takes up that small imbalance
before the reference state is fixed (:func:`rebase`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bemdem.dem.bonds import Bonds
from bemdem.dem.packing import Region2D
from bemdem.elastic import Elastic
from bemdem.errors import ModelError
from bemdem.fem.explicit import d_matrix

__all__ = ["Excavation", "strain_of", "affine_bond_forces", "prestrain_bonds", "excavate",
           "rebase", "boundary_distance", "wall_offset", "relax_prestrain",
           "matched_prestrain"]


def strain_of(stress, material: Elastic) -> np.ndarray:
    """The uniform strain ``(eps_xx, eps_yy, gamma_xy) = D^-1 (s_xx, s_yy, s_xy)`` of the
    plane elasticity matrix ``D`` (plane strain or stress as the material says)."""
    return np.linalg.solve(d_matrix(material), np.asarray(stress, float).reshape(3))


def _affine(positions, i, j, kn, kt, strain):
    """Normal and tangential spring forces and frames of bonds under the affine strain."""
    l = positions[j] - positions[i]
    d = np.linalg.norm(l, axis=1)
    n = l / d[:, None]
    t = np.column_stack([-n[:, 1], n[:, 0]])
    exx, eyy, gxy = strain
    eps = np.array([[exx, 0.5 * gxy], [0.5 * gxy, eyy]])
    delta = l @ eps.T
    dn = np.einsum("bk,bk->b", n, delta)
    dt = np.einsum("bk,bk->b", t, delta)
    return kn * dn, kt * dt, n, t, d, dn


def affine_bond_forces(positions, i, j, kn, kt, strain) -> np.ndarray:
    """Force [b, 2] each bond ``(i, j)`` exerts on its first particle under the affine
    strain ``(eps_xx, eps_yy, gamma_xy)``: ``f_n n + f_t t`` (tension positive, as in
    the DEM's bond kernel, ``dem/_kernels.py``)."""
    fn, ft, n, t, _, _ = _affine(np.asarray(positions, float), i, j, np.asarray(kn, float),
                                 np.asarray(kt, float), strain)
    return fn[:, None] * n + ft[:, None] * t


def prestrain_bonds(positions, bonds: Bonds, strain) -> None:
    """Load every intact bond with the affine strain at the current ``positions``:
    ``d_0 <- d - n . delta``, ``f_t <- k_t t . delta``, and the overlap a broken bond keeps,
    ``c_0 = max(-n . delta, 0)`` (compression goes on pushing after a break)."""
    if bonds.n == 0:
        return
    fn, ft, _, _, d, dn = _affine(np.asarray(positions, float), bonds.i, bonds.j, bonds.kn,
                                  bonds.kt, strain)
    intact = bonds.state == 0
    bonds.d0[intact] = (d - dn)[intact]
    bonds.ft[intact] = ft[intact]
    bonds.c0[intact] = np.maximum(-dn, 0.0)[intact]


def relax_prestrain(positions, radii, bonds: Bonds, strain, held) -> np.ndarray:
    """The displacements ``[n, 3]`` (u_x, u_y, theta) at which the pre-strained bonds balance
    every disc not ``held`` (held discs stay put), by one linear static solve.

    With the affine pre-strain forces ``f_n = k_n n . delta``, ``f_t = k_t t . delta``
    (:func:`prestrain_bonds`) and the bond network's linear stiffness ``K``
    (:func:`bemdem.dem.calibrate.network_stiffness`, with the flat joints' bending
    stiffness if the bonds have them), the free dofs solve

        K_ff u_f = -sum_b (g_n f_n + g_t f_t)_f .

    On a calibrated lattice the right-hand side vanishes in the bulk.  A random packing's
    affine forces do not balance disc by disc and are stiffer than its relaxed response
    (the Voigt bound; benchmarks/README.md, "Figures quoted by docstrings"), so forces
    read off the affine state would overstate what a cut passes on.  A small shift (1e-12
    of the mean diagonal) keeps clusters with no held disc determinate.
    """
    from scipy.sparse import identity
    from scipy.sparse.linalg import splu

    from bemdem.dem.calibrate import network_stiffness

    pos = np.asarray(positions, float)
    n = len(pos)
    strains = np.atleast_2d(np.asarray(strain, float))
    u = np.zeros((len(strains), n, 3))
    if bonds.n == 0:
        return u if np.ndim(strain) == 2 else u[0]
    intact = np.flatnonzero(bonds.state == 0)
    i, j = bonds.i[intact], bonds.j[intact]
    kn, kt = bonds.kn[intact], bonds.kt[intact]
    kr = (None if bonds.joint is None
          else bonds.joint.bending_stiffness(bonds.kn, radii, bonds.i, bonds.j)[intact])
    K, gn, gt, dofs = network_stiffness(pos, np.asarray(radii, float),
                                        np.column_stack([i, j]), kn, kt, kr)
    free = np.ones((n, 3), bool)
    free[np.asarray(held, bool)] = False
    free = np.flatnonzero(free.ravel())
    Kff = K[free][:, free].tocsc()
    shift = 1e-12 * float(np.mean(Kff.diagonal())) if Kff.shape[0] else 0.0
    lu = splu(Kff + shift * identity(Kff.shape[0], format="csc"))  # once for all strains
    for m, e in enumerate(strains):
        fn, ft, _, _, _, _ = _affine(pos, i, j, kn, kt, e)
        F = np.zeros(3 * n)
        np.add.at(F, dofs, gn * fn[:, None] + gt * ft[:, None])
        u[m].ravel()[free] = lu.solve(-F[free])
    return u if np.ndim(strain) == 2 else u[0]


def matched_prestrain(positions, radii, bonds: Bonds, stress, held, window, area: float,
                      responses: bool = False):
    """The uniform pre-strain whose relaxed state has the mean stress ``stress``.

    A random packing relaxes away from the affine pre-strain (:func:`relax_prestrain`),
    and what it relaxes to is its own stiffness, not the calibrated ``D`` it was meant to
    have: the calibration sample is another packing, and a packing is not isotropic to
    better than a few percent.  Its installed stress then differs from ``sigma_0`` (on the
    tunnel with radii 0.07 to 0.12 m, 0.94 to 1.08 of it ring by ring), and where the
    discs meet the FEM zone, which carries ``sigma_0`` exactly, the difference is released
    as soon as the interface is let go (a first excavation stage that moved the far field
    by a quarter more than the rest).  Here the relaxed state's Love-Weber stress
    ``sigma = (1 / A) sum_b f_b (x) l_b`` over the bonds whose midpoints are in ``window``
    (``points -> bool``, of area ``area``) is measured for the three unit strains, ``M``
    (3 x 3, Voigt), and ``M^-1 sigma_0`` returned (with ``responses``, also the relaxed
    displacements [n, 3] of that pre-strain, the unit responses combined: it is linear).
    """
    pos = np.asarray(positions, float)
    intact = bonds.state == 0
    mid = 0.5 * (pos[bonds.i] + pos[bonds.j])
    sel = np.flatnonzero(intact & np.asarray(window(mid), bool))
    if sel.size == 0 or not area > 0:
        raise ModelError("no bond to measure the packing's relaxed stress on")
    cut = np.zeros(bonds.n, bool)
    cut[sel] = True
    M = np.zeros((3, 3))
    unit = 1e-4 * np.eye(3)
    U = relax_prestrain(pos, radii, bonds, unit, held)
    for k in range(3):
        f = _cut_forces(pos, np.asarray(radii, float), bonds, cut, unit[k], U[k])
        l = pos[bonds.j[cut]] - pos[bonds.i[cut]]
        sig = np.einsum("bi,bj->ij", f, l) / area
        M[:, k] = [sig[0, 0], sig[1, 1], 0.5 * (sig[0, 1] + sig[1, 0])]
    M /= 1e-4
    e_star = np.linalg.solve(M, np.asarray(stress, float).reshape(3))
    if responses:
        return e_star, np.einsum("k,knd->nd", e_star / 1e-4, U)
    return e_star


def _cut_forces(pos, radii, bonds: Bonds, cut, strain, relaxed):
    """Force [c, 2] on the first disc of each cut bond: the affine pre-strain force, plus
    the bond's linear response to the ``relaxed`` displacements [n, 3] if given."""
    ci, cj = bonds.i[cut], bonds.j[cut]
    kn, kt = bonds.kn[cut], bonds.kt[cut]
    fn, ft, n, t, _, _ = _affine(pos, ci, cj, kn, kt, strain)
    if relaxed is not None and len(ci):
        from bemdem.dem.calibrate import network_stiffness

        # the bonds' stretch and slide of network_stiffness (its lever arms are the kernels')
        _, gn, gt, dofs = network_stiffness(pos, radii, np.column_stack([ci, cj]), kn, kt)
        ue = np.asarray(relaxed, float).ravel()[dofs]
        fn = fn + kn * np.einsum("bk,bk->b", gn, ue)
        ft = ft + kt * np.einsum("bk,bk->b", gt, ue)
    return fn[:, None] * n + ft[:, None] * t


@dataclass
class Excavation:
    """An opening and what replaces the discs taken out of it.

    Attributes
    ----------
    region : the opening; name : its wall's name
    wall : [k] ids (after removal) of the discs that were bonded to removed ones
    support : [k, 2] the removed discs' pre-strain forces on them, N (full support)
    removed : number of discs removed; stages : support fractions, 1 to 0
    offset : how far inside the opening's boundary the discs were cut, m
    """

    region: Region2D
    name: str
    wall: np.ndarray
    support: np.ndarray
    removed: int
    stages: list[float]
    offset: float = 0.0


def boundary_distance(region: Region2D, points) -> np.ndarray:
    """Signed distance [n] of points from a region's boundary, positive outside it
    (:meth:`Region2D.boundary_distance` with the sign of :meth:`Region2D.contains`)."""
    p = np.atleast_2d(np.asarray(points, float))
    return np.where(region.contains(p), -1.0, 1.0) * region.boundary_distance(p)


def wall_offset(positions, bonds: Bonds, opening: Region2D, spacing: float) -> float:
    """How far inside the opening's boundary the discs are cut, ``d`` (m).

    Removing the discs whose centres lie in the opening (the usual rule) leaves a wall of
    discs whose centres stand on average some 0.5 to 0.7 radii outside it, and the wall's
    bonds then behave as if the hole were larger: on a circular tunnel (Kirsch) the far
    field reads 4 to 6 % too large with discs of a / 20, 3.5 % with a / 40, first order in
    r / a.  Taking the hole's boundary at the wall discs' centres instead (cutting deeper,
    until their mean signed distance from the boundary is zero, ``d_c``) overshoots: -0.7
    to -4.5 % at a / 20.  The wall's surface lies between the two: ``d = d_c / 2``
    brought the far field (BEM at 8 a) to +1.5, +0.04, -0.5 and -0.1 % for four placements
    of the lattice at a / 20 (K0 = 1) and -0.1 % at a / 40 (K0 = 0.5); the wall points
    scatter by about r / a around it, with the lattice's pattern along the wall.  ``d_c``
    is searched over ``[0, 2 spacing]`` (0 if the wall centres lie inside on average
    already)."""
    pos = np.asarray(positions, float)
    sd = boundary_distance(opening, pos)

    def mean_wall(d):
        inside = sd < -d
        cut = inside[bonds.i] != inside[bonds.j]
        if not np.any(cut) or np.all(inside):
            return np.nan
        w = np.unique(np.where(inside[bonds.i[cut]], bonds.j[cut], bonds.i[cut]))
        return float(sd[w].mean())

    cands = np.unique(np.clip(-sd[(sd < 0) & (sd > -2 * spacing)], 0, None))
    best_d, best = 0.0, mean_wall(0.0)
    if not best > 0:
        return 0.0
    for d in np.concatenate([[0.0], cands + 1e-12 * spacing]):
        m = mean_wall(d)
        if np.isfinite(m) and abs(m) < abs(best):
            best_d, best = float(d), m
    return 0.5 * best_d


def excavate(positions, radii, bonds: Bonds, opening: Region2D, strain,
             weight=None, offset: float = 0.0, keep: np.ndarray | None = None,
             relaxed: np.ndarray | None = None
             ) -> tuple[np.ndarray, Bonds, np.ndarray, np.ndarray]:
    """Remove the discs whose centres lie in ``opening`` deeper than ``offset`` (m, see
    :func:`wall_offset`), and then every disc left hanging by fewer than two bonds (a
    random packing's wall has such discs: held by one bond, a hinge, one swung 7 cm under
    the support while the rest moved 0.2 mm), again until none is; ``keep`` [n] bool marks
    discs never removed that way (tied to the FEM zone, say).

    Returns ``(keep [n] bool, bonds of the kept discs renumbered, wall [k] new ids,
    support [k, 2])``: the support is the sum, on each wall disc, of the pre-strain forces
    of the bonds cut, in the state of the ``relaxed`` displacements [n, 3] of the whole
    packing (:func:`relax_prestrain`; the affine state if None), times ``weight(points)``,
    the bridging weight of a bond at its midpoint (1 by default).

    Raises
    ------
    ModelError
        If the opening holds no disc centre, or every disc.
    """
    pos = np.asarray(positions, float)
    inside = (boundary_distance(opening, pos) < -offset) if offset > 0 \
        else opening.contains(pos)
    if not np.any(inside):
        raise ModelError("the excavation holds no disc centre: it lies outside the discs or "
                         "is smaller than one disc")
    held = np.zeros(len(pos), bool) if keep is None else np.asarray(keep, bool)
    while True:
        both = ~inside[bonds.i] & ~inside[bonds.j]
        n_b = np.bincount(np.concatenate([bonds.i[both], bonds.j[both]]), minlength=len(pos))
        loose = ~inside & ~held & (n_b < 2)
        if not np.any(loose):
            break
        inside |= loose
    if np.all(inside):
        raise ModelError("the excavation takes every disc of the DEM region")
    keep = ~inside
    index = np.cumsum(keep) - 1
    cut = inside[bonds.i] != inside[bonds.j]
    ci, cj = bonds.i[cut], bonds.j[cut]
    f_i = _cut_forces(pos, np.asarray(radii, float), bonds, cut, strain, relaxed)
    if weight is not None and len(ci):
        f_i = f_i * np.asarray(weight(0.5 * (pos[ci] + pos[cj])), float)[:, None]
    wall_old = np.where(keep[ci], ci, cj)
    f_on_wall = np.where(keep[ci][:, None], f_i, -f_i)
    wall_u, inv = np.unique(wall_old, return_inverse=True)
    support = np.zeros((len(wall_u), 2))
    np.add.at(support, inv, f_on_wall)
    # the removed discs were in balance, so the support sums to zero, but for what the
    # bridging weights of cut bonds in the overlap and the affine state of a random
    # packing (1.4% of the support's largest force) leave: that would load the rock mass
    # as a whole, and is shared out evenly over the wall
    support -= support.mean(axis=0)
    kept = bonds.subset(~inside[bonds.i] & ~inside[bonds.j], index)
    return keep, kept, index[wall_u], support


def rebase(system) -> float:
    """Make the current state of a DEM/FEM system its reference (the in-situ state with zero
    induced displacement): the discs' positions and the FE stresses stay, displacements,
    rotations and velocities become zero.  Returns the largest displacement removed, m."""
    d = system.sim.discs
    moved = float(max(np.abs(d.u).max(initial=0.0), np.abs(system.fem.u).max(initial=0.0)))
    d.x0 = np.ascontiguousarray(d.x0 + d.u)
    d.u[:] = 0.0
    d.v[:] = 0.0
    d.theta[:] = 0.0
    d.omega[:] = 0.0
    system.sim.work[:] = 0.0
    system.fem.rebase()
    return moved
