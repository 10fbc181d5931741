"""Homogeneity and isotropy of a packing: packing fraction, coordination and fabric over
windows.

A packing stands for a rock only if it is the same everywhere and in every direction.
:func:`window_fabric` cuts the packing's interior (its bounding box less a margin, which
leaves out the wall layers) into ``k x k`` square windows and measures in each

- the packing fraction ``phi_w = sum_{x_i in w} pi r_i^2 / A_w`` (discs counted by their
  centres);
- the mean coordination ``z_w``, the mean number of contacts of the discs whose centres lie
  in the window;
- the fabric tensor of the contact normals ``F_w = (1 / N_w) sum_c n_c (x) n_c`` over the
  ``N_w`` contacts whose midpoints lie in the window (Satake 1982; Oda 1982), and its
  anisotropy ``a_w = 2 (lambda_1 - lambda_2) = 2 sqrt((F_xx - F_yy)^2 + (2 F_xy)^2)``: the
  normals' density is ``(1 / 2 pi) (1 + a cos 2 (theta - theta_a))`` (Rothenburg &
  Bathurst 1989, Geotechnique 39:601-614), isotropic for ``a = 0``.

:func:`homogeneity` condenses them: the trends of ``phi`` and ``z`` across the sample, by
a least-squares fit ``q_w = q_0 + g_x xi_w + g_y eta_w + g_r rho_w`` over the windows
(``xi, eta`` in ``[-1, 1]`` across the box, ``rho = sqrt(xi^2 + eta^2)`` for a radial
trend such as a front grown from a point), each given as its change across the sample with
its standard error; the anisotropy of all the interior's contacts together (``a`` global,
and net of the sampling noise, ``sqrt(a^2 - 4 / N)``) and the local one, ``a_local =
sqrt(mean_w (a_w^2 - 4 / N_w))``, which counts a fabric that turns from window to window
(a spiral) and removes the sampling noise of ``N_w`` isotropic normals (``E[a_w^2] = 4 /
N_w``).  Figures of the random packings are in
``docs/packings.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bemdem.errors import ModelError

__all__ = ["Windows", "window_fabric", "homogeneity", "LIMITS"]

#: what :func:`homogeneity` calls homogeneous and isotropic: the change of the packing
#: fraction and of the coordination across the sample, the global and local anisotropy
LIMITS = {"phi_change": 0.01, "z_change": 0.1, "anisotropy": 0.05, "local_anisotropy": 0.05}


@dataclass(frozen=True)
class Windows:
    """Measures of a packing over ``k x k`` windows (row by row, increasing y then x).

    Attributes
    ----------
    centers : ndarray, shape (m, 2)
        Window centres, m.
    size : (float, float)
        Window width and height, m.
    bounds : (x0, y0, x1, y1)
        The box cut into windows (the packing's interior).
    discs : ndarray of int, shape (m,)
        Discs whose centres lie in each window.
    contacts : ndarray of int, shape (m,)
        Contacts whose midpoints lie in each window.
    packing_fraction, coordination : ndarray, shape (m,)
        ``phi_w`` and ``z_w`` (NaN for a window without discs).
    fabric : ndarray, shape (m, 3)
        ``(F_xx, F_yy, F_xy)`` of each window (NaN without contacts).
    anisotropy : ndarray, shape (m,)
        ``a_w``.
    total_fabric : ndarray, shape (3,)
        ``F`` of all the interior's contacts.
    """

    centers: np.ndarray
    size: tuple[float, float]
    bounds: tuple[float, float, float, float]
    discs: np.ndarray
    contacts: np.ndarray
    packing_fraction: np.ndarray
    coordination: np.ndarray
    fabric: np.ndarray
    anisotropy: np.ndarray
    total_fabric: np.ndarray


def _anisotropy(F: np.ndarray) -> np.ndarray:
    """``2 sqrt((F_xx - F_yy)^2 + (2 F_xy)^2)`` of ``F [..., 3]``."""
    return 2.0 * np.hypot(F[..., 0] - F[..., 1], 2.0 * F[..., 2])


def window_fabric(positions, radii, pairs, k: int = 4, margin: float | None = None,
                  bounds=None) -> Windows:
    """Packing fraction, coordination and fabric of ``k x k`` windows of a packing.

    Parameters
    ----------
    positions : ndarray, shape (n, 2)
        Disc centres, m.
    radii : ndarray, shape (n,)
        Radii, m.
    pairs : ndarray of int, shape (b, 2)
        Contacts (or bonds) ``(i, j)``.
    k : int
        Windows per side.
    margin : float, optional
        Left out of the packing's bounding box on every side, m; default two largest
        diameters (the wall layers, looser than the bulk).
    bounds : (x0, y0, x1, y1), optional
        The box to cut instead (then ``margin`` is not applied).

    Returns
    -------
    Windows

    Raises
    ------
    ModelError
        Fewer than two discs, ``k < 1``, or an empty box.
    """
    x = np.asarray(positions, float).reshape(-1, 2)
    r = np.asarray(radii, float).reshape(-1)
    p = np.asarray(pairs, np.int64).reshape(-1, 2)
    if len(x) < 2 or len(r) != len(x):
        raise ModelError("window_fabric: needs at least two discs with one radius each")
    if int(k) != k or k < 1:
        raise ModelError(f"window_fabric: k = {k!r} must be a positive integer")
    k = int(k)
    if bounds is None:
        m = 4.0 * float(r.max()) if margin is None else float(margin)
        lo, hi = x.min(axis=0) + m, x.max(axis=0) - m
    else:
        x0, y0, x1, y1 = (float(v) for v in bounds)
        lo, hi = np.array([x0, y0]), np.array([x1, y1])
    if np.any(hi <= lo):
        raise ModelError("window_fabric: the packing is too small for its margin")
    size = (hi - lo) / k

    def cell(pts):
        c = np.floor((pts - lo) / size).astype(np.int64)
        ok = np.all((c >= 0) & (c < k), axis=1)
        return np.where(ok, c[:, 1] * k + c[:, 0], -1)

    nw = k * k
    wd = cell(x)
    deg = np.bincount(p[:, 0], minlength=len(x)) + np.bincount(p[:, 1], minlength=len(x))
    ind = wd >= 0
    discs = np.bincount(wd[ind], minlength=nw)
    area = np.bincount(wd[ind], np.pi * r[ind] ** 2, minlength=nw)
    zsum = np.bincount(wd[ind], deg[ind].astype(float), minlength=nw)
    d = x[p[:, 1]] - x[p[:, 0]]
    nrm = d / np.linalg.norm(d, axis=1)[:, None]
    nn = np.column_stack([nrm[:, 0] ** 2, nrm[:, 1] ** 2, nrm[:, 0] * nrm[:, 1]])
    wc = cell(0.5 * (x[p[:, 0]] + x[p[:, 1]]))
    inc = wc >= 0
    contacts = np.bincount(wc[inc], minlength=nw)
    F = np.column_stack([np.bincount(wc[inc], nn[inc, q], minlength=nw) for q in range(3)])
    with np.errstate(invalid="ignore", divide="ignore"):
        phi = area / float(np.prod(size))
        z = np.where(discs > 0, zsum / np.maximum(discs, 1), np.nan)
        F = F / contacts[:, None]
    total = nn[inc].mean(axis=0) if np.any(inc) else np.full(3, np.nan)
    j, i = np.divmod(np.arange(nw), k)
    centers = lo + (np.column_stack([i, j]) + 0.5) * size
    return Windows(centers, (float(size[0]), float(size[1])),
                   (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])), discs, contacts,
                   phi, z, F, _anisotropy(F), total)


def _trend(w: Windows, q: np.ndarray) -> dict:
    """Least-squares ``q = q_0 + g_x xi + g_y eta + g_r rho`` over the windows: each term's
    change across the sample (``2 g_x``, ``2 g_y``, ``g_r`` from the centre to a side's
    middle) with its standard error."""
    x0, y0, x1, y1 = w.bounds
    xi = (w.centers[:, 0] - 0.5 * (x0 + x1)) / (0.5 * (x1 - x0))
    eta = (w.centers[:, 1] - 0.5 * (y0 + y1)) / (0.5 * (y1 - y0))
    ok = np.isfinite(q)
    A = np.column_stack([np.ones(len(q)), xi, eta, np.hypot(xi, eta)])[ok]
    b = q[ok]
    out = {"mean": float(b.mean()) if len(b) else float("nan"),
           "std": float(b.std(ddof=1)) if len(b) > 1 else float("nan")}
    if len(b) <= A.shape[1] or np.linalg.matrix_rank(A) < A.shape[1]:
        out.update(x=float("nan"), y=float("nan"), radial=float("nan"),
                   x_se=float("nan"), y_se=float("nan"), radial_se=float("nan"))
        return out
    coef, *_ = np.linalg.lstsq(A, b, rcond=None)
    res = b - A @ coef
    s2 = float(res @ res) / (len(b) - A.shape[1])
    se = np.sqrt(np.diag(np.linalg.inv(A.T @ A)) * s2)
    scale = np.array([0.0, 2.0, 2.0, 1.0])
    out.update(x=float(scale[1] * coef[1]), y=float(scale[2] * coef[2]),
               radial=float(coef[3]), x_se=float(scale[1] * se[1]),
               y_se=float(scale[2] * se[2]), radial_se=float(se[3]))
    return out


def homogeneity(positions, radii, pairs, k: int = 6, margin: float | None = None,
                bounds=None) -> dict:
    """Homogeneity and isotropy of a packing, from :func:`window_fabric`.

    Parameters
    ----------
    positions, radii, pairs, k, margin, bounds
        As :func:`window_fabric`.

    Returns
    -------
    dict
        ``windows`` (k), ``packing_fraction`` and ``coordination``: each ``mean``, ``std``
        over the windows and the trends ``x``, ``y``, ``radial`` (change across the
        sample, see :func:`_trend`) with their standard errors ``*_se``;
        ``fabric``: ``F`` (xx, yy, xy) of all the interior's contacts, its ``anisotropy``
        ``a`` and direction ``angle`` (degrees from x of the major principal direction),
        the mean ``a_noise = sqrt(pi / N)`` of ``a`` for ``N`` isotropic normals, the
        anisotropy net of that noise ``anisotropy_net = sqrt(max(a^2 - 4 / N, 0))`` and the
        ``local_anisotropy`` (module docstring); ``homogeneous`` and ``isotropic``: the
        trends of ``phi`` within ``LIMITS["phi_change"]`` and of ``z`` within
        ``LIMITS["z_change"]`` (or within three standard errors of zero), the net ``a``
        and ``a_local`` below ``LIMITS["anisotropy"]``, ``LIMITS["local_anisotropy"]``.
    """
    w = window_fabric(positions, radii, pairs, k, margin, bounds)
    phi = _trend(w, w.packing_fraction)
    z = _trend(w, w.coordination)
    F = w.total_fabric
    n = int(w.contacts.sum())
    ok = w.contacts > 0
    local2 = float(np.mean(w.anisotropy[ok] ** 2 - 4.0 / w.contacts[ok])) if ok.any() else 0.0

    def flat(t, limit):
        return all(abs(t[key]) <= max(limit, 3.0 * t[key + "_se"])
                   for key in ("x", "y", "radial") if np.isfinite(t[key]))

    a = float(_anisotropy(F))
    a_true = float(np.sqrt(max(a * a - 4.0 / max(n, 1), 0.0)))
    out = {
        "windows": w.centers.shape[0], "packing_fraction": phi, "coordination": z,
        "fabric": {"F": [float(v) for v in F], "anisotropy": a, "anisotropy_net": a_true,
                   "angle": float(np.degrees(0.5 * np.arctan2(2.0 * F[2], F[0] - F[1]))),
                   "a_noise": float(np.sqrt(np.pi / max(n, 1))),
                   "local_anisotropy": float(np.sqrt(max(local2, 0.0))), "contacts": n},
    }
    out["homogeneous"] = bool(flat(phi, LIMITS["phi_change"]) and flat(z, LIMITS["z_change"]))
    out["isotropic"] = bool(a_true <= LIMITS["anisotropy"]
                            and out["fabric"]["local_anisotropy"] <= LIMITS["local_anisotropy"])
    return out
