"""PNG figures of a staged tunnel excavation (matplotlib, Agg backend).

The ground reaction curve, the comparison with Kirsch around the opening and along radial
lines (elastic circular case), the broken bonds and the displacement of the discs and of
the FEM ring.  Drawn from a ``DemFemSetup`` (or any object with the same attributes) and
the run's summary; all drawing is vectorised (collections, no loop over particles).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.tri as mtri  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection, LineCollection  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

__all__ = ["plot_tunnel"]

#: named wall points: angle from +x (degrees), colour, marker, fill, label
_POINTS = {
    "crown": (90.0, "C0", "o", "full", "crown"),
    "springline_right": (0.0, "C1", "s", "full", "springline right"),
    "springline_left": (180.0, "C2", "D", "none", "springline left"),
    "invert": (270.0, "C3", "^", "full", "invert"),
}
_MODES = {1: ("tension", "Reds"), 2: ("shear", "Blues")}


def _save(fig, path: Path, dpi: int = 120) -> Path:
    """Lay out, write the PNG and close the figure."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def _num(values) -> np.ndarray:
    """A list with possible ``None`` as floats (``None`` -> nan)."""
    return np.array([np.nan if v is None else v for v in values], float)


def _opening(setup) -> tuple[np.ndarray, float | None]:
    """Centre of the opening and its radius (None for a polygon)."""
    reg = setup.excavation.region
    if getattr(reg, "circle", None) is not None:
        cx, cy, _, a = reg.circle
        return np.array([cx, cy], float), float(a)
    return np.asarray(reg.outer, float).mean(axis=0), None


def _draw_opening(ax, setup, **kw) -> None:
    """The opening's outline."""
    c, a = _opening(setup)
    style = dict(fill=False, edgecolor="k", lw=1.2, zorder=5, label="opening")
    style.update(kw)
    if a is not None:
        ax.add_patch(Circle(tuple(c), a, **style))
    else:
        ax.add_patch(Polygon(np.asarray(setup.excavation.region.outer, float), closed=True,
                             **style))


def _discs(setup, displaced: bool = False):
    """Centres, displacements and radii of the real discs."""
    d, n = setup.sim.discs, setup.n_real
    x0, u, r = np.asarray(d.x0)[:n], np.asarray(d.u)[:n], np.asarray(d.radius)[:n]
    return (x0 + u if displaced else x0), u, r


def _disc_collection(ax, x, r, **kw) -> EllipseCollection:
    """Discs as one collection of circles in data units."""
    col = EllipseCollection(2 * r, 2 * r, 0.0, units="xy", offsets=x,
                            offset_transform=ax.transData, **kw)
    ax.add_collection(col)
    return col


def _frame(ax, pts: np.ndarray) -> None:
    """Equal axes fitted to ``pts`` [m, 2] with units."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.03 * float(np.max(hi - lo))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _ground_reaction(path: Path, summary: dict, title: str) -> Path:
    """Support left against the inward wall displacement ``-u_r`` (``|u_r|`` where the
    wall moves in; an outward move stays visible, left of 0) at the named wall points, with
    Kirsch's elastic line."""
    grc = summary["excavation"]["grc"]
    wall = (summary.get("validation") or {}).get("wall", {})
    s = np.array([g["support"] for g in grc], float)
    fig, ax = plt.subplots(figsize=(7, 5))
    umax, umin = 0.0, 0.0
    for name, (_, col, mk, fill, lab) in _POINTS.items():
        if not any(name in g for g in grc):
            continue
        u = -1e3 * _num([g.get(name) for g in grc])
        umax = max(umax, float(np.nanmax(u, initial=0.0)))
        umin = min(umin, float(np.nanmin(u, initial=0.0)))
        ax.plot(u, s, "-", color=col, marker=mk, fillstyle=fill, ms=7, lw=1.2,
                label=f"{lab} (model)")
        uk = wall.get(name, {}).get("kirsch") if isinstance(wall.get(name), dict) else None
        if uk is not None:
            ax.plot([0.0, -1e3 * uk], [1.0, 0.0], "--", color=col, lw=1.0,
                    label=f"{lab} (Kirsch, elastic)")
            umax, umin = max(umax, -1e3 * uk), min(umin, -1e3 * uk)
    # stage numbers next to the points of the largest displacement
    names = [p for p in _POINTS if any(p in g for g in grc)]
    if names:
        far = max(names, key=lambda p: np.nanmax(np.abs(_num([g.get(p) for g in grc]))))
        for g in grc:
            if g.get(far) is not None:
                ax.annotate(f"stage {g['stage']}", (-1e3 * g[far], g["support"]),
                            textcoords="offset points", xytext=(6, 4), fontsize=7,
                            color="0.3")
    span = umax - umin if umax > umin else 1.0
    ax.set_xlim(umin - 0.05 * span if umin < -0.01 * span else 0.0, umax + 0.15 * span)
    ax.set_ylim(-0.03, 1.05)
    ax.set_xlabel("|u_r| at the wall (mm), inward (-u_r)")
    ax.set_ylabel("support left, fraction of the in-situ stress")
    ax.set_title(f"{title}: ground reaction curve")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return _save(fig, path)


