"""The flat-jointed bond (``law: flat_joint``, Potyondy 2012 in 2D) against its closed
forms: the face's normal and bending stiffness, its element-by-element breaking, the
broken face that still resists closing, energy and momentum, and a restart."""

from __future__ import annotations

import numpy as np
import pytest

from bemdem.dem.bonds import Bonds, ContactLaw, FlatJoint
from bemdem.dem.simulation import Damping, Simulation
from bemdem.dem.state import Discs
from bemdem.errors import ModelError
from bemdem.model.build_dem import build_dem
from bemdem.model.load import load_model

R = 0.01
RHO = 2700.0
KN, KT = 1e6, 4e5


def _pair(elements=4, width=1.0, rn=np.inf, rt=np.inf, tan_phi=0.0, damping="none"):
    d = Discs.from_packing(np.array([[0.0, 0.0], [2 * R, 0.0]]), np.array([R, R]), RHO)
    law = ContactLaw(kn=KN, kt=KT, friction=0.5)
    b = Bonds.between(d.positions, np.array([[0, 1]]), KN, KT)
    b.set_strengths(rn, rt, tan_phi)
    b.joint = FlatJoint.intact(1, elements, width)
    sim = Simulation(d, b, law, Damping(damping))
    return sim


def _kr(elements, width=1.0):
    h = width * R
    return KN * h * h * (1 - 1 / elements**2) / 3


@pytest.mark.parametrize("elements", [1, 2, 5])
def test_bending_stiffness_is_the_sum_over_the_elements(elements):
    """k_r = (k_n / N) sum_e s_e^2 with s_e = -h + (2e + 1) h / N."""
    fj = FlatJoint.intact(1, elements, 1.5)
    s = -1.5 * R + (2 * np.arange(elements) + 1) * 1.5 * R / elements
    expect = KN / elements * np.sum(s * s)
    kr = fj.bending_stiffness(np.array([KN]), np.array([R, R]), np.array([0]), np.array([1]))
    assert kr[0] == pytest.approx(expect, rel=1e-12)
    assert kr[0] == pytest.approx(_kr(elements, 1.5), rel=1e-12)


def test_a_moment_turns_the_free_disc_by_m_over_kr():
    """Disc 0 held, disc 1 free under an external moment M: at rest the face carries
    -M (no force, no shear), so the relative rotation is M / k_r (and disc 1 slides by
    theta l_j along t, so that the contact point does not slip)."""
    sim = _pair(elements=4, damping="local")
    d = sim.discs
    d.fix[0] = 1
    moment = 2e-3
    d.m_ext[1] = moment
    for _ in range(40):
        sim.step(500)
        if sim.unbalanced_ratio() < 1e-9:
            break
    phi = d.theta[1] - d.theta[0]
    assert phi == pytest.approx(moment / _kr(4), rel=1e-6)
    assert sim.bonds.joint.rot[0] == pytest.approx(phi, rel=1e-9)
    assert d.u[1, 1] == pytest.approx(phi * R, rel=1e-6)
    np.testing.assert_allclose(sim.bond_forces[0], 0.0, atol=1e-9 * moment / R)


def test_the_normal_branch_is_the_bond_spring():
    """Pulled without rotation every element carries k_n / N: f_n = k_n (d - d_0)."""
    sim = _pair(elements=3, rn=40.0)
    d = sim.discs
    d.fix[:] = 1
    d.vpres[1] = (1e-3, 0, 0)
    sim.dt = 0.05 * sim.dt_crit
    rows = []
    while sim.bonds.state[0] == 0 and sim.time < 1.0:
        stretch = d.u[1, 0] - d.u[0, 0]
        sim.step(1)
        if sim.bonds.state[0] == 0:
            rows.append((stretch, sim.bond_forces[0, 0]))
    stretch, f = np.array(rows).T
    np.testing.assert_allclose(f, KN * stretch, rtol=1e-9, atol=1e-12)
    # uniform opening: all elements reach R_n / N together
    assert np.all(sim.bonds.joint.state[0] == 1) and sim.bonds.state[0] == 1
    assert f.max() == pytest.approx(40.0, rel=2e-3)


