"""In-situ stress in the DEM and the FEM zone, and the excavation's support, from the physics.

- Bonds pre-strained by the uniform strain of a stress: every interior disc of a calibrated
  lattice is in equilibrium and its Love-Weber stress is that stress.
- An FEM zone with an initial stress and the boundary tractions ``sigma_0 n`` stands still.
- Removing the discs of an opening and putting their bonds' forces on the wall discs leaves
  every remaining disc in force equilibrium; the support is self-equilibrated.
- A bond broken in shear under an installed compression keeps pushing.
"""

import numpy as np
import pytest

from bemdem.dem.bonds import Bonds, ContactLaw
from bemdem.dem.calibrate import lattice_calibration
from bemdem.dem.driver import run_to_equilibrium
from bemdem.dem.packing import Region2D, hexagonal_lattice, square_lattice
from bemdem.dem.simulation import Damping, Simulation
from bemdem.dem.state import Discs
from bemdem.demfem.insitu import (
    affine_bond_forces,
    excavate,
    prestrain_bonds,
    rebase,
    strain_of,
)
from bemdem.elastic import Elastic
from bemdem.fem import FemModel, rectangle_mesh

STRESSES = [(-5e6, -1e7, 0.0), (-1e7, -1e7, 0.0), (-3e6, -8e6, 2e6), (1e6, -2e6, -1.5e6)]


def _lattice(kind, nu, half=1.0, r=0.05):
    region = Region2D(np.array([[-half, -half], [half, -half], [half, half], [-half, half]]))
    pk = (hexagonal_lattice if kind == "hexagonal" else square_lattice)(region, r)
    mat = Elastic(1e10, nu, "strain")
    cal = lattice_calibration(kind, mat.E, nu, 1.0, "strain")
    bonds = Bonds.from_packing(pk.positions, pk.radii, cal.kn, cal.kt, 1e-9 * r)
    discs = Discs.from_packing(pk.positions, pk.radii, 2600.0)
    law = ContactLaw(cal.kn, cal.kt)
    return discs, bonds, law, mat, pk


def _disc_forces(sim):
    """Net force [n, 2] on every disc from its bonds (one step of zero length)."""
    sim.step(1)
    return sim.fvec.copy()


@pytest.mark.parametrize("stress", STRESSES)
@pytest.mark.parametrize("kind,nu", [("hexagonal", 0.2), ("hexagonal", 0.0), ("square", 0.0)])
def test_prestrained_lattice_is_in_equilibrium_at_the_stress(stress, kind, nu):
    discs, bonds, law, mat, pk = _lattice(kind, nu)
    eps = strain_of(stress, mat)
    prestrain_bonds(discs.x0, bonds, eps)
    f_i = affine_bond_forces(discs.x0, bonds.i, bonds.j, bonds.kn, bonds.kt, eps)
    n = discs.n
    net = np.zeros((n, 2))
    np.add.at(net, bonds.i, f_i)
    np.add.at(net, bonds.j, -f_i)
    coord = np.bincount(np.concatenate([bonds.i, bonds.j]), minlength=n)
    full = coord == coord.max()
    fscale = np.abs(f_i).max()
    assert np.abs(net[full]).max() < 1e-10 * fscale
    # Love-Weber stress of an interior disc: sum over its bonds of f (x) l / (2 A_cell)
    r = pk.radii[0]
    cell = 2 * np.sqrt(3) * r**2 if kind == "hexagonal" else 4 * r**2
    l_vec = discs.x0[bonds.j] - discs.x0[bonds.i]
    k = int(np.flatnonzero(full)[np.argmin(np.linalg.norm(discs.x0[full], axis=1))])
    mine = (bonds.i == k) | (bonds.j == k)
    # contact at +-l/2 from the centre, force +-f_i on it: the same (l / 2) (x) f_i either end
    sig = np.einsum("bi,bj->ij", l_vec[mine], f_i[mine]) / (2 * cell)
    want = np.array([[stress[0], stress[2]], [stress[2], stress[1]]])
    assert np.allclose(sig, want, atol=1e-9 * np.abs(want).max())
    # the simulation sees the same forces: the pre-strained lattice stands still
    sim = Simulation(discs, bonds, law, Damping("none"))
    res = _disc_forces(sim)
    assert np.abs(res[full]).max() < 1e-8 * fscale


