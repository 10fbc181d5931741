"""Boundary meshes: element counts and sizes, orientation, traction nodes, circles, names."""

import numpy as np
import pytest

from bemdem.bem.mesh import CurveSpec, build_mesh, signed_area
from bemdem.bem.region import element_geometry
from bemdem.errors import GeometryError
from conftest import circle, observed_order, polygon

RECT = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]  # counter-clockwise
NAMES = ("bottom", "right", "top", "left")


def _curve_nodes(mesh, curve):
    """The nodes of one curve in their order along it."""
    els = np.flatnonzero(mesh.elem_curve == curve)
    return mesh.nodes[mesh.conn[els, 0]]


def _midpoints(mesh):
    x, _, _, n = element_geometry(mesh, np.arange(mesh.n_elements), np.zeros(mesh.n_elements))
    return x, n


def test_signed_area_shoelace():
    assert signed_area(np.array(RECT)) == pytest.approx(2.0, abs=1e-15)
    assert signed_area(np.array(RECT[::-1])) == pytest.approx(-2.0, abs=1e-15)
    th = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    hexagon = np.column_stack([np.cos(th), np.sin(th)])
    assert signed_area(hexagon) == pytest.approx(1.5 * np.sqrt(3), abs=1e-14)


@pytest.mark.parametrize("element, per_el", [("linear", 1), ("quadratic", 2)])
def test_polygon_counts_and_lengths(element, per_el):
    """Edge of length L, size h: ceil(L / h) equal elements; nodes per element 1 or 2
    (shared along the curve); traction nodes one more per edge (split at each corner)."""
    mesh = build_mesh([polygon(RECT, NAMES, element, 0.3)], False)
    n_edge = {"bottom": 7, "right": 4, "top": 7, "left": 4}  # ceil(2/0.3), ceil(1/0.3)
    n_el = sum(n_edge.values())
    assert mesh.n_elements == n_el
    assert mesh.n_nodes == per_el * n_el
    assert mesh.n_tnodes == per_el * n_el + 4
    assert np.all(mesh.nen == per_el + 1)
    lengths = mesh.element_lengths()
    for name, k in n_edge.items():
        els = mesh.elements_named([name])
        assert els.size == k
        edge_len = 2.0 if name in ("bottom", "top") else 1.0
        assert np.allclose(lengths[els], edge_len / k, rtol=1e-14)
    assert lengths.sum() == pytest.approx(6.0, rel=1e-14)
    if element == "quadratic":  # mid node halfway between the end nodes (straight edge)
        c = mesh.conn
        assert np.allclose(mesh.nodes[c[:, 1]], 0.5 * (mesh.nodes[c[:, 0]] + mesh.nodes[c[:, 2]]),
                           rtol=0, atol=1e-15)
    else:
        assert np.all(mesh.conn[:, 2] == -1) and np.all(mesh.tconn[:, 2] == -1)


def test_size_dividing_the_edge_exactly_gives_no_extra_element():
    """1 / 0.1 is 10.000000000000002 in floating point: still 10 elements."""
    mesh = build_mesh([polygon([[0, 0], [1, 0], [1, 1], [0, 1]], "abcd", "linear", 0.1)], False)
    assert mesh.n_elements == 40
    mesh = build_mesh([polygon([[0, 0], [1, 0], [1, 1], [0, 1]], "abcd", "linear", 0.25)], False)
    assert mesh.n_elements == 16


def test_divisions_override_the_size():
    spec = CurveSpec("polygon", NAMES, "quadratic", 0.3, vertices=np.array(RECT),
                     divisions=(("bottom", 3), ("left", 5)))
    mesh = build_mesh([spec], False)
    assert mesh.elements_named(["bottom"]).size == 3
    assert mesh.elements_named(["left"]).size == 5
    assert mesh.elements_named(["top"]).size == 7
    assert np.allclose(mesh.element_lengths()[mesh.elements_named(["bottom"])], 2 / 3)


