"""Kernel tier of the BEM (bemdem.bem._kernels): Kelvin solution, element integrals,
collocation rows, Somigliana at interior points, nearest boundary point.

The references are written out here: the Kelvin kernels of Brebbia, Telles & Wrobel
(1984, ch. 5) in plain numpy, element integrals by graded composite Gauss rules, and the
physical identities the kernels must satisfy (traction of the displacement kernel by
Hooke's law, Navier's equation, the unit-force balance on a closed curve).
"""

import numpy as np
import pytest

from bemdem.bem import _kernels as K
from bemdem.bem.mesh import build_mesh
from bemdem.bem.quadrature import gauss_log, gauss_table
from bemdem.bem.region import element_geometry
from conftest import circle, polygon

G, NU = 3.0e9, 0.3
CU = 1.0 / (8.0 * np.pi * G * (1.0 - NU))
CT = -1.0 / (4.0 * np.pi * (1.0 - NU))
K34, K12 = 3.0 - 4.0 * NU, 1.0 - 2.0 * NU
GLX, GLW = gauss_table(16)
LGX, LGW = gauss_log(8)


def btw(r, n, ell=1.0):
    """Kelvin U_ij and T_ij (BTW 1984 eqs. 5.13, 5.15), r = x(Q) - x(P), n normal at Q:

    U_ij = 1/(8 pi G (1-nu)) [-(3-4nu) ln(r/ell) d_ij + r,i r,j]
    T_ij = -1/(4 pi (1-nu) r) {dr/dn [(1-2nu) d_ij + 2 r,i r,j] - (1-2nu)(r,i n_j - r,j n_i)}
    """
    r = np.asarray(r, float)
    n = np.asarray(n, float)
    rr = np.hypot(*r)
    d = r / rr
    I2 = np.eye(2)
    U = (-(3 - 4 * NU) * np.log(rr / ell) * I2 + np.outer(d, d)) / (8 * np.pi * G * (1 - NU))
    drdn = d @ n
    T = -(drdn * ((1 - 2 * NU) * I2 + 2 * np.outer(d, d))
          - (1 - 2 * NU) * (np.outer(d, n) - np.outer(n, d))) / (4 * np.pi * (1 - NU) * rr)
    return U, T


def kel(r, n, ell=1.0):
    """The package's kernel as 2x2 matrices."""
    U11, U12, U22, T11, T12, T21, T22 = K._kelvin_UT(r[0], r[1], n[0], n[1], CU, CT, K34,
                                                     K12, ell)
    return np.array([[U11, U12], [U12, U22]]), np.array([[T11, T12], [T21, T22]])


def _unit(a):
    a = np.asarray(a, float)
    return a / np.linalg.norm(a)


# ----------------------------------------------------------------- point kernels
def test_shape_functions_partition_of_unity_and_nodal_values():
    for nen, nodes in ((2, (-1.0, 1.0)), (3, (-1.0, 0.0, 1.0))):
        for xi in np.linspace(-1, 1, 9):
            v = K.shape(nen, xi)
            N, dN = np.array(v[:nen]), np.array(v[3:3 + nen])
            assert abs(N.sum() - 1.0) < 1e-15 and abs(dN.sum()) < 1e-15
            assert abs(N @ np.array(nodes) - xi) < 1e-15  # reproduces x = xi
            assert abs(dN @ np.array(nodes) - 1.0) < 1e-15
        for a, xa in enumerate(nodes):
            assert np.allclose(K.shape(nen, xa)[:nen], np.eye(nen)[a], atol=1e-15)


@pytest.mark.parametrize("r, n", [((1.0, 0.0), (0.0, 1.0)), ((0.3, -1.7), (0.6, 0.8)),
                                  ((-2e-3, 5e-4), _unit((1, 1))), ((40.0, 25.0), (-1, 0))])
def test_kelvin_kernels_match_the_closed_form(r, n):
    U, T = kel(r, n)
    Ur, Tr = btw(r, n)
    assert np.allclose(U, Ur, rtol=1e-13, atol=0)
    assert np.allclose(T, Tr, rtol=1e-13, atol=1e-13 * np.abs(Tr).max())


