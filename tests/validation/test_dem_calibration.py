"""Micro-macro calibration: closed-form lattice formulas and the DEM reaching them."""

import numpy as np
import pytest

from bemdem.dem.bonds import Bonds, ContactLaw
from bemdem.dem.calibrate import (
    lattice_calibration,
    lattice_moduli,
    network_lame,
    nu_range,
    target_lame,
)
from bemdem.dem.driver import run_to_equilibrium
from bemdem.dem.measure import mean_stress
from bemdem.dem.simulation import Damping, Simulation
from bemdem.dem.state import Discs
from bemdem.errors import ModelError

R = 0.01
H = np.sqrt(3) * R  # row spacing of the hexagonal lattice


def hex_block(nx, ny):
    pts = np.array([((i + 0.5 * (j % 2)) * 2 * R, j * H) for j in range(ny) for i in range(nx)])
    dist = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    i, j = np.nonzero(np.triu(dist < 2 * R * 1.01, 1))
    return pts, np.column_stack([i, j])


@pytest.mark.parametrize("plane", ["strain", "stress"])
@pytest.mark.parametrize("nu", [-0.5, 0.0, 0.1, 0.24])
def test_lattice_formulas_round_trip(plane, nu):
    c = lattice_calibration("hexagonal", 3e10, nu, 0.5, plane)
    E, nu2 = lattice_moduli("hexagonal", c.kn, c.kt, 0.5, plane)
    assert E == pytest.approx(3e10, rel=1e-12)
    assert nu2 == pytest.approx(nu, abs=1e-12)
    assert c.kn > 0 and c.kt > 0


def test_lattice_limits_are_stated_and_enforced():
    assert nu_range("hexagonal", "strain")[1] == 0.25
    assert nu_range("hexagonal", "stress")[1] == pytest.approx(1 / 3)
    with pytest.raises(ModelError, match="nu < 0.25"):
        lattice_calibration("hexagonal", 1e10, 0.3, 1.0, "strain")
    lattice_calibration("hexagonal", 1e10, 0.3, 1.0, "stress")
    with pytest.raises(ModelError, match="nu = 0 only"):
        lattice_calibration("square", 1e10, 0.2)
    c = lattice_calibration("square", 1e10, 0.0, 2.0)
    assert c.kn == c.kt == pytest.approx(1e10 * 2.0)


def test_hexagonal_virtual_test_agrees_with_the_formula():
    """The virtual test (used for random packings) against the lattice's closed form; its
    window counts bonds by their midpoints, a bias of order bond length / window size."""
    pts, pairs = hex_block(40, 46)
    for kt in (0.2, 1.0, 3.0):
        lam, mu = network_lame(pts, np.full(len(pts), R), pairs, 1.0, 1.0, kt)
        assert lam / mu == pytest.approx((1 - kt) / (1 + kt), abs=1e-2)
        assert mu == pytest.approx(np.sqrt(3) * (1 + kt) / 4, rel=0.02)


@pytest.mark.parametrize("nu,plane", [(0.2, "strain"), (0.3, "stress"), (0.0, "strain")])
def test_dem_block_reaches_the_calibrated_E_and_nu(nu, plane):
    """Uniaxial stress along the rows, free flat faces on top and bottom (exact for the
    lattice), measured in the bulk: strains by a least-squares fit of the displacements,
    stress by Love-Weber over a window aligned with the lattice period."""
    E = 1e9
    c = lattice_calibration("hexagonal", E, nu, 1.0, plane)
    nx, ny = 30, 9
    pos, pairs = hex_block(nx, ny)
    d = Discs.from_packing(pos, np.full(len(pos), R), 2700.0, 1.0)
    law = ContactLaw(c.kn, c.kt)
    sim = Simulation(d, Bonds.between(pos, pairs, law.kn, law.kt), law, Damping("local", 0.7))
    row = np.round(pos[:, 1] / H).astype(int)
    col_min = np.array([pos[row == r, 0].min() for r in range(ny)])
    col_max = np.array([pos[row == r, 0].max() for r in range(ny)])
    left = np.isclose(pos[:, 0], col_min[row])
    right = np.isclose(pos[:, 0], col_max[row])
    d.fix[left, 0] = 1
    d.fix[np.flatnonzero(left)[0], 1] = 1
    d.f_ext[right, 0] = 1e6 * ny * H / right.sum()
    run_to_equilibrium(sim, ratio=1e-9, interval=200, max_steps=400_000)
    x0 = 10 * 2 * R + 0.25 * R
    y0 = 2 * H - 0.25 * H
    w, h = 10 * 2 * R, 4 * H

    def window(p):
        return (p[:, 0] >= x0) & (p[:, 0] < x0 + w) & (p[:, 1] >= y0) & (p[:, 1] < y0 + h)

    sig = mean_stress(sim, window, w * h)
    sel = window(pos)
    A = np.column_stack([pos[sel], np.ones(sel.sum())])
    exx = np.linalg.lstsq(A, d.u[sel, 0], rcond=None)[0][0]
    eyy = np.linalg.lstsq(A, d.u[sel, 1], rcond=None)[0][1]
    lam, mu = target_lame(E, nu, plane)
    E2 = 4 * mu * (lam + mu) / (lam + 2 * mu)  # in-plane uniaxial-stress modulus
    nu2 = lam / (lam + 2 * mu)
    assert abs(sig[1, 1]) < 1e-3 * sig[0, 0]
    assert sig[0, 0] / exx == pytest.approx(E2, rel=0.01)
    assert -eyy / exx == pytest.approx(nu2, abs=0.01 * max(nu2, 0.1))