def test_divisions_survive_reorientation():
    spec = CurveSpec("polygon", NAMES, "quadratic", 0.3, vertices=np.array(RECT[::-1]),
                     divisions=(("bottom", 3),))
    mesh = build_mesh([spec], False)
    assert mesh.notes  # reversed
    assert mesh.elements_named(["bottom"]).size == 3


def test_automatic_size_is_noted():
    mesh = build_mesh([CurveSpec("polygon", NAMES, "linear", None, vertices=np.array(RECT))],
                      False)
    assert mesh.element_lengths().max() <= 6.0 / 64 * (1 + 1e-12)
    assert any("element size chosen" in n for n in mesh.notes)


@pytest.mark.parametrize("element", ["linear", "quadratic"])
def test_clockwise_outer_polygon_is_reversed_and_noted(element):
    """Vertices given clockwise for a finite region: the curve is turned counter-clockwise,
    the edge names stay with their geometric edges, and the normals point outward."""
    cw = RECT[::-1]  # edges: (0,1)-(2,1) top, (2,1)-(2,0) right, (2,0)-(0,0) bottom, left
    names = ("top", "right", "bottom", "left")
    mesh = build_mesh([polygon(cw, names, element, 0.25)], False)
    assert len(mesh.notes) == 1 and "reversed" in mesh.notes[0]
    assert "counter-clockwise" in mesh.notes[0]
    assert signed_area(_curve_nodes(mesh, 0)) == pytest.approx(2.0, rel=1e-12)
    assert mesh.curve_outer == [True]
    x, n = _midpoints(mesh)
    expect_normal = {"bottom": (0, -1), "right": (1, 0), "top": (0, 1), "left": (-1, 0)}
    for name, nrm in expect_normal.items():
        els = mesh.elements_named([name])
        assert np.allclose(n[els], nrm, atol=1e-15), name
    assert np.allclose(x[mesh.elements_named(["top"]), 1], 1.0)
    assert np.allclose(x[mesh.elements_named(["left"]), 0], 0.0)


def test_counter_clockwise_polygon_is_kept():
    mesh = build_mesh([polygon(RECT, NAMES, size=0.25)], False)
    assert mesh.notes == []
    assert np.allclose(_curve_nodes(mesh, 0)[0], RECT[0])
    assert mesh.names == list(NAMES)


def test_infinite_region_and_hole_curves_run_clockwise():
    """Outward normal of the region: into the hole, i.e. toward the hole's centre."""
    hole = polygon([[0.5, 0.25], [1.5, 0.25], [1.5, 0.75], [0.5, 0.75]], "efgh", size=0.1,
                   label="hole")
    for curves, infinite in (([polygon(RECT, NAMES, size=0.25), hole], False),
                             ([hole], True)):
        mesh = build_mesh(curves, infinite)
        hc = len(curves) - 1
        assert signed_area(_curve_nodes(mesh, hc)) == pytest.approx(-0.5, rel=1e-12)
        assert any("hole: polygon reversed to run clockwise" in s for s in mesh.notes)
        x, n = _midpoints(mesh)
        els = mesh.elem_curve == hc
        assert np.all(np.sum((x[els] - [1.0, 0.5]) * n[els], axis=1) < 0)
    mesh = build_mesh([polygon(RECT, NAMES, size=0.25), hole], False)
    assert mesh.curve_outer == [True, False]
    assert mesh.curve_labels == ["curve", "hole"]
    assert np.all(mesh.conn[mesh.elem_curve == 1][:, :3] >= mesh.elements_named(NAMES).size * 2)


