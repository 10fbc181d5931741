"""Measures of the tunnel run against independent computations."""

import numpy as np

from bemdem.analytic import (
    cartesian_to_polar_stress,
    cartesian_to_polar_vector,
    kirsch_polar_stress,
    kirsch_stress,
)
from bemdem.analytic._elastic import polar_to_cartesian_stress, polar_to_cartesian_vector
from bemdem.dem.packing import Region2D
from bemdem.demfem.insitu import boundary_distance
from bemdem.runner.opening import hoop_stress, kirsch_circle_mean, kirsch_wall, wall_displacements

S0 = (-5e6, -1e7, 2e6)


def test_polar_conversions_invert_the_cartesian_ones():
    rng = np.random.default_rng(0)
    th = rng.uniform(-np.pi, np.pi, 50)
    c, s = np.cos(th), np.sin(th)
    srr, stt, srt = rng.normal(size=(3, 50))
    back = cartesian_to_polar_stress(np.column_stack(polar_to_cartesian_stress(
        srr, stt, srt, c, s)), c, s)
    assert np.allclose(back, (srr, stt, srt), atol=1e-12)
    ur, ut = rng.normal(size=(2, 50))
    assert np.allclose(cartesian_to_polar_vector(polar_to_cartesian_vector(ur, ut, c, s), c, s),
                       (ur, ut), atol=1e-12)


def test_hoop_stress_and_radial_displacement_match_kirsch_polar_forms():
    c0, a = np.array([0.4, -0.3]), 2.0
    th = np.linspace(0, 2 * np.pi, 13)
    pts = c0 + 3.1 * np.column_stack([np.cos(th), np.sin(th)])
    cart = np.column_stack(kirsch_stress(pts, c0, a, *S0))
    _, stt, _ = kirsch_polar_stress(pts, c0, a, *S0)
    assert np.allclose(hoop_stress(cart, pts, c0), stt, rtol=1e-12, atol=1e-3)
    u = np.column_stack([np.cos(th), np.sin(th)]) * 2.5e-3  # purely radial, outward
    assert np.allclose(wall_displacements(pts, u, c0), 2.5e-3)
    # a point inside the circle reads the wall's value at its angle
    inner = c0 + 0.9 * a * np.column_stack([np.cos(th), np.sin(th)])
    wall = c0 + a * np.column_stack([np.cos(th), np.sin(th)])
    assert np.allclose(kirsch_wall(inner, c0, a, S0, 1e10, 0.2),
                       kirsch_wall(wall, c0, a, S0, 1e10, 0.2))


def test_circle_mean_of_kirsch_matches_a_fine_midpoint_rule():
    c0, a = np.zeros(2), 2.0
    centers = np.array([[3.0, 0.0], [0.0, 2.6], [-2.2, -2.2]])
    R = 0.4
    got = kirsch_circle_mean(centers, R, c0, a, S0)
    n_r, n_t = 200, 400
    rr = (np.arange(n_r) + 0.5) / n_r * R
    tt = (np.arange(n_t) + 0.5) / n_t * 2 * np.pi
    rg, tg = np.meshgrid(rr, tt, indexing="ij")
    w = (rg * (R / n_r) * (2 * np.pi / n_t)).ravel() / (np.pi * R**2)
    for k, cc in enumerate(centers):
        p = cc + np.column_stack([(rg * np.cos(tg)).ravel(), (rg * np.sin(tg)).ravel()])
        want = [w @ comp for comp in kirsch_stress(p, c0, a, *S0)]
        assert np.allclose(got[k], want, rtol=1e-4, atol=1e-6 * 1e7)
    # a vanishing circle gives the point value
    tiny = kirsch_circle_mean(centers, 1e-6, c0, a, S0)
    assert np.allclose(tiny, np.column_stack(kirsch_stress(centers, c0, a, *S0)), rtol=1e-9)


def test_signed_boundary_distance():
    circle = Region2D.annulus((1.0, 0.0), 0.0, 2.0)
    pts = np.array([[1.0, 0.0], [4.0, 0.0], [1.0, 1.5]])
    assert np.allclose(boundary_distance(circle, pts), [-2.0, 1.0, -0.5])
    square = Region2D(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]))
    assert np.allclose(boundary_distance(square, [[1.0, 0.5], [3.0, 3.0], [1.0, -0.25]]),
                       [-0.5, np.sqrt(2.0), 0.25])
