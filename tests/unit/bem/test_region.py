"""BemRegion: conditions, the boundary solve, nodal forces and condensation F = F0 + K u."""

import numpy as np
import pytest

from bemdem.bem.region import EdgeCondition, boundary_state, element_geometry
from bemdem.errors import ModelError, SolverError
from conftest import circle, observed_order, polygon, region

QUAD = [[0.0, 0.0], [2.0, 0.0], [2.5, 1.0], [0.3, 1.2]]  # no right angles, no symmetry
Q_NAMES = ("a", "b", "c", "d")
SQUARE = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
S_NAMES = ("bottom", "right", "top", "left")
HOLE = polygon([[1.0, 0.4], [1.4, 0.5], [1.1, 0.8]], ("h1", "h2", "h3"), size=0.1, label="hole")


def _uniform_state(reg, A, u0=(0.0, 0.0)):
    """u = u0 + A x and its uniform stress sigma (Hooke's law with the region's G, nu*)."""
    eps = 0.5 * (A + A.T)
    sxx, syy, sxy = reg.material.stress(eps[0, 0], eps[1, 1], eps[0, 1])
    sig = np.array([[sxx, sxy], [sxy, syy]])
    return (lambda x: np.asarray(u0) + x @ A.T), sig


def _tnode_normals(reg):
    """Normal of each traction node from its own element (each side of a corner its own)."""
    m = reg.mesh
    xi = m.local_xi()
    n = np.zeros((m.n_tnodes, 2))
    for a in range(3):
        sel = m.conn[:, a] >= 0
        n[m.tconn[sel, a]] = element_geometry(m, np.flatnonzero(sel), xi[sel, a])[3]
    return n


def _curves(element):
    return [polygon(QUAD, Q_NAMES, element, 0.3),
            polygon(HOLE.vertices, HOLE.names, element, 0.1, label="hole")]


ALL = Q_NAMES + HOLE.names


@pytest.mark.parametrize("element", ["linear", "quadratic"])
def test_rigid_motion_gives_zero_traction(element):
    """A translation (prescribed edge by edge) and a small rotation (prescribed node by
    node through the condensed form, every edge an interface): no traction anywhere."""
    d = (1e-3, -2e-3)
    reg = region(_curves(element), conditions={n: {"displacement": d} for n in ALL})
    sol = reg.solve()
    assert np.allclose(sol.u, d, rtol=0, atol=1e-15)
    G = reg.material.G
    assert np.abs(sol.t).max() < 1e-9 * G * 2e-3
    reg = region(_curves(element))
    c = reg.condense(ALL)
    w = 1e-3
    xc = c.points - c.points.mean(axis=0)
    rec = c.recover(w * np.column_stack([-xc[:, 1], xc[:, 0]]))
    assert np.abs(rec.t).max() < 1e-9 * G * w


@pytest.mark.parametrize("element", ["linear", "quadratic"])
@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_uniform_stress_patch_gives_exact_traction(element, plane):
    """The displacement u = u0 + A x of a uniform strain prescribed at every node (outer
    polygon and a polygonal hole, through condensation onto all edges): the traction at
    every traction node is sigma n to round-off, n the normal of that node's own side at a
    corner; the nodal forces are the consistent forces of sigma n."""
    reg = region(_curves(element), E=2e10, nu=0.3, plane=plane)
    A = np.array([[1.0, 0.4], [-0.3, -0.6]]) * 1e-4
    u_of, sig = _uniform_state(reg, A, (2e-4, -1e-4))
    c = reg.condense(ALL)
    u = u_of(c.points)
    rec = c.recover(u)
    expect = _tnode_normals(reg) @ sig.T
    # round-off amplified by the conditioning of the system: ~2e-8 seen
    assert np.abs(rec.t - expect).max() < 1e-7 * np.abs(sig).max()
    assert np.abs(rec.u[c.nodes] - u).max() == 0.0
    Mx = reg.consistent_matrix(np.arange(reg.mesh.n_elements))
    F_expect = (Mx @ expect)[c.nodes]
    assert np.abs(c.forces(u) - F_expect).max() < 1e-7 * np.abs(F_expect).max()


