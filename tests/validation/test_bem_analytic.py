"""BEM against closed-form solutions, with observed convergence orders."""

import numpy as np
import pytest

from bemdem.analytic import (
    kirsch_displacement,
    kirsch_polar_stress,
    kirsch_stress,
    lame_displacement,
    lame_stress,
)
from bemdem.bem.interior import evaluate
from conftest import circle, observed_order, polygon, region

E, NU = 2e10, 0.3


def _kirsch_errors(element, size, insitu, plane="strain", nu=NU, center=(0.0, 0.0), a=1.0):
    reg = region([circle(center, a, "wall", element, size)], E=E, nu=nu, plane=plane,
                 infinite=True, insitu=insitu)
    sol = reg.solve()
    th = np.linspace(0, 2 * np.pi, 73)[:-1]
    c = np.asarray(center)
    wall = c + a * np.column_stack([np.cos(th), np.sin(th)])
    ring = c + 1.5 * a * np.column_stack([np.cos(th), np.sin(th)])
    pts = np.vstack([wall, ring])
    u, s, _ = evaluate(reg, sol, pts)
    ua = kirsch_displacement(pts, center, a, *insitu, E, nu, plane)
    sa = np.column_stack(kirsch_stress(pts, center, a, *insitu))
    eu = np.abs(u - ua).max() / np.abs(ua).max()
    es = np.abs(s - sa).max() / np.abs(sa).max()
    return eu, es


@pytest.mark.parametrize(
    "insitu", [(-10e6, -20e6, 0.0), (-20e6, -20e6, 0.0), (-5e6, -15e6, 4e6), (0.0, 0.0, 7e6),
               (3e6, -12e6, 0.0)],
)
def test_kirsch_any_insitu_ratio(insitu):
    eu, es = _kirsch_errors("quadratic", 0.1, insitu, center=(3.0, -2.0), a=1.0)
    assert eu < 1e-5
    assert es < 1e-3


@pytest.mark.parametrize("plane,nu", [("stress", 0.2), ("strain", 0.0), ("strain", 0.49)])
def test_kirsch_material_and_plane(plane, nu):
    eu, es = _kirsch_errors("quadratic", 0.15, (-8e6, -16e6, 2e6), plane=plane, nu=nu)
    assert eu < 1e-4
    assert es < 2e-3


def test_kirsch_wall_hoop_stress_concentration():
    """Vertical major stress: sigma_tt at the springline is 3 s_v - s_h (compressive)."""
    sv, sh = -20e6, -10e6
    reg = region([circle((0, 0), 2.0, "wall", size=0.2)], E=E, nu=NU, infinite=True,
                 insitu=(sh, sv, 0.0))
    sol = reg.solve()
    pts = np.array([[2.0, 0.0], [0.0, 2.0]])
    _, s, _ = evaluate(reg, sol, pts)
    sxx, syy, sxy = s.T
    assert syy[0] == pytest.approx(3 * sv - sh, rel=2e-3)
    assert sxx[1] == pytest.approx(3 * sh - sv, rel=2e-3)
    srr, stt, srt = kirsch_polar_stress(pts, (0, 0), 2.0, sh, sv, 0.0)
    assert np.allclose([syy[0], sxx[1]], stt, rtol=2e-3)


@pytest.mark.parametrize("element,order", [("linear", 1.8), ("quadratic", 3.5)])
def test_kirsch_displacement_convergence_order(element, order):
    sizes = np.array([0.4, 0.2, 0.1])
    errs = [_kirsch_errors(element, h, (-10e6, -20e6, 3e6))[0] for h in sizes]
    assert observed_order(sizes, errs) >= order
    assert errs[-1] < (5e-3 if element == "linear" else 1e-5)


@pytest.mark.parametrize("element,order", [("linear", 1.8), ("quadratic", 2.5)])
def test_kirsch_wall_stress_convergence_order(element, order):
    sizes = np.array([0.2, 0.1, 0.05])
    errs = [_kirsch_errors(element, h, (-10e6, -20e6, 3e6))[1] for h in sizes]
    assert observed_order(sizes, errs) >= order


