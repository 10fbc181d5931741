"""Numba kernels of the disc packing generators (private; plain arrays in and out).

Region data
    ``seg`` : [M, 4] float64, every boundary edge ``(ax, ay, bx, by)`` of the outer polygon
    and of the holes; ``circ`` : [4] float64 ``(cx, cy, r_inner, r_outer)``.  When
    ``circ[3] > 0`` the region is the exact annulus ``r_inner <= |x - c| <= r_outer`` (a
    disc when ``r_inner == 0``) and ``seg`` is ignored; otherwise it is the polygon given
    by ``seg`` under the even-odd (crossing number) rule, Shimrat, CACM 5 (1962) 434, with
    the half-open convention of O'Rourke, *Computational Geometry in C* (1998), 7.4.

Cell grids
    Uniform cells of side ``h`` over ``[x0, x0 + nx h) x [y0, y0 + ny h)``; indices are
    clamped to the grid, which is monotone and 1-Lipschitz in cell units, so two points at
    distance ``<= h`` always lie in the same or in adjacent cells (Allen & Tildesley,
    *Computer Simulation of Liquids* (1987), 5.3.2).  The packing kernels also keep, per
    cell, the boundary edges within a reach ``rq`` (``bnd``, see :func:`build_local`), so
    that a trial disc is tested against a few edges instead of all of them.

Placements
    A disc of radius r touching discs A and B has its centre at the apex of the triangle
    with sides ``|AB|``, ``r_A + r``, ``r_B + r`` (:func:`_tangent`); one touching disc i
    and the boundary lies on the intersection of the circle ``|x - x_i| = r_i + r`` with an
    edge's parallel, a vertex's circle or an annulus' circle at distance ``r + lift``
    (:func:`_wall_candidates`).
"""

import numpy as np
from numba import njit, prange

_BUF = 64  # overlapping front discs remembered per trial placement


# --------------------------------------------------------------------------- geometry


@njit(cache=True)
def _seg_dist2(px, py, ax, ay, bx, by):
    vx = bx - ax
    vy = by - ay
    L2 = vx * vx + vy * vy
    s = 0.0
    if L2 > 0.0:
        s = ((px - ax) * vx + (py - ay) * vy) / L2
        s = min(1.0, max(0.0, s))
    qx = ax + s * vx - px
    qy = ay + s * vy - py
    return qx * qx + qy * qy


@njit(cache=True)
def _inside_dist(px, py, seg, circ):
    """(inside, distance to the boundary) of one point."""
    if circ[3] > 0.0:
        dx = px - circ[0]
        dy = py - circ[1]
        r = np.sqrt(dx * dx + dy * dy)
        d = circ[3] - r
        inside = r <= circ[3]
        if circ[2] > 0.0:
            d = min(abs(d), abs(r - circ[2]))
            inside = inside and r >= circ[2]
        else:
            d = abs(d)
        return inside, d
    inside = False
    d2 = np.inf
    for k in range(seg.shape[0]):
        ax, ay, bx, by = seg[k, 0], seg[k, 1], seg[k, 2], seg[k, 3]
        if (ay > py) != (by > py):
            xint = ax + (py - ay) * (bx - ax) / (by - ay)
            if px < xint:
                inside = not inside
        q = _seg_dist2(px, py, ax, ay, bx, by)
        if q < d2:
            d2 = q
    return inside, np.sqrt(d2)


@njit(cache=True)
def _contains_one(px, py, margin, seg, circ):
    """Inside at distance >= margin (margin < 0: inside or within -margin outside)."""
    if circ[3] > 0.0:
        dx = px - circ[0]
        dy = py - circ[1]
        r = np.sqrt(dx * dx + dy * dy)
        if not r <= circ[3] - margin:
            return False
        if circ[2] > 0.0 and not r >= circ[2] + margin:
            return False
        return True
    inside, d = _inside_dist(px, py, seg, circ)
    if margin >= 0.0:
        return inside and d >= margin
    return inside or d <= -margin


@njit(cache=True)
def build_local(seg, x0, y0, h, nx, ny, rq):
    """Cell lists of the boundary edges: for each cell, the edges within ``rq`` of it.

    Returns CSR arrays ``(start [nx ny + 1], edges)``; an edge is listed for a cell when
    its distance to the cell centre is at most ``rq + h / sqrt 2``.
    """
    M = seg.shape[0]
    reach = rq + h * np.sqrt(0.5) * (1.0 + 1e-9)
    count = np.zeros(nx * ny + 1, dtype=np.int64)
    for sweep in range(2):
        if sweep == 1:
            for c in range(nx * ny):
                count[c + 1] += count[c]
            edges = np.empty(count[nx * ny], dtype=np.int64)
            fill = count[:-1].copy()
        for e in range(M):
            ax, ay, bx, by = seg[e, 0], seg[e, 1], seg[e, 2], seg[e, 3]
            i0, j0 = _cell(min(ax, bx) - reach, min(ay, by) - reach, x0, y0, h, nx, ny)
            i1, j1 = _cell(max(ax, bx) + reach, max(ay, by) + reach, x0, y0, h, nx, ny)
            for j in range(j0, j1 + 1):
                for i in range(i0, i1 + 1):
                    cx = x0 + (i + 0.5) * h
                    cy = y0 + (j + 0.5) * h
                    if _seg_dist2(cx, cy, ax, ay, bx, by) <= reach * reach:
                        c = j * nx + i
                        if sweep == 0:
                            count[c + 1] += 1
                        else:
                            edges[fill[c]] = e
                            fill[c] += 1
    return count, edges


