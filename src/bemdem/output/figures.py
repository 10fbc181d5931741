"""PNG figures of a run (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.tri as mtri  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["plot_model", "plot_field", "plot_probes", "plot_reference", "plot_profile",
           "plot_convergence"]


def _save(fig, path: Path, dpi: int = 120) -> Path:
    """Lay out, write the PNG and close the figure."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)


def _boundary_lines(mesh, u=None, scale=0.0):
    """Polylines of each element (sampled), optionally displaced by ``scale * u``."""
    xi = np.linspace(-1, 1, 9)
    lines = []
    for e in range(mesh.n_elements):
        if mesh.nen[e] == 2:
            N = np.array([0.5 * (1 - xi), 0.5 * (1 + xi)])
        else:
            N = np.array([0.5 * xi * (xi - 1), 1 - xi * xi, 0.5 * xi * (xi + 1)])
        ids = mesh.conn[e, : mesh.nen[e]]
        x = N.T @ mesh.nodes[ids]
        if u is not None:
            x = x + scale * (N.T @ u[ids])
        lines.append(x)
    return lines


def _draw_demfem(ax, name: str, setup, col) -> None:
    """Discs (tied ones shaded), the FEM mesh and its weight."""
    from matplotlib.collections import EllipseCollection, LineCollection

    sim = setup.system.sim
    n = setup.n_real
    x, r = sim.discs.x0[:n], sim.discs.radius[:n]
    tied = np.zeros(n, bool)
    tied[setup.system.tied[setup.system.tied < n]] = True
    face = np.where(tied[:, None], [0.75, 0.75, 0.95, 1.0], [0.85, 0.85, 0.85, 1.0])
    ax.add_collection(EllipseCollection(2 * r, 2 * r, 0.0, units="xy", offsets=x,
                                        offset_transform=ax.transData, facecolors=face,
                                        edgecolors="0.45", linewidths=0.3))
    m = setup.mesh
    el = m.elements
    segs = np.concatenate([m.nodes[np.stack([el[:, k], el[:, (k + 1) % el.shape[1]]], 1)]
                           for k in range(el.shape[1])])
    ax.add_collection(LineCollection(segs, colors=col, linewidths=0.7,
                                     label=f"{name}: FEM zone ({len(el)} {m.kind})"))
    ax.plot([], [], "o", mfc=(0.85, 0.85, 0.85), mec="0.45",
            label=f"{name}: {n} discs ({len(setup.system.tied)} tied, shaded)")
    ax.update_datalim(np.vstack([x - r[:, None], x + r[:, None], m.nodes]))
    ax.autoscale_view()


