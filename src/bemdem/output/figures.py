"""PNG figures of a run (matplotlib, Agg backend).

Stress maps are in MPa with a colour map chosen from the field (:func:`colour_scale`):
diverging and centred on zero (``RdBu_r``: tension red, compression blue) when the field
changes sign, sequential otherwise (``Blues_r`` for compression, ``Reds`` for tension), one
colour for a field uniform to round-off, and a range clipped to the 1st-99th percentile
when singular peaks (corners) would squash the rest of the field into one colour.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.tri as mtri  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["plot_model", "plot_field", "plot_probes", "plot_reference", "plot_profile",
           "plot_convergence", "ColourScale", "colour_scale", "log_series"]

#: relative range below which a field is drawn as uniform (round-off)
UNIFORM_TOL = 1e-8
#: relative size below which the opposite sign of a field counts as round-off
SIGN_TOL = 1e-6


@dataclass(frozen=True)
class ColourScale:
    """How a scalar field is coloured (see :func:`colour_scale`).

    Attributes
    ----------
    lo, hi : float
        The range drawn (contour levels span it).
    vmin, vmax : float
        The colour map's limits (symmetric about zero for a diverging map).
    cmap : str
        Matplotlib colour map name.
    diverging : bool
        The field changes sign and zero is the map's centre.
    uniform : bool
        The field is uniform to round-off; ``value`` is drawn in one colour.
    value : float
        The field's mean.
    clip_low, clip_high : bool
        The range is clipped at the low / high percentile.
    clip : tuple of float
        The percentiles used when clipping.
    """

    lo: float
    hi: float
    vmin: float
    vmax: float
    cmap: str
    diverging: bool
    uniform: bool
    value: float
    clip_low: bool = False
    clip_high: bool = False
    clip: tuple[float, float] = (1.0, 99.0)

    @property
    def clipped(self) -> bool:
        """The range is clipped on either side."""
        return self.clip_low or self.clip_high

    @property
    def extend(self) -> str:
        """The colour bar's ``extend``: arrows on the clipped sides."""
        return {(False, False): "neither", (True, False): "min", (False, True): "max",
                (True, True): "both"}[(self.clip_low, self.clip_high)]

    def label(self, name: str, unit: str) -> str:
        """The colour bar's label, e.g. ``"sxx (MPa), clipped to 1-99th percentile"``."""
        if self.uniform:
            return f"{name} (uniform {self.value:.4g} {unit})"
        if not self.clipped:
            return f"{name} ({unit})"
        lo, hi = (f"{c:g}" for c in self.clip)
        return f"{name} ({unit}), clipped to {lo}-{hi}th percentile"


def colour_scale(values, *, clip: tuple[float, float] = (1.0, 99.0), gain: float = 0.45,
                 sequential: str | None = None, uniform_tol: float = UNIFORM_TOL,
                 reference: float | None = None) -> ColourScale:
    """Colour map, limits and clipping of a scalar field.

    Parameters
    ----------
    values : array_like
        The field (non-finite values are ignored).
    clip : tuple of float, optional
        Low and high percentiles the range may be clipped to.
    gain : float, optional
        A side is clipped only when the values beyond its percentile reach further than
        ``gain`` times the percentile range: a singular peak (a corner's grows as the
        sampling is refined), not the tail of a smooth field (Kirsch's concentration
        around a circular hole reaches 0.40).
    sequential : str, optional
        Colour map of a field of one sign; by default ``Blues_r`` when the field is
        non-positive (compression darker) and ``Reds`` when non-negative.
    uniform_tol : float, optional
        A field whose range is below ``uniform_tol`` times its magnitude (or
        ``reference``, when larger) is uniform, and drawn at its mean (zero when the mean
        is below that too).
    reference : float, optional
        Magnitude of the problem (e.g. the largest stress component of the figure), so
        that round-off in a component that should be zero counts as uniform.

    Returns
    -------
    ColourScale
        Diverging ``RdBu_r`` with limits symmetric about zero when the field changes sign
        (beyond ``SIGN_TOL`` of its magnitude), sequential otherwise.
    """
    v = np.asarray(values, float).ravel()
    v = v[np.isfinite(v)]
    if v.size == 0:
        v = np.zeros(1)
    lo, hi = float(v.min()), float(v.max())
    mag = max(abs(lo), abs(hi))
    mean = float(v.mean())
    big = max(mag, abs(reference) if reference is not None else 0.0)
    if hi - lo <= uniform_tol * big or mag == 0.0:
        if abs(mean) <= uniform_tol * big:
            mean = 0.0
        cmap = sequential or ("Blues_r" if mean < 0 else "Reds")
        h = max(abs(mean), 1.0) * 1e-3
        return ColourScale(mean - h, mean + h, mean - h, mean + h, cmap, False, True, mean,
                           clip=clip)
    plo, phi = (float(p) for p in np.percentile(v, clip))
    core = max(phi - plo, 1e-300)
    clip_low = plo - lo > gain * core
    clip_high = hi - phi > gain * core
    dlo = plo if clip_low else lo
    dhi = phi if clip_high else hi
    diverging = lo < -SIGN_TOL * mag and hi > SIGN_TOL * mag
    if diverging:
        m = max(abs(dlo), abs(dhi))
        return ColourScale(dlo, dhi, -m, m, "RdBu_r", True, False, mean, clip_low,
                           clip_high, clip)
    neg = hi <= SIGN_TOL * mag
    cmap = sequential or ("Blues_r" if neg else "Reds")
    return ColourScale(dlo, dhi, dlo, dhi, cmap, False, False, mean, clip_low, clip_high,
                       clip)