def test_bending_breaks_the_outer_element_first_at_its_strength():
    """Turned at constant rate, the element at s = -h (1 - 1/N) opens the most (g_e =
    -s_e phi) and breaks alone when k_n s phi = R_n: phi = R_n / (k_n h (1 - 1/N))."""
    n_el, rn = 4, 10.0
    sim = _pair(elements=n_el, rn=rn)
    d = sim.discs
    d.fix[:] = 1
    d.vpres[1] = (0, 0, 1e-2)
    sim.dt = 0.02 * sim.dt_crit
    while sim.bonds.state[0] == 0 and sim.time < 10.0:
        sim.step(1)
    es = sim.bonds.joint.state[0]
    assert sim.bonds.state[0] == 1
    np.testing.assert_array_equal(es, [1, 0, 0, 0])  # s_0 = -3h/4 opens under phi > 0
    phi = sim.bonds.joint.rot[0]
    expect = rn / (KN * R * (1 - 1 / n_el))
    assert expect <= phi <= expect + 1e-2 * sim.dt * 1.01
    # the break point lies on the face, at the broken element
    assert sim.bonds.x_break[0, 1] == pytest.approx(-0.75 * R, rel=1e-6)


def test_a_broken_face_resists_closing_and_rotation_but_not_opening():
    """All elements broken: E = sum_e k_e min(g_e, 0)^2 / 2, i.e. k_n delta^2 / 2 +
    k_r phi^2 / 2 while every element is closed, and nothing when the face is open."""
    sim = _pair(elements=4)
    b = sim.bonds
    b.state[0] = 1
    b.joint.state[:] = 1
    d = sim.discs
    d.fix[:] = 1
    delta = -1e-6
    phi = 0.2 * abs(delta) / R  # small enough that every element stays closed
    d.u[1, 0] = delta
    b.joint.rot[0] = phi
    assert sim.strain_energy() == pytest.approx(0.5 * KN * delta**2 + 0.5 * _kr(4) * phi**2,
                                                rel=1e-9)
    d.u[1, 0] = -delta
    assert sim.strain_energy() == 0.0
    sim.step(1)
    np.testing.assert_array_equal(sim.bond_forces[0], 0.0)


def test_shear_strength_grows_with_compression():
    """Pressed by N and sheared: the elements (equal shares) break at
    T = R_t + tan(phi_b) N."""
    rt, tan_phi = 30.0, np.tan(np.radians(40.0))
    sim = _pair(elements=4, rn=1e9, rt=rt, tan_phi=tan_phi)
    d = sim.discs
    d.fix[:] = 1
    d.u[1, 0] = -50.0 / KN
    d.vpres[1] = (0, 1e-3, 0)
    sim.dt = 0.05 * sim.dt_crit
    peak, strength = 0.0, None

    def local(x=None):
        x = d.positions if x is None else x
        n = (x[1] - x[0]) / np.linalg.norm(x[1] - x[0])
        f = sim.bond_forces[0]  # on disc 0: f_n n + T t
        return f @ n, f @ np.array([-n[1], n[0]])

    while sim.bonds.state[0] == 0 and sim.time < 5.0:
        sim.step(1)
        if sim.bonds.state[0] == 0:
            fn, peak = local()
            strength = rt + tan_phi * max(-fn, 0.0)
    assert sim.bonds.state[0] == 2 and np.all(sim.bonds.joint.state[0] == 2)
    assert strength - KT * 1e-3 * sim.dt * 1.01 <= abs(peak) <= strength * (1 + 1e-9)
    assert strength == pytest.approx(rt + tan_phi * 50.0, rel=2e-2)
    # broken: Coulomb friction on the closed face (the forces of the last step act at
    # the positions before it)
    sim.step(199)
    x = d.positions
    sim.step(1)
    fn, ft = local(x)
    assert abs(ft) == pytest.approx(0.5 * abs(fn), rel=1e-6)


def _cluster(strength):
    rng = np.random.default_rng(3)
    nx, ny = 8, 8
    pos = np.array([((i + 0.5 * (j % 2)) * 2 * R, j * np.sqrt(3) * R)
                    for j in range(ny) for i in range(nx)])
    radii = np.full(len(pos), R)
    d = Discs.from_packing(pos, radii, RHO)
    law = ContactLaw(kn=1e7, kt=3e6, friction=0.5)
    b = Bonds.from_packing(pos, radii, law.kn, law.kt, 1e-6 * R, bond_range=1.2)
    b.set_strengths(strength, 3 * strength, 0.7)
    b.joint = FlatJoint.intact(b.n, 3, 1.0)
    sim = Simulation(d, b, law, Damping("none"))
    sim.dt = 0.1 * sim.dt_crit
    d.v[:] = rng.normal(0, 0.05, d.v.shape)
    d.omega[:] = rng.normal(0, 5.0, d.n)
    return sim


