"""FEM-zone meshes: polygon meshes, mesh files, boundary look-ups, annulus sectors."""

import sys

import meshio
import numpy as np
import pytest

from bemdem.bem.mesh import CurveSpec, build_mesh
from bemdem.elastic import Elastic
from bemdem.errors import ModelError
from bemdem.fem.explicit import FemModel
from bemdem.fem.mesh import (
    FemMesh,
    annulus_mesh,
    boundary_edges,
    nodes_on_circle,
    nodes_on_segment,
    polygon_mesh,
    read_mesh,
    rectangle_mesh,
)


def shoelace(v):
    v = np.asarray(v, float)
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def rotated_rectangle(w, h, angle, origin=(0.3, -1.2)):
    c, s = np.cos(angle), np.sin(angle)
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], float)
    return np.asarray(origin) + corners @ np.array([[c, s], [-s, c]])


QUADS = {
    "rectangle": np.array([[0, 0], [2, 0], [2, 1], [0, 1]], float),
    "rotated rectangle": rotated_rectangle(2.0, 0.7, 0.6),
    "rotated rectangle, steep": rotated_rectangle(1.3, 0.4, 2.5),
    "trapezoid": np.array([[0, 0], [3, 0], [2.2, 1.1], [0.5, 1.1]], float),
    "convex quad": np.array([[0.1, -0.2], [2.3, 0.4], [1.9, 1.7], [-0.4, 1.1]], float),
}


def edge_nodes_ok(mesh, a, b, n):
    """The edge a -> b carries exactly n + 1 nodes, equally spaced, as the BEM puts them."""
    ids = nodes_on_segment(mesh, a, b)
    assert len(ids) == n + 1
    a, b = np.asarray(a, float), np.asarray(b, float)
    expected = a + (np.arange(n + 1) / n)[:, None] * (b - a)
    L = np.linalg.norm(b - a)
    assert np.abs(mesh.nodes[ids] - expected).max() <= 1e-14 * L
    steps = np.linalg.norm(np.diff(mesh.nodes[ids], axis=0), axis=1)
    assert np.allclose(steps, L / n, rtol=1e-12, atol=0)


# --------------------------------------------------------------------------- structured


@pytest.mark.parametrize("name", list(QUADS))
@pytest.mark.parametrize("kind", ["quad4", "tri3"])
@pytest.mark.parametrize("reverse", [False, True])
def test_convex_quadrilateral_mesh_covers_the_area_with_ccw_elements(name, kind, reverse):
    v = QUADS[name][::-1] if reverse else QUADS[name]
    m = polygon_mesh(v, 0.23, kind)
    assert m.kind == kind and m.elements.shape[1] == (4 if kind == "quad4" else 3)
    a = m.areas()
    assert a.min() > 0
    assert abs(a.sum() - abs(shoelace(v))) <= 1e-12 * abs(shoelace(v))
    # structured: every node is used, and the boundary is the polygon's 4 edges
    assert np.array_equal(np.unique(m.elements), np.arange(len(m.nodes)))
    nb = sum(len(nodes_on_segment(m, v[i], v[(i + 1) % 4])) - 1 for i in range(4))
    assert nb == len(boundary_edges(m))


def test_default_divisions_take_the_larger_count_of_opposite_edges():
    v = QUADS["trapezoid"]  # edges 3, 1.36, 1.7, 1.2 long
    size = 0.5
    m = polygon_mesh(v, size)
    L = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
    auto = [int(np.ceil(x / size - 1e-9)) for x in L]
    n0, n1 = max(auto[0], auto[2]), max(auto[1], auto[3])
    assert (n0, n1) == (6, 3)
    for i, n in enumerate([n0, n1, n0, n1]):
        edge_nodes_ok(m, v[i], v[(i + 1) % 4], n)
    assert len(m.elements) == n0 * n1


@pytest.mark.parametrize("kind", ["quad4", "tri3"])
def test_given_divisions_are_respected_with_equally_spaced_edge_nodes(kind):
    v = QUADS["convex quad"]
    m = polygon_mesh(v, 1.0, kind, divisions=[7, 3, 7, 3])
    for i, n in enumerate([7, 3, 7, 3]):
        edge_nodes_ok(m, v[i], v[(i + 1) % 4], n)
    assert len(m.elements) == 21 * (1 if kind == "quad4" else 2)
    assert len(m.nodes) == 8 * 4