def _point_angles(summary: dict) -> dict:
    """Angle (degrees) of each named wall point, from the stage records when given."""
    ang = {p: v[0] for p, v in _POINTS.items()}
    for rec in summary["excavation"].get("stages", []):
        for p in ang:
            v = (rec.get("wall") or {}).get(f"{p}_angle")
            if v is not None:
                ang[p] = float(v)
    return ang


def _around(th: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A curve through values at angles (degrees) around the opening.

    Kirsch's u_r and sigma_tt on a circle (and their means over measurement circles) hold
    only the harmonics 0 and 2 of the angle, so a least-squares Fourier series up to the
    4th harmonic reproduces them between the samples; when it does not fit the values (to
    1e-6 of their size) they are joined by straight lines instead."""
    ok = np.isfinite(th) & np.isfinite(v)
    th, v = th[ok], v[ok]
    order = np.argsort(th)
    th, v = th[order], v[order]
    m = min(4, (len(th) - 1) // 2)
    if m >= 2:
        t = np.radians(th)
        def basis(t):
            k = np.arange(1, m + 1)
            return np.hstack([np.ones((len(t), 1)), np.cos(np.outer(t, k)),
                              np.sin(np.outer(t, k))])
        coef = np.linalg.lstsq(basis(t), v, rcond=None)[0]
        if np.max(np.abs(basis(t) @ coef - v)) <= 1e-6 * max(np.max(np.abs(v)), 1e-300):
            tt = np.linspace(0.0, 360.0, 361)
            return tt, basis(np.radians(tt)) @ coef
    if len(th) and th[-1] - th[0] < 360.0:
        th, v = np.append(th, th[0] + 360.0), np.append(v, v[0])
    return th, v


def _wall(path: Path, summary: dict, title: str) -> Path:
    """u_r and sigma_tt around the opening against Kirsch."""
    val = summary["validation"]
    a = float(val.get("radius", 1.0))
    fig, (au, asg) = plt.subplots(1, 2, figsize=(12, 4.8))
    rings = [(k, val[k], f"C{n}", mk) for n, (k, mk) in enumerate([("near_wall", "o"),
                                                                   ("r=1.5a", "s")])
             if isinstance(val.get(k), dict)]
    for _, ring, col, mk in rings:
        th = _num(ring["angles"])
        order = np.argsort(th)
        lab = f"r = {float(ring['radius']) / a:.2f} a"
        for ax, key, scale in ((au, "u_r", 1e3), (asg, "sigma_tt", 1e-6)):
            if key not in ring:
                continue
            ax.plot(th[order], scale * _num(ring[key])[order], mk, color=col, ms=5,
                    label=f"{lab} (model)")
            kk = ring.get(f"{key}_kirsch")
            if kk is not None:
                t, v = _around(th, _num(kk))
                ax.plot(t, scale * v, "-", color=col, lw=1.0, label=f"{lab} (Kirsch)")
    wall = val.get("wall") or {}
    ang = _point_angles(summary)
    pts = [(ang[p] % 360.0, wall[p]) for p in _POINTS if isinstance(wall.get(p), dict)]
    if pts:
        t = np.array([p[0] for p in pts])
        au.plot(t, [1e3 * p[1]["u_r"] for p in pts], "*", color="k", ms=9,
                label="r = a, wall points (model)")
        au.plot(t, [1e3 * p[1]["kirsch"] for p in pts], "x", color="k", ms=8, mew=1.5,
                label="r = a (Kirsch)")
    au.set_ylabel("u_r (mm), negative inward")
    au.set_title("radial displacement around the opening")
    asg.set_ylabel("sigma_tt (MPa), compression negative")
    asg.set_title("hoop stress around the opening (circle means)")
    for ax in (au, asg):
        ax.set_xlabel("angle from the +x axis (deg)")
        ax.set_xlim(-8.0, 368.0)
        ax.set_xticks(np.arange(0, 361, 45))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3)
    fig.suptitle(f"{title}: elastic check against Kirsch (a = {a:g} m)")
    return _save(fig, path)


def _zone_radii(setup, c: np.ndarray, a: float) -> list[tuple[float, str]]:
    """Where the DEM region ends and the FEM ring and the BEM begin (r / a), when they are
    circles about the opening's centre."""
    out = []
    for attr, k, lab in (("fem_region", 2, "FEM ring begins"), ("dem_region", 3, "DEM ends"),
                         ("fem_region", 3, "BEM begins")):
        circ = getattr(getattr(setup, attr, None), "circle", None)
        if circ is None or np.hypot(circ[0] - c[0], circ[1] - c[1]) > 1e-9 * a:
            continue
        if float(circ[k]) > 0:
            out.append((float(circ[k]) / a, lab))
    return out


def _radial(path: Path, setup, summary: dict, title: str) -> Path:
    """u_r and sigma_tt along the rays of the crown and the right springline."""
    val = summary["validation"]
    a = float(val.get("radius", 1.0))
    rad = val["radial"]
    fig, (au, asg) = plt.subplots(1, 2, figsize=(12, 4.8))
    for name in ("crown", "springline_right"):
        ray = rad.get(name)
        if not isinstance(ray, dict):
            continue
        _, col, mk, _, lab = _POINTS[name]
        r = _num(ray["r"]) / a
        for ax, key, scale in ((au, "u_r", 1e3), (asg, "sigma_tt", 1e-6)):
            if key in ray:
                v = scale * _num(ray[key])
                ok = np.isfinite(v)
                ax.plot(r[ok], v[ok], mk, color=col, ms=5, label=f"{lab} (model)")
            if f"{key}_kirsch" in ray:
                v = scale * _num(ray[f"{key}_kirsch"])
                ok = np.isfinite(v)
                ax.plot(r[ok], v[ok], "-", color=col, lw=1.0, label=f"{lab} (Kirsch)")
    c, _ = _opening(setup)
    zones = _zone_radii(setup, c, a)
    for ax in (au, asg):
        for rz, _ in zones:
            ax.axvline(rz, color="0.4", ls=":", lw=1.0)
        if zones:
            top = ax.secondary_xaxis("top")
            top.set_xticks([z[0] for z in zones], [z[1] for z in zones], fontsize=7,
                           rotation=35, ha="left", rotation_mode="anchor", color="0.3")
            top.tick_params(length=3, color="0.4")
        ax.set_xlabel("r / a")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    au.set_ylabel("u_r (mm), negative inward")
    au.set_title("radial displacement along radial lines")
    asg.set_ylabel("sigma_tt (MPa), compression negative")
    asg.set_title("hoop stress along radial lines")
    fig.suptitle(f"{title}: radial lines against Kirsch (a = {a:g} m)")
    return _save(fig, path)


def _break_stages(t_break: np.ndarray, stages: list) -> np.ndarray | None:
    """Stage of each broken bond: bonds ranked by break time, split by the counts of new
    breaks per stage; None when the counts do not add up to the bonds broken."""
    counts = [int((rec.get("new_broken") or {}).get("tension", 0))
              + int((rec.get("new_broken") or {}).get("shear", 0)) for rec in stages]
    if not stages or sum(counts) != len(t_break):
        return None
    order = np.argsort(np.where(np.isfinite(t_break), t_break, np.inf), kind="stable")
    st = np.empty(len(t_break), int)
    st[order] = np.repeat([int(rec.get("stage", k)) for k, rec in enumerate(stages)], counts)
    return st


def _damage(path: Path, setup, summary: dict, title: str) -> Path:
    """Discs, the opening and the broken bonds by mode and stage (legend right of the
    axes, off the discs)."""
    x, _, r = _discs(setup)
    b = setup.sim.bonds
    state = np.asarray(b.state)
    broken = np.flatnonzero(state != 0)
    fig, ax = plt.subplots(figsize=(9.5, 7))
    _disc_collection(ax, x, r, facecolors=(0.9, 0.9, 0.9, 1.0), edgecolors="0.65",
                     linewidths=0.2)
    _draw_opening(ax, setup)
    stages = summary.get("excavation", {}).get("stages", [])
    if len(broken):
        note = "\ncrack traces at the break point, across the bond"
        xb = np.asarray(b.x_break)[broken]
        xa = np.asarray(setup.sim.discs.x0) + np.asarray(setup.sim.discs.u)
        bi, bj = np.asarray(b.i)[broken], np.asarray(b.j)[broken]
        nrm = xa[bj] - xa[bi]
        nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
        tang = np.stack([-nrm[:, 1], nrm[:, 0]], axis=1)
        rad = np.asarray(setup.sim.discs.radius)
        half = 0.5 * (rad[bi] + rad[bj])[:, None] * 0.9
        segs = np.stack([xb - half * tang, xb + half * tang], axis=1)  # the crack's trace
        st = _break_stages(np.asarray(b.t_break)[broken], stages)
        present = [] if st is None else sorted(set(st.tolist()))
        for mode, (lab, cmap) in _MODES.items():
            sel = state[broken] == mode
            if not np.any(sel):
                continue
            if st is None:
                ax.add_collection(LineCollection(segs[sel], colors=plt.get_cmap(cmap)(0.8),
                                                 linewidths=1.6, zorder=4,
                                                 label=f"{lab}: {int(sel.sum())}"))
                continue
            for k in np.unique(st[sel]):
                sk = sel & (st == k)
                pos = present.index(k) / max(len(present) - 1, 1) if len(present) > 1 else 1
                shade = plt.get_cmap(cmap)(0.4 + 0.55 * pos)  # later stages darker
                sup = next((rec.get("support") for rec in stages if rec.get("stage") == k),
                           None)
                extra = f", support {sup:g}" if sup is not None else ""
                ax.add_collection(LineCollection(segs[sk], colors=shade, linewidths=1.6,
                                                 zorder=4,
                                                 label=f"{lab}, stage {k}{extra}: "
                                                       f"{int(sk.sum())}"))
        nt, ns = int(np.sum(state == 1)), int(np.sum(state == 2))
        head = f"{nt} in tension, {ns} in shear"
        if len(present) > 1:
            note += "; later stages darker"
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                  borderaxespad=0.0, title="broken bonds", title_fontsize=8)
    else:
        head = "no bond broken"
        note = ""
        ax.text(0.5, 0.5, "no bond broken", transform=ax.transAxes, ha="center",
                va="center", fontsize=14, color="0.2", zorder=6,
                bbox=dict(boxstyle="round", fc="white", ec="0.5", alpha=0.9))
    _frame(ax, np.vstack([x - r[:, None], x + r[:, None]]))
    ax.set_title(f"{title}: broken bonds ({head}){note}", fontsize=10)
    return _save(fig, path)