@njit(cache=True)
def _local_inside_dist(px, py, bnd, x0, y0, h, nx, ny):
    """(inside, distance to the boundary, capped at rq) from the cell lists ``bnd``.

    ``bnd = (seg, circ, eprev, enext, start, edges, cin, rq)``.  The nearest listed edge
    gives the distance; the side is that of the nearest edge (left = inside, the rings
    being counter-clockwise outside and clockwise round holes) or, when the nearest point
    is a vertex, inside iff left of both edges at a convex vertex, of either at a reflex
    one.  With no edge within rq the point is on the side of its cell centre (``cin``).
    Annuli and points off the grid use the exact global test.
    """
    seg, circ, eprev, enext, start, edges, cin, rq = bnd
    if circ[3] > 0.0:
        return _inside_dist(px, py, seg, circ)
    fx = (px - x0) / h
    fy = (py - y0) / h
    if not (fx >= 0.0 and fy >= 0.0 and fx < nx and fy < ny):
        return _inside_dist(px, py, seg, circ)
    c = int(fy) * nx + int(fx)
    best = np.inf
    be = -1
    bs = 0.0
    for q in range(start[c], start[c + 1]):
        e = edges[q]
        ax, ay, bx, by = seg[e, 0], seg[e, 1], seg[e, 2], seg[e, 3]
        vx = bx - ax
        vy = by - ay
        L2 = vx * vx + vy * vy
        t = 0.0
        if L2 > 0.0:
            t = min(1.0, max(0.0, ((px - ax) * vx + (py - ay) * vy) / L2))
        qx = ax + t * vx - px
        qy = ay + t * vy - py
        d2 = qx * qx + qy * qy
        if d2 < best:
            best = d2
            be = e
            bs = t
    if be < 0 or best > rq * rq:
        return cin[c], rq
    if bs <= 0.0 or bs >= 1.0:
        e1 = eprev[be] if bs <= 0.0 else be
        e2 = be if bs <= 0.0 else enext[be]
        ux = seg[e1, 2] - seg[e1, 0]
        uy = seg[e1, 3] - seg[e1, 1]
        wx = seg[e2, 2] - seg[e2, 0]
        wy = seg[e2, 3] - seg[e2, 1]
        l1 = ux * (py - seg[e1, 1]) - uy * (px - seg[e1, 0]) > 0.0
        l2 = wx * (py - seg[e2, 1]) - wy * (px - seg[e2, 0]) > 0.0
        inside = (l1 and l2) if ux * wy - uy * wx > 0.0 else (l1 or l2)
    else:
        inside = (seg[be, 2] - seg[be, 0]) * (py - seg[be, 1]) - (seg[be, 3] - seg[be, 1]) * (
            px - seg[be, 0]) > 0.0
    return inside, np.sqrt(best)


@njit(cache=True)
def _local_contains(px, py, margin, bnd, x0, y0, h, nx, ny):
    """Inside at distance >= margin (0 <= margin < rq), by :func:`_local_inside_dist`."""
    inside, d = _local_inside_dist(px, py, bnd, x0, y0, h, nx, ny)
    return inside and d >= margin


@njit(cache=True, parallel=True)
def local_query(points, margin, bnd, x0, y0, h, nx, ny):
    """(inside at distance >= margin[i], distance capped at rq) by the cell lists."""
    n = points.shape[0]
    ok = np.zeros(n, dtype=np.bool_)
    dist = np.empty(n)
    for i in prange(n):
        ins, d = _local_inside_dist(points[i, 0], points[i, 1], bnd, x0, y0, h, nx, ny)
        ok[i] = ins and d >= margin[i]
        dist[i] = d
    return ok, dist


@njit(cache=True, parallel=True)
def contains(points, margin, seg, circ):
    """Boolean [n]: point i inside the region at distance >= margin[i]."""
    n = points.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    for i in prange(n):
        out[i] = _contains_one(points[i, 0], points[i, 1], margin[i], seg, circ)
    return out


@njit(cache=True, parallel=True)
def boundary_distance(points, seg, circ):
    """Distance [n] from each point to the nearest boundary curve."""
    n = points.shape[0]
    out = np.empty(n)
    for i in prange(n):
        _, d = _inside_dist(points[i, 0], points[i, 1], seg, circ)
        out[i] = d
    return out