def test_fem_initial_stress_is_balanced_by_its_boundary_tractions():
    m = rectangle_mesh(0.0, 0.0, 2.0, 1.0, 0.25, "quad4")
    f = FemModel(m, Elastic(1e10, 0.25, "strain"), 2600.0)
    sig = np.array([-4e6, -9e6, 1.5e6])
    f.add_initial_stress(sig)
    x = m.nodes
    inner = (x[:, 0] > 1e-9) & (x[:, 0] < 2 - 1e-9) & (x[:, 1] > 1e-9) & (x[:, 1] < 1 - 1e-9)
    assert np.abs(f.f0[inner]).max() < 1e-9 * np.abs(f.f0).max()
    right = (x[:, 0] > 2 - 1e-9) & (x[:, 1] > 1e-9) & (x[:, 1] < 1 - 1e-9)
    top = (x[:, 1] > 1 - 1e-9) & (x[:, 0] > 1e-9) & (x[:, 0] < 2 - 1e-9)
    # int B^T sigma_0 = the consistent nodal forces of sigma_0 n: t h at edge nodes
    assert np.allclose(f.f0[right], np.array([sig[0], sig[2]]) * 0.25, rtol=1e-10)
    assert np.allclose(f.f0[top], np.array([sig[2], sig[1]]) * 0.25, rtol=1e-10)
    assert np.allclose(f.stresses(), sig, rtol=1e-12)
    # held by the tractions sigma n on its boundary (consistent nodal forces = f0 there),
    # it does not move
    f.f_ext[:] = f.f0
    f.f_ext[inner] = 0.0
    f.step(200)
    assert np.abs(f.u).max() < 1e-12 * 9e6 / 1e10  # round-off of a strain of 1e-3


def test_rebase_keeps_stresses_and_forces():
    m = rectangle_mesh(0.0, 0.0, 1.0, 1.0, 0.25, "quad4")
    f = FemModel(m, Elastic(1e10, 0.25, "strain"), 2600.0)
    f.add_initial_stress([-1e6, -2e6, 0.0])
    f.u[:] = 1e-4 * m.nodes[:, ::-1]
    s_before = f.stresses()
    F_before = f.internal_forces() + f.f0
    f.rebase()
    assert np.abs(f.u).max() == 0.0
    assert np.allclose(f.stresses(), s_before)
    assert np.allclose(f.internal_forces() + f.f0, F_before)


@pytest.mark.parametrize("stress", STRESSES)
def test_excavation_support_holds_the_wall(stress):
    """Opening of radius 0.4 in a pre-strained hexagonal block: with the support, every kept
    disc is in force equilibrium; the support sums to zero; its moment about the centre is
    zero; without shear in the frame of the lattice it makes no disc moment either."""
    discs, bonds, law, mat, pk = _lattice("hexagonal", 0.2)
    eps = strain_of(stress, mat)
    opening = Region2D.annulus((0.013, -0.021), 0.0, 0.4)
    keep, kept, wall, support = excavate(discs.x0, pk.radii, bonds, opening, eps)
    assert keep.sum() < discs.n and np.all(~opening.contains(discs.x0[keep]))
    assert np.abs(support.sum(axis=0)).max() < 1e-9 * np.abs(support).max()
    x = discs.x0[keep]
    d2 = Discs.from_packing(x, pk.radii[keep], 2600.0)
    prestrain_bonds(x, kept, eps)
    sim = Simulation(d2, kept, law, Damping("none"))
    sim.f_add[wall] = support  # the held support load
    res = _disc_forces(sim)
    coord = np.bincount(np.concatenate([kept.i, kept.j]), minlength=d2.n)
    outer = np.abs(x).max(axis=1) > 1.0 - 4 * pk.radii[0]  # the block's own free edge
    f_scale = np.abs(support).max()
    assert np.abs(res[~outer]).max() < 1e-8 * f_scale
    assert coord[wall].max() < 6  # wall discs lost bonds
    arm = x[wall] - np.array([0.013, -0.021])
    assert abs(np.sum(arm[:, 0] * support[:, 1] - arm[:, 1] * support[:, 0])) < \
        1e-8 * f_scale * 0.4 * len(wall)


def test_broken_bond_keeps_its_installed_compression():
    """Two discs bonded, the bond pre-compressed by 1e-5 m; sheared past its strength it
    breaks in shear and goes on pushing with k_n 1e-5 (less what it opened since)."""
    r, kn = 0.05, 1e9
    discs = Discs.from_packing(np.array([[0.0, 0.0], [2 * r, 0.0]]), np.full(2, r), 2600.0)
    bonds = Bonds.between(discs.x0, [[0, 1]], kn, kn)
    eps = (-1e-5 / (2 * r), 0.0, 0.0)
    prestrain_bonds(discs.x0, bonds, eps)
    assert bonds.c0[0] == pytest.approx(1e-5)
    law = ContactLaw(kn, kn, shear_strength=50.0, friction=10.0)
    sim = Simulation(discs, bonds, law, Damping("none"), dt=1e-7)
    discs.fix[:] = 1
    discs.vpres[1, 1] = 1.0  # shear the pair
    for _ in range(200):
        sim.step(1)
        if bonds.state[0] != 0:
            break
    assert bonds.state[0] == 2
    sim.step(1)
    fn = -np.dot(sim._bf[0], [1.0, 0.0])  # compression pushes disc 0 to -x: f on 0 is -x
    d = np.linalg.norm(discs.positions[1] - discs.positions[0])
    assert fn == pytest.approx(kn * (2 * r + 1e-5 - d), rel=1e-6)
    assert fn > 0.9 * kn * 1e-5


