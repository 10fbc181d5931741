"""The DEM against physics written down by hand."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bemdem.dem import _kernels as K
from bemdem.dem.bonds import Bonds, ContactLaw
from bemdem.dem.driver import run_to_equilibrium
from bemdem.dem.simulation import Damping, Simulation, Wall
from bemdem.dem.state import Discs
from bemdem.errors import ModelError, SolverError

R = 0.01
RHO = 2700.0


def _sim(pos, pairs, law, damping="none", coef=0.0, dt=None, radii=None, **kw):
    pos = np.asarray(pos, float)
    radii = np.full(len(pos), R) if radii is None else np.asarray(radii, float)
    d = Discs.from_packing(pos, radii, RHO, 1.0)
    b = Bonds.between(d.positions, np.asarray(pairs, np.int64).reshape(-1, 2), law.kn, law.kt)
    return Simulation(d, b, law, Damping(damping, coef), dt=dt, **kw)


def test_two_bonded_discs_oscillate_at_the_analytic_frequency():
    """Disc 0 held, disc 1 on the bond spring: omega = sqrt(kn / m); central differences
    shift it to (2 / dt) asin(omega dt / 2), which the run must match."""
    law = ContactLaw(kn=1e7, kt=5e6)
    sim = _sim([[0, 0], [2 * R, 0]], [[0, 1]], law)
    sim.discs.fix[0] = 1
    m = sim.discs.mass[1]
    omega = np.sqrt(law.kn / m)
    for frac, tol in ((0.02, 1e-3), (0.5, 2e-3)):
        sim.discs.u[:] = 0.0
        sim.discs.v[:] = 0.0
        sim.discs.u[1, 0] = 1e-5
        sim.dt = frac * sim.dt_crit
        xs = []
        for _ in range(int(6 * 2 * np.pi / omega / sim.dt)):
            sim.step(1)
            xs.append(sim.discs.u[1, 0])
        xs = np.array(xs)
        up = np.flatnonzero((xs[1:] > 0) & (xs[:-1] <= 0))
        frac_cross = -xs[up] / (xs[up + 1] - xs[up])
        t_cross = (up + frac_cross) * sim.dt
        period = np.diff(t_cross).mean()
        omega_cd = 2 / sim.dt * np.arcsin(omega * sim.dt / 2)
        assert 2 * np.pi / period == pytest.approx(omega_cd, rel=tol)
        if frac <= 0.02:
            assert 2 * np.pi / period == pytest.approx(omega, rel=1e-3)


def test_critical_step_is_refused_with_the_figures():
    law = ContactLaw(kn=1e7, kt=5e6)
    sim = _sim([[0, 0], [2 * R, 0]], [[0, 1]], law)
    with pytest.raises(ModelError, match="critical step"):
        _sim([[0, 0], [2 * R, 0]], [[0, 1]], law, dt=1.01 * sim.dt_crit)
    exact = 2 * np.sqrt(sim.discs.mass[0] / 2 / law.kn)  # two free equal masses, one spring
    assert sim.dt_crit <= exact * (1 + 1e-12)
    assert sim.dt_crit > 0.3 * exact


def _hex_block(nx, ny, gap=0.0):
    d = 2 * R + gap
    pts = [((i + 0.5 * (j % 2)) * d, j * d * np.sqrt(3) / 2) for j in range(ny) for i in range(nx)]
    pos = np.array(pts)
    dist = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    i, j = np.nonzero(np.triu(dist < d * 1.01, 1))
    return pos, np.column_stack([i, j])


def test_energy_is_conserved_without_damping():
    rng = np.random.default_rng(3)
    pos, pairs = _hex_block(8, 8)
    law = ContactLaw(kn=1e7, kt=3e6)
    sim = _sim(pos, pairs, law)
    sim.dt = 0.05 * sim.dt_crit
    sim.discs.v[:] = rng.normal(0, 0.01, sim.discs.v.shape)
    sim.discs.omega[:] = rng.normal(0, 1.0, sim.discs.n)
    d = sim.discs

    def total():
        """KE at step n from the mean of the half-step velocities, SE at x_n."""
        se = sim.strain_energy()
        v_old, w_old = d.v.copy(), d.omega.copy()
        sim.step(1)
        vm, wm = 0.5 * (v_old + d.v), 0.5 * (w_old + d.omega)
        ke = 0.5 * np.sum(d.mass * np.sum(vm**2, axis=1)) + 0.5 * np.sum(d.inertia * wm**2)
        return ke + se

    e = [total() for _ in range(10_000)]
    e = np.array(e)
    assert np.ptp(e) / e.mean() < 1e-3
    assert abs(e[-1000:].mean() - e[:1000].mean()) / e.mean() < 1e-4


@settings(max_examples=30, deadline=None)
@given(st.integers(2, 12), st.integers(0, 10_000))
def test_contact_forces_conserve_momentum(n, seed):
    """Newton's third law: the contact forces of any configuration sum to zero."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 6 * R, (n, 2))
    radii = rng.uniform(0.8 * R, 1.2 * R, n)
    if np.min(np.linalg.norm(pos[:, None] - pos[None], axis=2) + np.eye(n)) < 0.5 * R:
        return
    d = Discs.from_packing(pos, radii, RHO)
    dist = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    i, j = np.nonzero(np.triu(dist < 2.3 * R, 1))
    pairs = np.column_stack([i, j])
    keep = rng.random(len(pairs)) < 0.5
    law = ContactLaw(kn=1e6, kt=4e5, friction=0.4)
    b = Bonds.between(pos, pairs[keep], law.kn, law.kt)
    d.v[:] = rng.normal(0, 0.1, (n, 2))
    d.omega[:] = rng.normal(0, 10, n)
    d.u[:] = rng.normal(0, 0.05 * R, (n, 2))
    sim = Simulation(d, b, law, Damping("none"), skin=R, dt=1e-6)
    p0 = d.momentum()
    sim.step(1)
    p1 = d.momentum()
    fscale = law.kn * R * n
    assert np.abs(p1 - p0).max() <= 1e-12 * fscale * sim.dt + 1e-18


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 200), st.integers(0, 10_000), st.floats(0.01, 2.0))
def test_neighbour_search_equals_brute_force(n, seed, skin_frac):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 30 * R, (n, 2))
    r = rng.uniform(0.5 * R, 1.5 * R, n)
    skin = skin_frac * R
    empty = np.zeros(n + 1, dtype=np.int64)
    none = np.zeros(0, dtype=np.int64)
    ci, cj, _, _ = K.neighbour_pairs(pos, r, skin, empty, none, empty, none, np.zeros(0))
    got = {(int(a), int(b)) for a, b in zip(ci, cj, strict=True)}
    dist = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    lim = r[:, None] + r[None, :] + skin
    i, j = np.nonzero(np.triu(dist < lim, 1))
    assert got == {(int(a), int(b)) for a, b in zip(i, j, strict=True)}
    assert len(got) == len(ci)


