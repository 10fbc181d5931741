"""Figures of a staged tunnel excavation, from a small synthetic setup and summary."""

from __future__ import annotations

from types import SimpleNamespace as NS

import matplotlib.image as mpimg
import numpy as np
import pytest

from bemdem.output.tunnel_figures import plot_tunnel

A = 1.0
POINTS = {"springline_right": 0.0, "crown": 90.0, "springline_left": 180.0, "invert": 270.0}


def _setup(polygon: bool = False, broken: bool = True, center=(0.3, -0.2)):
    """A ring of discs about an opening, an annulus of quad4 (or tri3) around them."""
    c = np.asarray(center, float)
    rr, tt = np.meshgrid(np.linspace(1.1, 1.9, 5), np.linspace(0, 2 * np.pi, 40,
                                                                endpoint=False))
    x0 = c + np.stack([rr.ravel() * np.cos(tt.ravel()), rr.ravel() * np.sin(tt.ravel())], 1)
    n = len(x0)
    u = -1e-3 * (x0 - c) / np.linalg.norm(x0 - c, axis=1, keepdims=True)
    # one anchor after the real discs
    x0 = np.vstack([x0, c + [2.5, 0.0]])
    u = np.vstack([u, [0.0, 0.0]])
    radius = np.full(n + 1, 0.08)
    i = np.arange(n - 1)
    j = i + 1
    state = np.zeros(len(i), np.int8)
    t_break = np.full(len(i), np.nan)
    if broken:
        state[[0, 5, 9, 30]] = [1, 2, 1, 2]
        t_break[[0, 5, 9, 30]] = [0.1, 0.25, 0.5, 0.45]
    x_break = 0.5 * (x0[i] + x0[j])
    # FEM annulus 1.7 .. 3.0
    rn, tn = np.meshgrid(np.linspace(1.7, 3.0, 3), np.linspace(0, 2 * np.pi, 24,
                                                               endpoint=False))
    nodes = c + np.stack([rn.ravel() * np.cos(tn.ravel()), rn.ravel() * np.sin(tn.ravel())], 1)
    ids = np.arange(24 * 3).reshape(24, 3)
    quads = np.array([[ids[k, m], ids[k, m + 1], ids[(k + 1) % 24, m + 1], ids[(k + 1) % 24, m]]
                      for k in range(24) for m in range(2)])
    if polygon:
        elements, kind = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]), "tri3"
        outer = c + np.array([[-1, -0.8], [1, -0.8], [1, 0.6], [0, 1.1], [-1, 0.6]])
        opening = NS(outer=outer, circle=None)
    else:
        elements, kind = quads, "quad4"
        t = np.linspace(0, 2 * np.pi, 32, endpoint=False)
        opening = NS(outer=c + A * np.stack([np.cos(t), np.sin(t)], 1),
                     circle=(c[0], c[1], 0.0, A))
    fem_u = -5e-4 * (nodes - c) / np.linalg.norm(nodes - c, axis=1, keepdims=True)
    return NS(n_real=n,
              sim=NS(discs=NS(x0=x0, u=u, radius=radius),
                     bonds=NS(i=i, j=j, state=state, t_break=t_break, x_break=x_break)),
              mesh=NS(nodes=nodes, elements=elements, kind=kind),
              system=NS(fem=NS(u=fem_u)),
              excavation=NS(region=opening, wall=np.arange(40), stages=[1.0, 0.5, 0.0]),
              dem_region=NS(circle=(c[0], c[1], 0.0, 2.0)),
              fem_region=NS(circle=(c[0], c[1], 1.7, 3.0)))


def _summary(validation: bool = True, broken: bool = True) -> dict:
    sup = [1.0, 0.5, 0.0]
    grc = [{"stage": k, "support": s, **{p: -1e-3 * (1 - s) * (2 if p in ("crown", "invert")
                                                               else 1) for p in POINTS}}
           for k, s in enumerate(sup)]
    nb = [(0, 0), (1, 1), (1, 1)] if broken else [(0, 0)] * 3
    stages = [{"stage": k, "support": s, "converged": True, "iterations": 3, "steps": 100,
               "new_broken": {"tension": t, "shear": sh},
               "wall": {**{p: grc[k][p] for p in POINTS},
                        **{f"{p}_angle": a for p, a in POINTS.items()}}}
              for k, (s, (t, sh)) in enumerate(zip(sup, nb, strict=True))]
    out = {"excavation": {"grc": grc, "stages": stages}}
    if validation:
        ang = list(np.arange(0.0, 360.0, 15.0))
        th = np.radians(ang)

        def ring(r):
            return {"radius": r, "angles": ang,
                    "u_r": list(-1e-3 * (1.5 - np.cos(2 * th)) / r),
                    "u_r_kirsch": list(-1e-3 * (1.5 - np.cos(2 * th)) / r * 1.01),
                    "sigma_tt": list(-1e7 * (1 + np.cos(2 * th) / r**2)),
                    "sigma_tt_kirsch": list(-1e7 * (1 + np.cos(2 * th) / r**2) * 0.99)}
        r = [1.2, 1.5, 2.0, 3.0, 5.0]
        ray = {"r": r, "u_r": [-2e-3, -1.5e-3, None, -0.8e-3, -0.5e-3],
               "u_r_kirsch": [-2e-3, -1.5e-3, -1.2e-3, -0.8e-3, -0.5e-3],
               "sigma_tt": [-2e7, None, -1.5e7, -1.2e7, -1.1e7],
               "sigma_tt_kirsch": [-2e7, -1.7e7, -1.5e7, -1.2e7, -1.1e7]}
        out["validation"] = {
            "kind": "kirsch", "radius": A,
            "wall": {p: {"u_r": grc[-1][p], "kirsch": 0.98 * grc[-1][p], "rel_error": 0.02}
                     for p in POINTS},
            "r=1.5a": ring(1.5), "near_wall": ring(1.2),
            "radial": {"crown": ray, "springline_right": ray},
        }
    return out


def _check_pngs(paths):
    for p in paths:
        assert p.is_file()
        img = mpimg.imread(p)
        assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100


@pytest.mark.parametrize("broken", [True, False])
def test_with_validation(tmp_path, broken):
    paths = plot_tunnel(tmp_path / "figs", _setup(broken=broken), _summary(True, broken),
                        "tunnel")
    assert [p.name for p in paths] == ["ground_reaction.png", "wall.png", "radial.png",
                                       "damage.png", "displacement.png"]
    _check_pngs(paths)


def test_polygon_without_validation_skips_wall_and_radial(tmp_path):
    paths = plot_tunnel(tmp_path, _setup(polygon=True), _summary(False), "horseshoe")
    assert [p.name for p in paths] == ["ground_reaction.png", "damage.png",
                                       "displacement.png"]
    assert not (tmp_path / "wall.png").exists() and not (tmp_path / "radial.png").exists()
    _check_pngs(paths)


def test_validation_without_radial(tmp_path):
    s = _summary(True)
    del s["validation"]["radial"]
    names = [p.name for p in plot_tunnel(tmp_path, _setup(), s, "t")]
    assert "wall.png" in names and "radial.png" not in names


def test_break_counts_not_matching_stages(tmp_path):
    """New-break counts that do not add up: colour by mode only, still a figure."""
    s = _summary(True)
    s["excavation"]["stages"][1]["new_broken"] = {"tension": 7, "shear": 0}
    _check_pngs(plot_tunnel(tmp_path, _setup(), s, "t"))
