"""A boundary element region: conditions, solve, condensation onto interfaces, fields.

The region is the elastic domain inside (``finite``) or outside (``infinite``) its
boundary curves, optionally pre-stressed by a uniform in-situ stress ``sigma0``.  The BEM
unknowns are the *induced* fields (the rock stood in equilibrium under ``sigma0``
before): induced displacements ``u`` and tractions ``t - sigma0 n``.  Conditions are
given as total tractions (or pressures) and induced displacements; results report
induced displacements and total tractions and stresses.

The collocation equations (paper eqs. 1-3) ``H u = G t`` are written at every node and,
where a corner has tractions unknown on both sides in one component, at one extra point
inside the element after the corner (non-nodal collocation), so that the traction may
jump there.  One LU factorisation serves all right-hand sides of a pattern of conditions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from bemdem.bem import _kernels as K
from bemdem.bem.mesh import BoundaryMesh
from bemdem.bem.quadrature import gauss_log, gauss_table
from bemdem.elastic import Elastic
from bemdem.errors import ModelError, SolverError

__all__ = ["EdgeCondition", "BemRegion", "BoundarySolution", "CondensedInterface"]


@dataclass(frozen=True)
class EdgeCondition:
    """The condition on one named edge.

    ``displacement`` gives (ux, uy) with None for a free component; the free components
    take ``traction`` (total, Pa) or ``pressure`` (Pa, positive pushing into the region),
    or are traction-free.
    """

    displacement: tuple[float | None, float | None] | None = None
    traction: tuple[float, float] | None = None
    pressure: float | None = None


@dataclass
class BoundarySolution:
    """Boundary state of a region.

    Attributes
    ----------
    u : [N, 2] induced displacement at the mesh nodes, m
    t : [Nt, 2] induced traction at the traction nodes, Pa
    u_inf : [2] rigid displacement at infinity of an infinite region (zero unless
        displacements are prescribed on it: then the net traction vanishes instead)
    """

    u: np.ndarray
    t: np.ndarray
    u_inf: np.ndarray = field(default_factory=lambda: np.zeros(2))


@dataclass
class _Pattern:
    """Which boundary values are unknown, and the factorised system for that pattern."""

    u_known: np.ndarray  # [N, 2] bool
    t_unknown: np.ndarray  # [Nt, 2] bool
    rows_H: np.ndarray
    rows_G: np.ndarray
    lu: tuple
    u_cols: np.ndarray  # flat dof indices of unknown u
    t_cols: np.ndarray  # flat dof indices of unknown t
    inf_comps: np.ndarray  # components of u_inf that are unknown (infinite regions)
    resultant: np.ndarray  # [Nt] weights: net traction = sum_tn w t (infinite regions)


def _unpack(pat: _Pattern, x, u_val, t_val) -> BoundarySolution:
    """The boundary solution of the pattern's unknowns ``x`` with the known values."""
    u = u_val.ravel().copy()
    t = t_val.ravel().copy()
    nu = pat.u_cols.size
    nt = pat.t_cols.size
    u[pat.u_cols] = x[:nu]
    t[pat.t_cols] = x[nu:nu + nt]
    u_inf = np.zeros(2)
    u_inf[pat.inf_comps] = x[nu + nt:]
    return BoundarySolution(u.reshape(-1, 2), t.reshape(-1, 2), u_inf)