def test_rectangle_edges_match_the_bem_nodes_exactly():
    """Same count and spacing as build_mesh gives the rectangle's linear elements."""
    v = rotated_rectangle(2.0, 0.7, 0.6)
    size = 0.25
    spec = CurveSpec("polygon", ("a", "b", "c", "d"), "linear", size, vertices=v)
    bem = build_mesh([spec], infinite=False)
    m = polygon_mesh(v, size)
    for i in range(4):
        ids = nodes_on_segment(m, v[i], v[(i + 1) % 4])
        name = bem.names.index("abcd"[i])
        on_edge = np.unique(bem.conn[bem.elem_name == name][:, :2])
        assert len(ids) == len(on_edge)
    # every BEM node is an FEM node, to rounding
    d = np.linalg.norm(bem.nodes[:, None, :] - m.nodes[None, :, :], axis=2).min(axis=1)
    assert d.max() <= 1e-14 * 2.0


def test_unequal_opposite_divisions_name_the_edges():
    with pytest.raises(ModelError, match=r"opposite edges 1 and 3 .* 4 and 5 divisions"):
        polygon_mesh(QUADS["rectangle"], 0.1, divisions=[6, 4, 6, 5])
    with pytest.raises(ModelError, match=r"opposite edges 0 and 2"):
        polygon_mesh(QUADS["rectangle"], 0.1, divisions=[6, 4, 5, 4])


@pytest.mark.parametrize("bad, match", [
    ([[0, 0], [1, 0]], "at least 3 vertices"),
    ([[0, 0], [1, 0], [1, 0], [0, 1]], "edge 1 .* zero length"),
    ([[0, 0], [1, 1], [1, 0], [0, 1]], "intersects itself"),
    ([[0, 0], [1, 0], [2, 0]], "zero area"),
    ([[0, 0], [1, 0], [np.nan, 1]], "finite"),
])
def test_bad_polygons_are_refused(bad, match):
    with pytest.raises(ModelError, match=match):
        polygon_mesh(bad, 0.1)


def test_bad_arguments_are_refused():
    with pytest.raises(ModelError, match="size must be a positive number"):
        polygon_mesh(QUADS["rectangle"], 0.0)
    with pytest.raises(ModelError, match="quad4 or tri3"):
        polygon_mesh(QUADS["rectangle"], 0.1, "quad8")
    with pytest.raises(ModelError, match="4 positive integers"):
        polygon_mesh(QUADS["rectangle"], 0.1, divisions=[2, 2, 2])
    with pytest.raises(ModelError, match="4 positive integers"):
        polygon_mesh(QUADS["rectangle"], 0.1, divisions=[2, 0, 2, 0])


# --------------------------------------------------------------------------- physics


@pytest.mark.parametrize("kind", ["quad4", "tri3"])
@pytest.mark.parametrize("name", ["rotated rectangle", "convex quad"])
def test_uniform_strain_patch_test_on_a_transfinite_mesh(kind, name):
    """u = E x with a constant strain E: zero force at interior nodes, exact stress."""
    v = QUADS[name]
    m = polygon_mesh(v, 0.2, kind)
    mat = Elastic(3e9, 0.27, "strain")
    f = FemModel(m, mat, 2500.0)
    ex, ey, exy = 1e-3, -4e-4, 3e-4  # exy: tensor shear strain (gamma = 2 exy)
    E = np.array([[ex, exy], [exy, ey]])
    f.u[:] = m.nodes @ E.T
    F = f.internal_forces()
    on_boundary = np.unique(boundary_edges(m))
    inner = np.setdiff1d(np.arange(len(m.nodes)), on_boundary)
    assert len(inner) > 10
    assert np.abs(F[inner]).max() <= 1e-9 * np.abs(F).max()
    assert np.allclose(f.stresses(), mat.stress(ex, ey, exy), rtol=1e-10)


# --------------------------------------------------------------------------- files


def test_meshio_round_trip_reorients_a_clockwise_element(tmp_path):
    m = polygon_mesh(QUADS["convex quad"], 0.5)
    cells = m.elements.copy()
    cells[3] = cells[3, ::-1]  # one element written clockwise
    pts = np.column_stack([m.nodes, np.zeros(len(m.nodes))])
    path = tmp_path / "zone.vtu"
    meshio.write(path, meshio.Mesh(pts, [("quad", cells)]))
    r = read_mesh(path)
    assert r.kind == "quad4"
    assert np.array_equal(r.nodes, m.nodes)
    assert r.areas().min() > 0
    assert np.array_equal(np.delete(r.elements, 3, axis=0), np.delete(m.elements, 3, axis=0))
    # the reversed element comes back counter-clockwise, on the same nodes
    assert sorted(r.elements[3]) == sorted(m.elements[3])
    assert r.areas()[3] == pytest.approx(m.areas()[3], rel=1e-14)