def plot_model(path: Path, model_name: str, regions: dict, probes,
               demfem: dict | None = None) -> Path:
    """The subdomains with their elements, nodes, edge names and probe points; DEM/FEM
    subdomains with their discs and FEM mesh (the paper's Figure 2a)."""
    fig, ax = plt.subplots(figsize=(7, 6))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (name, setup) in enumerate((demfem or {}).items()):
        _draw_demfem(ax, name, setup, colors[(len(regions) + k) % len(colors)])
    for k, (name, reg) in enumerate(regions.items()):
        col = colors[k % len(colors)]
        m = reg.mesh
        for j, line in enumerate(_boundary_lines(m)):
            ax.plot(line[:, 0], line[:, 1], "-", color=col, lw=1.5,
                    label=f"{name} ({'infinite' if reg.infinite else 'finite'} BEM)"
                    if j == 0 else None)
        ax.plot(m.nodes[:, 0], m.nodes[:, 1], ".", color=col, ms=3)
        for i, nm in enumerate(m.names):
            els = np.flatnonzero(m.elem_name == i)
            e = els[len(els) // 2]
            p = m.nodes[m.conn[e, 1]]
            ax.annotate(nm, p, fontsize=8, color=col, xytext=(4, 4), textcoords="offset points")
    if probes:
        pts = np.array([p for _, p in probes])
        ax.plot(pts[:, 0], pts[:, 1], "k+", ms=6, label="probes")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{model_name}: model")
    ax.legend(loc="best", fontsize=8)
    return _save(fig, path, 120)


def plot_field(path: Path, name: str, reg, sol, points, triangles, u, stress) -> Path:
    """Displacement magnitude (with the deformed boundary) and the three stresses."""
    tri = mtri.Triangulation(points[:, 0], points[:, 1], triangles)
    umag = np.linalg.norm(u, axis=1)
    ext = np.ptp(points, axis=0).max()
    scale = 0.05 * ext / umag.max() if umag.max() > 0 else 0.0
    fig, axes = plt.subplots(2, 2, figsize=(11, 9))
    panels = [(umag, "|u| (m)"), (stress[:, 0], "sxx (Pa)"), (stress[:, 1], "syy (Pa)"),
              (stress[:, 2], "sxy (Pa)")]
    for ax, (val, title) in zip(axes.ravel(), panels, strict=True):
        cs = ax.tricontourf(tri, val, levels=24, cmap="viridis" if "u" in title else "RdBu_r")
        fig.colorbar(cs, ax=ax, shrink=0.85)
        for line in _boundary_lines(reg.mesh):
            ax.plot(line[:, 0], line[:, 1], "k-", lw=0.8)
        if "u" in title and scale > 0:
            for j, line in enumerate(_boundary_lines(reg.mesh, sol.u, scale)):
                ax.plot(line[:, 0], line[:, 1], "r-", lw=0.8,
                        label=f"deformed x{scale:.3g}" if j == 0 else None)
            ax.legend(loc="upper right", fontsize=7)
        ax.set_aspect("equal")
        ax.set_title(title)
    fig.suptitle(f"{name}: displacement (induced) and total stress, tension positive")
    return _save(fig, path, 110)


def plot_probes(path: Path, names, points, u, stress) -> Path | None:
    """Each probe with two or more points as profiles against distance along it."""
    names = np.asarray(names)
    groups = [n for n in dict.fromkeys(names) if np.count_nonzero(names == n) >= 2]
    if not groups:
        return None
    fig, axes = plt.subplots(len(groups), 2, figsize=(11, 3.6 * len(groups)), squeeze=False)
    for row, g in zip(axes, groups, strict=True):
        sel = names == g
        p = points[sel]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        row[0].plot(s, u[sel, 0], "o-", ms=3, label="ux")
        row[0].plot(s, u[sel, 1], "s-", ms=3, label="uy")
        row[0].set_ylabel("displacement (m)")
        for k, lab in enumerate(("sxx", "syy", "sxy")):
            row[1].plot(s, stress[sel, k], "o-", ms=3, label=lab)
        row[1].set_ylabel("stress (Pa)")
        for ax in row:
            ax.set_xlabel(f"distance along probe '{g}' (m)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    return _save(fig, path, 110)


def plot_reference(path: Path, kind: str, curves: dict, radius: float) -> Path:
    """u_r and sigma_tt around the wall and along radial lines, against the closed form."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    wall = curves.get("wall")
    if wall is not None:
        th = np.degrees(np.mod(wall["theta"], 2 * np.pi))
        o = np.argsort(th)
        for ax, key, lab in ((axes[0, 0], "u_r", "u_r (m)"),
                             (axes[0, 1], "sigma_tt", "sigma_tt (Pa)")):
            ax.plot(th[o], wall["analytic"][key][o], "k-", label=f"{kind} (analytic)")
            ax.plot(th[o], wall["numerical"][key][o], "o", ms=4, mfc="none", label="bemdem")
            ax.set_xlabel("angle from x axis (deg)")
            ax.set_ylabel(lab)
            ax.set_title(f"{lab.split()[0]} at the wall r = a")
    for ax, key, lab in ((axes[1, 0], "u_r", "u_r (m)"), (axes[1, 1], "sigma_tt", "stress (Pa)")):
        for name, mk in (("radial_0deg", "o"), ("radial_90deg", "s")):
            c = curves.get(name)
            if c is None:
                continue
            x = c["r"] / radius
            ax.plot(x, c["analytic"][key], "k-", lw=1)
            ax.plot(x, c["numerical"][key], mk, ms=4, mfc="none",
                    label=f"{key}, {name.split('_')[1]}")
            if key == "sigma_tt":
                ax.plot(x, c["analytic"]["sigma_rr"], "k--", lw=1)
                ax.plot(x, c["numerical"]["sigma_rr"], mk, ms=3,
                        label=f"sigma_rr, {name.split('_')[1]}")
        ax.set_xlabel("r / a")
        ax.set_ylabel(lab)
        ax.set_title("along radial lines (lines: analytic)")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path, 110)


def plot_profile(path: Path, y: np.ndarray, uy: np.ndarray, y_ref: np.ndarray,
                 uy_ref: np.ndarray, title: str) -> Path:
    """Vertical displacement along the vertical axis against the analytic solution, and
    the relative error (the paper's Figure 2b)."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.2))
    a.plot(uy_ref, y_ref, "-", color="0.3", lw=1.5, label="analytic")
    a.plot(uy, y, "o", ms=4, label="bemdem")
    a.set_xlabel("u_y (m)")
    a.set_ylabel("y (m)")
    a.legend(fontsize=8)
    ref = np.interp(y, y_ref, uy_ref)
    ok = np.abs(ref) > 0
    b.semilogx(np.abs(uy[ok] - ref[ok]) / np.abs(ref[ok]), y[ok], "o-", ms=4)
    b.set_xlabel("|u_y - u_y,analytic| / |u_y,analytic|")
    b.set_ylabel("y (m)")
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return _save(fig, path)


def plot_convergence(path: Path, residuals, force_residuals, tolerance: float,
                     title: str) -> Path:
    """Eq. 24 residual and force mismatch against the iteration."""
    fig, ax = plt.subplots(figsize=(6, 4))
    it = np.arange(1, len(residuals) + 1)
    ax.semilogy(it, np.maximum(residuals, 1e-300), "o-", label="eq. 24: |u - u_prev| / |u|")
    if force_residuals is not None and len(force_residuals):
        ax.semilogy(it, np.maximum(force_residuals, 1e-300), "s--", ms=4,
                    label="force mismatch |f_a + f_b| / |f|")
    ax.axhline(tolerance, color="k", lw=0.8, ls=":", label=f"tolerance {tolerance:g}")
    ax.set_xlabel("iteration")
    ax.set_ylabel("residual")
    ax.set_xticks(it)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title)
    return _save(fig, path)