def _angular_momentum(d):
    x = d.positions
    return float(np.sum(d.mass * (x[:, 0] * d.v[:, 1] - x[:, 1] * d.v[:, 0]))
                 + np.sum(d.inertia * d.omega))


def test_unbreakable_flat_joints_conserve_energy_and_momenta():
    """Undamped and shaken: the energy (kinetic at the half-step velocities, so off by
    O(dt)) stays within 2e-3 at dt = dt_crit / 100, without drift; momenta to
    round-off."""
    sim = _cluster(np.inf)
    sim.dt = 0.01 * sim.dt_crit
    d = sim.discs
    e0 = sim.total_energy()
    p0, l0 = d.momentum(), _angular_momentum(d)
    es = []
    for _ in range(20):
        sim.step(1000)
        es.append(sim.total_energy() / e0 - 1)
    assert np.abs(es).max() < 2e-3
    assert abs(np.mean(es)) < 2e-4
    scale = np.sum(d.mass) * 0.05
    assert np.abs(d.momentum() - p0).max() < 1e-12 * scale
    assert abs(_angular_momentum(d) - l0) < 1e-10 * scale * R


def test_breaking_flat_joints_keep_momentum_and_make_no_energy():
    sim = _cluster(2.0)
    d = sim.discs
    e0, p0 = sim.total_energy(), d.momentum()
    es = []
    for _ in range(100):
        sim.step(20)
        es.append(sim.total_energy())
    broken = sim.bonds.joint.broken()
    assert broken["tension"] + broken["shear"] > 0
    assert np.abs(d.momentum() - p0).max() < 1e-12 * np.sum(d.mass) * 0.05
    assert max(es) < e0 * 1.01


def test_restart_continues_the_same_flat_joints():
    a = _cluster(2.0)
    a.step(300)
    saved = a.save_state()
    assert "bonds.joint.state" in saved and "bonds.joint.rot" in saved
    a.step(300)
    b = _cluster(2.0)
    b.restore_state(saved)
    b.step(300)
    np.testing.assert_allclose(b.discs.u, a.discs.u, rtol=0, atol=1e-12 * R)
    np.testing.assert_array_equal(b.bonds.joint.state, a.bonds.joint.state)


def _block(extra=()):
    return load_model("dem_block", ["subdomains.block.packing={kind: random, r_min: 0.008, "
                                    "r_max: 0.014, seed: 3}",
                                    "subdomains.block.region.polygon=[[0, 0], [0.25, 0], "
                                    "[0.25, 0.25], [0, 0.25]]",
                                    "subdomains.block.bonds.kn=1.0e9",
                                    "subdomains.block.bonds.kt=3.0e8",
                                    "subdomains.block.bonds.tensile_strength=2.0e6",
                                    "subdomains.block.bonds.shear_strength=5.0e6", *extra])


def test_model_file_builds_flat_joints_with_strengths_on_the_face():
    setup = build_dem(_block(["subdomains.block.bonds.law=flat_joint",
                              "subdomains.block.bonds.elements=3",
                              "subdomains.block.bonds.width=1.5",
                              "subdomains.block.bonds.friction_angle=40"]), "block")
    b, r = setup.sim.bonds, setup.sim.discs.radius
    assert b.joint is not None and b.joint.state.shape == (b.n, 3)
    face = 2 * 1.5 * np.minimum(r[b.i], r[b.j]) * setup.sim.discs.thickness
    np.testing.assert_allclose(b.tensile, 2.0e6 * face, rtol=1e-12)
    np.testing.assert_allclose(b.tan_phi, np.tan(np.radians(40)), rtol=1e-12)


@pytest.mark.parametrize("key", ["elements=3", "width=1.5"])
def test_face_keys_need_the_flat_joint_law(key):
    with pytest.raises(ModelError, match="needs law: flat_joint"):
        _block([f"subdomains.block.bonds.{key}"])