def _draw_scalar(fig, ax, tri, values, name: str, unit: str, scale: float = 1.0,
                 sequential: str | None = None, levels: int = 20,
                 reference: float | None = None) -> ColourScale:
    """A filled contour map of ``scale * values`` with its colour bar (see
    :func:`colour_scale`); returns the colour scale."""
    from matplotlib.colors import ListedColormap, Normalize
    from matplotlib.ticker import MaxNLocator

    cs = colour_scale(scale * np.asarray(values, float), sequential=sequential,
                      reference=reference)
    if cs.uniform:
        cmap = plt.get_cmap(cs.cmap)
        colour = (0.85, 0.85, 0.85, 1.0) if cs.value == 0 else cmap(0.6)
        one = ListedColormap([colour])
        norm = Normalize(cs.vmin, cs.vmax)
        ax.tripcolor(tri, np.full(len(tri.x), cs.value), cmap=one, norm=norm)
        sm = plt.cm.ScalarMappable(norm=norm, cmap=one)
        cb = fig.colorbar(sm, ax=ax, shrink=0.85, ticks=[cs.value])
        cb.ax.set_yticklabels([f"{cs.value:.4g}"])
    else:
        norm = Normalize(cs.vmin, cs.vmax)
        lev = MaxNLocator(nbins=levels).tick_values(cs.lo, cs.hi)
        cf = ax.tricontourf(tri, scale * np.asarray(values, float), levels=lev,
                            cmap=cs.cmap, norm=norm, extend=cs.extend)
        cb = fig.colorbar(cf, ax=ax, shrink=0.85, extend=cs.extend)
    cb.set_label(cs.label(name, unit))
    return cs


def _save(fig, path: Path, dpi: int = 120) -> Path:
    """Lay out, write the PNG and close the figure."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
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
    subdomains with their discs and FEM mesh (the paper's Figure 2a).  The legend stands
    right of the axes."""
    fig, ax = plt.subplots(figsize=(9, 6))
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
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=8)
    return _save(fig, path, 120)