def test_gmsh_format_file_with_line_cells_and_an_unused_point(tmp_path):
    m = polygon_mesh(QUADS["trapezoid"], 0.6, "tri3")
    # an extra point that no element uses, and boundary line cells (as gmsh writes them)
    pts = np.vstack([np.column_stack([m.nodes, np.zeros(len(m.nodes))]), [[9.0, 9.0, 0.0]]])
    lines = boundary_edges(m)
    path = tmp_path / "zone.msh"
    meshio.write(path, meshio.Mesh(pts, [("line", lines), ("triangle", m.elements)]),
                 file_format="gmsh22", binary=False)
    r = read_mesh(path)
    assert r.kind == "tri3"
    assert np.allclose(r.nodes, m.nodes, rtol=0, atol=1e-15 * 3)
    assert np.array_equal(r.elements, m.elements)


def test_mesh_file_with_neither_quads_nor_triangles_names_its_cells(tmp_path):
    path = tmp_path / "lines.vtu"
    meshio.write(path, meshio.Mesh(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.0]]),
                                   [("line", np.array([[0, 1], [1, 2]]))]))
    with pytest.raises(ModelError, match=r"no quad or triangle cells \(found: line\)"):
        read_mesh(path)


def test_mesh_file_mixing_quads_and_triangles_is_refused(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0.5, 0]], float)
    path = tmp_path / "mixed.vtu"
    meshio.write(path, meshio.Mesh(pts, [("quad", np.array([[0, 1, 2, 3]])),
                                         ("triangle", np.array([[1, 4, 2]]))]))
    with pytest.raises(ModelError, match=r"mixes quad and triangle cells \(found: quad, "
                                         r"triangle\)"):
        read_mesh(path)


def test_non_planar_mesh_file_is_refused(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.2], [0, 1, 0]], float)
    path = tmp_path / "bent.vtu"
    meshio.write(path, meshio.Mesh(pts, [("quad", np.array([[0, 1, 2, 3]]))]))
    with pytest.raises(ModelError, match="not a plane mesh: z runs from 0 to 0.2"):
        read_mesh(path)


def test_constant_z_is_dropped(tmp_path):
    pts = np.array([[0, 0, 5], [1, 0, 5], [1, 1, 5], [0, 1, 5]], float)
    path = tmp_path / "lifted.vtu"
    meshio.write(path, meshio.Mesh(pts, [("quad", np.array([[0, 1, 2, 3]]))]))
    r = read_mesh(path)
    assert r.nodes.shape == (4, 2) and r.areas()[0] == pytest.approx(1.0, rel=1e-15)


def test_zero_area_element_is_named(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0]], float)
    path = tmp_path / "flat.vtu"
    meshio.write(path, meshio.Mesh(pts, [("triangle", np.array([[0, 1, 2], [0, 2, 3],
                                                                [0, 1, 4]]))]))
    with pytest.raises(ModelError, match=r"element 2 \(nodes \[0, 1, 4\]\) has zero area"):
        read_mesh(path)


def test_missing_mesh_file(tmp_path):
    with pytest.raises(ModelError, match="no mesh file"):
        read_mesh(tmp_path / "nope.msh")


# --------------------------------------------------------------------------- look-ups


@pytest.mark.parametrize("kind", ["quad4", "tri3"])
@pytest.mark.parametrize("nx, ny", [(1, 1), (4, 3), (7, 2)])
def test_boundary_edges_of_a_structured_mesh(kind, nx, ny):
    m = rectangle_mesh(0, 0, nx, ny, 1.0, kind)
    e = boundary_edges(m)
    assert e.shape == (2 * (nx + ny), 2)
    assert len({frozenset(x) for x in e.tolist()}) == len(e)  # each edge once
    x = m.nodes
    on_box = ((np.isclose(x[e, 0], 0) | np.isclose(x[e, 0], nx)).all(axis=1)
              | (np.isclose(x[e, 1], 0) | np.isclose(x[e, 1], ny)).all(axis=1))
    assert on_box.all()
    # counter-clockwise sense: the edges' shoelace sum is the area
    a, b = x[e[:, 0]], x[e[:, 1]]
    assert 0.5 * np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]) == pytest.approx(nx * ny)