@njit(cache=True)
def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def _on_segment(ax, ay, bx, by, cx, cy):
    """Collinear point c lies within the bounding box of segment ab."""
    return min(ax, bx) <= cx <= max(ax, bx) and min(ay, by) <= cy <= max(ay, by)


@njit(cache=True)
def _segments_meet(a, b):
    ax, ay, bx, by = a[0], a[1], a[2], a[3]
    cx, cy, dx, dy = b[0], b[1], b[2], b[3]
    d1 = _orient(cx, cy, dx, dy, ax, ay)
    d2 = _orient(cx, cy, dx, dy, bx, by)
    d3 = _orient(ax, ay, bx, by, cx, cy)
    d4 = _orient(ax, ay, bx, by, dx, dy)
    if ((d1 > 0 and d2 < 0) or (d1 < 0 and d2 > 0)) and (
        (d3 > 0 and d4 < 0) or (d3 < 0 and d4 > 0)
    ):
        return True
    if d1 == 0 and _on_segment(cx, cy, dx, dy, ax, ay):
        return True
    if d2 == 0 and _on_segment(cx, cy, dx, dy, bx, by):
        return True
    if d3 == 0 and _on_segment(ax, ay, bx, by, cx, cy):
        return True
    if d4 == 0 and _on_segment(ax, ay, bx, by, dx, dy):
        return True
    return False


@njit(cache=True)
def first_crossing(seg, nxt):
    """First pair (k, l) of boundary edges that meet other than at a shared vertex.

    ``nxt[k]`` is the edge after ``k`` in its ring.  Consecutive edges only share their
    common vertex unless the ring doubles back on itself there.  Returns (-1, -1) when
    the rings are simple and disjoint.
    """
    M = seg.shape[0]
    for k in range(M):
        l = nxt[k]
        # consecutive edges k -> l doubling back (collinear, opposite directions)
        ux = seg[k, 2] - seg[k, 0]
        uy = seg[k, 3] - seg[k, 1]
        vx = seg[l, 2] - seg[l, 0]
        vy = seg[l, 3] - seg[l, 1]
        if ux * vy - uy * vx == 0.0 and ux * vx + uy * vy < 0.0:
            return k, l
    for k in range(M):
        for l in range(k + 1, M):
            if nxt[k] == l or nxt[l] == k:
                continue
            if _segments_meet(seg[k], seg[l]):
                return k, l
    return -1, -1


# --------------------------------------------------------------------------- cell lists


@njit(cache=True)
def _cell(x, y, x0, y0, h, nx, ny):
    ix = int(np.floor((x - x0) / h))
    iy = int(np.floor((y - y0) / h))
    ix = min(max(ix, 0), nx - 1)
    iy = min(max(iy, 0), ny - 1)
    return ix, iy