def plot_field(path: Path, name: str, reg, sol, points, triangles, u, stress) -> Path:
    """Displacement magnitude (with the deformed boundary) and the three stresses.

    Displacements are in m, stresses in MPa (tension positive); each panel's colour map
    and range come from :func:`colour_scale`.
    """
    tri = mtri.Triangulation(points[:, 0], points[:, 1], triangles)
    umag = np.linalg.norm(u, axis=1)
    ext = np.ptp(points, axis=0).max()
    scale = 0.05 * ext / umag.max() if umag.max() > 0 else 0.0
    ref = 1e-6 * float(np.max(np.abs(stress), initial=0.0))
    fig, axes = plt.subplots(2, 2, figsize=(11, 9))
    panels = [(umag, "|u|", "m", 1.0, "viridis"), (stress[:, 0], "sxx", "MPa", 1e-6, None),
              (stress[:, 1], "syy", "MPa", 1e-6, None),
              (stress[:, 2], "sxy", "MPa", 1e-6, None)]
    for ax, (val, title, unit, f, seq) in zip(axes.ravel(), panels, strict=True):
        _draw_scalar(fig, ax, tri, val, title, unit, f, seq,
                     reference=None if unit == "m" else ref)
        for line in _boundary_lines(reg.mesh):
            ax.plot(line[:, 0], line[:, 1], "k-", lw=0.8)
        head = f"{title} ({unit})"
        if title == "|u|" and scale > 0:
            for line in _boundary_lines(reg.mesh, sol.u, scale):
                ax.plot(line[:, 0], line[:, 1], "r-", lw=0.8)
            head += f"; red: boundary deformed x{scale:.3g}"
        ax.set_xlim(points[:, 0].min(), points[:, 0].max())
        ax.set_ylim(points[:, 1].min(), points[:, 1].max())
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(head, fontsize=10)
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
            row[1].plot(s, 1e-6 * stress[sel, k], "o-", ms=3, label=lab)
        row[1].set_ylabel("stress (MPa), tension positive")
        for ax in row:
            ax.set_xlabel(f"distance along probe '{g}' (m)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, loc="best")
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
    err, note = log_series(np.abs(uy[ok] - ref[ok]) / np.abs(ref[ok]))
    if err is None:
        b.text(0.5, 0.5, f"relative error: {note}", transform=b.transAxes, ha="center")
    else:
        b.plot(err, y[ok], "o-", ms=4, label=note or None)
        b.set_xscale("log")
        if note:
            b.legend(fontsize=8, loc="best")
    b.set_xlabel("|u_y - u_y,analytic| / |u_y,analytic|")
    b.set_ylabel("y (m)")
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return _save(fig, path)


def log_series(values) -> tuple[np.ndarray | None, str]:
    """A series ready for a log axis, or why it is not drawn.

    Parameters
    ----------
    values : array_like
        The series.

    Returns
    -------
    series : ndarray or None
        The values with non-positive ones as NaN (gaps), or None when no value is positive.
    note : str
        Empty, or what is left out: ``"all zero"``, ``"no positive value"``, ``"3 zero
        values not shown"``.
    """
    v = np.asarray(values, float).ravel()
    pos = np.isfinite(v) & (v > 0)
    if not np.any(pos):
        return None, ("all zero" if v.size and np.all(v == 0) else "no positive value")
    bad = int(np.count_nonzero(~pos))
    note = f"{bad} zero value{'s' if bad > 1 else ''} not shown" if bad else ""
    return np.where(pos, v, np.nan), note


def plot_convergence(path: Path, residuals, force_residuals, tolerance: float,
                     title: str) -> Path:
    """Eq. 24 residual and force mismatch against the iteration (log axis).

    A series with no positive value is not drawn: its legend entry says so.
    """
    from matplotlib.ticker import MaxNLocator

    fig, ax = plt.subplots(figsize=(6, 4))
    it = np.arange(1, len(residuals) + 1)
    series = [(residuals, "o-", {}, "eq. 24: |u - u_prev| / |u|")]
    if force_residuals is not None and len(force_residuals):
        series.append((force_residuals, "s--", {"ms": 4}, "force mismatch |f_a + f_b| / |f|"))
    for vals, style, kw, lab in series:
        v, note = log_series(vals)
        if v is None:
            ax.plot([], [], style, **kw, label=f"{lab}: {note}, not shown")
            continue
        ax.plot(np.arange(1, len(v) + 1), v, style, **kw,
                label=f"{lab} ({note})" if note else lab)
    ax.axhline(tolerance, color="k", lw=0.8, ls=":", label=f"tolerance {tolerance:g}")
    ax.set_yscale("log")
    ax.set_xlabel("iteration")
    ax.set_ylabel("residual")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlim(0.5, max(len(it), 1) + 0.5)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="best")
    ax.set_title(title)
    return _save(fig, path)