def test_rebase_of_a_demfem_system_zeroes_displacements():
    from types import SimpleNamespace

    discs, bonds, law, mat, pk = _lattice("hexagonal", 0.2, half=0.3)
    sim = Simulation(discs, bonds, law)
    discs.u[:] = 1e-6
    m = rectangle_mesh(0.0, 0.0, 1.0, 1.0, 0.5, "quad4")
    fem = FemModel(m, mat, 2600.0)
    fem.u[:] = 2e-6
    x_before = discs.positions.copy()
    moved = rebase(SimpleNamespace(sim=sim, fem=fem))
    assert moved == pytest.approx(2e-6)
    assert np.abs(discs.u).max() == 0.0 and np.allclose(discs.x0, x_before)


def test_no_disc_is_left_hanging_by_one_bond():
    """A random packing's cut wall: every remaining disc keeps at least two bonds (a disc on
    one bond is a hinge the support would swing), and the support still sums to zero."""
    from bemdem.dem.packing import random_packing

    region = Region2D(np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]))
    pk = random_packing(region, 0.03, 0.05, seed=2)
    bonds = Bonds.from_packing(pk.positions, pk.radii, 1e9, 3e8, 0.05 * 0.03)
    eps = strain_of((-5e6, -1e7, 0.0), Elastic(1e10, 0.2, "strain"))
    edge = np.abs(pk.positions).max(axis=1) > 0.9  # the block's own edge: never removed
    keep, kept, wall, support = excavate(pk.positions, pk.radii, bonds,
                                         Region2D.annulus((0.0, 0.0), 0.0, 0.4), eps,
                                         keep=edge)
    n_b = np.bincount(np.concatenate([kept.i, kept.j]), minlength=int(keep.sum()))
    assert n_b[~edge[keep]].min() >= 2
    assert np.abs(support.sum(axis=0)).max() < 1e-9 * np.abs(support).max()


def _random_prestrained(seed=2, stress=(-5e6, -1e7, 0.0), half=1.0):
    from bemdem.dem.calibrate import calibrate
    from bemdem.dem.packing import random_packing

    region = Region2D(half * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]))
    pk = random_packing(region, 0.03, 0.05, seed=seed)
    mat = Elastic(1e10, 0.2, "strain")
    cal = calibrate("random", mat.E, mat.nu, 1.0, "strain", 0.03, 0.05)
    bonds = Bonds.from_packing(pk.positions, pk.radii, cal.kn, cal.kt, 0.05 * 0.03)
    eps = strain_of(stress, mat)
    held = np.abs(pk.positions).max(axis=1) > half - 0.15
    return pk, bonds, cal, eps, held


def test_relaxed_prestrain_is_the_dynamic_equilibrium():
    """A random packing's affine pre-strain does not balance disc by disc; the static solve
    of :func:`relax_prestrain` (edge band held) must be the state the damped DEM comes to
    rest in with the same band held (to 1e-4 of the largest displacement: a stress of
    0.1 MPa, so that the bonds' geometric non-linearity, of the order of the strain, stays
    below; at 10 MPa it is 2e-3), and on a lattice it is zero (the affine state is in
    balance)."""
    from bemdem.demfem.insitu import relax_prestrain

    pk, bonds, cal, eps, held = _random_prestrained(stress=(-5e4, -1e5, 0.0), half=0.5)
    u = relax_prestrain(pk.positions, pk.radii, bonds, eps, held)
    assert np.all(u[held] == 0.0)
    scale = np.abs(u[:, :2]).max()
    assert scale > 1e-9  # a random packing does move
    discs = Discs.from_packing(pk.positions, pk.radii, 2600.0)
    discs.fix[held] = 1
    prestrain_bonds(discs.x0, bonds, eps)
    sim = Simulation(discs, bonds, ContactLaw(cal.kn, cal.kt), Damping("local", 0.7))
    run_to_equilibrium(sim, 1e-8, max_steps=200_000)
    assert np.abs(discs.u - u[:, :2]).max() < 1e-4 * scale
    assert np.abs(discs.theta - u[:, 2]).max() < 1e-4 * scale / 0.03
    lat, lbonds, _, mat, lpk = _lattice("hexagonal", 0.2)
    ledge = np.abs(lpk.positions).max(axis=1) > 0.85
    ul = relax_prestrain(lpk.positions, lpk.radii, lbonds, strain_of((-5e6, -1e7, 0.0), mat),
                         ledge)
    assert np.abs(ul).max() < 1e-12 * 0.05