@pytest.mark.parametrize("element", ["linear", "quadratic"])
def test_traction_nodes_split_at_corners_only(element):
    """Each polygon vertex carries two traction nodes (one per adjacent edge), every other
    node one; an element starts / ends at a vertex exactly when flagged."""
    mesh = build_mesh([polygon(RECT, NAMES, element, 0.3)], False)
    per_node = np.bincount(mesh.tnode_node, minlength=mesh.n_nodes)
    at_vertex = np.array([np.min(np.linalg.norm(np.array(RECT) - p, axis=1)) < 1e-12
                          for p in mesh.nodes])
    assert at_vertex.sum() == 4
    assert np.all(per_node[at_vertex] == 2) and np.all(per_node[~at_vertex] == 1)
    last = np.where(mesh.nen == 3, 2, 1)
    e = np.arange(mesh.n_elements)
    # traction node under an element node is that node
    for a in range(3):
        sel = mesh.conn[:, a] >= 0
        assert np.array_equal(mesh.tnode_node[mesh.tconn[sel, a]], mesh.conn[sel, a])
    nxt = (e + 1) % mesh.n_elements
    shared_t = mesh.tconn[e, last] == mesh.tconn[nxt, 0]
    shared_n = mesh.conn[e, last] == mesh.conn[nxt, 0]
    assert np.all(shared_n)  # displacement continuous all round
    assert np.array_equal(~shared_t, mesh.elem_vertex_end)
    assert np.array_equal(mesh.elem_vertex_end, mesh.elem_vertex_start[nxt])
    assert mesh.elem_vertex_start.sum() == 4


@pytest.mark.parametrize("element", ["linear", "quadratic"])
@pytest.mark.parametrize("infinite", [False, True])
def test_circle_nodes_on_the_circle_and_traction_nodes_shared(element, infinite):
    c, R = np.array([1.0, -2.0]), 1.5
    mesh = build_mesh([circle(c, R, "wall", element, 0.3)], infinite)
    n_el = int(np.ceil(2 * np.pi * R / 0.3))
    assert mesh.n_elements == n_el
    assert np.allclose(np.linalg.norm(mesh.nodes - c, axis=1), R, rtol=1e-15)
    assert mesh.n_tnodes == mesh.n_nodes  # smooth curve: one traction node per node
    assert np.array_equal(np.sort(mesh.tnode_node), np.arange(mesh.n_nodes))
    assert not mesh.elem_vertex_start.any() and not mesh.elem_vertex_end.any()
    assert mesh.names == ["wall"] and np.all(mesh.elem_name == 0)
    ang = np.unwrap(np.arctan2(*(mesh.nodes[mesh.conn[:, 0]] - c)[:, ::-1].T))
    d = np.diff(ang)
    assert np.allclose(d, (-1 if infinite else 1) * 2 * np.pi / n_el, rtol=1e-12)
    x, n = _midpoints(mesh)
    radial = np.sum((x - c) * n, axis=1) / np.linalg.norm(x - c, axis=1)
    assert np.allclose(radial, -1.0 if infinite else 1.0, atol=1e-12)


def test_small_circle_has_at_least_four_elements():
    assert build_mesh([circle((0, 0), 0.01, "w", size=1.0)], False).n_elements == 4


def test_circle_length_converges_to_the_perimeter():
    """Linear elements: chords, total 2 n R sin(pi/n) exactly, error O(h^2); quadratic
    isoparametric arcs: arc length (Gauss integral of the Jacobian) error O(h^4)."""
    R = 1.3
    errs = {"linear": [], "quadratic": []}
    hs = []
    xg, wg = np.polynomial.legendre.leggauss(10)
    for n in (8, 16, 32, 64):
        hs.append(2 * np.pi * R / n)
        for element in errs:
            mesh = build_mesh([circle((0, 0), R, "w", element, hs[-1] * (1 + 1e-9))], False)
            assert mesh.n_elements == n
            e = np.repeat(np.arange(n), xg.size)
            _, J, _, _ = element_geometry(mesh, e, np.tile(xg, n))
            length = np.sum(np.tile(wg, n) * J)
            if element == "linear":
                assert length == pytest.approx(2 * n * R * np.sin(np.pi / n), rel=1e-14)
                assert mesh.element_lengths().sum() == pytest.approx(length, rel=1e-14)
            errs[element].append(2 * np.pi * R - length)
    assert all(e > 0 for v in errs.values() for e in v)  # inscribed: always short
    assert observed_order(hs, errs["linear"]) == pytest.approx(2.0, abs=0.05)
    assert observed_order(hs, errs["quadratic"]) == pytest.approx(4.0, abs=0.1)