@njit(cache=True)
def contact_pairs(pos, rad, tol, x0, y0, h, nx, ny):
    """All pairs i < j with ``sqrt(dx^2 + dy^2) - (r_i + r_j) <= tol``, sorted by (i, j).

    ``h`` must be at least ``2 max(r) + tol`` (the largest pair cut-off).
    """
    n = pos.shape[0]
    key = np.empty(n, dtype=np.int64)
    for i in range(n):
        ix, iy = _cell(pos[i, 0], pos[i, 1], x0, y0, h, nx, ny)
        key[i] = iy * nx + ix
    order = np.argsort(key)
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(n):
        start[key[i] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    count = np.zeros(n, dtype=np.int64)
    for i in range(n):
        ix = key[i] % nx
        iy = key[i] // nx
        c = 0
        for jy in range(max(iy - 1, 0), min(iy + 2, ny)):
            for jx in range(max(ix - 1, 0), min(ix + 2, nx)):
                cc = jy * nx + jx
                for q in range(start[cc], start[cc + 1]):
                    j = order[q]
                    if j <= i:
                        continue
                    dx = pos[j, 0] - pos[i, 0]
                    dy = pos[j, 1] - pos[i, 1]
                    if np.sqrt(dx * dx + dy * dy) - (rad[i] + rad[j]) <= tol:
                        c += 1
        count[i] = c
    offset = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        offset[i + 1] = offset[i] + count[i]
    pairs = np.empty((offset[n], 2), dtype=np.int64)
    for i in range(n):
        ix = key[i] % nx
        iy = key[i] // nx
        p = offset[i]
        for jy in range(max(iy - 1, 0), min(iy + 2, ny)):
            for jx in range(max(ix - 1, 0), min(ix + 2, nx)):
                cc = jy * nx + jx
                for q in range(start[cc], start[cc + 1]):
                    j = order[q]
                    if j <= i:
                        continue
                    dx = pos[j, 0] - pos[i, 0]
                    dy = pos[j, 1] - pos[i, 1]
                    if np.sqrt(dx * dx + dy * dy) - (rad[i] + rad[j]) <= tol:
                        pairs[p, 0] = i
                        pairs[p, 1] = j
                        p += 1
        # insertion sort of this particle's partners
        for a in range(offset[i] + 1, offset[i + 1]):
            v = pairs[a, 1]
            b = a - 1
            while b >= offset[i] and pairs[b, 1] > v:
                pairs[b + 1, 1] = pairs[b, 1]
                b -= 1
            pairs[b + 1, 1] = v
    return pairs


# --------------------------------------------------------------------------- binary heap


@njit(cache=True)
def _heap_push(hk, hv, size, k, v):
    i = size
    hk[i] = k
    hv[i] = v
    while i > 0:
        p = (i - 1) // 2
        if hk[p] < hk[i] or (hk[p] == hk[i] and hv[p] <= hv[i]):
            break
        hk[p], hk[i] = hk[i], hk[p]
        hv[p], hv[i] = hv[i], hv[p]
        i = p
    return size + 1


@njit(cache=True)
def _heap_pop(hk, hv, size):
    size -= 1
    hk[0] = hk[size]
    hv[0] = hv[size]
    i = 0
    while True:
        a = 2 * i + 1
        if a >= size:
            break
        b = a + 1
        m = a
        if b < size and (hk[b] < hk[a] or (hk[b] == hk[a] and hv[b] < hv[a])):
            m = b
        if hk[i] < hk[m] or (hk[i] == hk[m] and hv[i] <= hv[m]):
            break
        hk[m], hk[i] = hk[i], hk[m]
        hv[m], hv[i] = hv[i], hv[m]
        i = m
    return size


# --------------------------------------------------------------------------- placements


@njit(cache=True)
def _tangent(ax, ay, ra, bx, by, rb, r, side):
    """Centre of a disc of radius r touching discs A and B, right (side=1) or left (-1) of AB.

    Triangle with sides |AB| = d, |AC| = a = ra + r, |BC| = b = rb + r:
    C = A + t u + side h n with t = (a^2 - b^2 + d^2) / (2 d), h = sqrt(a^2 - t^2),
    u = AB / d and n = (u_y, -u_x).
    """
    dx = bx - ax
    dy = by - ay
    d = np.sqrt(dx * dx + dy * dy)
    a = ra + r
    b = rb + r
    if d <= 0.0 or d > a + b:
        return False, 0.0, 0.0
    ux = dx / d
    uy = dy / d
    t = (a * a - b * b + d * d) / (2.0 * d)
    h = np.sqrt(max(a * a - t * t, 0.0))
    return True, ax + t * ux + side * h * uy, ay + t * uy - side * h * ux


@njit(cache=True)
def _wall_candidates(xi, yi, ri, r, bnd, lift, out, x0, y0, h, nx, ny):
    """Centres of a disc of radius r touching disc i and the boundary; returns their count.

    The centre lies at ``w = r + lift`` from the boundary: on a parallel of an edge at
    distance w, on a circle of radius w about a vertex, or on the circle of radius
    ``r_outer - w`` or ``r_inner + w`` of an annulus, and on the circle of radius
    ``ri + r`` about disc i.  ``out`` needs ``6 M + 4`` rows.  The edges are those listed
    for the cell of disc i (all of them off the grid), which suffices for ``rq >= ri + 2 r +
    lift``.
    """
    seg, circ, _, _, start, edges, _, _ = bnd
    rho = ri + r
    w = r + lift
    k = 0
    if circ[3] > 0.0:
        for wall in range(2):
            if wall == 0:
                R = circ[3] - w
            else:
                if circ[2] <= 0.0:
                    continue
                R = circ[2] + w
            if R <= 0.0:
                continue
            dx = xi - circ[0]
            dy = yi - circ[1]
            d = np.sqrt(dx * dx + dy * dy)
            if d <= 0.0 or d > R + rho or d < abs(R - rho):
                continue
            t = (R * R - rho * rho + d * d) / (2.0 * d)
            hh = np.sqrt(max(R * R - t * t, 0.0))
            ux = dx / d
            uy = dy / d
            for side in (1.0, -1.0):
                out[k, 0] = circ[0] + t * ux + side * hh * uy
                out[k, 1] = circ[1] + t * uy - side * hh * ux
                k += 1
        return k
    reach2 = (rho + w) ** 2
    fx = (xi - x0) / h
    fy = (yi - y0) / h
    local = fx >= 0.0 and fy >= 0.0 and fx < nx and fy < ny
    c = int(fy) * nx + int(fx) if local else 0
    m = start[c + 1] - start[c] if local else seg.shape[0]
    for q in range(m):
        e = edges[start[c] + q] if local else q
        ax, ay, ex, ey = seg[e, 0], seg[e, 1], seg[e, 2], seg[e, 3]
        if _seg_dist2(xi, yi, ax, ay, ex, ey) > reach2:
            continue
        vx = ex - ax
        vy = ey - ay
        L = np.sqrt(vx * vx + vy * vy)
        if L <= 0.0:
            continue
        ux = vx / L
        uy = vy / L
        for side in (1.0, -1.0):
            # the parallel a + side w n + s u, n = (-u_y, u_x), meets circle (x_i, rho)
            lx = ax - side * w * uy
            ly = ay + side * w * ux
            s0 = (xi - lx) * ux + (yi - ly) * uy
            fx = lx + s0 * ux - xi
            fy = ly + s0 * uy - yi
            q = rho * rho - (fx * fx + fy * fy)
            if q < 0.0:
                continue
            sq = np.sqrt(q)
            for sgn in (1.0, -1.0):
                out[k, 0] = lx + (s0 + sgn * sq) * ux
                out[k, 1] = ly + (s0 + sgn * sq) * uy
                k += 1
        # the vertex a: circle (a, w) meets circle (x_i, rho)
        dx = xi - ax
        dy = yi - ay
        d = np.sqrt(dx * dx + dy * dy)
        if d > 0.0 and d <= w + rho and d >= abs(w - rho):
            t = (w * w - rho * rho + d * d) / (2.0 * d)
            hh = np.sqrt(max(w * w - t * t, 0.0))
            ux = dx / d
            uy = dy / d
            for side in (1.0, -1.0):
                out[k, 0] = ax + t * ux + side * hh * uy
                out[k, 1] = ay + t * uy - side * hh * ux
                k += 1
    return k


@njit(cache=True)
def _free(px, py, r, skip, skip2, pos, rad, head, link, x0, y0, h, nx, ny, eps):
    """No disc other than ``skip``, ``skip2`` overlaps the disc (px, py, r) by more than eps."""
    ix, iy = _cell(px, py, x0, y0, h, nx, ny)
    for jy in range(max(iy - 1, 0), min(iy + 2, ny)):
        for jx in range(max(ix - 1, 0), min(ix + 2, nx)):
            j = head[jy * nx + jx]
            while j >= 0:
                if j != skip and j != skip2:
                    dx = pos[j, 0] - px
                    dy = pos[j, 1] - py
                    lim = r + rad[j] - eps
                    if dx * dx + dy * dy < lim * lim:
                        return False
                j = link[j]
    return True


@njit(cache=True)
def _gap(px, py, r, skip, skip2, pos, rad, head, link, x0, y0, h, nx, ny, eps):
    """Smallest gap ``|x_j - p| - r - r_j`` to the discs j other than the skipped ones
    within the neighbouring cells (``inf`` if none); ``-inf`` if one overlaps by more
    than eps."""
    ix, iy = _cell(px, py, x0, y0, h, nx, ny)
    g = np.inf
    for jy in range(max(iy - 1, 0), min(iy + 2, ny)):
        for jx in range(max(ix - 1, 0), min(ix + 2, nx)):
            j = head[jy * nx + jx]
            while j >= 0:
                if j != skip and j != skip2:
                    dx = pos[j, 0] - px
                    dy = pos[j, 1] - py
                    lim = r + rad[j]
                    d = np.sqrt(dx * dx + dy * dy) - lim
                    if d < -eps:
                        return -np.inf
                    g = min(g, d)
                j = link[j]
    return g


@njit(cache=True)
def _grid_add(i, pos, head, link, x0, y0, h, nx, ny):
    ix, iy = _cell(pos[i, 0], pos[i, 1], x0, y0, h, nx, ny)
    c = iy * nx + ix
    link[i] = head[c]
    head[c] = i


@njit(cache=True)
def _edge_wall(A, B, r, pos, rad, bnd, lift, wall, head, link, x0, y0, h, nx, ny, eps):
    """Best free disc of radius r inside the region in the wedge of front edge A -> B.

    First choice: the disc touching A and B (right of A -> B) if it lies inside; else, of
    the discs touching the boundary and A or B, right of A -> B, the one nearest that
    position.  Returns (found, x, y).
    """
    ok, tx, ty = _tangent(pos[A, 0], pos[A, 1], rad[A], pos[B, 0], pos[B, 1], rad[B], r, 1.0)
    if not ok:
        d = np.hypot(pos[B, 0] - pos[A, 0], pos[B, 1] - pos[A, 1])
        s = (rad[A] + r) / d
        tx = pos[A, 0] + s * (pos[B, 0] - pos[A, 0])
        ty = pos[A, 1] + s * (pos[B, 1] - pos[A, 1])
    if _free(tx, ty, r, A, B, pos, rad, head, link, x0, y0, h, nx, ny, eps) and _local_contains(
            tx, ty, r, bnd, x0, y0, h, nx, ny):
        return True, tx, ty
    ux = pos[B, 0] - pos[A, 0]
    uy = pos[B, 1] - pos[A, 1]
    best = np.inf
    bx = 0.0
    by = 0.0
    for end in range(2):
        i = A if end == 0 else B
        m = _wall_candidates(pos[i, 0], pos[i, 1], rad[i], r, bnd, lift, wall, x0, y0, h, nx,
                             ny)
        for q in range(m):
            px = wall[q, 0]
            py = wall[q, 1]
            if ux * (py - pos[A, 1]) - uy * (px - pos[A, 0]) > 0.0:
                continue  # left of A -> B: inside the chain
            d2 = (px - tx) ** 2 + (py - ty) ** 2
            if d2 >= best:
                continue
            if not _free(px, py, r, i, -1, pos, rad, head, link, x0, y0, h, nx, ny, eps):
                continue
            if not _local_contains(px, py, r, bnd, x0, y0, h, nx, ny):
                continue
            best = d2
            bx = px
            by = py
    return best < np.inf, bx, by


# --------------------------------------------------------------------------- advancing front


@njit(cache=True)
def advancing_front(pool, flips, sx, sy, bnd, x0, y0, h, nx, ny, cap, eps, lift, look, fit):
    """Feng, Han & Owen (2003) advancing-front filling of a region, grown from (sx, sy).

    The front is a closed counter-clockwise chain of discs, started by three mutually
    touching discs at the seed.  The live front disc nearest the seed (binary heap) is
    taken; with ``flips[k]`` set at the k-th choice (cyclically) and its predecessor live,
    A is that predecessor, else the disc itself (all ``flips`` false: FHO's order).  A and
    its successor B receive a new disc C touching both, right of A -> B (outside the
    chain), of a radius from ``pool``:

    * best fit: of ``pool[used : used + fit]``, the radius whose C is inside the region
      (centre at distance >= r from the boundary), free, and nearest to a third disc or
      the boundary is swapped to ``pool[used]`` and C joins the chain between A and B;
    * otherwise, with r = pool[used]: C overlapping a front disc D shortens the chain
      (D forward of B: the discs from B to D's predecessor leave the front and B = D;
      D backward of A: the discs from D's successor to A leave and A = D; forward and
      backward are searched alternately, the nearest in the chain wins) and C is
      recomputed; A and B farther apart than 2 r: C touches A on the segment AB;
    * C crossing the boundary: of ``pool[used : used + look]``, the radius whose disc
      in the wedge of A -> B (see :func:`_edge_wall`) fits tightest is swapped forward
      and joins the chain between A and B; if there is none, A is retired (it stays in
      the chain but is never chosen again);
    * C blocked only by discs off the front (boundary discs the chain has passed under):
      A is retired.

    Overlap means a centre distance below ``r_i + r_j - eps``.  The seed discs may lie
    outside the region; the caller crops them.  ``pool`` is reordered in place.

    Returns (pos, rad, n, used, status, fallbacks, retired) with status 0 (done) or
    1 (capacity or pool exhausted); ``fallbacks`` counts the last case.
    """
    pos = np.empty((cap, 2))
    rad = np.empty(cap)
    head = np.full(nx * ny, -1, dtype=np.int64)
    link = np.full(cap, -1, dtype=np.int64)
    nxt = np.full(cap, -1, dtype=np.int64)
    prv = np.full(cap, -1, dtype=np.int64)
    onf = np.zeros(cap, dtype=np.bool_)
    dead = np.zeros(cap, dtype=np.bool_)
    hk = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    buf = np.empty(_BUF, dtype=np.int64)
    wall = np.empty((6 * bnd[0].shape[0] + 4, 2))
    hs = 0
    fallbacks = 0
    retired = 0
    if cap < 3 or pool.size < 3:
        return pos, rad, 0, 0, 1, 0, 0

    r0, r1, r2 = pool[0], pool[1], pool[2]
    pos[0, 0], pos[0, 1] = sx - 0.5 * (r0 + r1), sy
    pos[1, 0], pos[1, 1] = sx + 0.5 * (r0 + r1), sy
    _, cx, cy = _tangent(pos[0, 0], pos[0, 1], r0, pos[1, 0], pos[1, 1], r1, r2, -1.0)
    pos[2, 0], pos[2, 1] = cx, cy
    rad[0], rad[1], rad[2] = r0, r1, r2
    n = 3
    used = 3
    for i in range(3):
        nxt[i] = (i + 1) % 3
        prv[i] = (i + 2) % 3
        onf[i] = True
        _grid_add(i, pos, head, link, x0, y0, h, nx, ny)
        hs = _heap_push(hk, hv, hs, np.hypot(pos[i, 0] - sx, pos[i, 1] - sy), i)
    flen = 3
    status = 0
    it = 0

    while hs > 0:
        A = hv[0]
        if not onf[A] or dead[A]:
            hs = _heap_pop(hk, hv, hs)
            continue
        if n >= cap or used >= pool.size:
            status = 1
            break
        r = pool[used]
        if flips[it % flips.size] and not dead[prv[A]]:
            A = prv[A]  # the edge before A instead of the one after it
        it += 1
        B = nxt[A]
        placed = False
        while True:
            if fit > 1:
                # best fit: of the next ``fit`` radii, the free disc touching A and B that
                # comes closest to a third disc (swapped forward)
                bq = -1
                bs = np.inf
                for q in range(used, min(used + fit, pool.size)):
                    okq, qx, qy = _tangent(pos[A, 0], pos[A, 1], rad[A], pos[B, 0], pos[B, 1],
                                           rad[B], pool[q], 1.0)
                    if not okq:
                        continue
                    g = _gap(qx, qy, pool[q], A, B, pos, rad, head, link, x0, y0, h, nx, ny,
                             eps)
                    if g == -np.inf:
                        continue
                    ins, dw = _local_inside_dist(qx, qy, bnd, x0, y0, h, nx, ny)
                    if not (ins and dw >= pool[q]):
                        continue
                    g = min(g, dw - pool[q])
                    if bq < 0 or g < bs:
                        bq = q
                        bs = g
                        cx = qx
                        cy = qy
                if bq >= 0:
                    pool[used], pool[bq] = pool[bq], pool[used]
                    r = pool[used]
                    placed = True
                    break
            ok, cx, cy = _tangent(pos[A, 0], pos[A, 1], rad[A], pos[B, 0], pos[B, 1], rad[B],
                                  r, 1.0)
            if not ok:
                # A and B farther apart than 2 r: C touches A on the way to B
                d = np.hypot(pos[B, 0] - pos[A, 0], pos[B, 1] - pos[A, 1])
                s = (rad[A] + r) / d
                cx = pos[A, 0] + s * (pos[B, 0] - pos[A, 0])
                cy = pos[A, 1] + s * (pos[B, 1] - pos[A, 1])
                ok = True
            if not _local_contains(cx, cy, r, bnd, x0, y0, h, nx, ny):
                # C crosses the boundary: a disc in the wedge of A -> B next to the boundary,
                # of radius r or else the smallest of the next radii (swapped forward)
                found = False
                bs = np.inf
                for q in range(used, min(used + look, pool.size)):
                    okq, qx, qy = _edge_wall(A, B, pool[q], pos, rad, bnd, lift, wall, head,
                                             link, x0, y0, h, nx, ny, eps)
                    if not okq:
                        continue
                    g = _gap(qx, qy, pool[q], A, B, pos, rad, head, link, x0, y0, h, nx, ny,
                             eps)
                    _, dw = _local_inside_dist(qx, qy, bnd, x0, y0, h, nx, ny)
                    g = min(g, dw - pool[q])
                    if not found or g < bs:
                        found = True
                        bs = g
                        cx = qx
                        cy = qy
                        k = q
                if found:
                    pool[used], pool[k] = pool[k], pool[used]
                    r = pool[used]
                if found:
                    placed = True
                else:
                    dead[A] = True
                    retired += 1
                break
            nfront = 0
            nother = 0
            if ok:
                ix, iy = _cell(cx, cy, x0, y0, h, nx, ny)
                for jy in range(max(iy - 1, 0), min(iy + 2, ny)):
                    for jx in range(max(ix - 1, 0), min(ix + 2, nx)):
                        j = head[jy * nx + jx]
                        while j >= 0:
                            if j != A and j != B:
                                dx = pos[j, 0] - cx
                                dy = pos[j, 1] - cy
                                lim = r + rad[j] - eps
                                if dx * dx + dy * dy < lim * lim:
                                    if onf[j]:
                                        if nfront < _BUF:
                                            buf[nfront] = j
                                        nfront += 1
                                    else:
                                        nother += 1
                            j = link[j]
                if nfront == 0 and nother == 0:
                    placed = True
                    break
            if nfront > 0:
                mm = min(nfront, _BUF)
                f = B
                g = A
                D = -1
                forward = True
                for _ in range(flen):
                    f = nxt[f]
                    for q in range(mm):
                        if buf[q] == f:
                            D = f
                    if D >= 0:
                        break
                    g = prv[g]
                    for q in range(mm):
                        if buf[q] == g:
                            D = g
                    if D >= 0:
                        forward = False
                        break
                if D >= 0:
                    if forward:
                        x = B
                        while x != D:
                            onf[x] = False
                            flen -= 1
                            x = nxt[x]
                        nxt[A] = D
                        prv[D] = A
                        B = D
                    else:
                        x = nxt[D]
                        while x != B:
                            onf[x] = False
                            flen -= 1
                            x = nxt[x]
                        nxt[D] = B
                        prv[B] = D
                        A = D
                    if flen < 2:
                        break
                    continue
            # C blocked only by discs off the front (wall discs the chain has passed
            # under): A is retired, the gap is left to fill_gaps
            dead[A] = True
            fallbacks += 1
            break
        if placed:
            C = n
            pos[C, 0] = cx
            pos[C, 1] = cy
            rad[C] = r
            _grid_add(C, pos, head, link, x0, y0, h, nx, ny)
            nxt[A] = C
            prv[C] = A
            nxt[C] = B
            prv[B] = C
            onf[C] = True
            flen += 1
            hs = _heap_push(hk, hv, hs, np.hypot(cx - sx, cy - sy), C)
            n += 1
            used += 1
        elif flen <= 2:
            break
    return pos, rad, n, used, status, fallbacks, retired


# --------------------------------------------------------------------------- gap fill


@njit(cache=True)
def _fill_best(i, r, pos, rad, bnd, lift, wall, head, link, x0, y0, h, nx, ny, eps):
    """Free position inside, nearest the boundary, of a disc of radius r touching disc i
    and either another disc or the boundary.  Returns (found, x, y)."""
    xi = pos[i, 0]
    yi = pos[i, 1]
    ri = rad[i]
    best = np.inf
    bx = 0.0
    by = 0.0
    span = int(np.ceil((ri + 2.0 * r + h) / h))
    ix, iy = _cell(xi, yi, x0, y0, h, nx, ny)
    for jy in range(max(iy - span, 0), min(iy + span + 1, ny)):
        for jx in range(max(ix - span, 0), min(ix + span + 1, nx)):
            j = head[jy * nx + jx]
            while j >= 0:
                if j != i:
                    for side in (1.0, -1.0):
                        ok, px, py = _tangent(xi, yi, ri, pos[j, 0], pos[j, 1], rad[j], r, side)
                        if not ok:
                            break
                        if not _free(px, py, r, i, j, pos, rad, head, link, x0, y0, h, nx, ny,
                                     eps):
                            continue
                        ins, d = _local_inside_dist(px, py, bnd, x0, y0, h, nx, ny)
                        if ins and d >= r and d - r < best:
                            best = d - r
                            bx = px
                            by = py
                j = link[j]
    m = _wall_candidates(xi, yi, ri, r, bnd, lift, wall, x0, y0, h, nx, ny)
    for q in range(m):
        px = wall[q, 0]
        py = wall[q, 1]
        if not _free(px, py, r, i, -1, pos, rad, head, link, x0, y0, h, nx, ny, eps):
            continue
        ins, d = _local_inside_dist(px, py, bnd, x0, y0, h, nx, ny)
        if ins and d >= r and d - r < best:
            best = d - r
            bx = px
            by = py
    return best < np.inf, bx, by


@njit(cache=True)
def fill_gaps(pos, rad, n, pool, used, queue, bnd, x0, y0, h, nx, ny, eps, lift, look):
    """Add discs in the gaps left next to the boundary.

    For each disc i of the work list (in order) a disc of the current pool radius r (or
    else of the smallest of the next ``look`` radii, swapped forward) is tried at every
    position touching disc i and either another disc j or the boundary (see
    :func:`_wall_candidates`); of the free positions inside the region at distance >= r
    from the boundary the one nearest the boundary is taken, the new disc joins the work
    list and i is tried again; otherwise the list moves on.  Arrays ``pos``/``rad`` have
    spare capacity.

    Returns (n, used, status) with status 1 if the capacity or the pool ran out.
    """
    cap = pos.shape[0]
    head = np.full(nx * ny, -1, dtype=np.int64)
    link = np.full(cap, -1, dtype=np.int64)
    for i in range(n):
        _grid_add(i, pos, head, link, x0, y0, h, nx, ny)
    work = np.empty(queue.size + cap, dtype=np.int64)
    work[: queue.size] = queue
    nw = queue.size
    wall = np.empty((6 * bnd[0].shape[0] + 4, 2))
    qi = 0
    status = 0
    while qi < nw:
        if n >= cap or used >= pool.size:
            status = 1
            break
        i = work[qi]
        found = False
        k = used
        bx = 0.0
        by = 0.0
        for q in range(used, min(used + look, pool.size)):
            if found and pool[q] <= pool[k]:
                continue
            okq, qx, qy = _fill_best(i, pool[q], pos, rad, bnd, lift, wall, head, link, x0, y0,
                                     h, nx, ny, eps)
            if okq:
                found = True
                k = q
                bx = qx
                by = qy
        if found:
            pool[used], pool[k] = pool[k], pool[used]
        if found:
            pos[n, 0] = bx
            pos[n, 1] = by
            rad[n] = pool[used]
            _grid_add(n, pos, head, link, x0, y0, h, nx, ny)
            work[nw] = n
            nw += 1
            n += 1
            used += 1
        else:
            qi += 1
    return n, used, status
