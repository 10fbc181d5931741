"""field_grid: a triangulated sample of the region for plots and VTK."""

import numpy as np
import pytest

from bemdem.bem.interior import INSIDE, OUTSIDE, classify_points
from bemdem.bem.sampling import field_grid
from conftest import circle, polygon, region

RECT = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]
L_SHAPE = [[0, 0], [2, 0], [2, 2], [1, 2], [1, 1], [0, 1]]


def _areas(pts, tri):
    P = pts[tri]
    return 0.5 * ((P[:, 1, 0] - P[:, 0, 0]) * (P[:, 2, 1] - P[:, 0, 1])
                  - (P[:, 2, 0] - P[:, 0, 0]) * (P[:, 1, 1] - P[:, 0, 1]))


def _poly_area(v):
    x, y = v[:, 0], v[:, 1]
    return 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


CASES = {
    "rectangle": (lambda: region([polygon(RECT, "abcd", size=0.2)]), 2.0, 2.0),
    "L-shape": (lambda: region([polygon(L_SHAPE, "abcdef", size=0.2)]), 3.0, 4.0),
    "holed": (lambda: region([polygon(RECT, "abcd", size=0.2),
                              circle((1.0, 0.5), 0.3, "h", size=0.1)]), None, 2.0),
    "infinite": (lambda: region([circle((0.0, 0.0), 1.0, "w", size=0.2)], infinite=True),
                 None, 36.0),
}


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("n_points", [400, 2500])
def test_field_grid(case, n_points):
    make, area, box = CASES[case]
    reg = make()
    m = reg.mesh
    pts, tri = field_grid(reg, n_points)
    assert tri.dtype == np.int64 and tri.ndim == 2 and tri.shape[1] == 3
    assert np.array_equal(pts[:m.n_nodes], m.nodes)  # boundary nodes first
    grid = pts[m.n_nodes:]
    where = classify_points(reg, pts)
    assert np.all(where != OUTSIDE)
    assert np.all(classify_points(reg, grid) == INSIDE)
    # every point is used, every triangle is proper (counter-clockwise, non-degenerate)
    # and lies in the region
    assert np.array_equal(np.unique(tri), np.arange(pts.shape[0]))
    ar = _areas(pts, tri)
    h = np.sqrt(box / n_points)
    assert ar.min() > 1e-3 * h * h
    assert np.all(classify_points(reg, pts[tri].mean(axis=1)) == INSIDE)
    # the triangles tile the region: for polygons exactly; with curves, the domain between
    # the hull and the discretised holes, less slivers at the curved walls
    if case == "infinite":
        hole = _poly_area(m.nodes)
        area = box - hole
    elif case == "holed":
        hole_nodes = np.unique(m.conn[m.elem_curve == 1])  # numbered along the curve
        area = 2.0 - _poly_area(m.nodes[hole_nodes[hole_nodes >= 0]])
    assert ar.sum() <= area * (1 + 1e-12)
    assert ar.sum() > area * (0.995 if case in ("infinite", "holed") else 1 - 1e-12)
    # about n_points grid points over the sampled box ((nx + 1)(ny + 1) of them, a little
    # more), in proportion to the region's area, less those within h/4 of the boundary
    assert 0.8 * n_points * area / box < grid.shape[0] < 1.2 * n_points * area / box
