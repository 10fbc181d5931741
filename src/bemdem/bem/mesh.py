"""Boundary meshes: closed curves discretised into continuous line elements.

A curve is a polygon (edges named one by one) or a circle (one name).  Each is cut into
linear (2-node) or quadratic (3-node, isoparametric) elements of about the target size;
element nodes are shared along the curve, so displacements are continuous.  Tractions
live on *traction nodes*: one per element node, shared between two elements except at a
polygon vertex, where they are kept apart so that the traction may jump at a corner
(Beer, Smith & Duenser, *The Boundary Element Method with Programming*, 2008, ch. 3).

Orientation: a finite region's outer curve runs counter-clockwise, holes and the curves
of an infinite region clockwise, so that the right-hand normal ``(dy, -dx)/J`` is the
outward normal of the region everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bemdem.errors import GeometryError

__all__ = ["CurveSpec", "ExactPiece", "BoundaryMesh", "build_mesh", "signed_area"]

#: Most elements one curve may have (a dense BEM of more would not fit in memory anyway).
MAX_ELEMENTS = 100_000


@dataclass(frozen=True)
class CurveSpec:
    """A closed curve to discretise.

    Attributes
    ----------
    kind : "polygon" or "circle"
    vertices : [m, 2] polygon vertices (edge k from vertex k to k+1, closing edge last)
    names : one name per polygon edge (one entry for a circle)
    center, radius : circle geometry
    element : "linear" or "quadratic"
    size : target element length, or None for an automatic size
    label : how the curve is named in messages, e.g. ``subdomains.rock.boundary.0``
    divisions : (edge name, number of elements) pairs overriding ``size`` on those edges
    """

    kind: str
    names: tuple[str, ...]
    element: str = "quadratic"
    size: float | None = None
    vertices: np.ndarray | None = None
    center: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.0
    label: str = "curve"
    divisions: tuple[tuple[str, int], ...] = ()

    def length(self) -> float:
        if self.kind == "circle":
            return 2.0 * np.pi * self.radius
        v = np.asarray(self.vertices, float)
        return float(np.sum(np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)))


@dataclass(frozen=True)
class ExactPiece:
    """One piece of the exact boundary: a segment ``a -> b`` or a whole circle."""

    kind: str  # "segment" or "circle"
    a: np.ndarray
    b: np.ndarray
    center: np.ndarray
    radius: float
    curve: int


@dataclass
class BoundaryMesh:
    """Discretised boundary of one region (structure of arrays).

    Attributes
    ----------
    nodes : [N, 2] float64, coordinates of the global (displacement) nodes
    conn : [E, 3] int64, element nodes (start, mid, end) for quadratic elements,
        (start, end, -1) for linear ones
    nen : [E] int64, nodes per element (2 or 3)
    tconn : [E, 3] int64, traction node of each element node (-1 where unused)
    tnode_node : [Nt] int64, the global node under each traction node
    elem_name : [E] int64, index into ``names`` of the element's edge name
    elem_curve : [E] int64, the curve an element belongs to
    elem_vertex_start, elem_vertex_end : [E] bool, the element starts / ends at a polygon
        vertex (a corner where tractions are split)
    names : list of edge names
    exact : the exact curve pieces (for locating points on the true boundary)
    curve_labels : how each curve is named in messages
    curve_outer : per curve, True for the outer curve of a finite region (False for holes
        and for the curves of an infinite region)
    notes : what the discretisation corrected (orientation) or chose (sizes)
    """

    nodes: np.ndarray
    conn: np.ndarray
    nen: np.ndarray
    tconn: np.ndarray
    tnode_node: np.ndarray
    elem_name: np.ndarray
    elem_curve: np.ndarray
    elem_vertex_start: np.ndarray
    elem_vertex_end: np.ndarray
    names: list[str]
    exact: list[ExactPiece]
    curve_labels: list[str]
    curve_outer: list[bool]
    notes: list[str] = field(default_factory=list)

    @property
    def n_nodes(self) -> int:
        return self.nodes.shape[0]

    @property
    def n_elements(self) -> int:
        return self.conn.shape[0]

    @property
    def n_tnodes(self) -> int:
        return self.tnode_node.shape[0]

    def elements_named(self, names) -> np.ndarray:
        """Indices of the elements whose edge name is in ``names``."""
        ids = [self.names.index(n) for n in names if n in self.names]
        return np.flatnonzero(np.isin(self.elem_name, ids))

    def element_lengths(self) -> np.ndarray:
        """Chord length of every element ``[E]`` (start node to end node)."""
        last = np.where(self.nen == 3, self.conn[:, 2], self.conn[:, 1])
        return np.linalg.norm(self.nodes[last] - self.nodes[self.conn[:, 0]], axis=1)

    def local_xi(self) -> np.ndarray:
        """Local coordinate of each element node slot ``[E, 3]`` (nan where unused)."""
        xi = np.full(self.conn.shape, np.nan)
        lin = self.nen == 2
        xi[lin, 0], xi[lin, 1] = -1.0, 1.0
        xi[~lin, 0], xi[~lin, 1], xi[~lin, 2] = -1.0, 0.0, 1.0
        return xi


def signed_area(points: np.ndarray) -> float:
    """Shoelace area of a closed polyline, positive when counter-clockwise."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _point_in_polygon(p: np.ndarray, poly: np.ndarray) -> bool:
    x, y = p
    xs, ys = poly[:, 0], poly[:, 1]
    xe, ye = np.roll(xs, -1), np.roll(ys, -1)
    crosses = (ys > y) != (ye > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xint = xs + (y - ys) * (xe - xs) / (ye - ys)
    return bool(np.count_nonzero(crosses & (x < xint)) % 2)


def _outline(spec: CurveSpec, n: int = 64) -> np.ndarray:
    if spec.kind == "circle":
        th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        return np.column_stack(
            [spec.center[0] + spec.radius * np.cos(th), spec.center[1] + spec.radius * np.sin(th)]
        )
    return np.asarray(spec.vertices, float)


def _check_polygon(spec: CurveSpec) -> None:
    v = np.asarray(spec.vertices, float)
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
        raise GeometryError(f"{spec.label}: a polygon needs at least 3 points [x, y]")
    if not np.all(np.isfinite(v)):
        raise GeometryError(f"{spec.label}: polygon coordinates must be finite numbers")
    if len(spec.names) != v.shape[0]:
        raise GeometryError(
            f"{spec.label}: {v.shape[0]} edges but {len(spec.names)} names (one per edge)"
        )
    scale = float(np.max(np.ptp(v, axis=0)))
    if scale <= 0.0:
        raise GeometryError(f"{spec.label}: all polygon points coincide")
    edges = np.roll(v, -1, axis=0) - v
    lengths = np.linalg.norm(edges, axis=1)
    for k in np.flatnonzero(lengths <= 1e-12 * scale):
        raise GeometryError(
            f"{spec.label}: edge {k} ('{spec.names[k]}') from {v[k].tolist()} to "
            f"{v[(k + 1) % len(v)].tolist()} has zero length (repeated point; the polygon is "
            "closed automatically, do not repeat the first point)"
        )
    m = len(v)
    for i in range(m):
        for j in range(i + 1, m):
            if j == i + 1 or (i == 0 and j == m - 1):
                d1, d2 = edges[i] / lengths[i], edges[j] / lengths[j]
                if j == i + 1 and np.dot(d1, d2) < -1 + 1e-12:
                    raise GeometryError(f"{spec.label}: edges {i} and {j} fold back on each other")
                if i == 0 and j == m - 1 and np.dot(d1, d2) < -1 + 1e-12:
                    raise GeometryError(f"{spec.label}: edges {j} and {i} fold back on each other")
                continue
            if _segments_intersect(v[i], v[(i + 1) % m], v[j], v[(j + 1) % m]):
                raise GeometryError(
                    f"{spec.label}: the polygon intersects itself (edge {i} "
                    f"'{spec.names[i]}' crosses edge {j} '{spec.names[j]}')"
                )
    if abs(signed_area(v)) <= 1e-12 * scale * scale:
        raise GeometryError(f"{spec.label}: the polygon encloses no area")


def _segments_intersect(p1, p2, q1, q2) -> bool:
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    scale = max(np.ptp([p1[0], p2[0], q1[0], q2[0]]), np.ptp([p1[1], p2[1], q1[1], q2[1]]), 1e-300)
    tol = 1e-12 * scale * scale
    o1, o2 = orient(p1, p2, q1), orient(p1, p2, q2)
    o3, o4 = orient(q1, q2, p1), orient(q1, q2, p2)
    if ((o1 > tol and o2 < -tol) or (o1 < -tol and o2 > tol)) and (
        (o3 > tol and o4 < -tol) or (o3 < -tol and o4 > tol)
    ):
        return True

    def on_seg(a, b, c, o):
        return abs(o) <= tol and min(a[0], b[0]) - 1e-12 * scale <= c[0] <= max(
            a[0], b[0]
        ) + 1e-12 * scale and min(a[1], b[1]) - 1e-12 * scale <= c[1] <= max(a[1], b[1]) + (
            1e-12 * scale
        )

    return on_seg(p1, p2, q1, o1) or on_seg(p1, p2, q2, o2) or on_seg(q1, q2, p1, o3) or on_seg(
        q1, q2, p2, o4
    )


def _curves_cross(a: CurveSpec, b: CurveSpec) -> bool:
    pa, pb = _outline(a, 256), _outline(b, 256)
    for i in range(len(pa)):
        for j in range(len(pb)):
            if _segments_intersect(pa[i], pa[(i + 1) % len(pa)], pb[j], pb[(j + 1) % len(pb)]):
                return True
    return False


def _reverse(spec: CurveSpec) -> CurveSpec:
    v = np.asarray(spec.vertices, float)
    verts = np.vstack([v[:1], v[:0:-1]])
    names = tuple(reversed(spec.names))
    return CurveSpec(
        kind="polygon",
        names=names,
        element=spec.element,
        size=spec.size,
        vertices=verts,
        label=spec.label,
        divisions=spec.divisions,
    )


def _nodes_on_segment(a, b, n_el: int, quadratic: bool) -> np.ndarray:
    m = 2 * n_el if quadratic else n_el
    s = np.arange(m) / m
    return a[None, :] + s[:, None] * (b - a)[None, :]


def build_mesh(specs: list[CurveSpec], infinite: bool) -> BoundaryMesh:
    """Discretise and orient the closed curves of one region.

    Parameters
    ----------
    specs : the region's curves
    infinite : True for the exterior of the curves (every curve is then a hole)

    Returns
    -------
    BoundaryMesh

    Raises
    ------
    GeometryError
        For an open, degenerate or self-intersecting curve, crossing curves, a finite
        region without a single outer curve, or curves nested more than one deep.
    """
    _check_curves(specs)
    want_ccw = _orientations(specs, infinite)
    notes: list[str] = []
    total_len = sum(s.length() for s in specs)
    for s in specs:
        if s.size is not None and s.length() / s.size > MAX_ELEMENTS:
            raise GeometryError(
                f"{s.label}.size: {s.size:g} m would make {s.length() / s.size:.3g} elements on "
                f"a curve {s.length():.4g} m long (at most {MAX_ELEMENTS:.0e})"
            )
    nodes_l, conn_l, nen_l, tconn_l, tnn_l = [], [], [], [], []
    ename_l, ecurve_l, vs_l, ve_l = [], [], [], []
    names: list[str] = []
    exact: list[ExactPiece] = []
    n_off = 0
    t_off = 0
    for ci, spec in enumerate(specs):
        quadratic = spec.element == "quadratic"
        size = spec.size if spec.size is not None else total_len / 64.0
        if spec.size is None:
            notes.append(f"{spec.label}: element size chosen as {size:.4g} m")
        if spec.kind == "polygon":
            cnodes, e_name, e_first, e_last = _polygon_nodes(spec, ci, want_ccw[ci], size,
                                                             names, exact, notes)
        else:
            cnodes, e_name, e_first, e_last = _circle_nodes(spec, ci, want_ccw[ci], size,
                                                            names, exact)
        m = cnodes.shape[0]
        n_el = len(e_name)
        step = 2 if quadratic else 1
        conn, tconn, tnode_node = _curve_connectivity(m, e_first, e_last, step, n_off, t_off)
        nodes_l.append(cnodes)
        conn_l.append(conn)
        nen_l.append(np.full(n_el, step + 1, dtype=np.int64))
        tconn_l.append(tconn)
        tnn_l.append(np.asarray(tnode_node, dtype=np.int64))
        ename_l.append(np.asarray(e_name, dtype=np.int64))
        ecurve_l.append(np.full(n_el, ci, dtype=np.int64))
        vs_l.append(np.asarray(e_first, bool))
        ve_l.append(np.asarray(e_last, bool))
        n_off += m
        t_off += len(tnode_node)
    mesh = BoundaryMesh(
        nodes=np.vstack(nodes_l),
        conn=np.vstack(conn_l),
        nen=np.concatenate(nen_l),
        tconn=np.vstack(tconn_l),
        tnode_node=np.concatenate(tnn_l),
        elem_name=np.concatenate(ename_l),
        elem_curve=np.concatenate(ecurve_l),
        elem_vertex_start=np.concatenate(vs_l),
        elem_vertex_end=np.concatenate(ve_l),
        names=names,
        exact=exact,
        curve_labels=[s.label for s in specs],
        curve_outer=list(want_ccw),
        notes=notes,
    )
    lengths = mesh.element_lengths()
    bad = np.flatnonzero(lengths <= 1e-12 * max(total_len, 1e-300))
    if bad.size:
        raise GeometryError(f"degenerate element(s) of zero length: {bad.tolist()[:10]}")
    return mesh


def _check_curves(specs: list[CurveSpec]) -> None:
    """Each curve valid (a simple polygon, a circle of positive radius, a positive size)
    and no two crossing; GeometryError otherwise."""
    if not specs:
        raise GeometryError("a region needs at least one boundary curve")
    for s in specs:
        if s.kind == "polygon":
            _check_polygon(s)
        elif not (s.radius > 0 and np.all(np.isfinite(s.center))):
            raise GeometryError(f"{s.label}: a circle needs a positive radius")
        if s.size is not None and not s.size > 0:
            raise GeometryError(f"{s.label}.size: must be positive (got {s.size})")
    for i in range(len(specs)):
        for j in range(i + 1, len(specs)):
            if _curves_cross(specs[i], specs[j]):
                raise GeometryError(f"{specs[i].label} and {specs[j].label} cross each other")


def _orientations(specs: list[CurveSpec], infinite: bool) -> list[bool]:
    """Whether each curve runs counter-clockwise (the outer curve of a finite region) or
    clockwise (holes, and every curve of an infinite region), from how deep it is nested;
    GeometryError for a nesting the region cannot have."""
    outlines = [_outline(s) for s in specs]
    depth = []
    for i in range(len(specs)):
        d = sum(
            _point_in_polygon(outlines[i][0], outlines[j]) for j in range(len(specs)) if j != i
        )
        depth.append(d)
    if infinite:
        nested = [specs[i].label for i in range(len(specs)) if depth[i] > 0]
        if nested:
            raise GeometryError(
                f"an infinite region is the exterior of its curves; {', '.join(nested)} lies "
                "inside another curve"
            )
        return [False] * len(specs)
    outer = [i for i in range(len(specs)) if depth[i] == 0]
    if len(outer) != 1:
        raise GeometryError(
            "a finite region needs exactly one outer curve enclosing the others; found "
            f"{len(outer)}: {', '.join(specs[i].label for i in outer)}"
        )
    deep = [specs[i].label for i in range(len(specs)) if depth[i] > 1]
    if deep:
        raise GeometryError(f"{', '.join(deep)} lies inside a hole of the region")
    return [depth[i] == 0 for i in range(len(specs))]


def _polygon_nodes(spec: CurveSpec, ci: int, ccw_wanted: bool, size: float,
                   names: list[str], exact: list[ExactPiece], notes: list[str]):
    """Nodes of a polygon (reversed to run as wanted, with a note), and per element its
    edge name's index (``names`` extended) and whether it starts or ends at a vertex;
    one exact segment per side is appended to ``exact``."""
    quadratic = spec.element == "quadratic"
    ccw = signed_area(np.asarray(spec.vertices, float)) > 0
    if ccw != ccw_wanted:
        spec = _reverse(spec)
        role = "outer boundary" if ccw_wanted else "hole or infinite-region boundary"
        notes.append(
            f"{spec.label}: polygon reversed to run "
            f"{'counter-clockwise' if ccw_wanted else 'clockwise'} ({role})"
        )
    v = np.asarray(spec.vertices, float)
    pts, e_name, e_first, e_last = [], [], [], []
    for k in range(len(v)):
        a, b = v[k], v[(k + 1) % len(v)]
        n_el = dict(spec.divisions).get(spec.names[k]) or max(
            1, int(np.ceil(np.linalg.norm(b - a) / size - 1e-9)))
        pts.append(_nodes_on_segment(a, b, n_el, quadratic))
        if spec.names[k] not in names:
            names.append(spec.names[k])
        e_name += [names.index(spec.names[k])] * n_el
        e_first += [True] + [False] * (n_el - 1)
        e_last += [False] * (n_el - 1) + [True]
        exact.append(ExactPiece("segment", a.copy(), b.copy(), np.zeros(2), 0.0, ci))
    return np.vstack(pts), e_name, e_first, e_last


def _circle_nodes(spec: CurveSpec, ci: int, ccw_wanted: bool, size: float,
                  names: list[str], exact: list[ExactPiece]):
    """Nodes of a circle (at least 4 elements) and per element its name's index and the
    vertex flags (none), as :func:`_polygon_nodes`; the exact circle is appended."""
    quadratic = spec.element == "quadratic"
    n_el = max(4, int(np.ceil(2 * np.pi * spec.radius / size - 1e-9)))
    m = 2 * n_el if quadratic else n_el
    th = 2 * np.pi * np.arange(m) / m
    if not ccw_wanted:
        th = -th
    c = np.asarray(spec.center, float)
    cnodes = c[None, :] + spec.radius * np.column_stack([np.cos(th), np.sin(th)])
    if spec.names[0] not in names:
        names.append(spec.names[0])
    e_name = [names.index(spec.names[0])] * n_el
    exact.append(ExactPiece("circle", c, c, c, float(spec.radius), ci))
    return cnodes, e_name, [False] * n_el, [False] * n_el


def _curve_connectivity(m: int, e_first: list[bool], e_last: list[bool], step: int,
                        n_off: int, t_off: int):
    """Connectivity of one closed curve of ``m`` nodes: elements of ``step + 1`` nodes
    ``conn`` [e, 3] (-1 padded, offset by ``n_off``), traction nodes ``tconn`` [e, 3]
    (offset by ``t_off``; one per element node, merged across joins that are not
    vertices) and the geometric node of each traction node."""
    n_el = len(e_first)
    loc = np.arange(n_el)[:, None] * step + np.arange(step + 1)[None, :]
    loc %= m
    conn = np.full((n_el, 3), -1, dtype=np.int64)
    conn[:, : step + 1] = loc + n_off
    tconn = np.full((n_el, 3), -1, dtype=np.int64)
    tcount = 0
    tnode_node = []
    for e in range(n_el):
        for a in range(step + 1):
            if a == 0 and e > 0 and not e_first[e]:
                tconn[e, 0] = tconn[e - 1, step]
                continue
            if a == step and e == n_el - 1 and not e_first[0] and not e_last[e]:
                tconn[e, step] = tconn[0, 0]
                continue
            tconn[e, a] = t_off + tcount
            tnode_node.append(conn[e, a])
            tcount += 1
    return conn, tconn, tnode_node