def test_nodes_on_segment_are_ordered_from_a_to_b():
    m = rectangle_mesh(0, 0, 2, 1, 0.25)
    ids = nodes_on_segment(m, (2, 1), (2, 0))
    assert np.allclose(m.nodes[ids], np.column_stack([np.full(5, 2.0),
                                                      np.linspace(1, 0, 5)]))
    assert np.array_equal(nodes_on_segment(m, (2, 0), (2, 1)), ids[::-1])
    # a part of an edge, and the diagonal of the grid
    assert np.allclose(m.nodes[nodes_on_segment(m, (0.5, 0), (1.5, 0)), 0],
                       [0.5, 0.75, 1.0, 1.25, 1.5])
    diag = nodes_on_segment(m, (0, 0), (1, 1))
    assert np.allclose(m.nodes[diag], np.linspace(0, 1, 5)[:, None] * [1, 1])
    # the tolerance: nodes 0.01 off the segment are found only with a wider one
    m.nodes[ids[2], 0] += 0.01
    assert len(nodes_on_segment(m, (2, 1), (2, 0))) == 4
    assert len(nodes_on_segment(m, (2, 1), (2, 0), tol=0.011)) == 5
    with pytest.raises(ModelError, match="zero length"):
        nodes_on_segment(m, (1, 1), (1, 1))


def test_nodes_on_circle_are_ordered_counter_clockwise_from_angle_zero():
    c = (1.0, -2.0)
    m = annulus_mesh(c, 0.5, 1.5, 0.25, "quad4", sectors=12)
    for r in (0.5, 1.5):
        ids = nodes_on_circle(m, c, r)
        assert len(ids) == 12
        p = m.nodes[ids] - c
        ang = np.arctan2(p[:, 1], p[:, 0])
        assert np.allclose(np.mod(ang, 2 * np.pi), 2 * np.pi * np.arange(12) / 12,
                           atol=1e-12)
    # a node just below angle 0 comes first, not last
    m.nodes[nodes_on_circle(m, c, 1.5)[0]] = np.asarray(c) + 1.5 * np.array(
        [np.cos(-1e-13), np.sin(-1e-13)])
    ids = nodes_on_circle(m, c, 1.5)
    assert m.nodes[ids[0], 1] < c[1] and m.nodes[ids[1], 1] > c[1]
    with pytest.raises(ModelError, match="radius must be positive"):
        nodes_on_circle(m, c, 0.0)


# --------------------------------------------------------------------------- annulus


@pytest.mark.parametrize("kind", ["quad4", "tri3"])
@pytest.mark.parametrize("infinite", [False, True])
def test_annulus_sectors_match_a_bem_circle_exactly(kind, infinite):
    """sectors = n puts the ring nodes where build_mesh puts a circle of n linear
    elements (a hole in an infinite region runs clockwise: same nodes, reversed order)."""
    c, r, n = (0.4, -0.3), 0.8, 20
    m = annulus_mesh(c, r, 2.0, 0.3, kind, sectors=n)
    spec = CurveSpec("circle", ("hole",), "linear", 2 * np.pi * r / n, center=c, radius=r)
    bem = build_mesh([spec], infinite=infinite)
    assert len(bem.nodes) == n
    ring = m.nodes[nodes_on_circle(m, c, r)]
    if not infinite:
        assert np.array_equal(ring, bem.nodes)  # bit for bit
    else:
        assert np.allclose(ring, np.roll(bem.nodes[::-1], 1, axis=0), rtol=0, atol=1e-15)
    assert m.areas().min() > 0
    area = np.pi * (2.0**2 - r**2)
    polygon_area = 0.5 * n * np.sin(2 * np.pi / n) * (2.0**2 - r**2)
    assert m.areas().sum() == pytest.approx(polygon_area, rel=1e-12)
    assert m.areas().sum() < area


def test_annulus_default_is_unchanged_and_bad_sectors_are_refused():
    m = annulus_mesh((0, 0), 1.0, 3.0, 0.5)
    nt = max(8, int(np.ceil(2 * np.pi * 3.0 / 0.5 - 1e-9)))
    assert len(nodes_on_circle(m, (0, 0), 1.0)) == nt
    assert np.array_equal(annulus_mesh((0, 0), 1.0, 3.0, 0.5, sectors=nt).nodes, m.nodes)
    for bad in (2, 0, 4.5, True):
        with pytest.raises(ModelError, match="sectors must be an integer >= 3"):
            annulus_mesh((0, 0), 1.0, 3.0, 0.5, sectors=bad)


# --------------------------------------------------------------------------- gmsh


L_SHAPE = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)
TRIANGLE = np.array([[0, 0], [1.2, 0.1], [0.4, 0.9]], float)