def _triangles(mesh) -> np.ndarray:
    """Element connectivity as triangles (quad4 cut along a diagonal)."""
    el = np.asarray(mesh.elements)
    if el.shape[1] == 3:
        return el
    return np.concatenate([el[:, [0, 1, 2]], el[:, [0, 2, 3]]])


def _displacement(path: Path, setup, summary: dict, title: str) -> Path:
    """|u| of the discs and of the FEM ring on one colour scale."""
    x, u, r = _discs(setup)
    um = 1e3 * np.linalg.norm(u, axis=1)
    mesh = setup.mesh
    nodes = np.asarray(mesh.nodes, float)
    uf = 1e3 * np.linalg.norm(np.asarray(setup.system.fem.u, float).reshape(len(nodes), 2),
                              axis=1)
    vmax = float(max(np.max(um, initial=0.0), np.max(uf, initial=0.0)))
    norm = plt.Normalize(0.0, vmax if vmax > 0 else 1.0)
    fig, ax = plt.subplots(figsize=(8, 7))
    tri = mtri.Triangulation(nodes[:, 0], nodes[:, 1], _triangles(mesh))
    tp = ax.tripcolor(tri, uf, shading="gouraud", cmap="viridis", norm=norm, zorder=1)
    el = np.asarray(mesh.elements)
    edges = np.concatenate([nodes[np.stack([el[:, k], el[:, (k + 1) % el.shape[1]]], 1)]
                            for k in range(el.shape[1])])
    ax.add_collection(LineCollection(edges, colors="w", linewidths=0.25, alpha=0.5, zorder=2))
    col = _disc_collection(ax, x, r, cmap="viridis", norm=norm, edgecolors="none", zorder=3)
    col.set_array(um)
    _draw_opening(ax, setup, edgecolor="r")
    fig.colorbar(tp, ax=ax, shrink=0.85, label="|u| (mm)")
    _frame(ax, np.vstack([x - r[:, None], x + r[:, None], nodes]))
    stage = (summary.get("excavation", {}).get("grc") or [{}])[-1]
    when = f", support {stage['support']:g}" if "support" in stage else ""
    ax.set_title(f"{title}: displacement magnitude{when}\ndiscs (circles) over the FEM "
                 f"ring ({len(el)} {mesh.kind}); max {vmax:.3g} mm", fontsize=10)
    return _save(fig, path)