def test_bonded_chain_carries_a_wave_at_the_lattice_speed():
    """Long-wave speed of a chain of masses m at spacing L on springs kn: L sqrt(kn / m)."""
    n = 400
    pos = np.column_stack([np.arange(n) * 2 * R, np.zeros(n)])
    pairs = np.column_stack([np.arange(n - 1), np.arange(1, n)])
    law = ContactLaw(kn=1e7, kt=1e7)
    sim = _sim(pos, pairs, law)
    sim.dt = 0.2 * sim.dt_crit
    sim.discs.fix[0] = (1, 1, 1)
    sim.discs.vpres[0, 0] = 1e-3  # the end pushed at constant speed: a step front
    c = 2 * R * np.sqrt(law.kn / sim.discs.mass[0])
    probe = 300
    t_arrive = None
    while sim.time < 1.5 * probe * 2 * R / c:
        sim.step(10)
        if t_arrive is None and sim.discs.v[probe, 0] > 0.5e-3:
            t_arrive = sim.time
    assert t_arrive is not None
    assert probe * 2 * R / t_arrive == pytest.approx(c, rel=0.02)


@pytest.mark.parametrize("mode", ["tension", "shear"])
def test_bond_breaks_at_its_strength_with_the_mode(mode):
    rn, rt = 50.0, 30.0
    law = ContactLaw(kn=1e6, kt=5e5, tensile_strength=rn, shear_strength=rt)
    sim = _sim([[0, 0], [2 * R, 0]], [[0, 1]], law)
    sim.dt = 0.05 * sim.dt_crit
    d = sim.discs
    d.fix[:] = 1
    speed = 1e-4
    d.vpres[1] = (speed, 0, 0) if mode == "tension" else (0, speed, 0)
    peak = 0.0
    while sim.bonds.state[0] == 0 and sim.time < 1.0:
        sim.step(1)
        f = np.linalg.norm(sim._bf[0])
        if sim.bonds.state[0] == 0:
            peak = max(peak, f)
    strength = rn if mode == "tension" else rt
    k = law.kn if mode == "tension" else law.kt
    assert sim.bonds.state[0] == (1 if mode == "tension" else 2)
    assert strength - k * speed * sim.dt * 1.01 <= peak <= strength
    assert np.isfinite(sim.bonds.t_break[0])
    assert sim.bonds.x_break[0] == pytest.approx([R, 0.0 if mode == "tension" else 0.0],
                                                  abs=0.2 * R)
    assert sim.bonds.counts()["broken_" + mode] == 1


