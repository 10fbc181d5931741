"""Tests of the closed-form reference solutions in :mod:`bemdem.analytic`.

Every displacement solution is checked against its stress solution by applying Hooke's law
to a central finite-difference gradient of the displacement; every stress solution is
checked for equilibrium (finite-difference divergence) and for its boundary conditions.
Together these determine the solutions uniquely, so a wrong formula fails a test.
"""

from __future__ import annotations

import numpy as np
import pytest

from bemdem.analytic import (
    hooke_strain,
    hooke_stress,
    kelvin_displacement,
    kelvin_stress,
    kirsch_displacement,
    kirsch_polar_displacement,
    kirsch_polar_stress,
    kirsch_stress,
    lame_displacement,
    lame_polar_stress,
    lame_radial_displacement,
    lame_stress,
    uniaxial_bar,
    uniform_strain_displacement,
)

E = 20.0e9
PLANES = ("strain", "stress")
NUS = (0.0, 0.2, 0.3, 0.45)
CENTER = np.array([1.5, -2.0])
RADIUS = 2.0
INSITU = [
    (-10.0e6, -25.0e6, 4.0e6),  # general, shear included
    (0.0, -1.0e6, 0.0),  # uniaxial vertical compression
    (-5.0e6, -5.0e6, 0.0),  # hydrostatic
    (0.0, 0.0, 3.0e6),  # pure shear
    (7.0e6, -2.0e6, -6.0e6),  # mixed tension / compression
]


# ----------------------------------------------------------------------------- helpers


def _annulus_points(rng, center, r_min, r_max, n=40):
    r = rng.uniform(r_min, r_max, n)
    t = rng.uniform(0.0, 2.0 * np.pi, n)
    return center + np.column_stack((r * np.cos(t), r * np.sin(t)))