@dataclass
class CondensedInterface:
    """The region condensed onto an interface (paper eqs. 13-22).

    ``F = F0 + K u`` with ``u`` the interface node displacements (flat ``[2 nc]``, x and
    y interleaved) and ``F`` the nodal forces exerted *on* the region there, in N for the
    model thickness (total forces: the in-situ traction is included).

    Attributes
    ----------
    names : the edge names forming the interface
    nodes : [nc] mesh node ids of the interface
    points : [nc, 2] their coordinates
    F0 : [nc, 2] nodal forces with the interface fixed (u = 0), eq. 22
    K : [2 nc, 2 nc] interface stiffness, eq. 22
    supported : True when the region is held without the interface: K is invertible, or,
        for an infinite region, invertible but for the rigid translations, which
        :meth:`displacements` fixes by a zero displacement at infinity
    """

    names: tuple[str, ...]
    nodes: np.ndarray
    points: np.ndarray
    F0: np.ndarray
    K: np.ndarray
    supported: bool
    _x0: np.ndarray = field(repr=False)
    _X: np.ndarray = field(repr=False)
    _region: BemRegion = field(repr=False)
    _pattern: _Pattern = field(repr=False)
    _u_known_vals: np.ndarray = field(repr=False)
    _t_given: np.ndarray = field(repr=False)
    _inf_rows: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0, int))

    def forces(self, u: np.ndarray) -> np.ndarray:
        """Nodal forces ``[nc, 2]`` on the region for interface displacements ``u [nc, 2]``."""
        u = np.asarray(u, float).reshape(-1)
        return (self.F0.reshape(-1) + self.K @ u).reshape(-1, 2)

    def displacements(self, F: np.ndarray) -> np.ndarray:
        """Interface displacements ``[nc, 2]`` under nodal forces ``F [nc, 2]`` (inverse)."""
        if not self.supported:
            raise SolverError(
                f"region '{self._region.name}' floats without its interface '"
                f"{', '.join(self.names)}': it cannot take forces there (give it displacements)"
            )
        rhs = np.asarray(F, float).reshape(-1) - self.F0.reshape(-1)
        if self._inf_rows.size == 0:
            return np.linalg.solve(self.K, rhs).reshape(-1, 2)
        # infinite region: K is blind to rigid translations; pick the one that keeps
        # the displacement at infinity zero
        net = rhs.reshape(-1, 2).sum(axis=0)
        scale = np.abs(rhs).sum() + np.abs(self.F0).sum() + 1e-300
        if np.abs(net).max() > 1e-8 * scale:
            raise SolverError(
                f"the interface forces on infinite region '{self._region.name}' have a net "
                f"resultant {net.tolist()} N that an infinite plane cannot balance"
            )
        A = np.vstack([self.K, self._X[self._inf_rows]])
        b = np.concatenate([rhs, -self._x0[self._inf_rows]])
        return np.linalg.lstsq(A, b, rcond=None)[0].reshape(-1, 2)

    def recover(self, u: np.ndarray) -> BoundarySolution:
        """Full boundary solution for the interface displacements ``u [nc, 2]``."""
        x = self._x0 + self._X @ np.asarray(u, float).reshape(-1)
        uc = np.zeros_like(self._u_known_vals)
        uc[self.nodes] = np.asarray(u, float).reshape(-1, 2)
        return _unpack(self._pattern, x, self._u_known_vals + uc, self._t_given)


