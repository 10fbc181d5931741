"""The hexagonal column's geometric mismatch, in a continuum: how much softer a DEM/FEM
column is when the lattice's material is narrower than the FEM zone.

Across its rows a hexagonal lattice's material ends at the centres of its edge discs, a
radius r inside its region (tests/validation/test_demfem.py).  An FEM zone as wide as the
region then has two strips r wide in the overlap with the FEM's share ``1 - alpha`` alone,
and the load of the FEM-only part's strips must turn into the narrower lattice.  This
script solves that geometry as a continuum with fine bilinear elements of `bemdem.fem`
(no discs, no tie):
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
from scipy.integrate import quad
from scipy.sparse.linalg import spsolve

from bemdem.elastic import Elastic
from bemdem.fem import FemMesh, FemModel, rectangle_mesh

E, P, W, H, R = 1.0e11, 1.0e6, 0.5, 0.5, 0.0125


def excess(nu: float, per_radius: int) -> tuple[float, float, float]:
    """(measured / parts - 1, y_f, y_m) for the continuum column."""
    hrow = np.sqrt(3.0) * R
    rows = R + np.arange(40) * hrow
    y_f = 0.5 * (rows[15] + rows[16])  # between two rows, as the builder puts it
    y_m = rows[rows <= 0.45 - R + 1e-12].max() + hrow / 2
    h = R / per_radius

    def weight(p):
        """The stiffness share at points: the lattice's alpha (or 1) where it has material,
        the FEM's 1 - alpha above its end."""
        x, y = p[:, 0], p[:, 1]
        a = np.clip((y_m - y) / (y_m - y_f), 0.0, 1.0)
        dem = (x > R) & (x < W - R) & (y < y_m)
        fem = y > y_f
        return dem * np.where(fem, a, 1.0) + fem * (1 - a)

    full = rectangle_mesh(0.0, 0.0, W, H, h, "quad4")
    keep = weight(full.nodes[full.elements].mean(axis=1)) > 0  # the bare strips: none
    used, conn = np.unique(full.elements[keep], return_inverse=True)
    mesh = FemMesh(full.nodes[used], conn.reshape(-1, 4), "quad4")
    fem = FemModel(mesh, Elastic(E, nu, "strain"), 1.0, weight=weight)
    K = fem.stiffness_matrix()
    X = mesh.nodes
    n = 2 * len(X)
    top = np.flatnonzero(np.abs(X[:, 1] - H) < 1e-9 * H)
    f = np.zeros(n)
    w = np.full(len(top), h)
    w[np.isin(X[top, 0], [0.0, W])] = h / 2
    f[2 * top + 1] = -P * w
    fixed = np.zeros(n, bool)
    fixed[2 * np.flatnonzero(np.abs(X[:, 1]) < 1e-12) + 1] = True  # roller base
    fixed[2 * np.flatnonzero(np.abs(X[:, 0]) < 1e-12)] = True  # symmetry plane on the left
    free = np.flatnonzero(~fixed)
    u = np.zeros(n)
    u[free] = spsolve(K[free][:, free].tocsc(), f[free])
    uy = u[1::2]
    Ep = E / (1 - nu**2)
    E_D = Ep * (W - 2 * R) / W
    y_a = round(rows[int(np.argmin(np.abs(rows - 0.2))) // 2 * 2] / h) * h
    L_o = y_m - y_f
    ov = quad(lambda y: 1 / (E_D * (y_m - y) / L_o + Ep * (y - y_f) / L_o), y_f, y_m)[0]
    parts = P * ((y_f - y_a) / E_D + ov + (H - y_m) / Ep)
    row_a = (np.abs(X[:, 1] - y_a) < 1e-9) & (X[:, 0] > R - 1e-12) & (X[:, 0] < W - R + 1e-12)
    measured = uy[row_a].mean() - uy[top].mean()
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
