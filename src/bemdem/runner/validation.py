"""Comparison of a solved model with its analytic reference (the model's ``reference``).

Kirsch: a circular hole in an infinite region under the in-situ stress (Jaeger, Cook &
Zimmerman 2007, section 8.4).  Lame: a thick cylinder under inner and outer pressure
(Timoshenko & Goodier 1970, section 28).  Errors are maxima over the sample, relative to
the largest analytic displacement (for u_r, u_t) or stress component (for the stresses)
of the sample, so that a component that vanishes analytically is not divided by zero.
"""

from __future__ import annotations

import numpy as np

from bemdem.analytic import (
    cartesian_to_polar_stress,
    cartesian_to_polar_vector,
    kirsch_polar_displacement,
    kirsch_polar_stress,
    lame_polar_stress,
    lame_radial_displacement,
    polar,
)
from bemdem.bem.interior import OUTSIDE, classify_points, evaluate

__all__ = ["reference_samples", "compare"]


def _polar(points, center, u, stress):
    r, c, s = polar(np.asarray(points, float), np.asarray(center, float))
    ur, ut = cartesian_to_polar_vector(u, c, s)
    return (r, np.arctan2(s, c), ur, ut, *cartesian_to_polar_stress(stress, c, s))


def reference_samples(ref) -> dict[str, np.ndarray]:
    """Sample points: the wall (72 angles), a ring at 1.5 a, radial lines at 0 and 90 deg."""
    c = np.asarray(ref.center, float)
    a = float(ref.radius if ref.kind == "kirsch" else ref.inner)
    b = 5.0 * a if ref.kind == "kirsch" else float(ref.outer)
    th = np.linspace(0.0, 2 * np.pi, 73)[:-1]
    ring = 1.5 * a if ref.kind == "kirsch" else 0.5 * (a + b)
    r = np.linspace(a, b, 41)
    e = np.column_stack([np.cos(th), np.sin(th)])
    return {
        "wall": c + a * e,
        f"ring_{ring / a:g}a": c + ring * e,
        "radial_0deg": c + np.column_stack([r, np.zeros_like(r)]),
        "radial_90deg": c + np.column_stack([np.zeros_like(r), r]),
    }


def _analytic(ref, model, mat, pts):
    """The closed form at ``pts`` for the material ``mat`` (Elastic) of the owning region."""
    c = np.asarray(ref.center, float)
    s = model.insitu_stress
    if ref.kind == "kirsch":
        ur, ut = kirsch_polar_displacement(pts, c, ref.radius, s.sxx, s.syy, s.sxy, mat.E,
                                           mat.nu, model.plane)
        srr, stt, srt = kirsch_polar_stress(pts, c, ref.radius, s.sxx, s.syy, s.sxy)
    else:
        r = np.linalg.norm(pts - c, axis=1)
        ur = lame_radial_displacement(r, ref.inner, ref.outer, ref.p_inner, ref.p_outer,
                                      mat.E, mat.nu, model.plane)
        ut = np.zeros_like(ur)
        srr, stt, srt = lame_polar_stress(r, ref.inner, ref.outer, ref.p_inner, ref.p_outer)
    return ur, ut, srr, stt, srt


def compare(model, regions, solutions) -> tuple[dict, dict]:
    """Errors against the reference, and the curves for the figures.

    Returns
    -------
    validation : dict for ``summary.json`` (per sample: max relative errors of u_r, u_t,
        sigma_rr, sigma_tt, sigma_rt)
    curves : per sample, the numerical and analytic polar components
    """
    ref = model.reference
    samples = reference_samples(ref)
    out: dict = {"kind": ref.kind}
    curves: dict = {}
    for key, pts in samples.items():
        owner = None
        for name, reg in regions.items():
            if np.all(classify_points(reg, pts) != OUTSIDE):
                owner = name
                break
        if owner is None:
            out[key] = "not inside a single region"
            continue
        u, s, _ = evaluate(regions[owner], solutions[owner], pts)
        r, th, *num = _polar(pts, ref.center, u, s)
        ana = _analytic(ref, model, regions[owner].material, pts)
        names = ("u_r", "u_t", "sigma_rr", "sigma_tt", "sigma_rt")
        errs = {}
        u_scale = max(np.abs(ana[0]).max(), np.abs(ana[1]).max())
        s_scale = max(np.abs(ana[k]).max() for k in (2, 3, 4))
        for k, (nm, x, y) in enumerate(zip(names, num, ana, strict=True)):
            scale = u_scale if k < 2 else s_scale
            if scale > 0:
                errs[f"{nm}_max_rel_error"] = float(np.abs(x - y).max() / scale)
        out[key] = errs
        curves[key] = {"r": r, "theta": th, "numerical": dict(zip(names, num, strict=True)),
                       "analytic": dict(zip(names, ana, strict=True))}
    return out, curves


def _uniaxial_modulus(model) -> float:
    mat = model.materials[model.reference.material]
    return float(mat.E) / (1 - float(mat.nu) ** 2) if model.plane == "strain" else float(mat.E)


def uniaxial_profile(model, points: np.ndarray, u: np.ndarray):
    """Probe heights and u_y, and the analytic line over their range: (y, uy, y_ref, u_ref)."""
    ref = model.reference
    y = points[:, 1]
    yr = np.linspace(min(float(ref.base), y.min()), y.max(), 200)
    return y, u[:, 1], yr, -float(ref.pressure) * (yr - float(ref.base)) / _uniaxial_modulus(model)


def compare_uniaxial(model, points: np.ndarray, u: np.ndarray) -> dict:
    """Probe displacements against the column solution ``u_y = -p (y - base) / E'``:
    mean and max of ``|u_y - u_ref| / |u_ref|`` over the probes above the base."""
    ref = model.reference
    E = _uniaxial_modulus(model)
    y = points[:, 1] - float(ref.base)
    keep = (y > 1e-12 * max(np.ptp(points[:, 1]), 1.0)) & np.isfinite(u[:, 1])
    u_ref = -float(ref.pressure) * y[keep] / E
    err = np.abs(u[keep, 1] - u_ref) / np.abs(u_ref)
    return {"kind": "uniaxial", "points": int(keep.sum()),
            "mean_relative_error": float(err.mean()) if err.size else None,
            "max_relative_error": float(err.max()) if err.size else None,
            "E_effective": E}