def _lame_case(element, size, plane="strain", nu=NU):
    """Annulus a=1, b=2.5, inner pressure p, outer circle fixed: Lame with the outer
    pressure that makes u_r(b) = 0."""
    a, b, p = 1.0, 2.5, 5e6
    nus = nu if plane == "strain" else nu / (1 + nu)
    A = -p / (1 + (1 - 2 * nus) * b**2 / a**2)
    B = -(1 - 2 * nus) * A * b**2
    p_out = -(A - B / b**2)
    reg = region(
        [circle((0, 0), b, "outer", element, size), circle((0, 0), a, "inner", element, size)],
        E=E, nu=nu, plane=plane,
        conditions={"outer": {"displacement": (0.0, 0.0)}, "inner": {"pressure": p}},
    )
    sol = reg.solve()
    rng = np.random.default_rng(1)
    r = np.concatenate([[a, b, 1.001 * a, 0.999 * b], rng.uniform(a, b, 30)])
    th = rng.uniform(0, 2 * np.pi, r.size)
    pts = np.column_stack([r * np.cos(th), r * np.sin(th)])
    u, s, _ = evaluate(reg, sol, pts)
    ua = lame_displacement(pts, (0, 0), a, b, p, p_out, E, nu, plane)
    sa = np.column_stack(lame_stress(pts, (0, 0), a, b, p, p_out))
    return np.abs(u - ua).max() / np.abs(ua).max(), np.abs(s - sa).max() / np.abs(sa).max()


@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_lame_thick_cylinder(plane):
    eu, es = _lame_case("quadratic", 0.1, plane)
    assert eu < 1e-4
    assert es < 2e-3


@pytest.mark.parametrize("element,order_u,order_s", [("linear", 1.7, 1.6),
                                                      ("quadratic", 3.5, 3.0)])
def test_lame_convergence_order(element, order_u, order_s):
    sizes = np.array([0.4, 0.2, 0.1])
    errs = np.array([_lame_case(element, h) for h in sizes])
    assert observed_order(sizes, errs[:, 0]) >= order_u
    assert observed_order(sizes, errs[:, 1]) >= order_s


def test_polygon_hole_in_finite_plate_is_consistent_with_reciprocity():
    """A square hole in a finite plate: Betti's reciprocal theorem between two load cases
    (independent of any closed form) holds to discretisation accuracy."""
    outer = polygon([[-3, -3], [3, -3], [3, 3], [-3, 3]], ("b", "r", "t", "l"), size=0.3)
    hole = polygon([[-1, -1], [1, -1], [1, 1], [-1, 1]], ("h",) * 4, size=0.1)
    r1 = region([outer, hole], conditions={"b": {"displacement": (0, 0)}, "t": {"pressure": 1e6}})
    r2 = region([outer, hole], conditions={"b": {"displacement": (0, 0)},
                                           "r": {"traction": (1e6, 0)}})
    s1, s2 = r1.solve(), r2.solve()
    m = r1.mesh
    Mx = r1.consistent_matrix(np.arange(m.n_elements))
    f1 = Mx @ r1.total_traction(s1)
    f2 = Mx @ r2.total_traction(s2)
    w12 = np.sum(f1 * s2.u)
    w21 = np.sum(f2 * s1.u)
    assert w12 == pytest.approx(w21, rel=5e-3)


@pytest.mark.parametrize("element", ["linear", "quadratic"])
def test_stress_near_the_wall_is_as_good_as_on_it(element):
    """Points a tiny fraction of an element from a node: the near-singular integration
    (and, for linear elements, the interpolation along the normal) keeps the error at the
    level of the boundary stress itself."""
    insitu = (-10e6, -20e6, 3e6)
    reg = region([circle((0, 0), 1.0, "wall", element, 2 * np.pi / 128)], E=E, nu=NU,
                 infinite=True, insitu=insitu)
    sol = reg.solve()
    dirs = reg.mesh.nodes / np.linalg.norm(reg.mesh.nodes, axis=1)[:, None]
    L = 2 * np.pi / 128
    errs = []
    for d in (0.0, 1e-7, 1e-4, 1e-2, 0.3, 1.0, 3.0):
        pts = dirs * (1 + d * L)
        _, s, _ = evaluate(reg, sol, pts)
        sa = np.column_stack(kirsch_stress(pts, (0, 0), 1.0, *insitu))
        errs.append(np.abs(s - sa).max() / np.abs(sa).max())
    assert max(errs) < 4 * errs[0]
    assert max(errs) < (2e-2 if element == "linear" else 1e-4)