@pytest.mark.parametrize("element", ["linear", "quadratic"])
def test_uniform_stress_patch_mixed_conditions(element):
    """Rollers on two edges, tractions sigma n on the others (the total traction given with
    an in-situ stress part): the solve returns u = A x and t = sigma n exactly."""
    sxx, syy = 3e6, -5e6
    insitu = (-1e6, -2e6, 0.0)
    reg = region([polygon(SQUARE, S_NAMES, element, 0.25)], E=3e10, nu=0.2, insitu=insitu,
                 conditions={"left": {"displacement": (0.0, None)},
                             "bottom": {"displacement": (None, 0.0)},
                             "right": {"traction": (sxx, 0.0)},
                             "top": {"pressure": -syy}})
    sol = reg.solve()
    # induced stress = total - in-situ
    dsx, dsy = sxx - insitu[0], syy - insitu[1]
    exx, eyy, _ = reg.material.strain(dsx, dsy, 0.0)
    x = reg.mesh.nodes
    assert np.abs(sol.u - np.column_stack([exx * x[:, 0], eyy * x[:, 1]])).max() < \
        1e-9 * abs(eyy)
    sig = np.array([[sxx, 0.0], [0.0, syy]])
    assert np.abs(reg.total_traction(sol) - _tnode_normals(reg) @ sig.T).max() < 1e-7 * 5e6
    # boundary stress and gradient recovered from the boundary solution alone
    e = np.arange(reg.mesh.n_elements)
    for xi in (-0.7, 0.1, 0.9):
        _, ub, grad, s = boundary_state(reg, sol, e, np.full(e.size, xi))
        assert np.allclose(grad, [[exx, 0.0], [0.0, eyy]], rtol=0, atol=1e-7 * abs(eyy))
        assert np.allclose(s, [[dsx, 0.0], [0.0, dsy]], rtol=0, atol=1e-7 * 5e6)


def test_insitu_stress_in_equilibrium_induces_nothing():
    """Boundary tractions equal to the in-situ traction sigma0 n and zero displacements
    on the supports: the rock stays as it was, induced u = 0 and t = 0."""
    s0 = (-4e6, -9e6, 0.0)
    reg = region([polygon(SQUARE, S_NAMES, size=0.25)], insitu=s0,
                 conditions={"bottom": {"displacement": (0.0, 0.0)},
                             "left": {"traction": (-s0[0], 0.0)},
                             "right": {"traction": (s0[0], 0.0)},
                             "top": {"pressure": -s0[1]}})
    sol = reg.solve()
    assert np.abs(sol.u).max() < 1e-12 * 9e6 / reg.material.E
    assert np.abs(sol.t).max() < 1e-8 * 9e6


def test_pressure_is_minus_p_times_the_outward_normal():
    """A hole under pressure p in an infinite plane: t = -p n, with n into the hole."""
    p = 2e6
    reg = region([circle((0, 0), 1.0, "wall", size=0.2)], infinite=True,
                 conditions={"wall": {"pressure": p}})
    sol = reg.solve()
    xt = reg.mesh.nodes[reg.mesh.tnode_node]
    assert np.allclose(reg.total_traction(sol), p * xt / 1.0, rtol=0, atol=1e-12 * p)


def test_support_detection_and_floating_region():
    reg = region([polygon(SQUARE, S_NAMES, size=0.5)],
                 conditions={"bottom": {"displacement": (None, 0.0)}})
    assert not reg.is_supported()  # slides along x
    with pytest.raises(SolverError, match="floats"):
        reg.solve()
    assert reg.is_supported(("left",))  # an interface on another edge holds it
    reg = region([polygon(SQUARE, S_NAMES, size=0.5)],
                 conditions={"bottom": {"displacement": (None, 0.0)},
                             "left": {"displacement": (0.0, None)}})
    assert reg.is_supported()
    assert region([circle((0, 0), 1, "w", size=0.5)], infinite=True).is_supported()
    with pytest.raises(ModelError, match="unknown edge"):
        region([polygon(SQUARE, S_NAMES, size=0.5)], conditions={"roof": EdgeCondition()})


