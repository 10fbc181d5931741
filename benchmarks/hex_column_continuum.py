"""The hexagonal column's geometric mismatch, in a continuum: how much softer a DEM/FEM
column is when the lattice's material is narrower than the FEM zone.

Across its rows a hexagonal lattice's material ends at the centres of its edge discs, a
radius r inside its region (tests/validation/test_demfem.py).  An FEM zone as wide as the
region then has two strips r wide in the overlap with the FEM's share ``1 - alpha`` alone,
and the load of the FEM-only part's strips must turn into the narrower lattice.  This
script solves that geometry as a continuum with fine bilinear elements (no discs, no tie):
modulus E' over ``[r, W - r]`` below the overlap, ``alpha E'`` there plus ``(1 - alpha) E'``
over ``[0, W]``, E' over ``[0, W]`` above; alpha linear from 1 at the FEM zone's end to 0
where the lattice's material ends.  It prints the shortening from y = 0.2 to the top
against the 1D sum of the parts that the column test uses: the part of the coupled
column's excess compliance that is the two models' geometry, not the coupling.

    python benchmarks/hex_column_continuum.py [--nu 0 0.2] [--per-radius 4 8]
"""

from __future__ import annotations

import argparse

import numpy as np
import scipy.sparse as sp
from scipy.integrate import quad
from scipy.sparse.linalg import spsolve

E, P, W, H, R = 1.0e11, 1.0e6, 0.5, 0.5, 0.0125


def quad4_stiffness(h: float, D: np.ndarray) -> np.ndarray:
    """Stiffness of a square bilinear element of side h, 2 x 2 Gauss."""
    K = np.zeros((8, 8))
    g = np.array([-1.0, 1.0]) / np.sqrt(3.0)
    for xi in g:
        for et in g:
            dN = np.array([[-(1 - et), 1 - et, 1 + et, -(1 + et)],
                           [-(1 - xi), -(1 + xi), 1 + xi, 1 - xi]]) / (2 * h)
            B = np.zeros((3, 8))
            B[0, 0::2], B[1, 1::2] = dN[0], dN[1]
            B[2, 0::2], B[2, 1::2] = dN[1], dN[0]
            K += B.T @ D @ B * h * h / 4
    return K


def excess(nu: float, per_radius: int) -> tuple[float, float, float]:
    """(measured / parts - 1, y_f, y_m) for the continuum column."""
    hrow = np.sqrt(3.0) * R
    rows = R + np.arange(40) * hrow
    y_f = 0.5 * (rows[15] + rows[16])  # between two rows, as the builder puts it
    y_m = rows[rows <= 0.45 - R + 1e-12].max() + hrow / 2
    h = R / per_radius
    nx, ny = round(W / h), round(H / h)
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    D = np.array([[lam + 2 * mu, lam, 0], [lam, lam + 2 * mu, 0], [0, 0, mu]])
    ke = quad4_stiffness(h, D).ravel()
    xc = (np.arange(nx) + 0.5) * h
    yc = (np.arange(ny) + 0.5) * h
    XC, YC = np.meshgrid(xc, yc, indexing="ij")
    a = np.clip((y_m - YC) / (y_m - y_f), 0.0, 1.0)
    dem = (XC > R) & (XC < W - R) & (YC < y_m)
    fem = YC > y_f
    w = (dem * np.where(fem, a, 1.0) + fem * (1 - a)).ravel()
    nid = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    i, j = i.ravel(), j.ravel()
    nodes = np.stack([nid[i, j], nid[i + 1, j], nid[i + 1, j + 1], nid[i, j + 1]], axis=1)
    dofs = np.stack([2 * nodes, 2 * nodes + 1], axis=2).reshape(-1, 8)
    on = w > 0
    rows_ = np.repeat(dofs[on], 8, axis=1).ravel()
    cols_ = np.tile(dofs[on], (1, 8)).ravel()
    vals = (w[on, None] * ke[None, :]).ravel()
    n = 2 * (nx + 1) * (ny + 1)
    K = sp.csr_matrix((vals, (rows_, cols_)), shape=(n, n))
    f = np.zeros(n)
    wts = np.full(nx + 1, h)
    wts[[0, -1]] = h / 2
    f[2 * nid[:, -1] + 1] = -P * wts
    fixed = np.zeros(n, bool)
    fixed[2 * nid[:, 0] + 1] = True  # roller base
    fixed[2 * nid[0, :]] = True  # symmetry plane on the left
    free = np.flatnonzero((np.asarray(abs(K).sum(axis=1)).ravel() > 0) & ~fixed)
    u = np.zeros(n)
    u[free] = spsolve(K[free][:, free].tocsc(), f[free])
    uy = u[1::2].reshape(nx + 1, ny + 1)
    Ep = E / (1 - nu**2)
    E_D = Ep * (W - 2 * R) / W
    ja = round(rows[int(np.argmin(np.abs(rows - 0.2))) // 2 * 2] / h)
    y_a = ja * h
    L_o = y_m - y_f
    ov = quad(lambda y: 1 / (E_D * (y_m - y) / L_o + Ep * (y - y_f) / L_o), y_f, y_m)[0]
    parts = P * ((y_f - y_a) / E_D + ov + (H - y_m) / Ep)
    xs = np.arange(nx + 1) * h
    inner = (xs > R - 1e-12) & (xs < W - R + 1e-12)
    measured = uy[inner, ja].mean() - uy[:, -1].mean()
    return measured / parts - 1, y_f, y_m


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nu", type=float, nargs="+", default=[0.0, 0.2])
    ap.add_argument("--per-radius", type=int, nargs="+", default=[4, 8])
    args = ap.parse_args()
    print(f"{'nu':>5} {'elements/r':>10} {'excess':>9}")
    for nu in args.nu:
        for k in args.per_radius:
            e, _, _ = excess(nu, k)
            print(f"{nu:5.2f} {k:10d} {e:+9.4%}")


if __name__ == "__main__":
    main()