def test_relaxed_support_is_what_the_removed_discs_passed_on():
    """With the relaxed state the removed discs were each in balance, so the cut bonds'
    forces on them sum to zero before any correction (the affine state leaves a net force),
    and on the wall they are the forces of that state: the support's first moment
    ``sum F x^T`` is the removed body's stress integral, which for the relaxed state is
    within the packing's scatter of ``sigma_0`` times the opening's area, where the affine
    state's is the stiffer (Voigt) response."""
    from bemdem.demfem.insitu import _cut_forces, relax_prestrain

    pk, bonds, cal, eps, held = _random_prestrained()
    opening = Region2D.annulus((0.0, 0.0), 0.0, 0.4)
    u = relax_prestrain(pk.positions, pk.radii, bonds, eps, held)
    inside = opening.contains(pk.positions)
    cut = inside[bonds.i] != inside[bonds.j]
    sign = np.where(inside[bonds.i[cut]], 1.0, -1.0)[:, None]  # force on the removed end
    moments = {}
    for name, relaxed in (("affine", None), ("relaxed", u)):
        f = _cut_forces(pk.positions, pk.radii, bonds, cut, eps, relaxed) * sign
        fmax = np.abs(f).max()
        net = np.abs(f.sum(axis=0)).max()
        if name == "relaxed":
            assert net < 1e-8 * fmax
        else:
            assert net > 1e-4 * fmax
        # on the wall (the kept end), at the wall discs' centres
        wall = np.where(inside[bonds.i[cut]], bonds.j[cut], bonds.i[cut])
        moments[name] = -np.einsum("bi,bj->ij", f, pk.positions[wall])
    keep, kept, wall, support = excavate(pk.positions, pk.radii, bonds, opening, eps,
                                         keep=held, relaxed=u)
    assert np.abs(support.sum(axis=0)).max() < 1e-9 * np.abs(support).max()
    ratio_aff = np.diag(moments["affine"]) / np.diag(moments["relaxed"])
    assert np.all(ratio_aff > 1.03), ratio_aff


def test_matched_prestrain_gives_the_stress_on_average():
    """The plain ``D^-1 sigma_0`` of the calibration misses the mean stress of a random
    packing's relaxed state by the packing's own anisotropy and sample-to-sample scatter
    (here by more than 0.5%), so :func:`matched_prestrain` must correct it, by less than a
    fifth; the damped DEM relaxed from the matched pre-strain carries sigma_0 on average
    over the window (to 1%: the relaxation's tolerance and the bonds' non-linearity)."""
    from bemdem.demfem.insitu import _cut_forces, matched_prestrain, relax_prestrain

    stress = np.array([-5e6, -1e7, 1e6])
    pk, bonds, cal, eps, held = _random_prestrained(stress=stress)
    mat = Elastic(1e10, 0.2, "strain")

    def window(p):
        return np.abs(p).max(axis=1) < 0.6

    area = 1.2**2
    e_star = matched_prestrain(pk.positions, pk.radii, bonds, stress, held, window, area)

    def mean_stress(e):
        u = relax_prestrain(pk.positions, pk.radii, bonds, e, held)
        mid = 0.5 * (pk.positions[bonds.i] + pk.positions[bonds.j])
        cut = window(mid)
        f = _cut_forces(pk.positions, pk.radii, bonds, cut, e, u)
        s = np.einsum("bi,bj->ij", f, pk.positions[bonds.j[cut]] - pk.positions[bonds.i[cut]])
        return np.array([s[0, 0], s[1, 1], 0.5 * (s[0, 1] + s[1, 0])]) / area

    plain = mean_stress(strain_of(stress, mat))
    assert np.abs(plain - stress).max() > 5e-3 * 1e7
    # a correction, not another state: within a fifth of the plain strain
    e_plain = strain_of(stress, mat)
    assert np.abs(e_star - e_plain).max() < 0.2 * np.abs(e_plain).max()
    # the DEM itself, relaxed from it: its bonds' forces (current branch vectors)
    discs = Discs.from_packing(pk.positions, pk.radii, 2600.0)
    discs.fix[held] = 1
    prestrain_bonds(discs.x0, bonds, e_star)
    sim = Simulation(discs, bonds, ContactLaw(cal.kn, cal.kt), Damping("local", 0.7))
    run_to_equilibrium(sim, 1e-7, max_steps=200_000)
    from bemdem.dem.measure import mean_stress

    lw = mean_stress(sim, window, area)
    got = np.array([lw[0, 0], lw[1, 1], lw[0, 1]])
    assert np.abs(got - stress).max() < 0.01 * 1e7, got