def test_edge_names_kept_and_shared_names_merged():
    """An edge name repeated on several edges (and curves) is one name for all of them."""
    hole = circle((1.0, 0.5), 0.2, "rock", size=0.1)
    mesh = build_mesh([polygon(RECT, ("rock", "load", "rock", "fixed"), size=0.5), hole],
                      False)
    assert mesh.names == ["rock", "load", "fixed"]
    rock = mesh.elements_named(["rock"])
    x, _ = _midpoints(mesh)
    on_rect = (np.abs(x[rock, 1]) < 1e-12) | (np.abs(x[rock, 1] - 1) < 1e-12)
    on_hole = np.abs(np.linalg.norm(x[rock] - [1.0, 0.5], axis=1) - 0.2) < 1e-2
    assert np.all(on_rect | on_hole) and on_rect.sum() == 8 and on_hole.any()
    assert mesh.elements_named(["nothing"]).size == 0
    assert np.array_equal(np.sort(np.concatenate([mesh.elements_named(["load", "fixed"]),
                                                  rock])), np.arange(mesh.n_elements))


def test_local_xi_of_node_slots():
    mesh = build_mesh([polygon(RECT, NAMES, "quadratic", 0.5),
                       polygon([[0.5, 0.25], [1.5, 0.25], [1.0, 0.75]], "abc", "linear", 0.5)],
                      False)
    xi = mesh.local_xi()
    q, lin = mesh.nen == 3, mesh.nen == 2
    assert np.all(xi[q] == [-1.0, 0.0, 1.0])
    assert np.all(xi[lin, :2] == [-1.0, 1.0]) and np.all(np.isnan(xi[lin, 2]))
    x, _, _, _ = element_geometry(mesh, np.repeat(np.arange(mesh.n_elements), 2),
                                  np.tile([-1.0, 1.0], mesh.n_elements))
    last = np.where(q, mesh.conn[:, 2], mesh.conn[:, 1])
    assert np.allclose(x[0::2], mesh.nodes[mesh.conn[:, 0]], atol=1e-15)
    assert np.allclose(x[1::2], mesh.nodes[last], atol=1e-15)


def _square(cx, half, name):
    # polygons, not circles: crossing checks between circles cost ~1 s a pair
    v = [[cx - half, -half], [cx + half, -half], [cx + half, half], [cx - half, half]]
    return polygon(v, (name,) * 4, label=name)


@pytest.mark.parametrize("curves, infinite, match", [
    ([polygon([[0, 0], [1, 1], [1, 0], [0, 1]], "abcd")], False, "intersects itself"),
    ([polygon([[0, 0], [1, 0], [1, 0], [0, 1]], "abcd")], False, "zero length"),
    ([polygon([[0, 0], [1, 0], [2, 0]], "abc")], False, "fold back"),
    ([polygon(RECT, "abc")], False, "one per edge"),
    ([_square(0, 1, "a"), _square(3, 1, "b")], False, "exactly one outer"),
    ([_square(0, 1, "a"), _square(0.5, 1, "b")], False, "cross"),
    ([_square(0, 3, "a"), _square(0, 2, "b"), _square(0, 1, "c")], False, "inside a hole"),
    ([_square(0, 3, "a"), _square(0, 1, "b")], True, "lies inside another"),
    ([circle((0, 0), 0.0, "a")], False, "positive radius"),
    ([polygon(RECT, NAMES, size=-1.0)], False, "must be positive"),
])
def test_invalid_geometry_is_refused(curves, infinite, match):
    with pytest.raises(GeometryError, match=match):
        build_mesh(curves, infinite)