class BemRegion:
    """A 2D elastostatic boundary element region.

    Parameters
    ----------
    name : the subdomain's name (for messages)
    mesh : its discretised boundary
    material : elastic constants and plane state
    infinite : True for the exterior of the curves
    insitu : (sxx, syy, sxy) uniform initial stress, Pa, tension positive
    conditions : per edge name; an edge without one is traction-free
    thickness : out-of-plane thickness, m (scales nodal forces)
    """

    def __init__(
        self,
        name: str,
        mesh: BoundaryMesh,
        material: Elastic,
        infinite: bool = False,
        insitu: tuple[float, float, float] = (0.0, 0.0, 0.0),
        conditions: dict[str, EdgeCondition] | None = None,
        thickness: float = 1.0,
    ):
        self.name = name
        self.mesh = mesh
        self.material = material
        self.infinite = bool(infinite)
        self.insitu = np.array(
            [[insitu[0], insitu[2]], [insitu[2], insitu[1]]], dtype=float
        )
        self.thickness = float(thickness)
        self.conditions = dict(conditions or {})
        unknown = sorted(set(self.conditions) - set(mesh.names))
        if unknown:
            raise ModelError(
                f"subdomain '{name}': condition on unknown edge(s) {unknown}; edges are "
                f"{mesh.names}"
            )
        self.ell = float(np.hypot(*np.ptp(mesh.nodes, axis=0)))
        self._glx, self._glw = gauss_table(16)
        self._lgx, self._lgw = gauss_log(8)
        self._node_rows: tuple[np.ndarray, np.ndarray] | None = None
        self._extra_cache: dict[tuple[int, float], tuple[np.ndarray, np.ndarray]] = {}
        self._patterns: dict[bytes, _Pattern] = {}
        self.timings: dict[str, float] = {}
        self._tnode_normals = self._traction_node_normals()

    # ------------------------------------------------------------------ geometry
    @property
    def traction_node_normals(self) -> np.ndarray:
        """Unit normal ``n`` at each traction node [Nt, 2], averaged over the elements
        sharing it: the normal of the tractions ``t = sigma n`` (a pressure ``p`` is
        ``t = -p n``, the in-situ traction ``sigma_0 n``)."""
        return self._tnode_normals

    @property
    def gauss_rules(self) -> tuple[np.ndarray, np.ndarray]:
        """The Gauss-Legendre rules of 1..16 points the kernels choose from, packed as
        rows ``(points [17, 16], weights [17, 16])`` (see
        :func:`bemdem.bem.quadrature.gauss_table`)."""
        return self._glx, self._glw

    def _traction_node_normals(self) -> np.ndarray:
        """Unit normal at each traction node, averaged over the elements sharing it."""
        m = self.mesh
        xi = m.local_xi()
        nrm = np.zeros((m.n_tnodes, 2))
        for a in range(3):
            sel = m.conn[:, a] >= 0
            e = np.flatnonzero(sel)
            _, _, _, n = element_geometry(m, e, xi[sel, a])
            np.add.at(nrm, m.tconn[sel, a], n)
        return nrm / np.linalg.norm(nrm, axis=1)[:, None]

    # ------------------------------------------------------------------ assembly
    def _assemble_points(self, col_x, col_e, col_xi):
        m = self.mesh
        R = col_x.shape[0]
        H = np.zeros((2 * R, 2 * m.n_nodes))
        G = np.zeros((2 * R, 2 * m.n_tnodes))
        K.assemble(
            m.nodes, m.conn, m.nen, m.tconn, col_x, col_e, col_xi,
            self.material.G, self.material.nu_eff, 1.0 if self.infinite else 0.0, self.ell,
            self._glx, self._glw, self._lgx, self._lgw, H, G,
        )
        return H, G

    def node_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Collocation rows ``(H, G)`` at every node, ``[2N, 2N]`` and ``[2N, 2Nt]``."""
        if self._node_rows is None:
            import time

            t0 = time.perf_counter()
            m = self.mesh
            col_e = np.full((m.n_nodes, 2), -1, dtype=np.int64)
            col_xi = np.zeros((m.n_nodes, 2))
            xi = m.local_xi()
            count = np.zeros(m.n_nodes, dtype=np.int64)
            for a in range(3):
                for e in np.flatnonzero(m.conn[:, a] >= 0):
                    n = m.conn[e, a]
                    col_e[n, count[n]] = e
                    col_xi[n, count[n]] = xi[e, a]
                    count[n] += 1
            self._node_rows = self._assemble_points(m.nodes.copy(), col_e, col_xi)
            self.timings["assembly"] = time.perf_counter() - t0
        return self._node_rows

    def _extra_row(self, e: int, xi: float, comp: int) -> tuple[np.ndarray, np.ndarray]:
        key = (e, xi)
        if key not in self._extra_cache:
            x, _, _, _ = element_geometry(self.mesh, np.array([e]), np.array([xi]))
            H, G = self._assemble_points(
                x, np.array([[e, -1]], dtype=np.int64), np.array([[xi, 0.0]])
            )
            self._extra_cache[key] = (H, G)
        H, G = self._extra_cache[key]
        return H[comp], G[comp]

    # ------------------------------------------------------------------ conditions
    def _element_dirichlet(self, interface: tuple[str, ...] = ()) -> np.ndarray:
        m = self.mesh
        dirichlet = np.zeros((m.n_elements, 2), dtype=bool)
        for k, nm in enumerate(m.names):
            sel = m.elem_name == k
            if nm in interface:
                dirichlet[sel] = True
                continue
            c = self.conditions.get(nm)
            if c is not None and c.displacement is not None:
                for comp in range(2):
                    dirichlet[sel, comp] = c.displacement[comp] is not None
        return dirichlet

    def _given_values(self, interface: tuple[str, ...] = ()):
        """Prescribed induced displacements [N, 2] and induced tractions [Nt, 2]."""
        m = self.mesh
        u_val = np.zeros((m.n_nodes, 2))
        u_cnt = np.zeros((m.n_nodes, 2))
        t_tot = np.zeros((m.n_tnodes, 2))
        iface_nodes = set()
        for k, nm in enumerate(m.names):
            if nm in interface:
                iface_nodes.update(m.conn[m.elem_name == k].ravel().tolist())
        iface_nodes.discard(-1)
        for k, nm in enumerate(m.names):
            if nm in interface:
                continue
            c = self.conditions.get(nm)
            if c is None:
                continue
            els = np.flatnonzero(m.elem_name == k)
            tn = m.tconn[els][m.tconn[els] >= 0]
            if c.displacement is not None:
                nodes = np.unique(m.conn[els][m.conn[els] >= 0])
                nodes = np.array([n for n in nodes if n not in iface_nodes], dtype=np.int64)
                for comp in range(2):
                    if c.displacement[comp] is not None and nodes.size:
                        u_val[nodes, comp] += c.displacement[comp]
                        u_cnt[nodes, comp] += 1
            if c.traction is not None:
                t_tot[tn] = np.asarray(c.traction, float)
            if c.pressure is not None:
                t_tot[tn] = -c.pressure * self._tnode_normals[tn]
        u_val = np.divide(u_val, u_cnt, out=np.zeros_like(u_val), where=u_cnt > 0)
        t_ind = t_tot - self._tnode_normals @ self.insitu.T
        return u_val, t_ind

    def _pattern(self, dirichlet: np.ndarray) -> _Pattern:
        key = dirichlet.tobytes()
        if key in self._patterns:
            return self._patterns[key]
        import time

        m = self.mesh
        H, G = self.node_rows()
        u_known = np.zeros((m.n_nodes, 2), dtype=bool)
        t_unknown = np.zeros((m.n_tnodes, 2), dtype=bool)
        for a in range(3):
            sel = m.conn[:, a] >= 0
            np.logical_or.at(u_known, m.conn[sel, a], dirichlet[sel])
            t_unknown[m.tconn[sel, a]] |= dirichlet[sel]
        extra_H, extra_G = [], []
        self._extra_comps = []
        xi_in = np.where(m.nen == 3, -0.5, 0.0)
        for comp in range(2):
            cnt = np.bincount(
                m.tnode_node[t_unknown[:, comp]], minlength=m.n_nodes
            )
            for n in np.flatnonzero(cnt >= 2):
                e = int(np.flatnonzero((m.conn[:, 0] == n) & m.elem_vertex_start)[0])
                h, g = self._extra_row(e, float(xi_in[e]), comp)
                self._extra_comps.append(comp)
                extra_H.append(h)
                extra_G.append(g)
        rows_H = np.vstack([H, *extra_H]) if extra_H else H
        rows_G = np.vstack([G, *extra_G]) if extra_G else G
        u_cols = np.flatnonzero(~u_known.ravel())
        t_cols = np.flatnonzero(t_unknown.ravel())
        A = np.hstack([rows_H[:, u_cols], -rows_G[:, t_cols]])
        inf_comps = np.zeros(0, dtype=np.int64)
        resultant = np.zeros(m.n_tnodes)
        if self.infinite:
            inf_comps = np.flatnonzero(t_unknown.any(axis=0))
            resultant = self.consistent_matrix(np.arange(m.n_elements)).sum(axis=0)
        if inf_comps.size:
            # exterior problem with bounded displacement: c u + int T u - int U t = u_inf and
            # zero net traction, per component with prescribed displacements somewhere
            row_comp = np.concatenate([np.tile([0, 1], m.n_nodes),
                                       np.asarray(self._extra_comps, dtype=np.int64)])
            cols = np.zeros((A.shape[0], inf_comps.size))
            for k, c in enumerate(inf_comps):
                cols[row_comp == c, k] = -1.0
            rows = np.zeros((inf_comps.size, A.shape[1] + inf_comps.size))
            t_comp = t_cols % 2
            t_node = t_cols // 2
            for k, c in enumerate(inf_comps):
                sel = t_comp == c
                rows[k, u_cols.size + np.flatnonzero(sel)] = resultant[t_node[sel]]
            A = np.vstack([np.hstack([A, cols]), rows])
        if A.shape[0] != A.shape[1]:
            raise SolverError(
                f"region '{self.name}': {A.shape[0]} equations for {A.shape[1]} unknowns "
                "(inconsistent corner conditions)"
            )
        t0 = time.perf_counter()
        lu = sla.lu_factor(A, overwrite_a=True, check_finite=True)
        self.timings["factorisation"] = time.perf_counter() - t0
        pat = _Pattern(u_known, t_unknown, rows_H, rows_G, lu, u_cols, t_cols, inf_comps,
                       resultant)
        self._patterns[key] = pat
        return pat

    def _rhs(self, pat: _Pattern, u_val: np.ndarray, t_val: np.ndarray) -> np.ndarray:
        uk = np.flatnonzero(pat.u_known.ravel())
        tk = np.flatnonzero(~pat.t_unknown.ravel())
        b = pat.rows_G[:, tk] @ t_val.ravel()[tk] - pat.rows_H[:, uk] @ u_val.ravel()[uk]
        if pat.inf_comps.size:
            tn, tc = tk // 2, tk % 2
            known = t_val.ravel()[tk]
            net = [-np.sum(pat.resultant[tn[tc == c]] * known[tc == c]) for c in pat.inf_comps]
            b = np.concatenate([b, net])
        return b

    # ------------------------------------------------------------------ public
    def is_supported(self, interface: tuple[str, ...] = ()) -> bool:
        """Whether the displacement conditions (and the interface, if given) hold the region
        against rigid-body motion; an infinite region always is."""
        if self.infinite:
            return True
        m = self.mesh
        dirichlet = self._element_dirichlet(interface)
        u_known = np.zeros((m.n_nodes, 2), dtype=bool)
        for a in range(3):
            sel = m.conn[:, a] >= 0
            np.logical_or.at(u_known, m.conn[sel, a], dirichlet[sel])
        x = m.nodes - m.nodes.mean(axis=0)
        modes = np.zeros((3, m.n_nodes, 2))
        modes[0, :, 0] = 1.0
        modes[1, :, 1] = 1.0
        modes[2, :, 0], modes[2, :, 1] = -x[:, 1], x[:, 0]
        R = modes.reshape(3, -1)[:, u_known.ravel()]
        if R.shape[1] < 3:
            return False
        s = np.linalg.svd(R, compute_uv=False)
        return bool(s[-1] > 1e-10 * s[0])

    def solve(self) -> BoundarySolution:
        """Solve the region alone under its conditions.

        Raises
        ------
        SolverError
            If the region floats (too few displacement conditions) or the result is not finite.
        """
        if not self.is_supported():
            raise SolverError(
                f"subdomain '{self.name}' floats: its displacement conditions do not stop "
                "rigid-body motion (fix two components at two points at least, e.g. "
                "{on: EDGE, displacement: [0, 0]})"
            )
        pat = self._pattern(self._element_dirichlet())
        u_val, t_val = self._given_values()
        x = sla.lu_solve(pat.lu, self._rhs(pat, u_val, t_val))
        if not np.all(np.isfinite(x)):
            raise SolverError(f"subdomain '{self.name}': the boundary solve gave non-finite values")
        return _unpack(pat, x, u_val, t_val)

    def consistent_matrix(self, elements: np.ndarray) -> np.ndarray:
        """``N_jn = int N_j N_n dS`` (paper eq. 20) over ``elements`` as ``[N, Nt]``.

        Row j is a mesh node, column n a traction node; multiplied by the nodal tractions it
        gives the work-equivalent nodal forces per unit thickness (eqs. 17-19).
        """
        m = self.mesh
        els = np.asarray(elements, dtype=np.int64)
        Mx = np.zeros((m.n_nodes, m.n_tnodes))
        if els.size == 0:
            return Mx
        xg, wg = np.polynomial.legendre.leggauss(8)
        ee = np.repeat(els, xg.size)
        xi = np.tile(xg, els.size)
        _, J, _, _ = element_geometry(m, ee, xi)
        N, _ = _shape_all(m, ee, xi)  # [n, 3], zero in unused slots
        wJ = (np.tile(wg, els.size) * J).reshape(els.size, xg.size)
        N = N.reshape(els.size, xg.size, 3)
        Me = np.einsum("eg,ega,egb->eab", wJ, N, N)  # [e, 3, 3]
        rows = np.broadcast_to(m.conn[els][:, :, None], Me.shape)
        cols = np.broadcast_to(m.tconn[els][:, None, :], Me.shape)
        ok = (rows >= 0) & (cols >= 0)
        np.add.at(Mx, (rows[ok], cols[ok]), Me[ok])
        return Mx

    def nodal_forces(self, sol: BoundarySolution, names) -> tuple[np.ndarray, np.ndarray]:
        """Total work-equivalent nodal forces (N) on the edges ``names``: (node ids, [n, 2])."""
        els = self.mesh.elements_named(names)
        Mx = self.consistent_matrix(els)
        nodes = np.unique(self.mesh.conn[els][self.mesh.conn[els] >= 0])
        t_tot = self.total_traction(sol)
        return nodes, self.thickness * (Mx @ t_tot)[nodes]

    def total_traction(self, sol: BoundarySolution) -> np.ndarray:
        """Total traction ``t_ind + sigma0 n`` at the traction nodes ``[Nt, 2]``."""
        return sol.t + self._tnode_normals @ self.insitu.T

    def condense(self, names) -> CondensedInterface:
        """Condense the region onto the edges ``names`` (paper eqs. 13-22).

        One factorisation of the system with the interface displacements prescribed,
        one solve with the interface fixed (load term ``F0``) and one multi-right-hand-side
        solve with a unit displacement per interface degree of freedom (columns of ``K``).
        The interface condition overrides, at a shared corner node, the displacement
        condition of an adjacent edge.
        """
        names = tuple(names)
        missing = [n for n in names if n not in self.mesh.names]
        if missing:
            raise ModelError(
                f"subdomain '{self.name}': interface edge(s) {missing} not on its boundary; "
                f"edges are {self.mesh.names}"
            )
        m = self.mesh
        els = m.elements_named(names)
        nodes = np.unique(m.conn[els][m.conn[els] >= 0])
        pat = self._pattern(self._element_dirichlet(names))
        u_val, t_val = self._given_values(names)
        x0 = sla.lu_solve(pat.lu, self._rhs(pat, u_val, t_val))
        dofs = (2 * nodes[:, None] + np.arange(2)[None, :]).ravel()
        Bc = -pat.rows_H[:, dofs]
        if pat.inf_comps.size:
            Bc = np.vstack([Bc, np.zeros((pat.inf_comps.size, dofs.size))])
        X = sla.lu_solve(pat.lu, Bc)
        n_u = pat.u_cols.size
        Mx = self.consistent_matrix(els)[nodes] * self.thickness  # [nc, Nt]
        # interface traction unknowns: position of each (tnode, comp) in x
        t_pos = np.full(2 * m.n_tnodes, -1, dtype=np.int64)
        t_pos[pat.t_cols] = n_u + np.arange(pat.t_cols.size)
        tn = np.unique(m.tconn[els][m.tconn[els] >= 0])
        tdofs = (2 * tn[:, None] + np.arange(2)[None, :]).ravel()
        rows = t_pos[tdofs]
        Mfull = np.kron(Mx[:, tn], np.eye(2))  # [2nc, 2ntc]
        t0_ind = x0[rows]
        t_insitu = (self._tnode_normals[tn] @ self.insitu.T).ravel()
        F0 = Mfull @ (t0_ind + t_insitu)
        Kc = Mfull @ X[rows]
        return CondensedInterface(
            names=names, nodes=nodes, points=m.nodes[nodes].copy(), F0=F0.reshape(-1, 2),
            K=Kc, supported=self.is_supported(), _x0=x0, _X=X, _region=self,
            _pattern=pat, _u_known_vals=u_val, _t_given=t_val,
            _inf_rows=n_u + pat.t_cols.size + np.arange(pat.inf_comps.size),
        )


# ---------------------------------------------------------------------- helpers
def shape_values(nen: int, xi: np.ndarray) -> np.ndarray:
    """Shape functions ``[nen, len(xi)]`` of a 2- or 3-node element."""
    xi = np.asarray(xi, float)
    if nen == 2:
        return np.array([0.5 * (1 - xi), 0.5 * (1 + xi)])
    return np.array([0.5 * xi * (xi - 1), 1 - xi * xi, 0.5 * xi * (xi + 1)])


def shape_derivatives(nen: int, xi: np.ndarray) -> np.ndarray:
    """Derivatives ``dN/dxi`` ``[nen, len(xi)]``."""
    xi = np.asarray(xi, float)
    if nen == 2:
        return np.array([np.full_like(xi, -0.5), np.full_like(xi, 0.5)])
    return np.array([xi - 0.5, -2 * xi, xi + 0.5])


def _shape_all(mesh: BoundaryMesh, e: np.ndarray, xi: np.ndarray):
    """Padded shape functions and derivatives ``[n, 3]`` for mixed element types."""
    N = np.zeros((e.size, 3))
    dN = np.zeros((e.size, 3))
    lin = mesh.nen[e] == 2
    N[lin, :2] = shape_values(2, xi[lin]).T
    dN[lin, :2] = shape_derivatives(2, xi[lin]).T
    N[~lin] = shape_values(3, xi[~lin]).T
    dN[~lin] = shape_derivatives(3, xi[~lin]).T
    return N, dN


def element_geometry(mesh: BoundaryMesh, e: np.ndarray, xi: np.ndarray):
    """Points ``[n, 2]``, Jacobians ``[n]``, unit tangents and outward normals ``[n, 2]``."""
    e = np.asarray(e, dtype=np.int64)
    xi = np.asarray(xi, float)
    N, dN = _shape_all(mesh, e, xi)
    Xe = mesh.nodes[np.maximum(mesh.conn[e], 0)]  # [n, 3, 2]
    x = np.einsum("na,nak->nk", N, Xe)
    dx = np.einsum("na,nak->nk", dN, Xe)
    J = np.linalg.norm(dx, axis=1)
    s = dx / J[:, None]
    n = np.column_stack([s[:, 1], -s[:, 0]])
    return x, J, s, n


def _recovered_slopes(mesh: BoundaryMesh, sol: BoundarySolution) -> np.ndarray:
    """Tangential derivative ``du/ds`` of linear elements recovered at traction nodes [Nt, 2].

    A linear element's slope is constant, first-order accurate at its nodes; the average
    of the two slopes at a smooth join (a shared traction node) is second-order accurate
    there (nodal averaging, Zienkiewicz & Zhu 1992), and is interpolated linearly.
    Corners keep the one-sided slope of each side.
    """
    lin = np.flatnonzero(mesh.nen == 2)
    i0, i1 = mesh.conn[lin, 0], mesh.conn[lin, 1]
    L = np.linalg.norm(mesh.nodes[i1] - mesh.nodes[i0], axis=1)
    slope = (sol.u[i1] - sol.u[i0]) / L[:, None]
    acc = np.zeros((mesh.n_tnodes, 2))
    cnt = np.zeros(mesh.n_tnodes)
    for a in range(2):
        np.add.at(acc, mesh.tconn[lin, a], slope)
        np.add.at(cnt, mesh.tconn[lin, a], 1.0)
    return np.divide(acc, cnt[:, None], out=np.zeros_like(acc), where=cnt[:, None] > 0)


def boundary_state(region: BemRegion, sol: BoundarySolution, e: np.ndarray, xi: np.ndarray):
    """Induced displacement, its gradient and the induced stress at boundary points.

    The stress follows from the traction ``t = sigma n`` and the tangential strain
    ``eps_ss = (du/ds) . s`` by Hooke's law in the local (s, n) frame:
    ``sigma_ss = (2 G eps_ss + nu* sigma_nn) / (1 - nu*)`` (plane strain form, nu* the
    effective Poisson ratio).

    Returns
    -------
    x [n, 2], u [n, 2], grad [n, 2, 2] (du_i/dx_j), stress [n, 2, 2] (induced)
    """
    m = region.mesh
    e = np.asarray(e, dtype=np.int64)
    xi = np.asarray(xi, float)
    N, dN = _shape_all(m, e, xi)
    x, J, s, n = element_geometry(m, e, xi)
    conn = np.maximum(m.conn[e], 0)
    tconn = np.maximum(m.tconn[e], 0)
    u = np.einsum("na,nak->nk", N, sol.u[conn])
    duds = np.einsum("na,nak->nk", dN, sol.u[conn]) / J[:, None]
    lin = m.nen[e] == 2
    if np.any(lin):
        rec = _recovered_slopes(m, sol)
        duds[lin] = np.einsum("na,nak->nk", N[lin, :2], rec[tconn[lin, :2]])
        nl = np.einsum("na,nak->nk", N[lin, :2], region.traction_node_normals[tconn[lin, :2]])
        n[lin] = nl / np.linalg.norm(nl, axis=1)[:, None]
        s[lin] = np.column_stack([-n[lin, 1], n[lin, 0]])
    t = np.einsum("na,nak->nk", N, sol.t[tconn])
    G, v = region.material.G, region.material.nu_eff
    s_nn = np.sum(t * n, axis=1)
    s_sn = np.sum(t * s, axis=1)
    e_ss = np.sum(duds * s, axis=1)
    s_ss = (2 * G * e_ss + v * s_nn) / (1 - v)
    sig = (
        s_ss[:, None, None] * np.einsum("ni,nj->nij", s, s)
        + s_nn[:, None, None] * np.einsum("ni,nj->nij", n, n)
        + s_sn[:, None, None] * (np.einsum("ni,nj->nij", s, n) + np.einsum("ni,nj->nij", n, s))
    )
    e_nn = (s_nn - v * (s_ss + s_nn)) / (2 * G)
    e_sn = s_sn / (2 * G)
    dudn = e_nn[:, None] * n + (2 * e_sn - np.sum(duds * n, axis=1))[:, None] * s
    grad = np.einsum("ni,nj->nij", duds, s) + np.einsum("ni,nj->nij", dudn, n)
    return x, u, grad, sig
