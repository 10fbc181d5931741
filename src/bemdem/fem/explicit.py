"""Explicit dynamic FEM (paper eq. 23): ``M u'' = F_ext - F_int``, central differences.

Plane bilinear quadrilaterals (quad4) with full 2 x 2 Gauss integration, so that no
hourglass mode exists and no hourglass control is needed (shear locking in bending is
the price, see Hughes 2000, section 4.7), and constant-strain triangles (tri3).  Small
strains, linear elasticity ``sigma = D eps`` with
``D = [[l + 2m, l, 0], [l, l + 2m, 0], [0, 0, m]]`` (plane strain Lame constants, or
plane stress through the effective Poisson ratio).  Element stiffnesses are formed once,
``K_e = int B^T D B t dA``; the lumped mass gives each node ``rho t A_e / nen`` of every
element (exact row sums of the consistent mass for these elements on parallelograms).
"""

from __future__ import annotations

import numpy as np

from bemdem.elastic import Elastic
from bemdem.errors import ModelError, SolverError
from bemdem.fem import _kernels as K
from bemdem.fem.mesh import FemMesh

__all__ = ["FemModel", "b_matrices", "d_matrix", "gauss_points"]

_GP = np.array([-1.0, 1.0]) / np.sqrt(3.0)


def d_matrix(material: Elastic) -> np.ndarray:
    """Plane elasticity matrix [3, 3] for (eps_xx, eps_yy, gamma_xy)."""
    G, v = material.G, material.nu_eff
    lam = 2 * G * v / (1 - 2 * v)
    return np.array([[lam + 2 * G, lam, 0.0], [lam, lam + 2 * G, 0.0], [0.0, 0.0, G]])


def b_matrices(mesh: FemMesh, points) -> tuple[np.ndarray, np.ndarray]:
    """Strain-displacement matrices of every element at local points.

    ``eps = B u_e`` with ``eps = (eps_xx, eps_yy, gamma_xy)`` and ``u_e`` the element's
    nodal displacements ``(u_x1, u_y1, u_x2, ...)``; ``B`` holds the shape functions'
    Cartesian derivatives ``dN_a/dx = J^-1 dN_a/dxi`` (Hughes 2000, section 3.5).

    Parameters
    ----------
    mesh : FemMesh
    points : sequence of (xi, eta)
        Local points (quad4: in ``[-1, 1]^2``; ignored for tri3, whose strain is
        constant).

    Returns
    -------
    B : [e, g, 3, 2 nen] float64
    detJ : [e, g] float64
        Jacobian determinant of the element map at each point (tri3: the area).
    """
    xe = mesh.nodes[mesh.elements]  # [e, nen, 2]
    if mesh.kind == "quad4":
        pts = np.asarray(points, float)
        xi, eta = pts[:, 0], pts[:, 1]
        dN = 0.25 * np.stack([
            np.stack([-(1 - eta), (1 - eta), (1 + eta), -(1 + eta)], axis=1),
            np.stack([-(1 - xi), -(1 + xi), (1 + xi), (1 - xi)], axis=1)], axis=1)  # [g,2,4]
        J = np.einsum("gka,eaj->egkj", dN, xe)
        detJ = np.linalg.det(J)
        dNx = np.linalg.solve(J, np.broadcast_to(dN, J.shape[:2] + dN.shape[1:]))
    else:
        x, y = xe[:, :, 0], xe[:, :, 1]
        A2 = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
        b = np.stack([y[:, 1] - y[:, 2], y[:, 2] - y[:, 0], y[:, 0] - y[:, 1]], axis=1)
        c = np.stack([x[:, 2] - x[:, 1], x[:, 0] - x[:, 2], x[:, 1] - x[:, 0]], axis=1)
        dNx = np.stack([b, c], axis=1)[:, None] / A2[:, None, None, None]
        detJ = (0.5 * A2)[:, None]
    ne, ng, _, nen = dNx.shape
    B = np.zeros((ne, ng, 3, 2 * nen))
    B[:, :, 0, 0::2], B[:, :, 1, 1::2] = dNx[:, :, 0], dNx[:, :, 1]
    B[:, :, 2, 0::2], B[:, :, 2, 1::2] = dNx[:, :, 1], dNx[:, :, 0]
    return B, detJ