def test_kelvin_value_written_out():
    """One value by hand: r = (3, 4) (|r| = 5, r,1 = 0.6, r,2 = 0.8), n = (0, 1), so
    dr/dn = 0.8; nu = 0.3, ell = 1:
    U_11 = cu (-1.8 ln 5 + 0.36), U_12 = 0.48 cu, U_22 = cu (-1.8 ln 5 + 0.64);
    T_11 = ct/5 * 0.8 (0.4 + 0.72), T_12 = ct/5 (0.8*0.96 - 0.4*0.6),
    T_21 = ct/5 (0.8*0.96 + 0.4*0.6), T_22 = ct/5 * 0.8 (0.4 + 1.28)."""
    U, T = kel((3.0, 4.0), (0.0, 1.0))
    ln5 = np.log(5.0)
    assert np.allclose(U, CU * np.array([[-1.8 * ln5 + 0.36, 0.48], [0.48, -1.8 * ln5 + 0.64]]),
                       rtol=1e-14)
    f = CT / 5
    assert np.allclose(T, f * np.array([[0.8 * 1.12, 0.768 - 0.24], [0.768 + 0.24, 0.8 * 1.68]]),
                       rtol=1e-14)


def test_kelvin_symmetry_and_parity():
    """U_ij = U_ji and U(-r) = U(r) (reciprocity, P and Q swapped); T(-r) = -T(r)."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        r = rng.normal(size=2)
        n = _unit(rng.normal(size=2))
        U, T = kel(r, n)
        Um, Tm = kel(-r, n)
        assert U[0, 1] == U[1, 0]
        assert np.allclose(Um, U, rtol=1e-15, atol=0)
        assert np.allclose(Tm, -T, rtol=1e-14, atol=1e-20)
        # rotating r and n together rotates the kernels: U' = R U R^T
        c, s = np.cos(0.7), np.sin(0.7)
        Rm = np.array([[c, -s], [s, c]])
        Ur, Tr = kel(Rm @ r, Rm @ n)
        assert np.allclose(Ur, Rm @ U @ Rm.T, rtol=1e-12, atol=1e-12 * np.abs(U).max())
        assert np.allclose(Tr, Rm @ T @ Rm.T, rtol=1e-12, atol=1e-12 * np.abs(T).max())


def test_traction_kernel_is_the_traction_of_the_displacement_kernel():
    """T_ij = sigma_jk(U_i.) n_k with sigma by Hooke's law from the strain of U_i. (the
    displacement field of a unit force in direction i), derivatives by central differences."""
    P, Q, n = np.array([0.3, -0.2]), np.array([1.1, 0.5]), _unit((0.6, 0.8))
    h = 1e-5
    dU = np.zeros((2, 2, 2))  # [i, j, k] = d U_ij / d x_k (at Q)
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        dU[:, :, k] = (kel(Q + e - P, n)[0] - kel(Q - e - P, n)[0]) / (2 * h)
    lam = 2 * G * NU / (1 - 2 * NU)
    T_fd = np.zeros((2, 2))
    for i in range(2):
        eps = 0.5 * (dU[i] + dU[i].T)
        T_fd[i] = (2 * G * eps + lam * np.trace(eps) * np.eye(2)) @ n
    T = kel(Q - P, n)[1]
    assert np.abs(T_fd - T).max() < 1e-7 * np.abs(T).max()


def test_displacement_kernel_satisfies_navier():
    """Away from the source: G lap u + (lambda + G) grad div u = 0 for each U_i.."""
    P, Q = np.zeros(2), np.array([0.8, -0.45])
    h = 2e-4
    lam = 2 * G * NU / (1 - 2 * NU)

    def u(x):
        return kel(x - P, (1.0, 0.0))[0]

    e = np.eye(2) * h
    d2 = np.zeros((2, 2, 2, 2))  # [i, j, k, l] = d^2 U_ij / dx_k dx_l
    for k in range(2):
        for m in range(2):
            d2[:, :, k, m] = (u(Q + e[k] + e[m]) - u(Q + e[k] - e[m]) - u(Q - e[k] + e[m])
                              + u(Q - e[k] - e[m])) / (4 * h * h)
    for i in range(2):
        lap = d2[i, :, 0, 0] + d2[i, :, 1, 1]
        graddiv = np.array([d2[i, 0, 0, j] + d2[i, 1, 1, j] for j in range(2)])
        res = G * lap + (lam + G) * graddiv
        scale = G * np.abs(d2[i]).max()
        assert np.abs(res).max() < 1e-5 * scale


@pytest.mark.parametrize("P, expect", [((0.2, 0.1), -1.0), ((-0.6, 0.5), -1.0),
                                       ((1.7, 0.4), 0.0), ((0.0, -3.0), 0.0)])
def test_unit_force_balance_on_a_closed_circle(P, expect):
    """int_circle T_ij dS = -delta_ij for the source inside (the traction on the circle
    balances the unit point force), 0 outside (no force enclosed); trapezoid rule,
    spectrally accurate for the smooth periodic integrand."""
    th = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    S = np.zeros((2, 2))
    for t in th:
        q = np.array([np.cos(t), np.sin(t)])
        S += kel(q - np.asarray(P), q)[1] * (2 * np.pi / th.size)
    assert np.allclose(S, expect * np.eye(2), rtol=0, atol=1e-12)


def test_far_field_decay_and_length_scale():
    """U grows like -ln r (U(2r) - U(r) = -(3-4nu) cu ln 2 I), T decays like 1/r; the
    scale ell of the logarithm shifts U by a constant diagonal only."""
    r, n = np.array([0.6, -0.8]), _unit((0.2, 1.0))
    for s in (1.0, 10.0, 1e3):
        U1, T1 = kel(s * r, n)
        U2, T2 = kel(2 * s * r, n)
        assert np.allclose(U2 - U1, -K34 * CU * np.log(2) * np.eye(2), rtol=1e-12,
                           atol=1e-12 * CU)
        assert np.allclose(T2, 0.5 * T1, rtol=1e-13, atol=0)
    U1, T1 = kel(r, n, ell=1.0)
    U7, T7 = kel(r, n, ell=7.0)
    assert np.allclose(U7 - U1, K34 * CU * np.log(7.0) * np.eye(2), rtol=1e-12, atol=1e-12 * CU)
    assert np.array_equal(T7, T1)


# ----------------------------------------------------------------- element integrals
def _shape(ne, xi):
    if ne == 2:
        return np.array([0.5 * (1 - xi), 0.5 * (1 + xi)])
    return np.array([0.5 * xi * (xi - 1), 1 - xi * xi, 0.5 * xi * (xi + 1)])


def _dshape(ne, xi):
    return np.array([-0.5, 0.5]) if ne == 2 else np.array([xi - 0.5, -2 * xi, xi + 0.5])


def _btw_many(r, n, ell):
    """btw() vectorised over points: r, n [m, 2] -> U, T [m, 2, 2]."""
    rr = np.hypot(r[:, 0], r[:, 1])
    d = r / rr[:, None]
    I2 = np.eye(2)[None]
    dd = np.einsum("mi,mj->mij", d, d)
    U = (-(3 - 4 * NU) * np.log(rr / ell)[:, None, None] * I2 + dd) / (8 * np.pi * G * (1 - NU))
    drdn = np.sum(d * n, axis=1)[:, None, None]
    T = -(drdn * ((1 - 2 * NU) * I2 + 2 * dd)
          - (1 - 2 * NU) * (np.einsum("mi,mj->mij", d, n) - np.einsum("mi,mj->mij", n, d)))
    return U, T / (4 * np.pi * (1 - NU) * rr)[:, None, None]


def _nearest_xi(Xe, P):
    from scipy.optimize import minimize_scalar

    ne = Xe.shape[0]
    grid = np.linspace(-1, 1, 2001)
    k = int(np.argmin(np.linalg.norm(_shape(ne, grid).T @ Xe - P, axis=1)))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    return minimize_scalar(lambda t: np.linalg.norm(_shape(ne, t) @ Xe - P), bounds=(lo, hi),
                           method="bounded", options={"xatol": 1e-15}).x


def _reference(Xe, P, ell, xi0=None):
    """int U_ij N_a dS and int T_ij N_a dS [2, ne, 2, 2] over one element, by an
    independent rule: 30-point Gauss on panels graded geometrically (ratio 0.25, down
    to 1e-12) toward the element point nearest P, where the integrand peaks (or has its
    ln r singularity when P is on the element)."""
    ne = Xe.shape[0]
    if xi0 is None:
        xi0 = _nearest_xi(Xe, P)
    steps = 0.25 ** np.arange(21)
    breaks = np.unique(np.clip(np.concatenate([xi0 - (xi0 + 1) * steps, [xi0],
                                               xi0 + (1 - xi0) * steps, [-1, 1]]), -1, 1))
    xg, wg = np.polynomial.legendre.leggauss(30)
    a, b = breaks[:-1], breaks[1:]
    xi = (0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * xg[None, :]).ravel()
    w = (0.5 * (b - a)[:, None] * wg[None, :]).ravel()
    N, dN = _shape(ne, xi), _dshape(ne, xi)
    if ne == 2:
        dN = np.repeat(dN[:, None], xi.size, axis=1)
    x, dx = N.T @ Xe, dN.T @ Xe
    J = np.hypot(dx[:, 0], dx[:, 1])
    U, T = _btw_many(x - P, np.column_stack([dx[:, 1], -dx[:, 0]]) / J[:, None], ell)
    return np.array([np.einsum("m,am,mij->aij", w * J, N, U),
                     np.einsum("m,am,mij->aij", w * J, N, T)])


def _one_element_rows(Xe, P, xiP=None, ell=1.7):
    """Collocation rows at P for a mesh of the element under test (element 0) plus a far
    dummy linear element (element 1).  With xiP, P = x(xiP) lies on element 0 (singular
    integration); without, P is the first node of the dummy, so that element 0 is
    integrated by the regular (adaptive) rule and the diagonal term lands on the dummy."""
    ne = Xe.shape[0]
    d0 = P + (5.0, 5.0) if xiP is not None else P
    X = np.vstack([Xe, d0, d0 + (0.2, 0.0)])
    conn = np.array([[0, 1, 2] if ne == 3 else [0, 1, -1], [ne, ne + 1, -1]], dtype=np.int64)
    nen = np.array([ne, 2], dtype=np.int64)
    col_e = np.array([[0, -1]] if xiP is not None else [[1, -1]], dtype=np.int64)
    col_xi = np.array([[xiP if xiP is not None else -1.0, 0.0]])
    H = np.zeros((2, 2 * X.shape[0]))
    Gm = np.zeros((2, 2 * X.shape[0]))
    K.assemble(X, conn, nen, conn.copy(), np.array([P], float), col_e, col_xi, G, NU, 0.0,
               ell, GLX, GLW, LGX, LGW, H, Gm)
    Ue = Gm[:, :2 * ne].reshape(2, ne, 2).transpose(1, 0, 2)
    Te = H[:, :2 * ne].reshape(2, ne, 2).transpose(1, 0, 2)
    return Ue, Te


ARC = np.array([[1.0, 0.0], [np.cos(0.4), np.sin(0.4)], [np.cos(0.8), np.sin(0.8)]])
LINE = ARC[[0, 2]]


@pytest.mark.parametrize("Xe", [ARC, LINE], ids=["quadratic-arc", "linear"])
@pytest.mark.parametrize("xiP", [-1.0, -0.5, 0.0, 0.3, 1.0])
def test_weakly_singular_integral_of_U(Xe, xiP):
    """int U N_a dS over the element through P (ln r singular at P; the Gauss-log rule
    takes it), against a rule graded toward P."""
    ne = Xe.shape[0]
    P = _shape(ne, xiP) @ Xe
    Ue, _ = _one_element_rows(Xe, P, xiP)
    ref = _reference(Xe, P, 1.7, xi0=xiP)[0]
    assert np.abs(Ue - ref).max() < 1e-12 * np.abs(ref).max()


def test_weakly_singular_integral_on_a_straight_element_closed_form():
    """Straight linear element of length L from P along x: r,1 = 1, r,2 = 0, so
    int U_11 N_a = cu [-(3-4nu) I_a + int N_a], I_a = int_0^L ln(s/ell) N_a(s) ds:
    I_P = L (ln(L/ell)/2 - 3/4) (N = 1 - s/L), I_far = L (ln(L/ell)/2 - 1/4) (N = s/L)."""
    L, ell = 0.37, 1.7
    Xe = np.array([[0.0, 0.0], [L, 0.0]])
    Ue, _ = _one_element_rows(Xe, Xe[0].copy(), -1.0, ell)
    lg = np.log(L / ell)
    IP, IF = L * (lg / 2 - 0.75), L * (lg / 2 - 0.25)
    assert Ue[0, 0, 0] == pytest.approx(CU * (-K34 * IP + L / 2), rel=1e-13)
    assert Ue[1, 0, 0] == pytest.approx(CU * (-K34 * IF + L / 2), rel=1e-13)
    assert Ue[0, 1, 1] == pytest.approx(CU * (-K34 * IP), rel=1e-13)
    assert Ue[1, 1, 1] == pytest.approx(CU * (-K34 * IF), rel=1e-13)
    assert abs(Ue[0, 0, 1]) < 1e-15 * CU and abs(Ue[1, 1, 0]) < 1e-15 * CU


@pytest.mark.parametrize("Xe", [ARC, LINE], ids=["quadratic-arc", "linear"])
@pytest.mark.parametrize("d", [2.0, 0.3, 1e-2, 1e-3, 1e-4, -0.3, -1e-2, -1e-4])
def test_regular_and_nearly_singular_element_integrals(Xe, d):
    """P off the element at relative radius 1 + d (outside the arc for d > 0, inside for
    d < 0): the adaptive Gauss rule against the graded reference, U and T, to 1e-7 relative.
    (The worst case, 1.6e-8, is the far convex side, where the complex preimage of P under
    the quadratic map is nearer the element than P is.)"""
    ne = Xe.shape[0]
    P = (_shape(ne, 0.2) @ Xe) * (1 + d)
    Ue, Te = _one_element_rows(Xe, P)
    ref = _reference(Xe, P, 1.7)
    assert np.abs(Ue - ref[0]).max() < 1e-7 * np.abs(ref[0]).max()
    assert np.abs(Te - ref[1]).max() < 1e-7 * np.abs(ref[1]).max()


# ----------------------------------------------------------------- collocation rows
def _rows(mesh, infinite, nu=NU):
    col_e = np.full((mesh.n_nodes, 2), -1, dtype=np.int64)
    col_xi = np.zeros((mesh.n_nodes, 2))
    cnt = np.zeros(mesh.n_nodes, dtype=np.int64)
    xi = mesh.local_xi()
    for e in range(mesh.n_elements):
        for a in range(mesh.nen[e]):
            n = mesh.conn[e, a]
            col_e[n, cnt[n]], col_xi[n, cnt[n]] = e, xi[e, a]
            cnt[n] += 1
    assert np.all(cnt >= 1)  # end nodes on two elements, mid nodes on one
    ell = float(np.hypot(*np.ptp(mesh.nodes, axis=0)))
    H = np.zeros((2 * mesh.n_nodes, 2 * mesh.n_nodes))
    Gm = np.zeros((2 * mesh.n_nodes, 2 * mesh.n_tnodes))
    K.assemble(mesh.nodes, mesh.conn, mesh.nen, mesh.tconn, mesh.nodes.copy(), col_e, col_xi,
               G, nu, 1.0 if infinite else 0.0, ell, GLX, GLW, LGX, LGW, H, Gm)
    return H, Gm


def _tnode_traction(mesh, sig):
    """sigma n at each traction node, with the normal of its own element (so that corner
    nodes take the normal of their side)."""
    xi = mesh.local_xi()
    t = np.zeros((mesh.n_tnodes, 2))
    for a in range(3):
        sel = mesh.conn[:, a] >= 0
        _, _, _, n = element_geometry(mesh, np.flatnonzero(sel), xi[sel, a])
        t[mesh.tconn[sel, a]] = n @ sig.T
    return t


RECT = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]


@pytest.mark.parametrize("element", ["linear", "quadratic"])
@pytest.mark.parametrize("infinite", [False, True])
def test_rigid_body_rows(element, infinite):
    """H u = G t with t = 0 for rigid motions: translations by construction (c + int T = 0
    finite, = I exterior, with the exterior's normal into the hole), the rotation as a
    check of the integrals (linear fields are interpolated exactly)."""
    mesh = build_mesh([polygon(RECT, "abcd", element, 0.3)], infinite)
    H, _ = _rows(mesh, infinite)
    x = mesh.nodes - mesh.nodes.mean(axis=0)
    modes = [np.tile([1.0, 0.0], mesh.n_nodes), np.tile([0.0, 1.0], mesh.n_nodes),
             np.column_stack([-x[:, 1], x[:, 0]]).ravel()]
    for m in modes:
        expect = m if infinite else 0.0
        assert np.abs(H @ m - expect).max() < 1e-12 * np.abs(H).max() * np.abs(m).max()


@pytest.mark.parametrize("element", ["linear", "quadratic"])
def test_uniform_stress_rows(element):
    """A linear displacement u = A x (uniform stress) satisfies every collocation row,
    H u = G (sigma n), on a polygon with a polygonal hole (both interpolated exactly:
    straight elements, tractions split at corners) to quadrature accuracy."""
    mesh = build_mesh([polygon([[0, 0], [2, 0], [2.5, 1.0], [0.3, 1.2]], "abcd", element, 0.3),
                       polygon([[1.0, 0.4], [1.4, 0.5], [1.1, 0.8]], "efg", element, 0.1)],
                      False)
    H, Gm = _rows(mesh, False)
    A = np.array([[1.0, 0.3], [-0.2, 0.5]]) * 1e-3
    eps = 0.5 * (A + A.T)
    lam = 2 * G * NU / (1 - 2 * NU)
    sig = 2 * G * eps + lam * np.trace(eps) * np.eye(2)
    Hu = H @ (mesh.nodes @ A.T).ravel()
    res = Hu - Gm @ _tnode_traction(mesh, sig).ravel()
    assert np.abs(res).max() < 1e-9 * np.abs(Hu).max()


def test_rows_exterior_pressurised_hole():
    """Exterior solution u = p a^2 / (2 G r) e_r, t = -p n on the hole (n into the hole):
    the rows of the infinite region hold to the discretisation error."""
    a, p = 1.0, 1e6
    mesh = build_mesh([circle((0, 0), a, "w", "quadratic", 0.1)], True)
    H, Gm = _rows(mesh, True)
    x = mesh.nodes
    u = (p * a * a / (2 * G) * x / np.sum(x * x, axis=1)[:, None]).ravel()
    t = -p * (-x / a)  # -p n, n = -e_r
    t = t[mesh.tnode_node]
    res = H @ u - Gm @ t.ravel()
    assert np.abs(res).max() < 1e-4 * np.abs(H @ u).max()


# ----------------------------------------------------------------- interior and nearest
def test_somigliana_reproduces_a_linear_field_inside():
    """u(p) = int U t - int T u and sigma(p) = int D t - int S u for u = u0 + A x,
    t = sigma n on a polygon (interpolated exactly): exact inside to quadrature accuracy."""
    mesh = build_mesh([polygon([[0, 0], [2, 0], [2.5, 1.0], [0.3, 1.2]], "abcd", "quadratic",
                               0.25)], False)
    A = np.array([[1.0, 0.3], [-0.2, 0.5]]) * 1e-3
    u0 = np.array([2e-4, -1e-4])
    eps = 0.5 * (A + A.T)
    lam = 2 * G * NU / (1 - 2 * NU)
    sig = 2 * G * eps + lam * np.trace(eps) * np.eye(2)
    Ub = mesh.nodes @ A.T + u0
    Tb = _tnode_traction(mesh, sig)
    pts = np.array([[1.0, 0.5], [0.2, 0.1], [2.3, 1.0], [1.0, 1e-2]])
    n = len(pts)
    out_u, out_s = np.zeros((n, 2)), np.zeros((n, 3))
    z2, z22 = np.zeros((n, 2)), np.zeros((n, 2, 2))
    ell = float(np.hypot(*np.ptp(mesh.nodes, axis=0)))
    K.interior(mesh.nodes, mesh.conn, mesh.nen, mesh.tconn, Ub, Tb, pts, np.zeros(n, np.bool_),
               z2, z22, z22, z2, G, NU, ell, GLX, GLW, out_u, out_s)
    assert np.abs(out_u - (pts @ A.T + u0)).max() < 1e-9 * np.abs(Ub).max()
    expect = np.array([sig[0, 0], sig[1, 1], sig[0, 1]])
    assert np.abs(out_s - expect).max() < 1e-7 * np.abs(sig).max()


def test_nearest_boundary_point():
    mesh = build_mesh([polygon(RECT, "abcd", "quadratic", 0.5), circle((1.0, 0.5), 0.2, "h",
                                                                       "quadratic", 0.1)], False)
    pts = np.array([[0.7, -0.3], [2.4, 0.6], [1.0, 0.5], [1.0, 0.95], [0.3, 0.2]])
    e = np.zeros(len(pts), np.int64)
    xi, d = np.zeros(len(pts)), np.zeros(len(pts))
    K.nearest(mesh.nodes, mesh.conn, mesh.nen, pts, e, xi, d)
    x, _, _, _ = element_geometry(mesh, e, xi)
    assert np.allclose(np.linalg.norm(pts - x, axis=1), d, rtol=1e-12)
    assert np.allclose(x[0], [0.7, 0.0], atol=1e-12) and d[0] == pytest.approx(0.3, rel=1e-12)
    assert np.allclose(x[1], [2.0, 0.6], atol=1e-12) and d[1] == pytest.approx(0.4, rel=1e-12)
    # centre of the hole: every point of the discretised circle is about 0.2 away
    assert abs(d[2] - 0.2) < 1e-3 and mesh.elem_curve[e[2]] == 1
    # 0.05 below the top edge, 0.25 above the hole
    assert np.allclose(x[3], [1.0, 1.0], atol=1e-12) and d[3] == pytest.approx(0.05, rel=1e-12)
    assert np.allclose(x[4], [0.3, 0.0], atol=1e-12) and d[4] == pytest.approx(0.2, rel=1e-12)