@pytest.mark.parametrize("element", ["linear", "quadratic"])
def test_consistent_matrix_and_nodal_forces(element):
    """N_jn = int N_j N_n dS: all entries sum to the boundary length (partition of unity
    twice); a uniform traction on an edge gives forces summing to t L thickness, with
    the consistent split (h/2, h/2 linear; h/6, 2h/3, h/6 quadratic per element)."""
    reg = region(_curves(element), thickness=0.5,
                 conditions={"a": {"displacement": (0, 0)}, "c": {"traction": (1e6, -2e6)}})
    m = reg.mesh
    Mx = reg.consistent_matrix(np.arange(m.n_elements))
    length = np.sum(m.element_lengths())
    assert Mx.sum() == pytest.approx(length, rel=1e-13)
    if element == "linear":  # hat functions: a non-negative mass matrix
        assert np.all(Mx >= 0.0)
    sol = reg.solve()
    nodes, F = reg.nodal_forces(sol, ["c"])
    Lc = np.linalg.norm(np.array(QUAD[3]) - QUAD[2])
    assert np.allclose(F.sum(axis=0), 0.5 * Lc * np.array([1e6, -2e6]), rtol=1e-12)
    h = Lc / m.elements_named(["c"]).size
    ends = np.isin(nodes, [m.conn[m.elements_named(["c"])[0], 0],
                           m.conn[m.elements_named(["c"])[-1], -1 if element == "quadratic"
                                  else 1]])
    end_share = h / 6 if element == "quadratic" else h / 2
    assert np.allclose(F[ends], 0.5 * end_share * np.array([1e6, -2e6]), rtol=1e-12)


# ------------------------------------------------------------------------ condensation
def test_condensed_forces_of_a_uniform_state_and_thickness():
    """Rollers left and bottom, right edge free, interface on top: u_top = (exx x, eyy y)
    of a uniaxial stress syy gives exactly the consistent nodal forces of (0, syy); the
    inverse returns u; F0 (no loads) vanishes; K and F scale with the thickness."""
    syy = -4e6
    conds = {"left": {"displacement": (0.0, None)}, "bottom": {"displacement": (None, 0.0)}}
    reg = region([polygon(SQUARE, S_NAMES, "quadratic", 0.25)], E=2e10, nu=0.25,
                 conditions=conds, thickness=2.0)
    c = reg.condense(["top"])
    assert c.supported and np.abs(c.F0).max() == 0.0
    exx, eyy, _ = reg.material.strain(0.0, syy, 0.0)
    u = np.column_stack([exx * c.points[:, 0], eyy * c.points[:, 1]])
    F = c.forces(u)
    h = 0.25
    interior_vertex = np.isclose(np.mod(c.points[:, 0], h), 0) | np.isclose(
        np.mod(c.points[:, 0], h), h)
    corner = np.isclose(c.points[:, 0], 0) | np.isclose(c.points[:, 0], 1)
    share = np.where(corner, h / 6, np.where(interior_vertex, h / 3, 2 * h / 3))
    assert np.allclose(F[:, 1], 2.0 * share * syy, rtol=1e-8)
    assert np.abs(F[:, 0]).max() < 1e-8 * abs(syy) * h
    assert np.abs(c.displacements(F) - u).max() < 1e-9 * abs(eyy)
    rec = c.recover(u)
    assert np.abs(rec.t - _tnode_normals(reg) @ np.diag([0.0, syy]).T).max() < 1e-6 * abs(syy)
    c1 = region([polygon(SQUARE, S_NAMES, "quadratic", 0.25)], E=2e10, nu=0.25,
                conditions=conds, thickness=1.0).condense(["top"])
    assert np.allclose(c.K, 2.0 * c1.K, rtol=1e-13, atol=0)


def test_condensed_load_term_F0_with_insitu_stress():
    """Interface fixed, the rest in equilibrium with the in-situ stress: F0 is the
    consistent nodal force of the in-situ traction (0, syy) on the interface."""
    sxx, syy = -3e6, -7e6
    for element, share in (("linear", [1 / 8, 1 / 4, 1 / 4, 1 / 4, 1 / 8]),
                           ("quadratic", [1 / 24, 1 / 6, 1 / 12, 1 / 6, 1 / 12, 1 / 6, 1 / 12,
                                          1 / 6, 1 / 24])):
        reg = region([polygon(SQUARE, S_NAMES, element, 0.25)], insitu=(sxx, syy, 0.0),
                     thickness=2.0,
                     conditions={"bottom": {"displacement": (0, 0)},
                                 "left": {"traction": (-sxx, 0)},
                                 "right": {"traction": (sxx, 0)}})
        c = reg.condense(["top"])
        order = np.argsort(c.points[:, 0])
        assert np.allclose(c.F0[order, 1], 2.0 * syy * np.array(share), rtol=1e-12)
        assert np.abs(c.F0[:, 0]).max() < 1e-12 * abs(syy)
        assert np.allclose(c.F0.sum(axis=0), [0.0, 2.0 * syy], rtol=1e-12, atol=1e-6)