def test_network_stiffness_counts_the_bending_of_the_face():
    """The linear network of a flat-jointed bond is the contact bond's plus ``k_r`` on the
    relative rotation: ``K(k_r) - K(0)`` is ``k_r [[1, -1], [-1, 1]]`` on (theta_i,
    theta_j) and nil elsewhere, and a relative rotation of the static network costs the
    moment ``k_r phi`` the dynamic face carries (test above)."""
    from bemdem.dem.calibrate import bending_ratio, network_stiffness

    pos = np.array([[0.0, 0.0], [1.7 * R, 1.1 * R]])
    radii = np.array([R, 1.2 * R])
    pairs = np.array([[0, 1]])
    kr = KN * bending_ratio(radii, pairs, (4, 1.5))
    assert kr[0] == pytest.approx(
        FlatJoint.intact(1, 4, 1.5).bending_stiffness(KN, radii, [0], [1])[0], rel=1e-14)
    K0 = network_stiffness(pos, radii, pairs, KN, KT)[0].toarray()
    K1 = network_stiffness(pos, radii, pairs, KN, KT, kr)[0].toarray()
    d = K1 - K0
    want = np.zeros((6, 6))
    want[2, 2] = want[5, 5] = kr[0]
    want[2, 5] = want[5, 2] = -kr[0]
    np.testing.assert_allclose(d, want, rtol=1e-12, atol=1e-12 * kr[0])


def test_auto_stiffness_of_flat_joints_reaches_e_and_nu_with_their_bending():
    """``kn: auto`` for flat joints counts their bending stiffness: on a random packing the
    springs it finds give the target E and nu on a fresh sample with ``k_r`` in (to 1%);
    they are softer than the contact bond's (kt most), whose springs with the face's
    bending added read E several percent too high (the discs of a random packing turn
    under a uniform strain, and the face resists it).  On a hexagonal lattice no disc turns under a
    uniform strain: the virtual test with the faces finds the springs it finds without
    them."""
    from bemdem.dem.calibrate import (
        _from_lame,
        bending_ratio,
        calibrate,
        network_lame,
        random_calibration,
    )
    from bemdem.dem.packing import Region2D, hexagonal_lattice, random_packing

    E, nu = 5e10, 0.2
    opts = {"r_min": 0.8e-3, "r_max": 1.2e-3, "seed": 1}
    plain = calibrate("random", E, nu, 1.0, "strain", **opts)
    fj = calibrate("random", E, nu, 1.0, "strain", joint=(4, 1.0), **opts)
    assert fj.achieved[0] == pytest.approx(E, rel=0.01)
    assert fj.achieved[1] == pytest.approx(nu, abs=0.01 * nu)
    assert fj.kn < plain.kn and fj.kt < 0.95 * plain.kt   # measured: -1.0%, -7.8%
    side = 40 * 2e-3
    pk = random_packing(Region2D.rectangle(0.0, 0.0, side, side), 0.8e-3, 1.2e-3, seed=5)
    b = Bonds.from_packing(pk.positions, pk.radii, 1.0, 1.0, 0.05 * 0.8e-3)
    pairs = np.column_stack([b.i, b.j])
    kr = plain.kn * bending_ratio(pk.radii, pairs, (4, 1.0))
    args = (pk.positions, pk.radii, pairs, 1.0, plain.kn, plain.kt)
    stiff = _from_lame(*network_lame(*args, kr=kr), "strain")[0]
    bare = _from_lame(*network_lame(*args), "strain")[0]
    assert stiff > 1.02 * bare
    lat = hexagonal_lattice(Region2D.rectangle(0.0, 0.0, 0.08, 0.08), 1e-3)
    lb = Bonds.from_packing(lat.positions, lat.radii, 1.0, 1.0, 5e-5)
    lp = np.column_stack([lb.i, lb.j])
    with_face = random_calibration(lat.positions, lat.radii, lp, E, nu, joint=(4, 1.0))
    without = random_calibration(lat.positions, lat.radii, lp, E, nu)
    assert with_face.kn == pytest.approx(without.kn, rel=1e-6)
    assert calibrate("hexagonal", E, nu, radius=1e-3, joint=(4, 1.0)).method == "virtual test"
