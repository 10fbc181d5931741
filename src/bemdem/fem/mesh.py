"""Meshes of quadrilaterals (quad4) or triangles (tri3) for the FEM zone.

Structured meshes of rectangles, annuli and convex quadrilaterals (a bilinear,
transfinite map of a grid); other polygons through the optional gmsh package; meshes read
from files through meshio; and look-ups of the nodes on a segment or circle, to find the
nodes of a named edge.

Edge nodes are placed as ``bemdem.bem.mesh.build_mesh`` places the nodes of a boundary
element curve: an edge ``a -> b`` of ``n`` divisions carries the ``n + 1`` nodes
``a + (k / n) (b - a)``, a circle of ``n`` nodes has them at the angles ``2 pi k / n``.  A
FEM edge of ``n`` divisions so matches a BEM edge of ``n`` linear elements, or of ``n / 2``
quadratic ones (whose mid-side nodes are nodes too).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral
from pathlib import Path

import numpy as np

from bemdem.errors import GeometryError, ModelError

__all__ = ["FemMesh", "rectangle_mesh", "annulus_mesh", "polygon_mesh", "read_mesh",
           "boundary_edges", "nodes_on_segment", "nodes_on_circle"]

_KINDS = ("quad4", "tri3")


@dataclass
class FemMesh:
    """Nodes ``[n, 2]`` and element connectivity ``[e, 4]`` (quad4, counter-clockwise) or
    ``[e, 3]`` (tri3); ``kind`` is "quad4" or "tri3"."""

    nodes: np.ndarray
    elements: np.ndarray
    kind: str

    def areas(self) -> np.ndarray:
        """Signed element areas (positive for counter-clockwise elements)."""
        x = self.nodes[self.elements]
        return 0.5 * np.sum(x[:, :, 0] * np.roll(x[:, :, 1], -1, axis=1)
                            - np.roll(x[:, :, 0], -1, axis=1) * x[:, :, 1], axis=1)


def _is_int(n) -> bool:
    return isinstance(n, Integral) and not isinstance(n, bool)


def _check_kind(kind: str) -> None:
    if kind not in _KINDS:
        raise ModelError(f"element must be quad4 or tri3 (got {kind!r})")


def _grid(nx: int, ny: int, kind: str):
    ids = np.arange((nx + 1) * (ny + 1)).reshape(ny + 1, nx + 1)
    a, b = ids[:-1, :-1].ravel(), ids[:-1, 1:].ravel()
    c, d = ids[1:, 1:].ravel(), ids[1:, :-1].ravel()
    if kind == "quad4":
        return np.column_stack([a, b, c, d])
    if kind == "tri3":
        return np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    raise ModelError(f"element must be quad4 or tri3 (got {kind!r})")


def rectangle_mesh(x0, y0, x1, y1, size: float, kind: str = "quad4") -> FemMesh:
    """A structured mesh of the rectangle with elements of about ``size``."""
    if not (x1 > x0 and y1 > y0 and size > 0):
        raise ModelError("rectangle_mesh needs x1 > x0, y1 > y0 and size > 0")
    nx = max(1, int(np.ceil((x1 - x0) / size - 1e-9)))
    ny = max(1, int(np.ceil((y1 - y0) / size - 1e-9)))
    gx, gy = np.meshgrid(np.linspace(x0, x1, nx + 1), np.linspace(y0, y1, ny + 1))
    return FemMesh(np.column_stack([gx.ravel(), gy.ravel()]), _grid(nx, ny, kind), kind)


def annulus_mesh(center, inner: float, outer: float, size: float,
                 kind: str = "quad4", sectors: int | None = None) -> FemMesh:
    """A structured mesh of an annulus (rings by ``size``, sectors of about ``size``).

    Node ``j`` of every ring sits at angle ``2 pi j / nt`` (``j = 0 .. nt-1``, counter-
    clockwise from angle 0), computed exactly as ``bemdem.bem.mesh.build_mesh`` places the
    nodes of a circle: ``center + r (cos th, sin th)``.  ``nt`` is ``sectors`` when given
    (at least 3), else ``max(8, ceil(2 pi outer / size))``.  So with ``sectors = n`` the
    inner and outer rings carry the nodes of a BEM circle of ``n`` linear elements (or
    ``n / 2`` quadratic ones, whose ``n`` nodes include the mid-side nodes); a clockwise
    BEM circle (a hole) has the same nodes, listed in the opposite order.
    """
    if not (outer > inner > 0 and size > 0):
        raise ModelError("annulus_mesh needs outer > inner > 0 and size > 0")
    if sectors is not None and not (_is_int(sectors) and sectors >= 3):
        raise ModelError(f"annulus_mesh sectors must be an integer >= 3 (got {sectors!r})")
    nr = max(1, int(np.ceil((outer - inner) / size - 1e-9)))
    if sectors is None:
        nt = max(8, int(np.ceil(2 * np.pi * outer / size - 1e-9)))
    else:
        nt = int(sectors)
    r = np.linspace(inner, outer, nr + 1)
    th = 2 * np.pi * np.arange(nt) / nt
    R, T = np.meshgrid(r, th, indexing="ij")
    nodes = np.asarray(center, float) + np.column_stack(
        [(R * np.cos(T)).ravel(), (R * np.sin(T)).ravel()])
    ids = np.arange((nr + 1) * nt).reshape(nr + 1, nt)
    a, b = ids[:-1, :].ravel(), np.roll(ids[:-1, :], -1, axis=1).ravel()
    c, d = np.roll(ids[1:, :], -1, axis=1).ravel(), ids[1:, :].ravel()
    # counter-clockwise: inner ring a -> outer d ... order (a, d, c, b) runs CCW in (r, theta)
    quads = np.column_stack([a, b, c, d])
    mesh = FemMesh(nodes, quads, "quad4")
    if np.any(mesh.areas() < 0):
        quads = quads[:, ::-1]
    if kind == "tri3":
        quads = np.vstack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    elif kind != "quad4":
        raise ModelError(f"element must be quad4 or tri3 (got {kind!r})")
    return FemMesh(nodes, quads, kind)


# --------------------------------------------------------------------------- polygons


def _segments_cross(p1, p2, q1, q2, eps: float) -> bool:
    """True when the closed segments p1-p2 and q1-q2 touch or cross."""
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    def on(a, b, c):  # c on segment a-b, given collinear
        return (min(a[0], b[0]) - eps <= c[0] <= max(a[0], b[0]) + eps
                and min(a[1], b[1]) - eps <= c[1] <= max(a[1], b[1]) + eps)

    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    tol = eps * max(np.linalg.norm(p2 - p1), np.linalg.norm(q2 - q1))
    if ((d1 > tol and d2 < -tol) or (d1 < -tol and d2 > tol)) and \
            ((d3 > tol and d4 < -tol) or (d3 < -tol and d4 > tol)):
        return True
    return ((abs(d1) <= tol and on(q1, q2, p1)) or (abs(d2) <= tol and on(q1, q2, p2))
            or (abs(d3) <= tol and on(p1, p2, q1)) or (abs(d4) <= tol and on(p1, p2, q2)))


def _check_polygon(v: np.ndarray) -> tuple[np.ndarray, float]:
    """Validate a simple polygon; returns its edge lengths and signed area."""
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
        raise GeometryError(f"polygon_mesh needs at least 3 vertices [x, y] "
                            f"(got an array of shape {list(v.shape)})")
    if not np.all(np.isfinite(v)):
        raise GeometryError("polygon_mesh: vertex coordinates must be finite numbers")
    k = v.shape[0]
    lengths = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
    scale = float(np.max(np.ptp(v, axis=0)))
    for i in np.flatnonzero(lengths <= 1e-12 * scale):
        raise GeometryError(f"polygon_mesh: edge {i} from vertex {i} {v[i].tolist()} to "
                            f"vertex {(i + 1) % k} has zero length (repeated vertex; the "
                            "polygon closes itself, do not repeat the first vertex)")
    for i in range(k):
        for j in range(i + 1, k):
            if j == i + 1 or (i == 0 and j == k - 1):
                continue  # neighbours share a vertex; folding back shows as zero area
            if _segments_cross(v[i], v[(i + 1) % k], v[j], v[(j + 1) % k], 1e-12):
                raise GeometryError(f"polygon_mesh: the polygon intersects itself "
                                    f"(edges {i} and {j} touch or cross)")
    x, y = v[:, 0], v[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    if abs(area) <= 1e-12 * scale * scale:
        raise GeometryError("polygon_mesh: the polygon has zero area")
    # two neighbouring edges folding back onto each other make a zero-width spike
    e = np.roll(v, -1, axis=0) - v
    en = e / lengths[:, None]
    fold = np.flatnonzero(np.einsum("ij,ij->i", en, np.roll(en, -1, axis=0)) < -1 + 1e-12)
    for i in fold:
        raise GeometryError(f"polygon_mesh: edges {i} and {(i + 1) % k} fold back on "
                            "each other")
    return lengths, area


def _divisions(divisions, lengths: np.ndarray) -> list[int] | None:
    """Checked user divisions (one positive int per edge) or None."""
    if divisions is None:
        return None
    k = len(lengths)
    d = list(divisions)
    if len(d) != k or not all(_is_int(n) and n >= 1 for n in d):
        raise ModelError(f"polygon_mesh divisions must be {k} positive integers, one per "
                         f"edge (edge i from vertex i to i+1); got {divisions!r}")
    return [int(n) for n in d]


def _edge_points(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """The ``n + 1`` nodes ``a + (k / n)(b - a)``, as the BEM places them."""
    s = np.arange(n + 1) / n
    pts = a[None, :] + s[:, None] * (b - a)[None, :]
    pts[-1] = b
    return pts


def _quad_mesh(v: np.ndarray, n: list[int], kind: str) -> FemMesh:
    """Bilinear (transfinite) map of an ``n[0] x n[1]`` grid onto the convex quad ``v``."""
    nx, ny = n[0], n[1]
    s = np.arange(nx + 1) / nx
    t = np.arange(ny + 1) / ny
    S, T = np.meshgrid(s, t)  # [ny+1, nx+1], row j at t_j
    S, T = S[..., None], T[..., None]
    X = ((1 - S) * (1 - T) * v[0] + S * (1 - T) * v[1] + S * T * v[2] + (1 - S) * T * v[3])
    # edge nodes exactly as the BEM puts them, each edge in its own direction
    X[0, :] = _edge_points(v[0], v[1], nx)
    X[:, -1] = _edge_points(v[1], v[2], ny)
    X[-1, :] = _edge_points(v[2], v[3], nx)[::-1]
    X[:, 0] = _edge_points(v[3], v[0], ny)[::-1]
    nodes = X.reshape(-1, 2)
    quads = _grid(nx, ny, "quad4")
    if FemMesh(nodes, quads, "quad4").areas()[0] < 0:  # clockwise vertices
        quads = quads[:, ::-1]
    if kind == "tri3":
        quads = np.vstack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    return FemMesh(np.ascontiguousarray(nodes), quads, kind)


def _is_convex_quad(v: np.ndarray, lengths: np.ndarray) -> bool:
    e = np.roll(v, -1, axis=0) - v
    en = np.roll(e, -1, axis=0)
    cross = (e[:, 0] * en[:, 1] - e[:, 1] * en[:, 0]) / (lengths * np.roll(lengths, -1))
    return bool(np.all(cross > 1e-9) or np.all(cross < -1e-9))


def polygon_mesh(vertices, size: float, kind: str = "quad4",
                 divisions: list[int] | None = None) -> FemMesh:
    """A mesh of the simple polygon ``vertices`` [k, 2] (either orientation) with
    elements of about ``size``; every element is counter-clockwise, of positive area.

    Edge ``i`` runs from vertex ``i`` to vertex ``i + 1`` (the last edge closes the
    polygon).  It gets ``divisions[i]`` element edges, by default
    ``max(1, ceil(L_i / size))`` as the BEM cuts an edge of length ``L_i``, and its
    ``divisions[i] + 1`` nodes are ``a + (j / n)(b - a)``, the nodes that
    ``bemdem.bem.mesh.build_mesh`` places on that edge (for ``n`` linear or ``n / 2``
    quadratic boundary elements).

    * A convex quadrilateral (k = 4, rectangles included, any orientation) gets a
      structured mesh: the bilinear (transfinite) map of an ``n0 x n1`` grid.  Opposite
      edges need equal divisions: by default each pair takes the larger of its two
      counts; given ``divisions`` that differ on opposite edges raise a ModelError.
      For tri3 each quad is cut into two triangles.
    * Any other polygon is meshed with gmsh (optional: ``pip install gmsh``), the edges
      as transfinite curves with the counts above; tri3 is a Frontal-Delaunay
      triangulation, quad4 recombines the triangles (Blossom) into quadrilaterals only
      (see ``_gmsh_mesh``: with even divisions on every edge an all-quad mesh is always
      found; with odd ones the leftover triangles are paired off, which can fail for
      coarse meshes near sharp corners, and a ModelError then suggests even divisions,
      tri3 or a mesh file).  An all-quad mesh needs an even number of boundary edges:
      for quad4 with default divisions whose sum is odd, the edge with the longest
      element edge (``L_i / n_i``) gets one division more; odd given divisions raise a
      ModelError.  Without gmsh, a ModelError says the polygon needs gmsh or a mesh
      file (see ``read_mesh``).

    Raises GeometryError (a ModelError) for a degenerate or self-intersecting polygon.
    """
    _check_kind(kind)
    try:
        size = float(size)
    except (TypeError, ValueError):
        size = math.nan
    if not (size > 0 and math.isfinite(size)):
        raise ModelError(f"polygon_mesh size must be a positive number (got {size!r})")
    v = np.array(vertices, dtype=float)
    lengths, _ = _check_polygon(v)
    k = v.shape[0]
    given = _divisions(divisions, lengths)
    auto = [max(1, int(np.ceil(L / size - 1e-9))) for L in lengths]
    if k == 4 and _is_convex_quad(v, lengths):
        if given is None:
            n = [max(auto[0], auto[2]), max(auto[1], auto[3])]
        else:
            for i in (0, 1):
                if given[i] != given[i + 2]:
                    raise ModelError(
                        f"polygon_mesh: opposite edges {i} and {i + 2} of the quadrilateral "
                        f"have {given[i]} and {given[i + 2]} divisions; a structured mesh "
                        "needs equal counts on opposite edges")
            n = [given[0], given[1]]
        return _quad_mesh(v, n, kind)
    if given is None:
        n = list(auto)
        if kind == "quad4" and sum(n) % 2:
            i = int(np.argmax(lengths / np.asarray(n)))
            n[i] += 1
    else:
        n = given
        if kind == "quad4" and sum(n) % 2:
            raise ModelError(f"polygon_mesh: an all-quad (quad4) mesh needs an even number "
                             f"of boundary divisions; divisions {n} add up to {sum(n)}")
    return _gmsh_polygon(v, n, size, kind)


def _gmsh_polygon(v: np.ndarray, n: list[int], size: float, kind: str) -> FemMesh:
    try:
        import gmsh
    except ImportError:
        raise ModelError(
            f"polygon_mesh: a polygon of {len(v)} vertices (not a convex quadrilateral) "
            "needs gmsh (`pip install gmsh`) or a mesh file read with read_mesh") from None
    own = not gmsh.isInitialized()
    if own:
        try:
            gmsh.initialize(readConfigFiles=False, interruptible=False)
        except TypeError:  # older gmsh without the keyword
            gmsh.initialize(readConfigFiles=False)
    # a caller's own gmsh session keeps its options and current model
    saved = {o: gmsh.option.getNumber(o) for o in _GMSH_OPTIONS}
    current = None if own else gmsh.model.getCurrent()
    try:
        return _gmsh_mesh(gmsh, v, n, size, kind)
    finally:
        if own:
            gmsh.finalize()
        else:
            for o, val in saved.items():
                gmsh.option.setNumber(o, val)
            if current:
                gmsh.model.setCurrent(current)


_GMSH_OPTIONS = ("General.Terminal", "Mesh.Algorithm", "Mesh.RecombinationAlgorithm",
                 "Mesh.SubdivisionAlgorithm", "Mesh.ElementOrder")


def _gmsh_try(gmsh, v: np.ndarray, n: list[int], size: float, kind: str, algorithm: int,
              subdivide: bool):
    """One gmsh run: nodes [N, 2] (edge nodes put where the BEM puts them), the elements
    {3: [t, 3] triangles, 4: [q, 4] quads} by node index, and the divisions of each edge."""
    k = len(v)
    gmsh.model.add("bemdem_polygon")
    try:
        g = gmsh.model.geo
        pts = [g.addPoint(float(x), float(y), 0.0, float(size)) for x, y in v]
        lines = [g.addLine(pts[i], pts[(i + 1) % k]) for i in range(k)]
        surf = g.addPlaneSurface([g.addCurveLoop(lines)])
        for line, ni in zip(lines, n, strict=True):
            g.mesh.setTransfiniteCurve(line, ni + 1)
        if kind == "quad4":
            g.mesh.setRecombine(2, surf)
        g.synchronize()
        gmsh.option.setNumber("Mesh.Algorithm", algorithm)
        gmsh.option.setNumber("Mesh.RecombinationAlgorithm", 1)  # Blossom
        gmsh.option.setNumber("Mesh.SubdivisionAlgorithm", 1 if subdivide else 0)
        gmsh.option.setNumber("Mesh.ElementOrder", 1)
        gmsh.model.mesh.generate(2)
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        etypes, _, enodes = gmsh.model.mesh.getElements(2, surf)
        edge_tags = []
        for i, line in enumerate(lines):
            et, ec, _ = gmsh.model.mesh.getNodes(1, line, includeBoundary=True)
            ec = np.asarray(ec, float).reshape(-1, 3)[:, :2]
            a, b = v[i], v[(i + 1) % k]
            edge_tags.append(np.asarray(et, np.int64)[np.argsort((ec - a) @ (b - a))])
    finally:
        gmsh.model.remove()
    tags = np.asarray(tags, np.int64)
    nodes = np.asarray(xyz, float).reshape(-1, 3)[:, :2].copy()
    index = np.full(int(tags.max()) + 1, -1, np.int64)
    index[tags] = np.arange(len(tags))
    counts = [len(et) - 1 for et in edge_tags]
    if counts == (n if not subdivide else [2 * ni for ni in n]):
        for i, et in enumerate(edge_tags):
            nodes[index[et]] = _edge_points(v[i], v[(i + 1) % k], counts[i])
    elems = {}
    for t, en in zip(etypes, enodes, strict=True):
        nen = {2: 3, 3: 4}.get(int(t))
        if nen is None:
            raise ModelError(f"polygon_mesh: gmsh gave elements of type {int(t)}")
        elems[nen] = index[np.asarray(en, np.int64)].reshape(-1, nen)
    return nodes, elems, counts


def _gmsh_mesh(gmsh, v: np.ndarray, n: list[int], size: float, kind: str) -> FemMesh:
    """Mesh the polygon with gmsh, ``n`` divisions on the edges, elements of ``kind`` only.

    tri3: Frontal-Delaunay (then Delaunay).  quad4: Blossom recombination after the
    Frontal-Delaunay-for-quads, Frontal-Delaunay, Delaunay and MeshAdapt triangulations;
    Blossom may leave a few triangles.  Then, if every count is even, the mesh of half the
    divisions with every element split into quadrilaterals (all quads by construction);
    last, the leftover triangles of those quad-dominant meshes (fewest first) are paired
    off by moving them through quads to each other (``_pair_off_triangles``), which can
    fail near sharp corners of coarse meshes."""
    k = len(v)
    gmsh.option.setNumber("General.Terminal", 0)
    nen = 4 if kind == "quad4" else 3
    if kind == "quad4":
        attempts = (8, 6, 5, 1)  # (the experimental packing algorithm 9 once hung)
    else:
        attempts = (6, 5)
    mixed, last = [], ""
    result = None
    for alg in attempts:
        try:
            nodes, elems, counts = _gmsh_try(gmsh, v, n, size, kind, alg, False)
        except Exception as exc:  # gmsh reports its failures as plain Exceptions
            last = f"gmsh algorithm {alg}: {exc}"
            continue
        if counts != n:
            last = f"gmsh gave edge divisions {counts}"
        elif list(elems) == [nen]:
            result = (nodes, elems[nen])
            break
        else:
            mixed.append((nodes, elems))
            last = "gmsh left " + ", ".join(f"{len(e)} {'quads' if m == 4 else 'triangles'}"
                                            for m, e in elems.items())
    if result is None and kind == "quad4" and all(ni % 2 == 0 for ni in n):
        try:
            nodes, elems, counts = _gmsh_try(gmsh, v, [ni // 2 for ni in n], 2 * size,
                                             kind, 8, True)
        except Exception as exc:
            last = f"gmsh subdivision: {exc}"
        else:
            if counts == n and list(elems) == [4]:
                result = (nodes, elems[4])
    if result is None and kind == "quad4":
        for nodes, elems in sorted(mixed, key=lambda m: len(m[1].get(3, ()))):
            quads = _pair_off_triangles(nodes, elems)
            if quads is not None:
                result = (nodes, quads)
                break
        else:
            last += "; the leftover triangles could not be paired off"
    if result is None:
        hint = ("other divisions" if kind == "tri3" else
                "even divisions on every edge (always all-quad), tri3")
        raise ModelError(f"polygon_mesh: gmsh could not make a {kind}-only mesh of the "
                         f"{k}-vertex polygon with divisions {n} ({last}); try {hint} "
                         "or a mesh file")
    nodes, elements = result
    used = np.unique(elements)
    if len(used) != len(nodes):  # drop nodes that no element uses
        remap = np.full(len(nodes), -1, np.int64)
        remap[used] = np.arange(len(used))
        nodes, elements = nodes[used], remap[elements]
    return _oriented(FemMesh(np.ascontiguousarray(nodes), elements, kind), "polygon_mesh")


def _corner_sines(x: np.ndarray) -> np.ndarray:
    """Sines of the corner angles of the polygon ``x`` [m, 2] (negative where reflex or
    clockwise)."""
    e = np.roll(x, -1, axis=0) - x
    en = np.roll(e, -1, axis=0)
    le = np.linalg.norm(e, axis=1)
    return (e[:, 0] * en[:, 1] - e[:, 1] * en[:, 0]) / (le * np.roll(le, -1) + 1e-300)


def _rotate_to(e: list[int], a: int) -> list[int]:
    i = e.index(a)
    return e[i:] + e[:i]


def _edge_first(tri: list[int], other: list[int]) -> list[int]:
    """``tri`` rotated so that its edge shared with ``other`` comes first."""
    shared = [a for a in tri if a in other]
    t = _rotate_to(tri, shared[0])
    return t if t[1] == shared[1] else _rotate_to(tri, shared[1])


def _shape(x: np.ndarray, e: list[int]) -> float:
    """Smallest corner sine of element ``e`` (a triangle's scaled by 1 / sin 60 deg):
    positive for a convex counter-clockwise element, up to 1."""
    q = float(_corner_sines(x[e]).min())
    return q / 0.8660254037844386 if len(e) == 3 else q


def _usable(x: np.ndarray, e: list[int], fixed: set[int]) -> bool:
    """Good enough for a step of the walk: positive area and, for a quad, at most one
    corner of 180 degrees or more, not on the boundary (``fixed``: smoothing afterwards
    must make every quad convex)."""
    c = _corner_sines(x[e])
    area = 0.5 * float(np.sum(x[e, 0] * np.roll(x[e, 1], -1) - np.roll(x[e, 0], -1) * x[e, 1]))
    bad = [e[(i + 1) % len(e)] for i in np.flatnonzero(c <= 1e-6)]
    if len(e) == 3:
        return area > 0 and not bad
    return area > 0 and len(bad) <= 1 and not (set(bad) & fixed)


def _edges(e: list[int]):
    return zip(e, e[1:] + e[:1], strict=True)


def _edge_map(el: list) -> dict:
    """{frozenset(edge): [element index, ...]} of the live elements of ``el``."""
    emap: dict = {}
    for i, e in enumerate(el):
        if e is not None:
            for a, b in _edges(e):
                emap.setdefault(frozenset((a, b)), []).append(i)
    return emap


def _boundary_of(el: list) -> np.ndarray:
    """Edges [m, 2] of the live elements of ``el`` that belong to one element only."""
    count: dict = {}
    for e in el:
        if e is not None:
            for ab in _edges(e):
                key = frozenset(ab)
                count[key] = (count.get(key, (0, ab))[0] + 1, ab)
    return np.array([ab for c, ab in count.values() if c == 1], np.int64).reshape(-1, 2)


def _shift(x: np.ndarray, tri: list[int], quad: list[int], exit_edge: set,
           fixed: set[int]):
    """Cut the pentagon ``tri`` + ``quad`` into a triangle holding ``exit_edge`` (an edge
    of ``quad``) and a quad; returns (shape, new triangle, new quad) or None."""
    p, q, r = _edge_first(tri, quad)  # tri = (p, q, r), edge p -> q
    qq = _rotate_to(quad, q)  # quad = (q, p, u, w)
    if qq[1] != p:
        return None
    pent = [q, r, p, qq[2], qq[3]]
    i = next((i for i in range(5) if {pent[i], pent[(i + 1) % 5]} == exit_edge), None)
    if i is None:
        return None
    best = None
    for drop in (i, i + 1):  # the ear (i-1, i, i+1) or (i, i+1, i+2) is the triangle
        t_new = [pent[(drop - 1) % 5], pent[drop % 5], pent[(drop + 1) % 5]]
        q_new = [pent[(drop + j) % 5] for j in range(1, 5)]
        if _usable(x, t_new, fixed) and _usable(x, q_new, fixed):
            score = min(_shape(x, t_new), _shape(x, q_new))
            if best is None or score > best[0]:
                best = (score, t_new, q_new)
    return best


def _merge(x: np.ndarray, el: list, tri: list[int], goal: int, fixed: set[int]):
    """Merge ``tri`` with the triangle ``el[goal]`` into a quad or, when that quad is not
    usable, cut the hexagon of the pair and a neighbouring quad into two quads; returns
    {element index: new element} (None: remove) or None."""
    a, b, c = _edge_first(tri, el[goal])  # tri = (a, b, c), edge a -> b
    d = next(m for m in el[goal] if m not in (a, b))
    merged = [a, d, b, c]
    if _usable(x, merged, fixed):
        return {goal: merged}
    best = None
    emap = _edge_map(el)
    for a1, b1 in _edges(merged):
        for qi in emap.get(frozenset((a1, b1)), []):
            if qi == goal or len(el[qi]) != 4:
                continue
            m = _rotate_to(merged, b1)  # (b1, ., ., a1)
            qq = _rotate_to(el[qi], a1)  # (a1, u, w, b1)
            if qq[3] != b1:
                continue
            hexa = m + [qq[1], qq[2]]  # b1 . . a1 u w
            for k in range(3):
                q1 = [hexa[(k + j) % 6] for j in range(4)]
                q2 = [hexa[(k + 3 + j) % 6] for j in range(4)]
                if _usable(x, q1, fixed) and _usable(x, q2, fixed):
                    score = min(_shape(x, q1), _shape(x, q2))
                    if best is None or score > best[0]:
                        best = (score, {qi: q1, goal: q2})
    return None if best is None else best[1]


def _walks(x: np.ndarray, el: list, start: int, fixed: set[int]):
    """Move the triangle ``el[start]`` through quads to another triangle (breadth first:
    the fewest steps first, every step cut so that all elements stay usable) and merge
    the two; yields each way found as (new element list, nodes touched)."""
    from collections import deque

    emap = _edge_map(el)
    # a state: (triangle, parent state, (quad index, new quad) or None)
    root = (el[start], None, None)
    seen = {start}
    queue = deque([root])
    while queue:
        state = queue.popleft()
        tri = state[0]
        for a, b in _edges(tri):
            for nb in emap.get(frozenset((a, b)), []):
                if nb in seen or (state[2] is not None and nb == state[2][0]):
                    continue
                if len(el[nb]) == 3:  # another triangle: try to merge
                    trial = list(el)
                    trial[start] = None
                    s, touched = state, set()
                    while s[2] is not None:
                        trial[s[2][0]] = s[2][1]
                        touched.update(s[2][1])
                        s = s[1]
                    done = _merge(x, trial, tri, nb, fixed)
                    if done is not None:
                        for k, e in done.items():
                            trial[k] = e
                            touched.update(e)
                        touched.update(tri)
                        yield trial, touched
                    continue
                seen.add(nb)
                quad = el[nb]
                for e1, e2 in _edges(quad):
                    if {e1, e2} == {a, b} or len(emap[frozenset((e1, e2))]) < 2:
                        continue  # the way in, or a boundary edge: no way on
                    cut = _shift(x, tri, quad, {e1, e2}, fixed)
                    if cut is not None:
                        queue.append((cut[1], state, (nb, cut[2])))


#: Most triangle walks that ``_pair_off_triangles`` tries (depth-first, backtracking).
_PAIRING_BUDGET = 200


def _pair_off_triangles(nodes: np.ndarray, elems: dict) -> np.ndarray | None:
    """Turn a quad-dominant mesh with an even number of triangles into quads only.

    Each triangle walks, along the shortest path of quads, to the nearest other
    triangle: at each step the pentagon made of the triangle and the next quad is cut
    again into a quad and a triangle on the far side (the cut of better corner angles),
    and the two triangles that meet are merged into one quad (or, if that quad would not
    be convex, the hexagon of the pair and a neighbouring quad is cut into two quads).
    The nodes near these steps are then smoothed (Laplace, boundary nodes fixed, a move
    kept only if it leaves the node's quads convex or better shaped than before).
    ``nodes`` may be moved in place.  Returns the quads [q, 4] (counter-clockwise) or
    None when no triangle can be paired off this way or a quad stays non-convex."""
    x = nodes
    el: list = [list(map(int, e)) for m in (4, 3) for e in elems.get(m, [])]
    for e in el:
        if _corner_sines(x[e]).sum() < 0:
            e.reverse()
    if sum(len(e) == 3 for e in el) % 2:
        return None
    bnd = _boundary_of(el)
    fixed = set(bnd.ravel().tolist())
    bset = {frozenset(e) for e in bnd.tolist()}
    budget = [_PAIRING_BUDGET]

    def solve(el, touched):
        tris = [i for i, e in enumerate(el) if e is not None and len(e) == 3]
        if not tris:
            return el, touched
        # the most constrained triangle first (most boundary edges: a corner's)
        start = max(tris, key=lambda i: sum(frozenset(ab) in bset for ab in _edges(el[i])))
        for trial, t in _walks(x, el, start, fixed):
            budget[0] -= 1
            if budget[0] < 0:
                return None
            done = solve(trial, touched | t)
            if done is not None:
                return done
        return None

    done = solve(el, set())
    if done is None:
        return None
    el, touched = done
    quads = np.array([e for e in el if e is not None], np.int64).reshape(-1, 4)
    _smooth(x, quads, touched)
    if min(_shape(x, e) for e in quads.tolist()) <= 1e-6:
        return None
    return quads


def _smooth(x: np.ndarray, quads: np.ndarray, seeds: set[int], sweeps: int = 30) -> None:
    """Laplace smoothing, in place, of the nodes of ``seeds`` and their neighbours (not
    on the boundary); a move is kept only if the node's quads end convex, or better
    shaped (their smallest corner sine) than before."""
    from collections import defaultdict

    bnd = set(boundary_edges(FemMesh(x, quads, "quad4")).ravel().tolist())
    nbrs, owners = defaultdict(set), defaultdict(list)
    for e in quads.tolist():
        for j in range(4):
            nbrs[e[j]].update((e[j - 1], e[(j + 1) % 4]))
            owners[e[j]].append(e)
    ring = set(seeds)
    for p in seeds:
        ring |= nbrs[p]
    movable = sorted(ring - bnd)
    for _ in range(sweeps):
        for p in movable:
            old = x[p].copy()
            before = min(_shape(x, e) for e in owners[p])
            x[p] = x[sorted(nbrs[p])].mean(axis=0)
            after = min(_shape(x, e) for e in owners[p])
            if not (after > 1e-6 or after > before):
                x[p] = old


def _oriented(mesh: FemMesh, who: str) -> FemMesh:
    """Reverse clockwise elements; zero-area and (quad4) non-convex elements raise."""
    a = mesh.areas()
    scale = float(np.max(np.abs(a))) if a.size else 0.0
    if a.size == 0:
        raise ModelError(f"{who}: the mesh has no elements")
    bad = np.flatnonzero(np.abs(a) <= 1e-12 * scale)
    if bad.size:
        i = int(bad[0])
        raise ModelError(f"{who}: element {i} (nodes {mesh.elements[i].tolist()}) has zero "
                         f"area; {bad.size} such element(s)")
    el = mesh.elements.copy()
    cw = a < 0
    el[cw] = el[cw, ::-1]
    if mesh.kind == "quad4":
        x = mesh.nodes[el]
        e = np.roll(x, -1, axis=1) - x
        en = np.roll(e, -1, axis=1)
        cross = e[:, :, 0] * en[:, :, 1] - e[:, :, 1] * en[:, :, 0]
        bad = np.flatnonzero(np.any(cross <= 1e-12 * scale, axis=1))
        if bad.size:
            i = int(bad[0])
            raise ModelError(f"{who}: quad element {i} (nodes {mesh.elements[i].tolist()}) "
                             "is not convex (a corner of 180 degrees or more, or crossed "
                             f"sides); {bad.size} such element(s)")
    return FemMesh(mesh.nodes, el, mesh.kind)


# --------------------------------------------------------------------------- files


def read_mesh(path) -> FemMesh:
    """Read a quad4 or tri3 mesh from any file that meshio reads (.msh, .vtu, .inp, ...).

    The file's "quad" cells (quad4) or "triangle" cells (tri3) are the elements; other
    cells (lines, vertices: boundary markers) are ignored, and a file with neither kind,
    or with both, raises a ModelError naming the cell types found.  Points become [n, 2]
    (a z coordinate must be constant, e.g. 0, and is dropped; a non-planar mesh raises);
    points that no element uses are dropped (the others keep their order).  Clockwise
    elements are reversed to counter-clockwise; a zero-area element, or a quad that is
    not convex, raises a ModelError naming the first.
    """
    import meshio

    path = Path(path)
    if not path.is_file():
        raise ModelError(f"read_mesh: no mesh file {str(path)!r}")
    try:
        m = meshio.read(path)
    except Exception as exc:  # meshio raises many kinds for unreadable files
        raise ModelError(f"read_mesh: cannot read {str(path)!r}: {exc}") from None
    found = list(dict.fromkeys(c.type for c in m.cells))
    have = [t for t in ("quad", "triangle") if t in found]
    if len(have) != 1:
        what = ", ".join(found) if found else "no cells"
        if not have:
            raise ModelError(f"read_mesh: {str(path)!r} has no quad or triangle cells "
                             f"(found: {what}); only linear quad4 or tri3 meshes are read")
        raise ModelError(f"read_mesh: {str(path)!r} mixes quad and triangle cells (found: "
                         f"{what}); the FEM zone takes one element kind")
    ctype = have[0]
    kind = "quad4" if ctype == "quad" else "tri3"
    elements = np.vstack([np.asarray(c.data, np.int64) for c in m.cells if c.type == ctype])
    pts = np.asarray(m.points, float)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ModelError(f"read_mesh: {str(path)!r} has points of shape {list(pts.shape)}")
    if pts.shape[1] == 3:
        z = pts[elements.ravel(), 2] if elements.size else pts[:, 2]
        scale = float(np.max(np.ptp(pts[:, :2], axis=0))) if len(pts) else 0.0
        if z.size and float(np.ptp(z)) > 1e-12 * max(scale, 1e-300):
            raise ModelError(f"read_mesh: {str(path)!r} is not a plane mesh: z runs from "
                             f"{float(z.min()):g} to {float(z.max()):g} (the FEM zone is "
                             "2D, in the x-y plane)")
        pts = pts[:, :2]
    if not np.all(np.isfinite(pts)):
        raise ModelError(f"read_mesh: {str(path)!r} has non-finite point coordinates")
    if elements.size and (elements.min() < 0 or elements.max() >= len(pts)):
        raise ModelError(f"read_mesh: {str(path)!r} has elements naming missing points")
    used = np.unique(elements)
    if len(used) != len(pts):
        remap = np.full(len(pts), -1, np.int64)
        remap[used] = np.arange(len(used))
        pts, elements = pts[used], remap[elements]
    return _oriented(FemMesh(np.ascontiguousarray(pts), elements, kind), "read_mesh")


# --------------------------------------------------------------------------- look-ups


def boundary_edges(mesh: FemMesh) -> np.ndarray:
    """The element edges [m, 2] (node ids) that belong to one element only: the mesh
    boundary, each edge once, in element order and in the element's counter-clockwise
    sense (the domain on the left of ``nodes[e0] -> nodes[e1]``)."""
    el = np.asarray(mesh.elements, np.int64)
    edges = np.stack([el, np.roll(el, -1, axis=1)], axis=2).reshape(-1, 2)
    key = np.sort(edges, axis=1)
    _, inv, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return edges[count[inv.ravel()] == 1]


def nodes_on_segment(mesh: FemMesh, a, b, tol: float | None = None) -> np.ndarray:
    """Ids of the nodes within ``tol`` (default ``1e-9 |b - a|``) of the segment
    ``a -> b``, ordered from ``a`` to ``b``."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    L2 = float(d @ d)
    if not L2 > 0:
        raise ModelError(f"nodes_on_segment: the segment {a.tolist()} -> {b.tolist()} has "
                         "zero length")
    tol = 1e-9 * math.sqrt(L2) if tol is None else float(tol)
    p = mesh.nodes - a
    t = p @ d / L2
    dist = np.linalg.norm(p - np.clip(t, 0.0, 1.0)[:, None] * d, axis=1)
    ids = np.flatnonzero(dist <= tol)
    return ids[np.argsort(t[ids], kind="stable")]


def nodes_on_circle(mesh: FemMesh, center, radius: float,
                    tol: float | None = None) -> np.ndarray:
    """Ids of the nodes within ``tol`` (default ``1e-9 radius``) of the circle, ordered
    counter-clockwise by angle from angle 0 (the order of a BEM circle's nodes)."""
    if not radius > 0:
        raise ModelError(f"nodes_on_circle: radius must be positive (got {radius!r})")
    tol = 1e-9 * radius if tol is None else float(tol)
    p = mesh.nodes - np.asarray(center, float)
    ids = np.flatnonzero(np.abs(np.hypot(p[:, 0], p[:, 1]) - radius) <= tol)
    ang = np.mod(np.arctan2(p[ids, 1], p[ids, 0]), 2 * np.pi)
    ang[ang >= 2 * np.pi - tol / radius] -= 2 * np.pi  # just below angle 0 comes first
    return ids[np.argsort(ang, kind="stable")]