@pytest.mark.parametrize("ratio,slides", [(0.8, False), (1.2, True)])
def test_friction_holds_below_and_slides_above_mu_fn(ratio, slides):
    """A disc pressed on a wall by Fn and pushed sideways by ratio * mu * Fn."""
    mu, fn = 0.5, 10.0
    law = ContactLaw(kn=1e6, kt=5e5, friction=mu)
    d = Discs.from_packing(np.array([[0.0, R * (1 - 1e-4)]]), np.array([R]), RHO)
    b = Bonds.between(d.positions, np.zeros((0, 2), np.int64), law.kn, law.kt)
    d.fix[0, 2] = 1  # no rolling: the tangential force acts at the contact only
    d.f_ext[0] = (ratio * mu * fn, -fn)
    sim = Simulation(d, b, law, Damping("viscous", 0.0), walls=[Wall((0, 0), (0, 1))])
    sim.dt = 0.1 * sim.dt_crit
    # settle normally first with damping, then apply the tangential load
    for _ in range(200):
        sim.step(50)
        d.v *= 0.5
    u0 = d.u[0, 0]
    sim.step(20_000)
    travel = d.u[0, 0] - u0
    elastic = ratio * mu * fn / law.kt
    if slides:
        assert travel > 100 * elastic
    else:
        assert abs(travel) < 3 * elastic


def test_equilibrium_test_stops_a_damped_block_at_the_chosen_residual():
    pos, pairs = _hex_block(10, 6)
    law = ContactLaw(kn=1e7, kt=3e6)
    sim = _sim(pos, pairs, law, damping="local", coef=0.7)
    d = sim.discs
    bottom = d.x0[:, 1] < 1e-9
    top = d.x0[:, 1] > d.x0[:, 1].max() - 1e-9
    d.fix[bottom, 1] = 1
    d.fix[np.flatnonzero(bottom)[0], 0] = 1
    d.f_ext[top, 1] = -20.0
    for tol in (1e-3, 1e-5):
        hist = run_to_equilibrium(sim, ratio=tol, interval=50, max_steps=200_000)
        assert hist.rows[-1]["unbalanced_ratio"] < tol
        assert len(hist.rows) == 1 or hist.rows[-2]["unbalanced_ratio"] >= tol
    with pytest.raises(SolverError, match="no equilibrium"):
        d.f_ext[top, 1] = -40.0
        run_to_equilibrium(sim, ratio=1e-12, interval=50, max_steps=500)


def test_nan_stops_the_run_naming_step_and_particle():
    law = ContactLaw(kn=1e7, kt=5e6)
    sim = _sim([[0, 0], [2 * R, 0]], [[0, 1]], law)
    sim.discs.f_ext[1, 0] = np.nan
    with pytest.raises(SolverError, match="particle 1"):
        sim.step(10)
    assert sim.steps >= 1


def test_neighbour_grid_stays_small_when_a_disc_flies_away():
    """One disc 1e6 radii away must not make a grid of 1e12 cells."""
    pos = np.array([[0.0, 0.0], [2 * R, 0.0], [1e6 * R, 3e5 * R]])
    r = np.full(3, R)
    empty = np.zeros(4, dtype=np.int64)
    none = np.zeros(0, dtype=np.int64)
    ci, cj, _, _ = K.neighbour_pairs(pos, r, 0.1 * R, empty, none, empty, none, np.zeros(0))
    assert list(zip(ci, cj, strict=True)) == [(0, 1)]


