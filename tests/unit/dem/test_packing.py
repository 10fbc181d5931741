"""Tests of the disc packing generators in :mod:`bemdem.dem.packing`.

Geometry is checked independently of the module: distances to the boundary by a numpy
point-to-segment formula (or the exact radii of an annulus), inside-ness by an even-odd
crossing count, overlaps and contacts by scipy's k-d tree or a brute-force double loop.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from bemdem.dem.packing import (
    Packing,
    Region2D,
    contact_pairs,
    hexagonal_lattice,
    mean_coordination,
    random_packing,
    spatial_order,
    square_lattice,
)
from bemdem.errors import ModelError

HEX_FRACTION = np.pi / (2.0 * np.sqrt(3.0))


# --------------------------------------------------------------------------- references


def ref_inside_distance(region: Region2D, points: np.ndarray):
    """(inside, distance to the boundary) by brute force, independent of the module."""
    if region.circle is not None:
        cx, cy, rin, rout = region.circle
        r = np.hypot(points[:, 0] - cx, points[:, 1] - cy)
        d = rout - r
        inside = r <= rout
        if rin > 0:
            d = np.minimum(d, r - rin)
            inside &= r >= rin
        return inside, np.abs(d)
    inside = np.zeros(len(points), bool)
    dist = np.full(len(points), np.inf)
    px, py = points[:, 0], points[:, 1]
    for ring in (region.outer, *region.holes):
        a, b = ring, np.roll(ring, -1, axis=0)
        for (ax, ay), (bx, by) in zip(a, b, strict=True):
            crosses = (ay > py) != (by > py)
            with np.errstate(divide="ignore", invalid="ignore"):
                xint = ax + (py - ay) * (bx - ax) / (by - ay)
            inside ^= crosses & (px < xint)
            vx, vy = bx - ax, by - ay
            s = np.clip(((px - ax) * vx + (py - ay) * vy) / (vx * vx + vy * vy), 0, 1)
            dist = np.minimum(dist, np.hypot(ax + s * vx - px, ay + s * vy - py))
    return inside, dist


def brute_pairs(pos, rad, tol):
    n = len(rad)
    out = []
    for i in range(n):
        for j in range(i + 1, n):
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            if np.sqrt(dx * dx + dy * dy) - (rad[i] + rad[j]) <= tol:
                out.append((i, j))
    return np.array(out, dtype=np.int64).reshape(-1, 2)


def max_overlap(p: Packing) -> float:
    """Largest ``r_i + r_j - |x_i - x_j|`` over all pairs (k-d tree), relative to r_min."""
    pairs = cKDTree(p.positions).query_pairs(2.0 * p.radii.max(), output_type="ndarray")
    if len(pairs) == 0:
        return -np.inf
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.hypot(*(p.positions[i] - p.positions[j]).T)
    return float(np.max(p.radii[i] + p.radii[j] - d) / p.radii.min())


def assert_wholly_inside(region: Region2D, p: Packing, tol=1e-12):
    inside, d = ref_inside_distance(region, p.positions)
    assert inside.all()
    assert np.all(d >= p.radii - tol), float(np.min(d - p.radii))


def square_with_hole(w=120.0, h=80.0):
    outer = np.array([[0, 0], [w, 0], [w, h], [0, h]], float)
    hole = np.array([[w / 3, h / 4], [2 * w / 3, h / 4], [2 * w / 3, 3 * h / 4],
                     [w / 3, 3 * h / 4]])
    return Region2D(outer, (hole,))


def star_with_holes():
    """A concave outer polygon (clockwise) with a triangular and a polygonal hole."""
    th = np.linspace(0, 2 * np.pi, 14, endpoint=False)
    rr = np.where(np.arange(14) % 2 == 0, 40.0, 28.0)
    outer = np.column_stack([rr * np.cos(th), rr * np.sin(th)])[::-1]
    tri = np.array([[-12.0, -5.0], [-4.0, -5.0], [-8.0, 4.0]])
    hexa = 6.0 * np.column_stack([np.cos(th[::2]), np.sin(th[::2])]) + [10.0, 5.0]
    return Region2D(outer, (tri, hexa))


REGIONS = {
    "square": lambda: Region2D.rectangle(0.0, 0.0, 100.0, 100.0),
    "annulus": lambda: Region2D.annulus((3.0, -2.0), 15.0, 60.0),
    "hole": square_with_hole,
}


# --------------------------------------------------------------------------- region


def test_region_area_bounds_contains():
    reg = square_with_hole(12.0, 8.0)
    assert reg.area() == pytest.approx(96.0 - 4.0 * 4.0)
    assert reg.bounds() == (0.0, 0.0, 12.0, 8.0)
    pts = np.array([[1.0, 1.0], [6.0, 4.0], [13.0, 1.0], [0.5, 4.0], [3.5, 4.0]])
    assert reg.contains(pts).tolist() == [True, False, False, True, True]
    # margin: distance >= margin inside; negative margin also takes points just outside
    assert reg.contains(pts, 0.75).tolist() == [True, False, False, False, False]
    assert reg.contains(pts, [0.5, 0.5, 0.5, 0.5, 0.5]).tolist() == [True, False, False,
                                                                     True, True]
    assert reg.contains(np.array([[12.5, 1.0], [13.5, 1.0]]), -1.0).tolist() == [True, False]
    assert reg.boundary_distance(pts) == pytest.approx([1.0, 2.0, 1.0, 0.5, 0.5])
    assert reg.contains(np.array([1.0, 1.0])).shape == ()


def test_region_orientation_and_closing_vertex_do_not_matter():
    ccw = np.array([[0, 0], [4, 0], [4, 3], [0, 3]], float)
    a = Region2D(ccw)
    b = Region2D(np.vstack([ccw[::-1], ccw[-1:]]))  # clockwise, first vertex repeated
    assert a.area() == b.area() == pytest.approx(12.0)
    pts = np.random.default_rng(0).uniform(-1, 5, (500, 2))
    assert np.array_equal(a.contains(pts, 0.3), b.contains(pts, 0.3))


def test_single_hole_may_be_given_bare():
    outer = np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float)
    hole = np.array([[1, 1], [3, 1], [3, 3], [1, 3]], float)
    assert Region2D(outer, hole).area() == pytest.approx(12.0)
    assert len(Region2D(outer, [hole]).holes) == 1


def test_annulus_is_exact():
    reg = Region2D.annulus((1.0, 2.0), 3.0, 5.0, segments=16)
    assert reg.area() == pytest.approx(np.pi * 16.0, rel=1e-15)
    assert reg.bounds() == (-4.0, -3.0, 6.0, 7.0)
    # points between the 16-gon and the circle are inside; the radii decide, not the polygon
    r = np.array([3.0, 3.0 + 1e-9, 4.0, 5.0 - 1e-9, 5.0 + 1e-9, 2.999])
    pts = np.column_stack([1.0 + r * np.cos(0.2), 2.0 + r * np.sin(0.2)])
    assert reg.contains(pts).tolist() == [True, True, True, True, False, False]
    assert reg.contains(pts, 0.5).tolist() == [False, False, True, False, False, False]
    disc = Region2D.annulus((0, 0), 0.0, 2.0)
    assert disc.holes == ()
    assert disc.contains(np.array([[0.0, 0.0], [1.5, 0.0]]), 0.5).tolist() == [True, True]


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Region2D(np.array([[0, 0], [1, 1], [2, 2]])), "zero area"),
        (lambda: Region2D.rectangle(0, 0, 0, 1), "zero area"),
        (lambda: Region2D.annulus((0, 0), 2.0, 2.0), "zero area"),
        (lambda: Region2D(np.array([[0, 0], [2, 2], [2, 0], [0, 2]])), "outer polygon is self"),
        (lambda: Region2D(np.array([[0, 0], [4, 0], [4, 4], [0, 4]]),
                          (np.array([[3, 1], [5, 1], [5, 2], [3, 2]]),)), "holes\\[0\\] crosses"),
        (lambda: Region2D(np.array([[0, 0], [4, 0], [4, 4], [0, 4]]),
                          (np.array([[5, 1], [6, 1], [6, 2]]),)), "holes\\[0\\] lies outside"),
        (lambda: Region2D(np.array([[0, 0], [1, 0]])), "at least 3"),
        (lambda: Region2D(np.array([[0, 0], [1, 0], [np.nan, 1]])), "non-finite"),
    ],
)
def test_bad_regions(make, match):
    with pytest.raises(ModelError, match=match):
        make()


# --------------------------------------------------------------------------- lattices


def test_square_lattice_counts_are_exact():
    reg = Region2D.rectangle(0.0, 0.0, 10.0, 5.0)
    p = square_lattice(reg, 0.5)
    assert len(p) == 50 and p.kind == "square"
    xs, ys = np.meshgrid(np.arange(10) + 0.5, np.arange(5) + 0.5)
    assert np.array_equal(p.positions, np.column_stack([xs.ravel(), ys.ravel()]))
    assert np.all(p.radii == 0.5)
    assert p.packing_fraction(reg) == pytest.approx(np.pi / 4)
    # spacing 1.25: floor(10.25 / 1.25) = 8 per row, floor(5.25 / 1.25) = 4 rows
    assert len(square_lattice(reg, 0.5, gap=0.25)) == 32
    # rounding of non-representable spacings does not lose the last row or column
    assert len(square_lattice(Region2D.rectangle(0, 0, 1, 1), 0.1)) == 25
    assert len(square_lattice(Region2D.rectangle(-3.3, 7.1, -2.3, 7.8), 0.05)) == 70
    # an origin off the default shifts the grid
    assert len(square_lattice(reg, 0.5, origin=(0.7, 0.7))) == 9 * 4


def test_hexagonal_lattice_counts_and_neighbours():
    reg = Region2D.rectangle(0.0, 0.0, 10.0, 5.0)
    p = hexagonal_lattice(reg, 0.5)
    # rows y = 0.5 + j sqrt(3)/2 <= 4.5: j = 0..4; even rows 10 discs, odd rows 9
    assert len(p) == 3 * 10 + 2 * 9
    pairs = contact_pairs(p.positions, p.radii, 1e-9)
    d = np.hypot(*(p.positions[pairs[:, 0]] - p.positions[pairs[:, 1]]).T)
    assert d == pytest.approx(1.0, abs=1e-12)
    assert len(contact_pairs(p.positions, p.radii, -1e-9)) == 0
    # gap: neighbours at 2 r + gap
    q = hexagonal_lattice(reg, 0.5, gap=0.1)
    pq = contact_pairs(q.positions, q.radii, 0.1 + 1e-9)
    dq = np.hypot(*(q.positions[pq[:, 0]] - q.positions[pq[:, 1]]).T)
    assert dq == pytest.approx(1.1, abs=1e-12)


def test_hexagonal_lattice_large_box():
    reg = Region2D.rectangle(0.0, 0.0, 200.0, 200.0)
    p = hexagonal_lattice(reg, 0.5)
    phi = p.packing_fraction(reg)
    print(f"\nhexagonal lattice 200 x 200, r = 0.5: n = {len(p)}, fraction = {phi:.4f}")
    assert abs(phi - HEX_FRACTION) < 0.01
    pairs = contact_pairs(p.positions, p.radii, 1e-9)
    z = np.bincount(pairs.ravel(), minlength=len(p))
    interior = reg.boundary_distance(p.positions) > 2.0
    assert np.all(z[interior] == 6)
    assert z.max() == 6
    assert mean_coordination(len(p), pairs) == pytest.approx(6.0, abs=0.05)


@pytest.mark.parametrize("gen", [square_lattice, hexagonal_lattice])
@pytest.mark.parametrize("which", ["star", "annulus", "disc"])
def test_lattices_wholly_inside(gen, which):
    reg = {
        "star": star_with_holes,
        "annulus": lambda: Region2D.annulus((0.3, -0.2), 7.0, 20.0, segments=64),
        "disc": lambda: Region2D.annulus((0.0, 0.0), 0.0, 10.0, segments=32),
    }[which]()
    p = gen(reg, 0.7, gap=0.05)
    assert len(p) > 100
    assert_wholly_inside(reg, p)
    assert max_overlap(p) < 0
    # complete: every site of the same lattice whose disc fits is taken
    x0, y0, x1, y1 = reg.bounds()
    big = gen(Region2D.rectangle(x0 - 2, y0 - 2, x1 + 2, y1 + 2), 0.7, gap=0.05,
              origin=tuple(p.positions[0]))
    inside, d = ref_inside_distance(reg, big.positions)
    fits = inside & (d >= 0.7 + 1e-9)
    assert np.count_nonzero(fits) <= len(p) <= np.count_nonzero(inside & (d >= 0.7 - 1e-9))
    assert len(set(map(tuple, np.round(big.positions[fits], 6)))
               - set(map(tuple, np.round(p.positions, 6)))) == 0


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda r: square_lattice(r, 0.0), "radius = 0.0 must be positive"),
        (lambda r: hexagonal_lattice(r, -1.0), "radius = -1.0 must be positive"),
        (lambda r: square_lattice(r, 0.5, gap=-0.1), "gap = -0.1"),
        (lambda r: square_lattice(r, 3.0), "no disc of radius 3.0 fits"),
        (lambda r: hexagonal_lattice(r, 2.6), "no disc of radius 2.6 fits"),
        (lambda r: square_lattice(r, 0.5, origin=(np.nan, 0)), "origin"),
    ],
)
def test_lattice_errors(call, match):
    with pytest.raises(ModelError, match=match):
        call(Region2D.rectangle(0, 0, 10, 5))


# --------------------------------------------------------------------------- contact pairs


@settings(max_examples=150, deadline=None)
@given(
    n=st.integers(0, 40),
    spread=st.sampled_from([1.0, 10.0, 1000.0]),
    rmax=st.floats(0.0, 2.0),
    tol=st.floats(-1.0, 1.0),
    seed=st.integers(0, 2**32 - 1),
    lattice=st.booleans(),
)
def test_contact_pairs_equal_brute_force(n, spread, rmax, tol, seed, lattice):
    rng = np.random.default_rng(seed)
    if lattice:  # exact touching distances and coincident points
        pos = rng.integers(0, 5, (n, 2)).astype(float)
        rad = rng.integers(0, 3, n) * 0.5
        tol = float(np.round(tol * 2) / 2)
    else:
        pos = rng.uniform(-spread, spread, (n, 2))
        rad = rng.uniform(0.0, rmax, n)
    got = contact_pairs(pos, rad, tol)
    assert got.dtype == np.int64 and got.shape[1] == 2
    assert np.array_equal(got, brute_pairs(pos, rad, tol))


def test_contact_pairs_errors_and_coordination():
    with pytest.raises(ModelError, match="radii"):
        contact_pairs(np.zeros((3, 2)), np.array([1.0, -1.0, 1.0]), 0.0)
    with pytest.raises(ModelError, match="tolerance"):
        contact_pairs(np.zeros((3, 2)), np.ones(3), np.nan)
    pairs = contact_pairs(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), np.full(3, 0.5), 0.0)
    assert pairs.tolist() == [[0, 1], [1, 2]]
    assert mean_coordination(3, pairs) == pytest.approx(4.0 / 3.0)
    with pytest.raises(ModelError, match="n = 0"):
        mean_coordination(0, pairs)


def test_spatial_order_is_a_cell_sort_permutation():
    rng = np.random.default_rng(3)
    pos = rng.uniform(-5.0, 20.0, (5000, 2))
    order = spatial_order(pos, 1.5)
    assert order.dtype == np.int64
    assert np.array_equal(np.sort(order), np.arange(len(pos)))
    c = np.floor((pos[order] - pos.min(axis=0)) / 1.5)
    key = c[:, 1] * 1e6 + c[:, 0]
    assert np.all(np.diff(key) >= 0)
    assert spatial_order(np.zeros((0, 2)), 1.0).size == 0
    with pytest.raises(ModelError, match="cell_size"):
        spatial_order(pos, 0.0)


# --------------------------------------------------------------------------- random packing


def check_random(reg, p, r_min, r_max, phi_min=0.8, z_min=3.5):
    assert p.kind == "random"
    assert p.positions.shape == (len(p), 2) and p.positions.dtype == np.float64
    assert np.all((p.radii >= r_min) & (p.radii <= r_max))
    assert_wholly_inside(reg, p)
    assert max_overlap(p) <= 1e-6
    phi = p.packing_fraction(reg)
    pairs = contact_pairs(p.positions, p.radii, 0.05 * r_min)
    z = mean_coordination(len(p), pairs)
    assert phi >= phi_min, phi
    assert z >= z_min, z
    return phi, z


@pytest.mark.parametrize("which", sorted(REGIONS))
@pytest.mark.parametrize("ratio", [1.5, 2.0])
def test_random_packing_dense_and_bonded(which, ratio):
    reg = REGIONS[which]()
    r_min, r_max = 0.5, 0.5 * ratio
    p = random_packing(reg, r_min, r_max, seed=7)
    phi, z = check_random(reg, p, r_min, r_max)
    # uniform radii: the mean within 4 standard errors of (r_min + r_max) / 2
    se = (r_max - r_min) / np.sqrt(12.0 * len(p))
    assert abs(p.radii.mean() - 0.5 * (r_min + r_max)) < 4 * se
    print(f"\nrandom {which}, r in [{r_min}, {r_max}]: n = {len(p)}, fraction = {phi:.4f}, "
          f"coordination = {z:.3f}")


def test_random_packing_concave_region_with_holes_and_equal_radii():
    reg = star_with_holes()
    p = random_packing(reg, 0.4, 0.8, seed=1)
    check_random(reg, p, 0.4, 0.8, phi_min=0.78)
    q = random_packing(Region2D.rectangle(0, 0, 40, 40), 0.5, 0.5, seed=2)
    phi, z = check_random(Region2D.rectangle(0, 0, 40, 40), q, 0.5, 0.5, phi_min=0.85, z_min=5)
    print(f"\nrandom equal radii 40 x 40: fraction = {phi:.4f}, coordination = {z:.3f}")


def test_random_packing_is_deterministic():
    reg = Region2D.annulus((0.0, 0.0), 5.0, 25.0)
    a = random_packing(reg, 0.5, 1.0, seed=11)
    b = random_packing(reg, 0.5, 1.0, seed=11)
    c = random_packing(reg, 0.5, 1.0, seed=12)
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.radii, b.radii)
    assert len(a) != len(c) or not np.array_equal(a.radii, c.radii)
    # the order is the spatial order
    assert np.array_equal(spatial_order(a.positions, 2.0), np.arange(len(a)))


def test_random_packing_20k_correct():
    reg = Region2D.rectangle(0.0, 0.0, 220.0, 220.0)
    t = time.perf_counter()
    p = random_packing(reg, 0.5, 1.0, seed=0)
    dt = time.perf_counter() - t
    assert len(p) >= 20_000
    phi, z = check_random(reg, p, 0.5, 1.0, phi_min=0.81, z_min=4.0)
    print(f"\nrandom 220 x 220, r in [0.5, 1]: n = {len(p)} in {dt:.2f} s, fraction = "
          f"{phi:.4f}, coordination = {z:.3f}")


def test_random_packing_100k_timing():
    """Measured and printed, not asserted (run with -s to see it)."""
    reg = Region2D.rectangle(0.0, 0.0, 475.0, 475.0)
    random_packing(Region2D.rectangle(0, 0, 10, 10), 0.5, 1.0)  # compiled
    t = time.perf_counter()
    p = random_packing(reg, 0.5, 1.0, seed=0)
    dt = time.perf_counter() - t
    t = time.perf_counter()
    pairs = contact_pairs(p.positions, p.radii, 0.025)
    dt_pairs = time.perf_counter() - t
    print(f"\nrandom 475 x 475: {len(p)} discs in {dt:.2f} s; contact_pairs {dt_pairs:.3f} s; "
          f"fraction = {p.packing_fraction(reg):.4f}, "
          f"coordination = {mean_coordination(len(p), pairs):.3f}")
    assert len(p) >= 100_000


def test_random_packing_small_regions():
    # no room for the three seed discs, but one disc fits
    one = random_packing(Region2D.rectangle(0, 0, 3, 3), 1.0, 1.4)
    assert len(one) >= 1
    assert_wholly_inside(Region2D.rectangle(0, 0, 3, 3), one)
    # a strip two to three discs wide
    strip = Region2D.rectangle(0, 0, 60, 3)
    p = random_packing(strip, 0.5, 1.0)
    assert_wholly_inside(strip, p)
    assert max_overlap(p) <= 1e-6
    assert p.packing_fraction(strip) > 0.6


@pytest.mark.parametrize(
    "args, match",
    [
        ((0.0, 1.0), "r_min = 0.0 must be positive"),
        ((0.5, -1.0), "r_max = -1.0 must be positive"),
        ((1.0, 0.5), "r_min = 1.0 exceeds r_max = 0.5"),
        ((np.nan, 1.0), "r_min = nan"),
        ((6.0, 7.0), "no disc with radius in \\[6.0, 7.0\\] fits"),
    ],
)
def test_random_packing_errors(args, match):
    with pytest.raises(ModelError, match=match):
        random_packing(Region2D.rectangle(0, 0, 10, 5), *args)


def test_random_packing_target_fraction():
    reg = Region2D.rectangle(0, 0, 40, 40)
    p = random_packing(reg, 0.5, 1.0, target_fraction=0.75)
    assert p.packing_fraction(reg) >= 0.75
    with pytest.raises(ModelError, match="below target_fraction = 0.95"):
        random_packing(reg, 0.5, 1.0, target_fraction=0.95)
    with pytest.raises(ModelError, match="target_fraction = 1.5"):
        random_packing(reg, 0.5, 1.0, target_fraction=1.5)
