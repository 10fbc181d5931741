"""Fields inside a BEM region: point classification, the patch test, near-boundary points."""

import numpy as np
import pytest

from bemdem.bem.interior import (
    INSIDE,
    ON_BOUNDARY,
    OUTSIDE,
    classify_points,
    dist_to_boundary,
    evaluate,
)
from bemdem.errors import ModelError
from conftest import circle, polygon, region

SQUARE = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]
NAMES = ("bottom", "right", "top", "left")


@pytest.fixture(scope="module")
def patch():
    """Rollers left and bottom, tractions on the others: a biaxial uniform stress."""
    sxx, syy = 2e6, -5e6
    out = {}
    for element in ("linear", "quadratic"):
        reg = region([polygon(SQUARE, NAMES, element, 0.25)], E=3e10, nu=0.3,
                     conditions={"left": {"displacement": (0.0, None)},
                                 "bottom": {"displacement": (None, 0.0)},
                                 "right": {"traction": (sxx, 0.0)},
                                 "top": {"traction": (0.0, syy)}})
        out[element] = (reg, reg.solve())
    exx, eyy, _ = out["linear"][0].material.strain(sxx, syy, 0.0)
    return out, (sxx, syy), (exx, eyy)


@pytest.mark.parametrize("element", ["linear", "quadratic"])
def test_patch_field_exact_inside_and_near_the_boundary(patch, element):
    """u = (exx x, eyy y), sigma uniform at interior points at any distance from the
    boundary, down to 1e-7 of an element (singularity subtraction makes the linear field
    exact), near corners too, and on the boundary itself."""
    out, (sxx, syy), (exx, eyy) = patch
    reg, sol = out[element]
    d = np.array([0.3, 0.1, 0.02, 1e-3, 1e-5, 1e-7])
    pts = np.vstack([np.column_stack([0.77 + 0 * d, d]),            # above the bottom
                     np.column_stack([2.0 - d, 0.41 + 0 * d]),       # left of the right edge
                     np.column_stack([d, 1.0 - d]),                  # into the top-left corner
                     [[1.0, 0.5], [2.0, 0.5], [0.0, 0.0], [1.3, 1.0]]])  # centre, boundary
    u, s, where = evaluate(reg, sol, pts)
    assert np.all(where[:-3] == INSIDE) and np.all(where[-3:] == ON_BOUNDARY)
    exact_u = np.column_stack([exx * pts[:, 0], eyy * pts[:, 1]])
    assert np.abs(u - exact_u).max() < 1e-9 * abs(eyy)
    assert np.abs(s - [sxx, syy, 0.0]).max() < 1e-6 * abs(syy)


def test_somigliana_field_of_the_pressurised_hole():
    """Lame: a hole of radius a under pressure p in an infinite plane, u_r = p a^2/(2 G r),
    sigma_rr = -p a^2/r^2 = -sigma_tt.  Quadratic elements h = 0.2 a: the displacement to
    1e-5 of p a / 2G and the stress to 1e-4 p, uniformly from the wall (1e-6 a away) to
    5 a: the near-boundary treatment keeps the error bounded as the point nears the wall."""
    a, p = 1.0, 1e6
    reg = region([circle((0, 0), a, "wall", "quadratic", 0.2)], infinite=True,
                 conditions={"wall": {"pressure": p}})
    sol = reg.solve()
    G = reg.material.G
    th = 0.37  # between nodes
    rr = np.array([1 + 1e-6, 1 + 1e-4, 1 + 1e-2, 1.05, 1.2, 2.0, 5.0])
    c, s_ = np.cos(th), np.sin(th)
    pts = np.column_stack([rr * c, rr * s_])
    u, s, where = evaluate(reg, sol, pts)
    assert np.all(where == INSIDE)
    ur = p * a * a / (2 * G * rr)
    assert np.abs(u - ur[:, None] * [c, s_]).max() < 1e-5 * p * a / (2 * G)
    srr, stt = -p * a * a / rr**2, p * a * a / rr**2
    exact = np.column_stack([srr * c * c + stt * s_ * s_, srr * s_ * s_ + stt * c * c,
                             (srr - stt) * c * s_])
    err = np.abs(s - exact).max(axis=1)
    assert err.max() < 1e-4 * p
    # the far field decays: at 5a both the field and its error are small
    assert err[-1] < 1e-6 * p