def plot_tunnel(out_dir: Path, setup, summary: dict, title: str) -> list[Path]:
    """Figures of a staged tunnel excavation.

    Parameters
    ----------
    out_dir : Path
        Folder to write the PNGs into (created if missing).
    setup : DemFemSetup
        The excavated DEM/FEM subdomain (``sim``, ``n_real``, ``mesh``, ``system.fem``,
        ``excavation``; ``dem_region`` and ``fem_region`` optional).
    summary : dict
        The run's summary; uses ``summary["excavation"]`` (``grc``, ``stages``) and, when
        present, ``summary["validation"]`` (the elastic check against Kirsch).
    title : str
        Prefix of the figures' titles.

    Returns
    -------
    list of Path
        ``ground_reaction.png``, ``wall.png`` and ``radial.png`` (with validation only),
        ``damage.png`` and ``displacement.png``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [_ground_reaction(out / "ground_reaction.png", summary, title)]
    val = summary.get("validation")
    if isinstance(val, dict):
        if any(isinstance(val.get(k), dict) for k in ("near_wall", "r=1.5a")):
            paths.append(_wall(out / "wall.png", summary, title))
        if isinstance(val.get("radial"), dict) and val["radial"]:
            paths.append(_radial(out / "radial.png", setup, summary, title))
    paths.append(_damage(out / "damage.png", setup, summary, title))
    paths.append(_displacement(out / "displacement.png", setup, summary, title))
    return paths