def _betti_error(c, u, v):
    """|v.K u - u.K v| / sqrt(u.K u v.K v): Betti's reciprocity for two interface fields."""
    u, v = u.ravel(), v.ravel()
    return abs(v @ c.K @ u - u @ c.K @ v) / np.sqrt(abs((u @ c.K @ u) * (v @ c.K @ v)))


def test_condensed_stiffness_symmetric_positive_definite():
    """Square held by its fixed outer edge, condensed onto a circular hole.  Collocation is
    not a Galerkin method, so K is not symmetric entry by entry (a few per cent, not
    shrinking with h); the elastic energy it represents is: Betti's reciprocity
    v.K u = u.K v for smooth u, v holds to the discretisation error, O(h^4) with quadratic
    elements.  The symmetric part is positive definite (the region is held)."""
    hs, errs = [0.5, 0.25], []
    for h in hs:
        reg = region([polygon([[-2, -2], [2, -2], [2, 2], [-2, 2]], ("o",) * 4, size=h),
                      circle((0.3, 0.2), 1.0, "inner", size=h)],
                     conditions={"o": {"displacement": (0, 0)}})
        c = reg.condense(["inner"])
        th = np.arctan2(c.points[:, 1] - 0.2, c.points[:, 0] - 0.3)
        u = np.column_stack([np.cos(2 * th), np.sin(th)])
        v = np.column_stack([np.sin(3 * th), np.cos(th) ** 2])
        errs.append(_betti_error(c, u, v))
        asym = np.abs(c.K - c.K.T).max() / np.abs(c.K).max()
        assert 1e-3 < asym < 0.1
        ev = np.linalg.eigvalsh(0.5 * (c.K + c.K.T))
        assert ev.min() > 0.05 * ev.max()
        assert c.supported
    assert errs[-1] < 2e-7
    assert observed_order(hs, errs) > 3.5


def test_infinite_region_stiffness_has_the_translations_as_null_space():
    """Hole in an infinite plane: a rigid translation of the wall costs no force (2D
    Kelvin solution, net force zero at infinity), a rotation does; K is PSD with exactly
    two zero modes spanning the translations."""
    reg = region([polygon([[0, 0], [1, 0], [1.2, 0.9], [0.1, 0.7]], "abcd", size=0.2)],
                 infinite=True)
    c = reg.condense(["a", "b", "c", "d"])
    n = c.points.shape[0]
    tx, ty = np.tile([1.0, 0.0], n), np.tile([0.0, 1.0], n)
    scale = np.abs(c.K).max()
    for t in (tx, ty):
        assert np.abs(c.K @ t).max() < 1e-9 * scale
        assert np.abs(t @ c.K).max() < 1e-9 * scale  # net force of any wall motion is zero
    xc = c.points - c.points.mean(axis=0)
    rot = np.column_stack([-xc[:, 1], xc[:, 0]]).ravel()
    assert rot @ c.K @ rot > 1e-3 * scale * rot @ rot
    ev, vec = np.linalg.eigh(0.5 * (c.K + c.K.T))
    assert np.abs(ev[:2]).max() < 1e-10 * ev[-1] and ev[2] > 1e-3 * ev[-1]
    basis = np.column_stack([tx, ty]) / np.sqrt(n)
    assert np.allclose(np.linalg.svd(basis.T @ vec[:, :2], compute_uv=False), 1.0, atol=1e-9)
    assert c.supported
    # the inverse fixes the translation by zero displacement at infinity; forces with a
    # net resultant are refused
    with pytest.raises(SolverError, match="net"):
        c.displacements(np.tile([1.0, 0.0], (n, 1)))


def test_finite_region_floating_on_its_interface_has_three_rigid_modes():
    """Whole boundary condensed, nothing else holding the region: K u = 0 for the two
    translations and the rotation (they cause no traction), the other modes positive."""
    reg = region([polygon(QUAD, Q_NAMES, size=0.3)])
    c = reg.condense(Q_NAMES)
    assert not c.supported
    n = c.points.shape[0]
    xc = c.points - c.points.mean(axis=0)
    modes = [np.tile([1.0, 0.0], n), np.tile([0.0, 1.0], n),
             np.column_stack([-xc[:, 1], xc[:, 0]]).ravel()]
    for mo in modes:
        assert np.abs(c.K @ mo).max() < 1e-9 * np.abs(c.K).max() * np.abs(mo).max()
    s = np.linalg.svd(c.K, compute_uv=False)
    assert s[-3] < 1e-10 * s[0] and s[-4] > 1e-3 * s[0]
    with pytest.raises(SolverError, match="floats"):
        c.displacements(np.zeros((n, 2)))