def test_without_gmsh_other_polygons_ask_for_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "gmsh", None)  # import gmsh -> ImportError
    with pytest.raises(ModelError, match=r"polygon of 6 vertices .* needs gmsh "
                                         r"\(`pip install gmsh`\) or a mesh file"):
        polygon_mesh(L_SHAPE, 0.25)
    with pytest.raises(ModelError, match="polygon of 4 vertices"):  # non-convex quad
        polygon_mesh([[0, 0], [2, 0.5], [0, 2], [0.6, 0.7]], 0.25)
    # convex quadrilaterals need no gmsh
    assert polygon_mesh(QUADS["trapezoid"], 0.25).areas().min() > 0


@pytest.mark.parametrize("kind", ["quad4", "tri3"])
@pytest.mark.parametrize("shape, divisions", [
    ("L", [8, 4, 4, 4, 4, 8]),
    ("L", None),
    ("triangle", [6, 8, 6]),
    ("triangle", [4, 6, 4]),
])
def test_gmsh_polygons_have_exact_area_and_the_asked_edge_nodes(kind, shape, divisions):
    pytest.importorskip("gmsh")
    v = L_SHAPE if shape == "L" else TRIANGLE
    size = 0.25
    m = polygon_mesh(v, size, kind, divisions=divisions)
    assert m.kind == kind and m.elements.shape[1] == (4 if kind == "quad4" else 3)
    a = m.areas()
    assert a.min() > 0
    assert abs(a.sum() - shoelace(v)) <= 1e-12 * shoelace(v)
    k = len(v)
    L = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
    n = divisions or [max(1, int(np.ceil(x / size - 1e-9))) for x in L]
    for i in range(k):
        edge_nodes_ok(m, v[i], v[(i + 1) % k], n[i])
    assert len(boundary_edges(m)) == sum(n)
    if kind == "quad4":  # convex quads: every corner turns left
        x = m.nodes[m.elements]
        e = np.roll(x, -1, axis=1) - x
        en = np.roll(e, -1, axis=1)
        assert (e[:, :, 0] * en[:, :, 1] - e[:, :, 1] * en[:, :, 0]).min() > 0


def test_gmsh_clockwise_polygon_gives_ccw_elements():
    pytest.importorskip("gmsh")
    m = polygon_mesh(L_SHAPE[::-1], 0.25, "quad4")
    assert m.areas().min() > 0
    assert m.areas().sum() == pytest.approx(3.0, rel=1e-12)


def test_gmsh_quad4_needs_an_even_number_of_boundary_divisions():
    pytest.importorskip("gmsh")
    with pytest.raises(ModelError, match=r"even number of boundary divisions; divisions "
                                         r"\[3, 4, 4\] add up to 11"):
        polygon_mesh(TRIANGLE, 0.3, "quad4", divisions=[3, 4, 4])
    # tri3 takes any counts
    m = polygon_mesh(TRIANGLE, 0.3, "tri3", divisions=[3, 4, 4])
    assert len(boundary_edges(m)) == 11


def test_gmsh_quad4_default_odd_total_gets_one_more_division_on_the_coarsest_edge():
    pytest.importorskip("gmsh")
    v = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2.2], [0, 2.2]], float)
    size = 0.3
    L = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
    auto = [int(np.ceil(x / size - 1e-9)) for x in L]
    assert sum(auto) % 2 == 1
    bump = int(np.argmax(L / np.asarray(auto)))
    m = polygon_mesh(v, size, "quad4")
    got = [len(nodes_on_segment(m, v[i], v[(i + 1) % 6])) - 1 for i in range(6)]
    assert got == [n + (i == bump) for i, n in enumerate(auto)]
    assert m.areas().min() > 0


def test_gmsh_mesh_runs_the_patch_test():
    pytest.importorskip("gmsh")
    for kind in ("quad4", "tri3"):
        m = polygon_mesh(L_SHAPE, 0.25, kind)
        mat = Elastic(1e9, 0.3, "stress")
        f = FemModel(m, mat, 2000.0)
        f.u[:] = np.column_stack([1e-3 * m.nodes[:, 0] + 2e-4 * m.nodes[:, 1],
                                  -3e-4 * m.nodes[:, 1] + 2e-4 * m.nodes[:, 0]])
        F = f.internal_forces()
        inner = np.setdiff1d(np.arange(len(m.nodes)), np.unique(boundary_edges(m)))
        assert np.abs(F[inner]).max() <= 1e-9 * np.abs(F).max()


def test_femmesh_is_unchanged():
    m = FemMesh(np.array([[0, 0], [1, 0], [0, 1.0]]), np.array([[0, 1, 2]]), "tri3")
    assert m.areas()[0] == pytest.approx(0.5)
