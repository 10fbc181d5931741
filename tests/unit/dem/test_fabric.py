"""Homogeneity and isotropy of packings (bemdem.dem.fabric): the measure flags a synthetic
density gradient and a synthetic fabric, and the random packing passes."""

import numpy as np
import pytest

from bemdem.dem.fabric import homogeneity, window_fabric
from bemdem.dem.packing import Region2D, contact_pairs, hexagonal_lattice, random_packing
from bemdem.errors import ModelError

R_MIN, R_MAX = 0.008, 0.012


def pack(diameters, seed=1, sides="random"):
    side = diameters * (R_MIN + R_MAX)
    p = random_packing(Region2D.rectangle(0, 0, side, side), R_MIN, R_MAX, seed=seed,
                       sides=sides)
    return p.positions, p.radii, contact_pairs(p.positions, p.radii, 0.05 * R_MIN)


def test_a_hexagonal_lattice_is_uniform_and_its_fabric_isotropic():
    """Six neighbours at 60 degrees: F = I / 2, phi = pi / (2 sqrt 3) per cell, up to the
    bonds cut by the window's edges (of order bond length / window size, 0.3% here)."""
    p = hexagonal_lattice(Region2D.rectangle(0, 0, 1, 1), 0.01)
    pairs = contact_pairs(p.positions, p.radii, 1e-9)
    w = window_fabric(p.positions, p.radii, pairs, k=3)
    assert np.allclose(w.total_fabric, [0.5, 0.5, 0.0], atol=5e-3)
    assert np.allclose(w.packing_fraction, np.pi / (2 * np.sqrt(3)), rtol=0.03)
    assert np.allclose(w.coordination, 6.0)


def test_the_random_packing_is_isotropic_and_homogeneous_outside_its_seeds_core():
    """The front is strongly curved near its seed: the coordination is higher there (the
    radial trend, measured -0.14 from the centre to the sides); away from the seed the
    packing is homogeneous."""
    x, r, pairs = pack(80)
    h = homogeneity(x, r, pairs)
    assert h["isotropic"], h
    assert h["fabric"]["anisotropy_net"] < 0.03
    assert 0.81 < h["packing_fraction"]["mean"] < 0.85
    assert not h["homogeneous"]
    assert h["coordination"]["radial"] < -3 * h["coordination"]["radial_se"]
    x, r, pairs = pack(140)
    c, d = x.mean(axis=0), R_MIN + R_MAX
    away = homogeneity(x, r, pairs, k=4, bounds=(c[0] + 25 * d, c[1] - 20 * d, c[0] + 65 * d,
                                                 c[1] + 20 * d))
    assert away["homogeneous"], away


def test_a_synthetic_density_gradient_is_flagged():
    """Discs removed with a probability rising from 0 to 20% across x: phi falls by about
    0.17 across the sample, far above the limit."""
    x, r, pairs = pack(80)
    xi = (x[:, 0] - x[:, 0].min()) / np.ptp(x[:, 0])
    keep = np.random.default_rng(0).random(len(x)) >= 0.2 * xi
    idx = -np.ones(len(x), np.int64)
    idx[keep] = np.arange(keep.sum())
    p2 = pairs[keep[pairs[:, 0]] & keep[pairs[:, 1]]]
    h = homogeneity(x[keep], r[keep], idx[p2])
    assert not h["homogeneous"]
    assert h["packing_fraction"]["x"] == pytest.approx(-0.8 * 0.2 * 0.83, rel=0.25)


def test_a_synthetic_fabric_is_flagged():
    """Only the contacts within 50 degrees of x kept: a strongly anisotropic fabric."""
    x, r, pairs = pack(60)
    d = x[pairs[:, 1]] - x[pairs[:, 0]]
    kept = pairs[np.abs(d[:, 0]) / np.linalg.norm(d, axis=1) > np.cos(np.radians(50))]
    h = homogeneity(x, r, kept)
    assert not h["isotropic"]
    assert h["fabric"]["angle"] == pytest.approx(0.0, abs=5.0)


def test_the_spiral_fabric_of_fhos_order_is_gone():
    """FHO's order (always the edge after the disc) turns the contact normals round the
    seed: no global anisotropy but a local one of about 0.11; building on a random side
    removes it."""
    fho = homogeneity(*pack(120, sides="after"))
    new = homogeneity(*pack(120))
    assert fho["fabric"]["local_anisotropy"] > 0.08
    assert not fho["isotropic"]
    assert new["fabric"]["local_anisotropy"] < 0.04


def test_window_fabric_refuses_bad_input():
    with pytest.raises(ModelError, match="positive integer"):
        window_fabric(np.zeros((3, 2)) + np.arange(3)[:, None], np.ones(3), np.zeros((0, 2)),
                      k=0)
    with pytest.raises(ModelError, match="too small"):
        window_fabric(np.array([[0.0, 0.0], [1.0, 1.0]]), np.ones(2), np.zeros((0, 2)))