def _disc_on_floor(law, **kw):
    d = Discs.from_packing(np.array([[0.0, R * (1 - 1e-3)]]), np.array([R]), RHO)
    b = Bonds.between(d.positions, np.zeros((0, 2), np.int64), law.kn, law.kt)
    return Simulation(d, b, law, Damping("none"), walls=[Wall((0, 0), (0, 1))], **kw)


def test_disc_rolling_on_a_wall_without_slip_feels_no_friction():
    law = ContactLaw(kn=1e6, kt=5e5, friction=0.5)
    sim = _disc_on_floor(law)
    d = sim.discs
    d.fix[0, 1] = 1
    d.v[0, 0], d.omega[0] = 1.0, -1.0 / R  # contact point at rest
    ke0 = d.kinetic_energy()
    sim.step(2000)
    assert d.kinetic_energy() == pytest.approx(ke0, rel=1e-9)
    assert abs(sim._wall_ft[0, 0]) < 1e-9


def test_spinning_disc_on_a_wall_is_braked():
    """Held in place, a spinning disc winds up the wall's tangential spring: the torque
    opposes the spin, and without slip the exchange is elastic."""
    law = ContactLaw(kn=1e6, kt=5e5, friction=0.5)
    sim = _disc_on_floor(law)
    d = sim.discs
    d.fix[0, :2] = 1  # held in place, free to spin
    sim.dt = 0.05 * sim.dt_crit  # resolve the torsional mode: half-step velocities
    d.omega[0] = 1.0
    om = []
    for _ in range(3000):
        sim.step(1)
        om.append(d.omega[0])
    om = np.abs(om)
    assert om.max() <= 1.01  # no energy from the wall (half-step velocities: O(dt^2))
    assert om.min() < 0.1  # its torque opposes the spin


@pytest.mark.parametrize("xi", [0.3, 1.0])
def test_viscous_damping_is_stable_at_the_default_step_and_dissipates(xi):
    rng = np.random.default_rng(5)
    pos, pairs = _hex_block(10, 10)
    law = ContactLaw(kn=1e7, kt=3e7)
    sim = _sim(pos, pairs, law, damping="viscous", coef=xi, dt=None)
    sim.dt = 0.99 * sim.dt_crit
    sim.discs.v[:] = rng.normal(0, 0.01, sim.discs.v.shape)
    e0 = sim.discs.kinetic_energy()
    sim.step(3000)
    e1 = sim.discs.kinetic_energy() + sim.strain_energy()
    assert np.isfinite(e1) and e1 < e0


def test_dashpot_cannot_pull_unbonded_discs_together_or_exceed_friction():
    law = ContactLaw(kn=1e6, kt=5e5, friction=0.2)
    d = Discs.from_packing(np.array([[0.0, 0.0], [2 * R - 1e-4, 0.0]]), np.full(2, R), RHO)
    b = Bonds.between(d.positions, np.zeros((0, 2), np.int64), law.kn, law.kt)
    sim = Simulation(d, b, law, Damping("viscous", 1.0), dt=1e-7)
    d.v[1] = (1.0, 1.0)  # separating fast, sliding fast
    sim.step(1)
    f = sim._cf[0]
    n = np.array([1.0, 0.0])
    fn = -f @ n  # force on the first disc along -n: compression pushes it away
    assert f @ n <= 1e-12  # never pulled towards the second disc
    assert abs(f[1]) <= 0.2 * abs(f @ n) + 1e-12 or fn == 0


def test_bond_across_a_gap_conserves_angular_momentum():
    """Levers in the ratio of the radii: sum of x cross F plus moments vanishes per contact."""
    law = ContactLaw(kn=1e6, kt=5e5)
    pos = np.array([[0.0, 0.0], [2.4 * R, 0.0]])  # gap of 0.4 R
    sim = _sim(pos, [[0, 1]], law, radii=[R, 0.8 * R])
    sim.dt = 0.05 * sim.dt_crit
    d = sim.discs
    d.v[1] = (0.0, 0.05)
    d.omega[:] = (3.0, -7.0)

    def ang():
        x = d.positions
        return float(np.sum(d.inertia * d.omega)
                     + np.sum(d.mass * (x[:, 0] * d.v[:, 1] - x[:, 1] * d.v[:, 0])))

    l0 = ang()
    sim.step(5000)
    assert ang() == pytest.approx(l0, rel=1e-6)
