"""The bond laws (``contact``, ``mohr_coulomb``), strengths on each bond's own section,
their scatter and the interaction range, tested against their closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from bemdem.dem.bonds import Bonds, ContactLaw, bond_areas, strength_factors
from bemdem.dem.simulation import Damping, Simulation
from bemdem.dem.state import Discs
from bemdem.errors import ModelError
from bemdem.model.build_dem import build_dem
from bemdem.model.load import load_model

R = 0.01
RHO = 2700.0


def _pair(law, tan_phi=0.0, rt=None, rn=None):
    d = Discs.from_packing(np.array([[0.0, 0.0], [2 * R, 0.0]]), np.array([R, R]), RHO)
    b = Bonds.between(d.positions, np.array([[0, 1]]), law.kn, law.kt)
    b.set_strengths(law.tensile_strength if rn is None else rn,
                    law.shear_strength if rt is None else rt, tan_phi)
    sim = Simulation(d, b, law, Damping("none"))
    sim.dt = 0.05 * sim.dt_crit
    d.fix[:] = 1
    return sim


def test_elastic_branch_is_the_spring_law_up_to_the_tensile_strength():
    """f_n = k_n (d - d_0) while intact; broken in tension at R_n, then no force apart."""
    law = ContactLaw(kn=1e6, kt=5e5, tensile_strength=40.0, shear_strength=1e9)
    sim = _pair(law)
    speed = 1e-3
    sim.discs.vpres[1] = (speed, 0, 0)
    rows = []
    while sim.bonds.state[0] == 0 and sim.time < 1.0:
        stretch = sim.discs.u[1, 0] - sim.discs.u[0, 0]  # the step's forces act on it
        sim.step(1)
        if sim.bonds.state[0] == 0:
            rows.append((stretch, sim.bond_forces[0, 0]))
    stretch, f = np.array(rows).T
    # the force on disc 0 pulls it toward disc 1: +k_n * stretch along +x
    np.testing.assert_allclose(f, law.kn * stretch, rtol=1e-9, atol=1e-12)
    assert sim.bonds.state[0] == 1
    assert law.tensile_strength - law.kn * speed * sim.dt * 1.01 <= f.max() <= 40.0
    sim.step(10)
    assert np.all(sim.bond_forces[0] == 0)  # apart: no force


@pytest.mark.parametrize("law_name", ["contact", "mohr_coulomb"])
def test_shear_strength_under_compression_follows_the_law(law_name):
    """Pressed by N and sheared: the contact bond breaks at R_t whatever N, the
    Mohr-Coulomb bond at R_t + tan(phi_b) N (N the bond's compression at that step: the
    shear opens the pair slightly)."""
    kn, kt, rt, tan_phi = 1e6, 5e5, 30.0, np.tan(np.radians(30.0))
    law = ContactLaw(kn=kn, kt=kt, tensile_strength=1e9, shear_strength=rt)
    sim = _pair(law, tan_phi if law_name == "mohr_coulomb" else 0.0)
    sim.discs.u[1, 0] = -50.0 / kn  # compressed: f_n = -50 N
    speed = 1e-3
    sim.discs.vpres[1] = (0, speed, 0)
    peak, strength = 0.0, None
    while sim.bonds.state[0] == 0 and sim.time < 5.0:
        sim.step(1)
        if sim.bonds.state[0] == 0:
            x = sim.discs.positions
            n = (x[1] - x[0]) / np.linalg.norm(x[1] - x[0])
            fn = sim.bond_forces[0] @ n  # on disc 0 toward disc 1: tension positive
            peak = abs(sim.bonds.ft[0])
            strength = rt + (tan_phi * max(-fn, 0.0) if law_name == "mohr_coulomb" else 0.0)
    assert sim.bonds.state[0] == 2
    assert strength - kt * speed * sim.dt * 1.01 <= peak <= strength * (1 + 1e-9)
    if law_name == "mohr_coulomb":
        assert strength == pytest.approx(rt + tan_phi * 50.0, rel=1e-2)


def test_mohr_coulomb_bond_has_no_friction_gain_in_tension():
    """A bond pulled (f_n > 0) keeps the bare cohesion as its shear strength."""
    kn, kt, rt = 1e6, 5e5, 30.0
    law = ContactLaw(kn=kn, kt=kt, tensile_strength=1e9, shear_strength=rt)
    sim = _pair(law, tan_phi=1.0)
    sim.discs.u[1, 0] = 20.0 / kn  # pulled: f_n = +20 N
    sim.discs.vpres[1] = (0, 1e-3, 0)
    peak = 0.0
    while sim.bonds.state[0] == 0 and sim.time < 1.0:
        sim.step(1)
        if sim.bonds.state[0] == 0:
            peak = max(peak, abs(sim.bonds.ft[0]))
    assert peak <= rt and sim.bonds.state[0] == 2


def _block(law_name="mohr_coulomb", strengths=(2e3, 6e3), angle=30.0):
    rng = np.random.default_rng(7)
    nx, ny = 10, 10
    pos = np.array([((i + 0.5 * (j % 2)) * 2 * R, j * np.sqrt(3) * R)
                    for j in range(ny) for i in range(nx)])
    radii = np.full(len(pos), R)
    d = Discs.from_packing(pos, radii, RHO)
    law = ContactLaw(kn=1e7, kt=3e6, friction=0.5)
    b = Bonds.from_packing(pos, radii, law.kn, law.kt, 1e-6 * R)
    area = bond_areas(radii, b.i, b.j, 1.0)
    b.set_strengths(strengths[0] * area, strengths[1] * area,
                    np.tan(np.radians(angle)) if law_name == "mohr_coulomb" else 0.0)
    sim = Simulation(d, b, law, Damping("none"))
    sim.dt = 0.1 * sim.dt_crit
    d.v[:] = rng.normal(0, 0.05, d.v.shape)
    d.omega[:] = rng.normal(0, 5.0, d.n)
    return sim


@pytest.mark.parametrize("law_name", ["contact", "mohr_coulomb"])
def test_breaking_keeps_momentum_and_does_not_make_energy(law_name):
    """Undamped, shaken hard enough to break bonds: momentum is kept to round-off and the
    energy never grows (a break releases the bond's spring energy, contacts dissipate)."""
    sim = _block(law_name)
    d = sim.discs
    p0 = d.momentum()
    e0 = d.kinetic_energy() + sim.strain_energy()
    es = []
    for _ in range(200):
        sim.step(20)
        es.append(d.kinetic_energy() + sim.strain_energy())
    assert sim.bonds.counts()["intact"] < sim.bonds.n  # bonds broke
    scale = np.sum(d.mass) * 0.05
    assert np.abs(d.momentum() - p0).max() < 1e-12 * scale
    assert max(es) < e0 * 1.01


def test_unbreakable_mohr_coulomb_block_conserves_energy():
    sim = _block("mohr_coulomb", strengths=(np.inf, np.inf))
    d = sim.discs
    e0 = d.kinetic_energy() + sim.strain_energy()
    sim.step(4000)
    e1 = d.kinetic_energy() + sim.strain_energy()
    assert sim.bonds.counts()["intact"] == sim.bonds.n
    assert abs(e1 - e0) / e0 < 2e-3


def test_strength_factors_have_the_asked_scatter_and_are_seeded():
    f = strength_factors(200_000, 0.3, seed=4)
    assert f.mean() == pytest.approx(1.0, abs=5e-3)
    assert f.std() / f.mean() == pytest.approx(0.3, rel=0.02)
    assert np.all(f > 0)
    np.testing.assert_array_equal(f[:100], strength_factors(200_000, 0.3, seed=4)[:100])
    assert not np.array_equal(f[:100], strength_factors(200_000, 0.3, seed=5)[:100])
    np.testing.assert_array_equal(strength_factors(5, 0.0), np.ones(5))
    with pytest.raises(ModelError, match="cv"):
        strength_factors(5, 1.5)


def test_interaction_range_bonds_second_neighbours():
    """A hexagonal lattice bonds its 6 touching neighbours; with a range above sqrt(3)
    the 6 at distance 2 sqrt(3) r as well (Scholtès & Donzé 2013)."""
    nx, ny = 12, 12
    pos = np.array([((i + 0.5 * (j % 2)) * 2 * R, j * np.sqrt(3) * R)
                    for j in range(ny) for i in range(nx)])
    radii = np.full(len(pos), R)
    near = Bonds.from_packing(pos, radii, 1.0, 1.0, 1e-6 * R)
    wide = Bonds.from_packing(pos, radii, 1.0, 1.0, 1e-6 * R, bond_range=1.8)
    centre = int(np.argmin(np.linalg.norm(pos - pos.mean(axis=0), axis=1)))

    def degree(b):
        return int(np.count_nonzero(b.i == centre) + np.count_nonzero(b.j == centre))

    assert degree(near) == 6 and degree(wide) == 12
    d = np.linalg.norm(pos[wide.j] - pos[wide.i], axis=1)
    assert np.all(d <= 1.8 * 2 * R * (1 + 1e-12))
    with pytest.raises(ModelError, match="range"):
        Bonds.from_packing(pos, radii, 1.0, 1.0, 0.0, bond_range=0.9)


def _random_block(extra=()):
    return load_model("dem_block", ["subdomains.block.packing={kind: random, r_min: 0.008, "
                                    "r_max: 0.014, seed: 3}",
                                    "subdomains.block.region.polygon=[[0, 0], [0.25, 0], "
                                    "[0.25, 0.25], [0, 0.25]]",
                                    "subdomains.block.bonds.kn=1.0e9",
                                    "subdomains.block.bonds.kt=3.0e8",
                                    "subdomains.block.bonds.tensile_strength=2.0e6",
                                    "subdomains.block.bonds.shear_strength=5.0e6", *extra])


def test_strengths_are_stresses_on_each_bonds_own_section():
    setup = build_dem(_random_block(), "block")
    b, r = setup.sim.bonds, setup.sim.discs.radius
    area = 2 * np.minimum(r[b.i], r[b.j]) * setup.sim.discs.thickness
    np.testing.assert_allclose(b.tensile, 2.0e6 * area, rtol=1e-12)
    np.testing.assert_allclose(b.cohesion, 5.0e6 * area, rtol=1e-12)
    np.testing.assert_array_equal(b.tan_phi, 0.0)


def test_model_file_sets_the_mohr_coulomb_law_range_and_scatter():
    m = _random_block(["subdomains.block.bonds.law=mohr_coulomb",
                       "subdomains.block.bonds.friction_angle=35",
                       "subdomains.block.bonds.range=1.3",
                       "subdomains.block.bonds.strength_scatter=0.2",
                       "subdomains.block.bonds.strength_seed=9"])
    setup = build_dem(m, "block")
    b, r = setup.sim.bonds, setup.sim.discs.radius
    np.testing.assert_allclose(b.tan_phi, np.tan(np.radians(35.0)))
    base = build_dem(_random_block(), "block").sim.bonds
    assert b.n > 1.15 * base.n  # the range bonds more pairs
    area = 2 * np.minimum(r[b.i], r[b.j]) * setup.sim.discs.thickness
    f = b.tensile / (2.0e6 * area)
    assert f.std() / f.mean() == pytest.approx(0.2, rel=0.15)
    np.testing.assert_allclose(b.cohesion / (5.0e6 * area), f)  # one factor per bond
    again = build_dem(m, "block").sim.bonds
    np.testing.assert_array_equal(again.tensile, b.tensile)


def test_friction_angle_needs_the_mohr_coulomb_law():
    with pytest.raises(ModelError, match="friction_angle.*mohr_coulomb"):
        _random_block(["subdomains.block.bonds.friction_angle=30"])