def _fd_gradient(u_fun, pts, h):
    """grad[:, i, j] = d u_i / d x_j by central differences (loop over the 2 axes only)."""
    grad = np.empty((pts.shape[0], 2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        grad[:, :, j] = (u_fun(pts + e) - u_fun(pts - e)) / (2.0 * h)
    return grad


def _fd_stress(u_fun, pts, h, nu, plane):
    g = _fd_gradient(u_fun, pts, h)
    exy = 0.5 * (g[:, 0, 1] + g[:, 1, 0])
    return hooke_stress(g[:, 0, 0], g[:, 1, 1], exy, E, nu, plane)


def _fd_divergence(s_fun, pts, h):
    ex, ey = np.array([h, 0.0]), np.array([0.0, h])
    xp, xm = s_fun(pts + ex), s_fun(pts - ex)
    yp, ym = s_fun(pts + ey), s_fun(pts - ey)
    d_dx = [(p - m) / (2.0 * h) for p, m in zip(xp, xm, strict=True)]
    d_dy = [(p - m) / (2.0 * h) for p, m in zip(yp, ym, strict=True)]
    div_x = d_dx[0] + d_dy[2]
    div_y = d_dx[2] + d_dy[1]
    return div_x, div_y


def _stress_norm(s):
    sxx, syy, sxy = s
    return np.sqrt(sxx**2 + syy**2 + 2.0 * sxy**2)


def _max_rel_error(actual, expected):
    """Largest component error, relative to the stress magnitude at the same point."""
    scale = _stress_norm(expected)
    assert np.all(scale > 0.0)
    err = np.max([np.abs(a - e) for a, e in zip(actual, expected, strict=True)], axis=0)
    return float(np.max(err / scale))


def _kirsch_total(s, nu, plane):
    """Total displacement: induced Kirsch displacement plus the uniform in-situ field."""
    exx, eyy, exy = (float(e) for e in hooke_strain(*s, E, nu, plane))

    def u(pts):
        induced = kirsch_displacement(pts, CENTER, RADIUS, *s, E, nu, plane)
        return induced + uniform_strain_displacement(pts, exx, eyy, exy)

    return u


def _rotate_tensor(sxx, syy, sxy, angle):
    """Components in the x, y frame of a tensor given in a frame rotated by ``angle``."""
    c, s = np.cos(angle), np.sin(angle)
    rxx = c * c * sxx + s * s * syy - 2.0 * c * s * sxy
    ryy = s * s * sxx + c * c * syy + 2.0 * c * s * sxy
    rxy = c * s * (sxx - syy) + (c * c - s * s) * sxy
    return rxx, ryy, rxy


# ----------------------------------------------------------------------------- Kirsch


@pytest.mark.parametrize("plane", PLANES)
@pytest.mark.parametrize("nu", NUS)
@pytest.mark.parametrize("s", INSITU)
def test_kirsch_displacement_consistent_with_stress(s, nu, plane):
    rng = np.random.default_rng(1)
    pts = _annulus_points(rng, CENTER, 1.02 * RADIUS, 6.0 * RADIUS)
    fd = _fd_stress(_kirsch_total(s, nu, plane), pts, 1e-4 * RADIUS, nu, plane)
    exact = kirsch_stress(pts, CENTER, RADIUS, *s)
    assert _max_rel_error(fd, exact) < 1e-6


def test_consistency_check_detects_wrong_material():
    """The finite-difference check is sensitive: a wrong nu or plane is caught."""
    rng = np.random.default_rng(2)
    pts = _annulus_points(rng, CENTER, 1.02 * RADIUS, 6.0 * RADIUS)
    s = INSITU[0]
    exact = kirsch_stress(pts, CENTER, RADIUS, *s)
    u_wrong_nu = _kirsch_total(s, 0.3, "strain")
    assert _max_rel_error(_fd_stress(u_wrong_nu, pts, 1e-4, 0.25, "strain"), exact) > 1e-3
    u_wrong_plane = _kirsch_total(s, 0.3, "stress")
    assert _max_rel_error(_fd_stress(u_wrong_plane, pts, 1e-4, 0.3, "strain"), exact) > 1e-3


@pytest.mark.parametrize("s", INSITU)
def test_kirsch_equilibrium(s):
    rng = np.random.default_rng(3)
    pts = _annulus_points(rng, CENTER, 1.02 * RADIUS, 6.0 * RADIUS)
    div_x, div_y = _fd_divergence(
        lambda p: kirsch_stress(p, CENTER, RADIUS, *s), pts, 1e-4 * RADIUS
    )
    scale = max(abs(v) for v in s) / RADIUS
    assert np.max(np.abs(div_x)) < 1e-6 * scale
    assert np.max(np.abs(div_y)) < 1e-6 * scale


@pytest.mark.parametrize("s", INSITU)
def test_kirsch_traction_free_hole(s):
    t = np.linspace(0.0, 2.0 * np.pi, 73)
    n = np.column_stack((np.cos(t), np.sin(t)))
    pts = CENTER + RADIUS * n
    scale = max(abs(v) for v in s)
    srr, _, srt = kirsch_polar_stress(pts, CENTER, RADIUS, *s)
    assert np.max(np.abs(srr)) < 1e-12 * scale
    assert np.max(np.abs(srt)) < 1e-12 * scale
    sxx, syy, sxy = kirsch_stress(pts, CENTER, RADIUS, *s)
    tx = sxx * n[:, 0] + sxy * n[:, 1]
    ty = sxy * n[:, 0] + syy * n[:, 1]
    assert np.max(np.hypot(tx, ty)) < 1e-12 * scale


@pytest.mark.parametrize("s", INSITU)
def test_kirsch_far_field(s):
    t = np.linspace(0.0, 2.0 * np.pi, 37)
    pts = CENTER + 1000.0 * RADIUS * np.column_stack((np.cos(t), np.sin(t)))
    scale = max(abs(v) for v in s)
    stress = kirsch_stress(pts, CENTER, RADIUS, *s)
    for comp, far in zip(stress, s, strict=True):
        np.testing.assert_allclose(comp, far, rtol=0.0, atol=1e-5 * scale)
    # ... while the hole is still felt there, at order (a/r)^2 = 1e-6
    assert max(np.max(np.abs(c - f)) for c, f in zip(stress, s, strict=True)) > 1e-7 * scale


def test_kirsch_stress_concentration_uniaxial():
    # vertical compression syy = -1: stt = -3 at theta = 0 and +1 at theta = 90 deg
    pts = CENTER + RADIUS * np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    _, stt, _ = kirsch_polar_stress(pts, CENTER, RADIUS, 0.0, -1.0, 0.0)
    np.testing.assert_allclose(stt, [-3.0, 1.0, -3.0, 1.0], rtol=0.0, atol=1e-14)
    sxx, syy, sxy = kirsch_stress(pts, CENTER, RADIUS, 0.0, -1.0, 0.0)
    np.testing.assert_allclose(syy[[0, 2]], -3.0, atol=1e-14)
    np.testing.assert_allclose(sxx[[1, 3]], 1.0, atol=1e-14)
    np.testing.assert_allclose(sxy, 0.0, atol=1e-14)


def test_kirsch_stress_concentration_shear_and_hydrostatic():
    t = np.linspace(0.0, 2.0 * np.pi, 721)
    pts = CENTER + RADIUS * np.column_stack((np.cos(t), np.sin(t)))
    tau = -2.5e6
    _, stt, _ = kirsch_polar_stress(pts, CENTER, RADIUS, 0.0, 0.0, tau)
    np.testing.assert_allclose(np.max(np.abs(stt)), 4.0 * abs(tau), rtol=1e-12)
    np.testing.assert_allclose(stt, -4.0 * tau * np.sin(2.0 * t), atol=1e-12 * abs(tau))
    p = -7.0e6
    srr, stt, srt = kirsch_polar_stress(pts, CENTER, RADIUS, p, p, 0.0)
    np.testing.assert_allclose(stt, 2.0 * p, rtol=1e-13)


@pytest.mark.parametrize("s", INSITU)
def test_kirsch_rotation_invariance(s):
    """A far field with shear equals the principal-stress solution in a rotated frame."""
    rng = np.random.default_rng(4)
    pts = _annulus_points(rng, CENTER, RADIUS, 5.0 * RADIUS)
    sxx, syy, sxy = s
    beta = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    rad = np.hypot(0.5 * (sxx - syy), sxy)
    s1, s2 = 0.5 * (sxx + syy) + rad, 0.5 * (sxx + syy) - rad
    d = pts - CENTER
    c, sn = np.cos(beta), np.sin(beta)
    local = np.column_stack((c * d[:, 0] + sn * d[:, 1], -sn * d[:, 0] + c * d[:, 1]))
    expected = _rotate_tensor(*kirsch_stress(local, (0.0, 0.0), RADIUS, s1, s2, 0.0), beta)
    assert _max_rel_error(kirsch_stress(pts, CENTER, RADIUS, *s), expected) < 1e-12
    for plane in PLANES:
        ul = kirsch_displacement(local, (0.0, 0.0), RADIUS, s1, s2, 0.0, E, 0.3, plane)
        u_exp = np.column_stack((c * ul[:, 0] - sn * ul[:, 1], sn * ul[:, 0] + c * ul[:, 1]))
        u = kirsch_displacement(pts, CENTER, RADIUS, *s, E, 0.3, plane)
        np.testing.assert_allclose(u, u_exp, rtol=0.0, atol=1e-12 * np.max(np.abs(u_exp)))


@pytest.mark.parametrize("s", INSITU)
def test_kirsch_polar_matches_cartesian(s):
    rng = np.random.default_rng(5)
    pts = _annulus_points(rng, CENTER, RADIUS, 5.0 * RADIUS)
    d = pts - CENTER
    t = np.arctan2(d[:, 1], d[:, 0])
    # cartesian components rotated into the polar frame
    rr, tt, rt = _rotate_tensor(*kirsch_stress(pts, CENTER, RADIUS, *s), -t)
    assert _max_rel_error((rr, tt, rt), kirsch_polar_stress(pts, CENTER, RADIUS, *s)) < 1e-12
    u = kirsch_displacement(pts, CENTER, RADIUS, *s, E, 0.25)
    u_r, u_t = kirsch_polar_displacement(pts, CENTER, RADIUS, *s, E, 0.25)
    np.testing.assert_allclose(u[:, 0] * np.cos(t) + u[:, 1] * np.sin(t), u_r, atol=1e-18)
    np.testing.assert_allclose(-u[:, 0] * np.sin(t) + u[:, 1] * np.cos(t), u_t, atol=1e-18)


@pytest.mark.parametrize("plane", PLANES)
@pytest.mark.parametrize("s", INSITU)
def test_kirsch_induced_displacement_decays_like_one_over_r(s, plane):
    t = np.linspace(0.0, 2.0 * np.pi, 25)
    n = np.column_stack((np.cos(t), np.sin(t)))
    big = 1000.0 * RADIUS
    u1 = kirsch_displacement(CENTER + big * n, CENTER, RADIUS, *s, E, 0.3, plane)
    u2 = kirsch_displacement(CENTER + 2.0 * big * n, CENTER, RADIUS, *s, E, 0.3, plane)
    scale = np.max(np.abs(u1))
    assert scale > 0.0
    np.testing.assert_allclose(2.0 * u2, u1, rtol=0.0, atol=1e-5 * scale)
    u_wall = kirsch_displacement(CENTER + RADIUS * n, CENTER, RADIUS, *s, E, 0.3, plane)
    assert scale < 2e-3 * np.max(np.abs(u_wall))


@pytest.mark.parametrize("plane", PLANES)
def test_kirsch_hydrostatic_wall_displacement(plane):
    # u_r(a) = p a / (2 G): the hole in a tension field opens, in compression closes
    nu, p = 0.3, -5.0e6
    G = E / (2.0 * (1.0 + nu))
    t = np.linspace(0.0, 2.0 * np.pi, 13)
    pts = CENTER + RADIUS * np.column_stack((np.cos(t), np.sin(t)))
    u_r, u_t = kirsch_polar_displacement(pts, CENTER, RADIUS, p, p, 0.0, E, nu, plane)
    np.testing.assert_allclose(u_r, p * RADIUS / (2.0 * G), rtol=1e-13)
    np.testing.assert_allclose(u_t, 0.0, atol=1e-20)


@pytest.mark.parametrize("plane", PLANES)
def test_kirsch_hydrostatic_equals_lame_infinite(plane):
    nu, p = 0.2, -6.0e6
    rng = np.random.default_rng(6)
    pts = _annulus_points(rng, CENTER, RADIUS, 8.0 * RADIUS)
    kirsch = kirsch_stress(pts, CENTER, RADIUS, p, p, 0.0)
    lame = lame_stress(pts, CENTER, RADIUS, np.inf, 0.0, -p)
    assert _max_rel_error(kirsch, lame) < 1e-13
    exx, eyy, exy = (float(e) for e in hooke_strain(p, p, 0.0, E, nu, plane))
    total = kirsch_displacement(pts, CENTER, RADIUS, p, p, 0.0, E, nu, plane)
    total += uniform_strain_displacement(pts - CENTER, exx, eyy, exy)
    lame_u = lame_displacement(pts, CENTER, RADIUS, np.inf, 0.0, -p, E, nu, plane)
    np.testing.assert_allclose(total, lame_u, rtol=0.0, atol=1e-12 * np.max(np.abs(lame_u)))


def test_kirsch_inside_hole_is_nan_and_shapes():
    pts = np.array([CENTER, CENTER + [0.5 * RADIUS, 0.0], CENTER + [RADIUS, 0.0]])
    sxx, syy, sxy = kirsch_stress(pts, CENTER, RADIUS, *INSITU[0])
    assert sxx.shape == syy.shape == sxy.shape == (3,)
    assert sxx.dtype == np.float64
    assert np.all(np.isnan(sxx[:2])) and np.isfinite(sxx[2])
    u = kirsch_displacement(pts, CENTER, RADIUS, *INSITU[0], E, 0.3)
    assert u.shape == (3, 2) and u.dtype == np.float64
    assert np.all(np.isnan(u[:2])) and np.all(np.isfinite(u[2]))
    with pytest.raises(ValueError):
        kirsch_stress(np.zeros((3, 3)), CENTER, RADIUS, *INSITU[0])
    with pytest.raises(ValueError):
        kirsch_stress(pts, CENTER, 0.0, *INSITU[0])
    with pytest.raises(ValueError):
        kirsch_displacement(pts, CENTER, RADIUS, *INSITU[0], E, 0.3, plane="strian")


# ----------------------------------------------------------------------------- Lamé

LAME_CASES = [
    (RADIUS, 3.0 * RADIUS, 10.0e6, 0.0),
    (RADIUS, 1.5 * RADIUS, 0.0, 4.0e6),
    (RADIUS, 4.0 * RADIUS, 3.0e6, -2.0e6),
    (RADIUS, np.inf, 8.0e6, 5.0e6),
]


@pytest.mark.parametrize("plane", PLANES)
@pytest.mark.parametrize("nu", NUS)
@pytest.mark.parametrize("case", LAME_CASES)
def test_lame_displacement_consistent_with_stress(case, nu, plane):
    a, b, p_in, p_out = case
    rng = np.random.default_rng(7)
    pts = _annulus_points(rng, CENTER, 1.01 * a, min(b, 8.0 * a) / 1.01)

    def u(p):
        return lame_displacement(p, CENTER, a, b, p_in, p_out, E, nu, plane)

    fd = _fd_stress(u, pts, 1e-4 * a, nu, plane)
    assert _max_rel_error(fd, lame_stress(pts, CENTER, a, b, p_in, p_out)) < 1e-6


@pytest.mark.parametrize("case", LAME_CASES)
def test_lame_equilibrium(case):
    a, b, p_in, p_out = case
    rng = np.random.default_rng(8)
    pts = _annulus_points(rng, CENTER, 1.01 * a, min(b, 8.0 * a) / 1.01)
    div = _fd_divergence(lambda p: lame_stress(p, CENTER, a, b, p_in, p_out), pts, 1e-4 * a)
    scale = max(abs(p_in), abs(p_out)) / a
    assert np.max(np.abs(div)) < 1e-6 * scale


@pytest.mark.parametrize("case", LAME_CASES)
def test_lame_boundary_conditions(case):
    a, b, p_in, p_out = case
    scale = max(abs(p_in), abs(p_out))
    srr, _, srt = lame_polar_stress(np.array([a]), a, b, p_in, p_out)
    np.testing.assert_allclose(srr, -p_in, rtol=0.0, atol=1e-12 * scale)
    np.testing.assert_allclose(srt, 0.0, atol=0.0)
    r_out = 1e8 * a if np.isinf(b) else b
    srr, stt, _ = lame_polar_stress(np.array([r_out]), a, b, p_in, p_out)
    np.testing.assert_allclose(srr, -p_out, rtol=0.0, atol=1e-12 * scale)
    if np.isinf(b):  # far field hydrostatic
        np.testing.assert_allclose(stt, -p_out, rtol=0.0, atol=1e-12 * scale)
    # cartesian traction sigma.n = -p n on both surfaces
    t = np.linspace(0.0, 2.0 * np.pi, 31)
    n = np.column_stack((np.cos(t), np.sin(t)))
    for radius, p in ((a, p_in), (r_out, p_out)):
        sxx, syy, sxy = lame_stress(CENTER + radius * n, CENTER, a, b, p_in, p_out)
        tx = sxx * n[:, 0] + sxy * n[:, 1]
        ty = sxy * n[:, 0] + syy * n[:, 1]
        np.testing.assert_allclose(tx, -p * n[:, 0], rtol=0.0, atol=1e-8 * scale)
        np.testing.assert_allclose(ty, -p * n[:, 1], rtol=0.0, atol=1e-8 * scale)


@pytest.mark.parametrize("plane", PLANES)
def test_lame_uniform_pressure_and_radial_displacement(plane):
    a, b, p, nu = 1.0, 3.0, 2.0e6, 0.25
    r = np.linspace(a, b, 9)
    srr, stt, srt = lame_polar_stress(r, a, b, p, p)
    np.testing.assert_allclose(srr, -p, rtol=1e-13)
    np.testing.assert_allclose(stt, -p, rtol=1e-13)
    # uniform pressure: u_r = e_tt r with e_tt from Hooke's law
    e_tt = hooke_strain(-p, -p, 0.0, E, nu, plane)[0]
    u_r = lame_radial_displacement(r, a, b, p, p, E, nu, plane)
    np.testing.assert_allclose(u_r, e_tt * r, rtol=1e-13)
    # cartesian displacement is radial with magnitude u_r
    t = np.linspace(0.0, 2.0 * np.pi, 9)
    pts = CENTER + np.column_stack((r * np.cos(t), r * np.sin(t)))
    u = lame_displacement(pts, CENTER, a, b, p, 0.0, E, nu, plane)
    u_r = lame_radial_displacement(r, a, b, p, 0.0, E, nu, plane)
    u_exp = u_r[:, None] * np.column_stack((np.cos(t), np.sin(t)))
    np.testing.assert_allclose(u, u_exp, rtol=0.0, atol=1e-14 * np.max(np.abs(u_exp)))
    assert np.all(u_r > 0.0)  # internal pressure pushes the wall out


def test_lame_outside_is_nan_and_invalid():
    srr, stt, srt = lame_polar_stress(np.array([0.5, 1.0, 2.0, 3.5]), 1.0, 3.0, 1.0, 0.0)
    assert np.isnan(srr[[0, 3]]).all() and np.isfinite(srr[[1, 2]]).all()
    with pytest.raises(ValueError):
        lame_polar_stress(np.array([1.0]), 2.0, 1.0, 1.0, 0.0)
    with pytest.raises(ValueError):
        lame_radial_displacement(np.array([1.0]), 1.0, 2.0, 1.0, 0.0, E, 0.5)


# ----------------------------------------------------------------------------- uniform


def test_uniform_strain_displacement_gradient_and_translation():
    eps, w, u0 = (1e-3, -2e-3, 5e-4), 3e-4, (0.1, -0.2)

    def u(p):
        return uniform_strain_displacement(p, *eps, rotation=w, translation=u0)

    rng = np.random.default_rng(9)
    pts = rng.uniform(-10.0, 10.0, (20, 2))
    g = _fd_gradient(u, pts, 1e-3)
    np.testing.assert_allclose(g[:, 0, 0], eps[0], rtol=1e-9)
    np.testing.assert_allclose(g[:, 1, 1], eps[1], rtol=1e-9)
    np.testing.assert_allclose(0.5 * (g[:, 0, 1] + g[:, 1, 0]), eps[2], rtol=1e-9)
    np.testing.assert_allclose(0.5 * (g[:, 1, 0] - g[:, 0, 1]), w, rtol=1e-9)
    np.testing.assert_allclose(u(np.zeros((1, 2))), [u0], atol=1e-15)


@pytest.mark.parametrize("nu", NUS)
def test_hooke_textbook_forms_and_inverse(nu):
    exx, eyy, exy = np.array([1e-3, -2e-4]), np.array([-5e-4, 3e-4]), np.array([2e-4, 0.0])
    # plane strain: E / ((1 + nu)(1 - 2 nu)) [(1 - nu) exx + nu eyy]
    k = E / ((1.0 + nu) * (1.0 - 2.0 * nu))
    sxx, syy, sxy = hooke_stress(exx, eyy, exy, E, nu, "strain")
    np.testing.assert_allclose(sxx, k * ((1.0 - nu) * exx + nu * eyy), rtol=1e-13)
    np.testing.assert_allclose(syy, k * ((1.0 - nu) * eyy + nu * exx), rtol=1e-13)
    np.testing.assert_allclose(sxy, E / (1.0 + nu) * exy, rtol=1e-13)
    # plane stress: E / (1 - nu^2) (exx + nu eyy)
    sxx, syy, sxy = hooke_stress(exx, eyy, exy, E, nu, "stress")
    np.testing.assert_allclose(sxx, E / (1.0 - nu**2) * (exx + nu * eyy), rtol=1e-13)
    np.testing.assert_allclose(syy, E / (1.0 - nu**2) * (eyy + nu * exx), rtol=1e-13)
    np.testing.assert_allclose(sxy, E / (1.0 + nu) * exy, rtol=1e-13)
    for plane in PLANES:
        back = hooke_strain(*hooke_stress(exx, eyy, exy, E, nu, plane), E, nu, plane)
        for b, e in zip(back, (exx, eyy, exy), strict=True):
            np.testing.assert_allclose(b, e, rtol=1e-12, atol=1e-18)
    # uniaxial stress
    ex, ey, _ = hooke_strain(1e6, 0.0, 0.0, E, nu, "stress")
    np.testing.assert_allclose([ex, ey], [1e6 / E, -nu * 1e6 / E], rtol=1e-13, atol=1e-20)
    ex, ey, _ = hooke_strain(1e6, 0.0, 0.0, E, nu, "strain")
    np.testing.assert_allclose(
        [ex, ey], [(1 - nu**2) * 1e6 / E, -nu * (1 + nu) * 1e6 / E], rtol=1e-13, atol=1e-20
    )


def test_hooke_invalid_arguments():
    with pytest.raises(ValueError):
        hooke_stress(1.0, 0.0, 0.0, E, 0.3, plane="axisymmetric")
    with pytest.raises(ValueError):
        hooke_stress(1.0, 0.0, 0.0, -E, 0.3)
    with pytest.raises(ValueError):
        hooke_strain(1.0, 0.0, 0.0, E, 0.5)


def test_uniaxial_bar():
    L, A, F = 3.0, 0.02, 5.0e4
    bar = uniaxial_bar(L, A, E, F)
    np.testing.assert_allclose(bar.tip_displacement, F * L / (E * A), rtol=1e-15)
    np.testing.assert_allclose(bar.stress, F / A, rtol=1e-15)
    np.testing.assert_allclose(bar.strain * E, bar.stress, rtol=1e-15)
    x = np.linspace(0.0, L, 7)
    np.testing.assert_allclose(bar.displacement(x), F * x / (E * A), rtol=1e-15)
    assert bar.displacement(np.array([0.0]))[0] == 0.0
    np.testing.assert_allclose(bar.displacement(L), bar.tip_displacement, rtol=1e-15)
    # a 2D plane-stress strip of height A under sxx = F / A has the same axial strain
    np.testing.assert_allclose(hooke_strain(F / A, 0.0, 0.0, E, 0.3, "stress")[0], bar.strain)
    tip, _, _, _ = uniaxial_bar(L, A, E, -F)
    assert tip < 0.0
    with pytest.raises(ValueError):
        uniaxial_bar(L, 0.0, E, F)


# ----------------------------------------------------------------------------- Kelvin

SOURCE = np.array([0.7, -1.3])
FORCES = [(1.0e6, 0.0), (0.0, -2.0e6), (3.0e5, 4.0e5)]


def _ring_points(rng, n=40, r_min=0.2, r_max=5.0):
    return _annulus_points(rng, SOURCE, r_min, r_max, n)


@pytest.mark.parametrize("plane", PLANES)
@pytest.mark.parametrize("nu", NUS)
@pytest.mark.parametrize("force", FORCES)
def test_kelvin_displacement_consistent_with_stress(force, nu, plane):
    rng = np.random.default_rng(10)
    pts = _ring_points(rng)

    def u(p):
        return kelvin_displacement(p, SOURCE, force, E, nu, plane)

    fd = _fd_stress(u, pts, 1e-5, nu, plane)
    assert _max_rel_error(fd, kelvin_stress(pts, SOURCE, force, E, nu, plane)) < 1e-6


@pytest.mark.parametrize("plane", PLANES)
@pytest.mark.parametrize("force", FORCES)
def test_kelvin_equilibrium(force, plane):
    rng = np.random.default_rng(11)
    pts = _ring_points(rng)
    div = _fd_divergence(lambda p: kelvin_stress(p, SOURCE, force, E, 0.3, plane), pts, 1e-5)
    dist = np.hypot(*(pts - SOURCE).T)
    scale = np.hypot(*force) / dist**2  # |sigma| ~ |f| / r, its derivatives ~ |f| / r^2
    assert np.max(np.abs(div[0]) / scale) < 1e-6
    assert np.max(np.abs(div[1]) / scale) < 1e-6


@pytest.mark.parametrize("plane", PLANES)
@pytest.mark.parametrize("nu", NUS)
@pytest.mark.parametrize("force", FORCES)
@pytest.mark.parametrize("R", [0.01, 1.0, 50.0])
def test_kelvin_tractions_balance_point_force(force, nu, plane, R):
    """Integral of sigma.n over a circle about the source (n away from it) equals -f."""
    m = 256
    t = 2.0 * np.pi * np.arange(m) / m
    n = np.column_stack((np.cos(t), np.sin(t)))
    pts = SOURCE + R * n
    sxx, syy, sxy = kelvin_stress(pts, SOURCE, force, E, nu, plane)
    tx = sxx * n[:, 0] + sxy * n[:, 1]
    ty = sxy * n[:, 0] + syy * n[:, 1]
    ds = 2.0 * np.pi * R / m
    resultant = np.array([tx.sum(), ty.sum()]) * ds
    f = np.asarray(force)
    np.testing.assert_allclose(resultant + f, 0.0, atol=1e-12 * np.hypot(*f))
    moment = np.sum(R * (n[:, 0] * ty - n[:, 1] * tx)) * ds
    assert abs(moment) < 1e-12 * np.hypot(*f) * R


@pytest.mark.parametrize("plane", PLANES)
def test_kelvin_reciprocity_and_known_values(plane):
    nu = 0.25
    x = np.array([[2.0, 1.0]])
    f, g = np.array([1.0e6, -3.0e5]), np.array([-2.0e5, 7.0e5])
    # Betti: g . u_f(x; source xi) = f . u_g(xi; source x)
    a = g @ kelvin_displacement(x, SOURCE, f, E, nu, plane)[0]
    b = f @ kelvin_displacement(SOURCE[None, :], x[0], g, E, nu, plane)[0]
    np.testing.assert_allclose(a, b, rtol=1e-13)
    # at unit distance along x, ln r = 0: u = f_x / (8 pi G (1 - nu*)) (1, 0)
    G = E / (2.0 * (1.0 + nu))
    nu_eff = nu if plane == "strain" else nu / (1.0 + nu)
    u = kelvin_displacement(SOURCE + [[1.0, 0.0]], SOURCE, (1.0, 0.0), E, nu, plane)
    np.testing.assert_allclose(u, [[1.0 / (8.0 * np.pi * G * (1.0 - nu_eff)), 0.0]], rtol=1e-14)
    # stress at unit distance ahead of a unit x force: -(3 - 2 nu*) / (4 pi (1 - nu*))
    sxx, syy, sxy = kelvin_stress(SOURCE + [[1.0, 0.0]], SOURCE, (1.0, 0.0), E, nu, plane)
    np.testing.assert_allclose(sxx, -(3.0 - 2.0 * nu_eff) / (4.0 * np.pi * (1.0 - nu_eff)))
    np.testing.assert_allclose(syy, (1.0 - 2.0 * nu_eff) / (4.0 * np.pi * (1.0 - nu_eff)))
    np.testing.assert_allclose(sxy, 0.0, atol=1e-17)


def test_kelvin_source_point_is_nan():
    pts = np.array([SOURCE, SOURCE + [1.0, 1.0]])
    u = kelvin_displacement(pts, SOURCE, (1.0, 2.0), E, 0.3)
    s = kelvin_stress(pts, SOURCE, (1.0, 2.0), E, 0.3)
    assert np.isnan(u[0]).all() and np.isfinite(u[1]).all()
    assert all(np.isnan(c[0]) and np.isfinite(c[1]) for c in s)