def gauss_points(mesh: FemMesh, local) -> np.ndarray:
    """Physical coordinates [e, g, 2] of the local points [(xi, eta), ...] (quad4: the
    bilinear map; tri3: area coordinates (L2, L3) = (xi, eta))."""
    xe = mesh.nodes[mesh.elements]
    pts = np.asarray(local, float)
    xi, eta = pts[:, 0], pts[:, 1]
    if mesh.kind == "quad4":
        N = 0.25 * np.stack([(1 - xi) * (1 - eta), (1 + xi) * (1 - eta),
                             (1 + xi) * (1 + eta), (1 - xi) * (1 + eta)], axis=1)
    else:
        N = np.stack([1 - xi - eta, xi, eta], axis=1)
    return np.einsum("ga,eaj->egj", N, xe)


def _node_slots(conn: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR of node -> (element, local node) slots ``e * nen + a``, for a gather without
    write conflicts."""
    flat = conn.ravel()
    order = np.argsort(flat, kind="stable")
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.add.at(ptr, flat + 1, 1)
    return np.cumsum(ptr), order.astype(np.int64)


class FemModel:
    """Plane elastic explicit FEM on ``mesh``.

    Attributes
    ----------
    u, v : [n, 2] displacements and half-step velocities; f_ext : [n, 2] external forces
    fix : [n, 2] bool prescribed components, following ``vpres`` [n, 2]
    mass : [n] lumped nodal masses; dt_crit : critical step (Gershgorin bound on M^-1 K)
    f_add : [n, 2] further forces (not scaled by the load factor), e.g. overlap constraints
    f0 : [n, 2] internal forces of the initial stress, ``int B^T sigma_0 w t dA`` (zero
        until :meth:`add_initial_stress`); sigma0 : [e, 3] the initial stress per element
    weight : optional callable ``w(points [m, 2]) -> [m]`` in [0, 1], the bridging-domain
        weight ``1 - alpha`` of the FEM zone (Xiao & Belytschko 2004): the stiffness
        integrand is multiplied by ``w`` at every Gauss point and the element mass by the
        mean of ``w`` over its Gauss points
    extra_d : optional [e, g, 3, 3] symmetric stiffness added to the integrand at every
        Gauss point, ``K_e += sum_g B^T extra_d B det J t`` (the overlap's consistency
        correction, :func:`bemdem.demfem.overlap.affine_consistency`); the masses are not
        changed
    """

    def __init__(self, mesh: FemMesh, material: Elastic, density: float,
                 thickness: float = 1.0, damping: float = 0.0, dt: float | None = None,
                 safety: float = 0.8, weight=None, extra_d=None):
        if not density > 0:
            raise ModelError(f"density must be positive (got {density})")
        areas = mesh.areas()
        bad = np.flatnonzero(areas <= 0)
        if bad.size:
            raise ModelError(f"element {int(bad[0])} has non-positive area (inverted or "
                             f"degenerate); {bad.size} element(s)")
        self.mesh, self.material, self.thickness = mesh, material, float(thickness)
        self.D = d_matrix(material)
        gauss = self._gauss()
        gw = np.ones(gauss_points(mesh, gauss).shape[:2])
        if weight is not None:
            gp = gauss_points(mesh, gauss)
            gw = np.asarray(weight(gp.reshape(-1, 2)), float).reshape(gp.shape[:2])
        self.gauss_weight = gw
        self.Ke = self._stiffness(gauss, gw)
        if extra_d is not None:
            extra_d = np.asarray(extra_d, float)
            B, detJ = b_matrices(mesh, gauss)
            if extra_d.shape != B.shape[:2] + (3, 3):
                raise ModelError(f"extra_d has shape {extra_d.shape}, expected "
                                 f"{B.shape[:2] + (3, 3)}")
            self.Ke = self.Ke + np.einsum("egki,egkl,eglj,eg->eij", B, extra_d, B,
                                          detJ) * self.thickness
        n = mesh.nodes.shape[0]
        nen = mesh.elements.shape[1]
        self.mass = np.zeros(n)
        np.add.at(self.mass, mesh.elements.ravel(),
                  np.repeat(density * self.thickness * areas * gw.mean(axis=1) / nen, nen))
        light = np.flatnonzero(~(self.mass > 0))
        if light.size:
            raise ModelError(f"FEM node {int(light[0])} at {mesh.nodes[light[0]].tolist()} has "
                             f"no mass (all its elements have zero weight)")
        self.u = np.zeros((n, 2))
        self.v = np.zeros((n, 2))
        self.f_ext = np.zeros((n, 2))
        self.fix = np.zeros((n, 2), dtype=np.bool_)
        self.vpres = np.zeros((n, 2))
        self.alpha = float(damping)
        self.f_int = np.zeros((n, 2))
        self.f_add = np.zeros((n, 2))
        self.f0 = np.zeros((n, 2))
        self.sigma0 = np.zeros((mesh.elements.shape[0], 3))
        self._ptr, self._slot = _node_slots(mesh.elements, n)
        self._fe = np.zeros((mesh.elements.shape[0], 2 * nen))
        self.dt_crit = self._critical_step()
        self.dt = safety * self.dt_crit if dt is None else float(dt)
        if self.dt > self.dt_crit:
            raise ModelError(f"time step {self.dt:.4g} s is above the critical step "
                             f"{self.dt_crit:.4g} s of the FEM zone")
        self.time = 0.0

    def _gauss(self):
        if self.mesh.kind == "quad4":
            return [(a, b) for a in _GP for b in _GP]  # 2 x 2, weights 1
        return [(1.0 / 3.0, 1.0 / 3.0)]  # tri3: one point at the centroid

    def _stiffness(self, gauss, gw) -> np.ndarray:
        """``K_e = sum_g w_g B^T D B det J t`` for every element at once [e, 2 nen, 2 nen]
        (``w_g`` the bridging weight at the Gauss point, 1 without an overlap)."""
        B, detJ = b_matrices(self.mesh, gauss)
        return np.einsum("egki,kl,eglj,eg->eij", B, self.D, B, detJ * gw) * self.thickness

    def _critical_step(self) -> float:
        m = self.mesh
        rows = np.zeros((m.nodes.shape[0], 2))
        absK = np.abs(self.Ke).sum(axis=2)  # [e, 2 nen]
        for c in range(2):
            np.add.at(rows[:, c], m.elements.ravel(), absK[:, c::2].ravel())
        lam = float((rows / self.mass[:, None]).max())
        return 2.0 / np.sqrt(lam) if lam > 0 else np.inf

    def add_initial_stress(self, sigma) -> None:
        """Add a uniform initial stress ``sigma`` = (xx, yy, xy), Pa, tension positive:
        the internal force becomes ``F_int = K u + f0`` with ``f0 = int B^T sigma_0 w t dA``
        over the Gauss points (``w`` the bridging weight; formed as ``K u_0`` of the affine
        field ``u_0 = eps_0 x``, ``eps_0 = D^-1 sigma_0``), and the element stresses
        ``sigma_0 + D B u`` (the initial-stress method, Zienkiewicz & Taylor 2000,
        section 2.4: the body stands in equilibrium under ``sigma_0`` when its boundary
        carries ``sigma_0 n``)."""
        sig = np.asarray(sigma, float).reshape(3)
        exx, eyy, gxy = np.linalg.solve(self.D, sig)
        x = self.mesh.nodes
        # K of the affine field eps_0 x: the same integral through whatever stiffness the
        # zone has (its bridging weight, or any correction added to it)
        u_aff = np.column_stack([exx * x[:, 0] + 0.5 * gxy * x[:, 1],
                                 0.5 * gxy * x[:, 0] + eyy * x[:, 1]])
        self.f0 += self.internal_forces(u_aff)
        self.sigma0 += sig

    def rebase(self) -> None:
        """Make the current state the reference: the stresses and internal forces stay,
        the displacements and velocities become zero (``f0 <- f0 + K u``)."""
        self.sigma0 = self.stresses()
        self.f0 = self.f0 + self.internal_forces()
        self.u[:] = 0.0
        self.v[:] = 0.0

    #: the arrays of the state (:meth:`save_state`)
    STATE = ("u", "v", "f0", "sigma0", "fix", "vpres", "f_ext")

    def save_state(self) -> dict[str, np.ndarray]:
        """Copies of everything that changes while the model runs: the arrays named in
        :attr:`STATE` under their names and the clock as ``time`` (a 0-d array).

        ``f_int`` and ``f_add`` are left out: each step forms them afresh."""
        out = {a: getattr(self, a).copy() for a in self.STATE}
        out["time"] = np.array(self.time)
        return out

    def restore_state(self, arrays: dict[str, np.ndarray]) -> None:
        """Put back a state from :meth:`save_state` of a model on the same mesh (arrays
        copied in, C-contiguous, of this model's dtypes).

        Raises
        ------
        ModelError
            An array whose shape does not fit this model.
        """
        for a in self.STATE:
            cur = getattr(self, a)
            new = np.ascontiguousarray(arrays[a], dtype=cur.dtype)
            if new.shape != cur.shape:
                raise ModelError(f"restore_state: FEM '{a}' has shape {new.shape}, the model "
                                 f"{cur.shape} (a state saved from another model?)")
            setattr(self, a, new)
        self.time = float(np.asarray(arrays["time"]))

    def internal_forces(self, u: np.ndarray | None = None) -> np.ndarray:
        """Assembled elastic part ``K u`` [n, 2] of the internal forces (``f0`` apart)."""
        u = self.u if u is None else np.ascontiguousarray(u, float)
        f = np.empty_like(u)
        K.element_forces(self.Ke, self.mesh.elements, u, self._fe)
        K.gather_nodal(self._fe, self._ptr, self._slot, f)
        return f

    def stiffness_matrix(self):
        """The assembled stiffness ``K`` [2n, 2n] (scipy CSR, dofs ``2 I + c``) of the
        element matrices ``Ke`` (bridging weights and corrections included), for static
        solves."""
        import scipy.sparse as sp

        m = 2 * self.mesh.elements.shape[1]
        dofs = (2 * self.mesh.elements[:, :, None] + np.arange(2)).reshape(-1, m)
        n = 2 * self.mesh.nodes.shape[0]
        return sp.csr_matrix((self.Ke.ravel(), (np.repeat(dofs, m, axis=1).ravel(),
                                                np.tile(dofs, (1, m)).ravel())), shape=(n, n))

    def strain_energy(self) -> float:
        """``u . K u / 2``, J."""
        return 0.5 * float(np.sum(self.internal_forces() * self.u))

    def kinetic_energy(self) -> float:
        """``sum m |v|^2 / 2`` at the half-step velocities, J."""
        return 0.5 * float(np.sum(self.mass[:, None] * self.v**2))

    def stress_at(self, elements: np.ndarray, local: np.ndarray) -> np.ndarray:
        """Stresses [m, 3] (xx, yy, xy) in ``elements`` [m] at their local coordinates
        ``local`` [m, 2] (quad4: (xi, eta) in [-1, 1]^2; tri3: ignored, constant)."""
        from bemdem.fem.mesh import FemMesh

        out = np.empty((len(elements), 3))
        for k, (e, nat) in enumerate(zip(elements, np.asarray(local, float), strict=True)):
            one = FemMesh(self.mesh.nodes, self.mesh.elements[e:e + 1], self.mesh.kind)
            B, _ = b_matrices(one, [tuple(nat)])
            out[k] = self.sigma0[e] + self.D @ B[0, 0] @ self.u[self.mesh.elements[e]].ravel()
        return out

    def stresses(self) -> np.ndarray:
        """Element stresses [e, 3] (xx, yy, xy) at the element centres, with the initial
        stress."""
        B, _ = b_matrices(self.mesh, [(0.0, 0.0)])
        ue = self.u[self.mesh.elements].reshape(len(self.mesh.elements), -1)
        return self.sigma0 + np.einsum("kl,eli,ei->ek", self.D, B[:, 0], ue)

    def step(self, n: int = 1, scale: float = 1.0, check_finite: bool = True) -> None:
        """Advance ``n`` central-difference steps.

        Parameters
        ----------
        n : int
            Number of steps.
        scale : float
            Load factor on ``f_ext`` (``f_add`` and ``f0`` are not scaled).
        check_finite : bool
            Check the displacements after the last step (a caller stepping one step at
            a time checks itself, less often).

        Raises
        ------
        SolverError
            A non-finite displacement after the steps (``check_finite`` true).
        """
        conn = self.mesh.elements
        for _ in range(n):
            K.full_step(self.Ke, conn, self._ptr, self._slot, self.f0, self.u, self.v,
                        self.mass, self.fix, self.vpres, self.f_ext, float(scale), self.f_add,
                        float(self.alpha), float(self.dt), self._fe, self.f_int)
            self.time += self.dt
        if check_finite and not np.all(np.isfinite(self.u)):
            node = int(np.flatnonzero(~np.isfinite(self.u).all(axis=1))[0])
            raise SolverError(f"FEM zone diverged by t = {self.time:.6g} s at node {node}")