def test_insitu_stress_is_added_to_the_induced_stress():
    """Hydrostatic in-situ stress -P and the same pressure P on the hole wall: nothing is
    induced, the total stress is -P I everywhere."""
    P = 5e6
    reg = region([circle((0, 0), 1.0, "wall", size=0.3)], infinite=True,
                 insitu=(-P, -P, 0.0), conditions={"wall": {"pressure": P}})
    sol = reg.solve()
    u, s, _ = evaluate(reg, sol, [[1.5, 0.2], [0.0, -1.01], [4.0, 4.0]])
    assert np.abs(u).max() < 1e-12 * P / reg.material.G
    assert np.allclose(s, [-P, -P, 0.0], rtol=0, atol=1e-8 * P)


def _holed():
    return region([polygon(SQUARE, NAMES, size=0.5),
                   circle((1.4, 0.5), 0.25, "hole", size=0.2)])


def test_classify_points_finite_region_with_hole():
    reg = _holed()
    pts = np.array([[0.5, 0.5], [1.9, 0.95], [1.4, 0.5], [1.5, 0.6],   # in, in, hole, hole
                    [-0.1, 0.5], [2.5, 2.0], [1.0, -1e-3],             # outside the square
                    [0.0, 0.3], [2.0, 1.0], [1.0, 1.0], [1.65, 0.5],   # on the boundary
                    [1.4, 0.75], [1.4 + 0.25 / np.sqrt(2), 0.5 + 0.25 / np.sqrt(2)]])
    expect = [INSIDE, INSIDE, OUTSIDE, OUTSIDE, OUTSIDE, OUTSIDE, OUTSIDE] + [ON_BOUNDARY] * 6
    assert classify_points(reg, pts).tolist() == expect
    # the tolerance of "on the boundary" is 1e-9 of the region's size
    size = np.hypot(2.0, 1.0)
    near = np.array([[1.0, 2e-10 * size], [1.0, -2e-10 * size], [1.0, 1e-8 * size],
                     [1.0, -1e-8 * size]])
    assert classify_points(reg, near).tolist() == [ON_BOUNDARY, ON_BOUNDARY, INSIDE, OUTSIDE]


def test_classify_points_infinite_region():
    reg = region([polygon([[0, 0], [1, 0], [1, 1], [0, 1]], "abcd", size=0.5),
                  circle((3.0, 0.0), 0.5, "c", size=0.3)], infinite=True)
    pts = np.array([[0.5, 0.5], [3.1, 0.1], [10.0, -7.0], [1.5, 0.5], [1.0, 0.5], [3.5, 0.0]])
    assert classify_points(reg, pts).tolist() == [OUTSIDE, OUTSIDE, INSIDE, INSIDE,
                                                  ON_BOUNDARY, ON_BOUNDARY]


def test_dist_to_boundary_closed_form():
    reg = _holed()
    pts = np.array([[0.5, 0.5], [1.4, 0.5], [-1.0, -1.0], [1.0, 0.2], [1.9, 0.5]])
    expect = [0.5, 0.25, np.sqrt(2.0), 0.2, 0.1]
    assert np.allclose(dist_to_boundary(reg, pts), expect, rtol=1e-14, atol=1e-15)


def test_points_outside_are_refused_or_nan(patch):
    out, _, _ = patch
    reg, sol = out["quadratic"]
    with pytest.raises(ModelError, match="outside"):
        evaluate(reg, sol, [[1.0, 0.5], [3.0, 0.5]])
    u, s, where = evaluate(reg, sol, [[1.0, 0.5], [3.0, 0.5]], check=False)
    assert where.tolist() == [INSIDE, OUTSIDE]
    assert np.all(np.isfinite(u[0])) and np.all(np.isnan(u[1])) and np.all(np.isnan(s[1]))
