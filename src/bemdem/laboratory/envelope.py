"""The strength envelope of a bonded material: biaxial tests at several confinements, the
Mohr-Coulomb friction angle and cohesion, and the Hoek-Brown ``m_i``.

``strength_envelope(model, subdomain)`` runs a UCS test and biaxial tests at
confinements ``sigma_3`` (default 5%, 10% and 20% of the measured UCS) on each packing
seed, and fits the peaks ``sigma_1`` (compression positive):

- Mohr-Coulomb: ``sigma_1 = sigma_c + k sigma_3`` by least squares, so that
  ``phi = asin((k - 1) / (k + 1))`` and ``c = sigma_c (1 - sin phi) / (2 cos phi)``
  (Jaeger, Cook & Zimmerman 2007, section 4.6);
- Hoek-Brown for intact rock, ``sigma_1 = sigma_3 + sigma_ci sqrt(m_i sigma_3 / sigma_ci
  + 1)``: with ``y = (sigma_1 - sigma_3)^2`` linear in ``x = sigma_3``, the regression
  ``y = sigma_ci^2 + m_i sigma_ci x`` gives both ``sigma_ci`` and ``m_i`` (Hoek & Brown
  1980; Hoek 2007, "Practical rock engineering", the fit of triaxial data).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from bemdem.errors import ModelError
from bemdem.laboratory.procedure import run_lab
from bemdem.model.load import load_model

__all__ = ["Envelope", "fit_hoek_brown", "fit_mohr_coulomb", "strength_envelope"]

#: default confinements, as fractions of the measured UCS
CONFINEMENT_FRACTIONS = (0.05, 0.1, 0.2)


@dataclass
class Envelope:
    """The outcome of :func:`strength_envelope` (Pa, degrees).

    Attributes
    ----------
    sigma_3, sigma_1 : [p] confinement and peak axial stress of every test (UCS included,
        at ``sigma_3 = 0``), compression positive
    seeds : [p] the packing seed of each test; statuses : [p] the lab statuses
    friction_angle, cohesion, sigma_c, k : the Mohr-Coulomb fit
    m_i, sigma_ci : the Hoek-Brown fit
    """

    subdomain: str
    sigma_3: list[float]
    sigma_1: list[float]
    seeds: list[int]
    statuses: list[str]
    friction_angle: float
    cohesion: float
    sigma_c: float
    k: float
    m_i: float
    sigma_ci: float
    width: float
    notes: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["files"] = [str(p) for p in self.files]
        return d


def fit_mohr_coulomb(s3, s1) -> dict:
    """``sigma_1 = sigma_c + k sigma_3``: ``phi`` (degrees), ``c``, ``sigma_c``, ``k``."""
    k, sc = np.polyfit(np.asarray(s3, float), np.asarray(s1, float), 1)
    if not k > 1:
        raise ModelError(f"the peaks do not grow with the confinement (slope {k:.3g}): no "
                         "Mohr-Coulomb friction angle")
    sin_phi = (k - 1) / (k + 1)
    phi = math.asin(sin_phi)
    return {"friction_angle": math.degrees(phi), "sigma_c": float(sc), "k": float(k),
            "cohesion": float(sc * (1 - sin_phi) / (2 * math.cos(phi)))}


def fit_hoek_brown(s3, s1) -> dict:
    """``(sigma_1 - sigma_3)^2 = sigma_ci^2 + m_i sigma_ci sigma_3``: ``m_i``,
    ``sigma_ci``."""
    s3 = np.asarray(s3, float)
    y = (np.asarray(s1, float) - s3) ** 2
    slope, intercept = np.polyfit(s3, y, 1)
    if not intercept > 0:
        raise ModelError("the Hoek-Brown fit gives no unconfined strength (sigma_ci^2 = "
                         f"{intercept:.3g} Pa^2)")
    sci = math.sqrt(intercept)
    return {"m_i": float(slope / sci), "sigma_ci": sci}


def strength_envelope(model, subdomain: str, *, confinements=None, seeds=(1,),
                      width: float = 20.0, threads: int | None = None,
                      out: str | Path | None = None, progress=None) -> Envelope:
    """Biaxial tests at several confinements and the envelope's parameters.

    Parameters
    ----------
    model : path, example name, mapping or Model
        As :func:`bemdem.load_model` takes it (``auto`` bonds are calibrated first, see
        :func:`~bemdem.laboratory.procedure.run_lab`).
    subdomain : str
        A ``dem`` or ``dem_fem`` subdomain.
    confinements : sequence of float, optional
        ``sigma_3``, Pa (> 0); default :data:`CONFINEMENT_FRACTIONS` of the measured UCS.
    seeds : sequence of int
        Packing seeds; every confinement is tested on each.
    width : float
        Specimen width in mean particle diameters.
    out : path, optional
        Folder for ``envelope.json`` and ``envelope.png``.
    progress : callable, optional
        Called with ``(sigma_3, seed, sigma_1)`` after each test.

    Returns
    -------
    Envelope

    Raises
    ------
    ModelError
        Bad confinements, fewer than two distinct confinement levels, or peaks that do
        not grow with the confinement.
    """
    m = load_model(model)
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ModelError("seeds: at least one packing seed")
    rows: list[tuple[float, int, float, str]] = []

    def test(name, seed, p):
        res = run_lab(name, m, subdomain, width=width, seed=seed, threads=threads,
                      confinement=p if name == "biaxial" else None)
        rows.append((p, seed, res.peak_stress, res.status))
        if progress is not None:
            progress((p, seed, res.peak_stress))

    for seed in seeds:
        test("ucs", seed, 0.0)
    ucs = float(np.mean([r[2] for r in rows]))
    levels = (tuple(f * ucs for f in CONFINEMENT_FRACTIONS) if confinements is None
              else tuple(float(c) for c in confinements))
    if not levels or any(not (math.isfinite(c) and c > 0) for c in levels):
        raise ModelError(f"confinements: pressures > 0 Pa (got {list(levels)})")
    for p in levels:
        for seed in seeds:
            test("biaxial", seed, p)
    s3 = [r[0] for r in rows]
    s1 = [r[2] for r in rows]
    mc, hb = fit_mohr_coulomb(s3, s1), fit_hoek_brown(s3, s1)
    bad = sorted({r[3] for r in rows if r[3] != "ok"})
    env = Envelope(subdomain=subdomain, sigma_3=s3, sigma_1=s1, seeds=[r[1] for r in rows],
                   statuses=[r[3] for r in rows], width=float(width),
                   notes=[f"lab status {', '.join(bad)} in some tests"] if bad else [],
                   **mc, **hb)
    if out is not None:
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        env.files = [folder / "envelope.json", _plot(folder / "envelope.png", env)]
        env.files[0].write_text(json.dumps(env.to_dict(), indent=2) + "\n")
    return env


def _plot(path: Path, env: Envelope) -> Path:
    """sigma_1 against sigma_3 (MPa): the tests and both fits."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s3 = np.asarray(env.sigma_3) / 1e6
    s1 = np.asarray(env.sigma_1) / 1e6
    x = np.linspace(0, 1.1 * s3.max(), 100)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(s3, s1, "o", color="k", label="virtual tests")
    ax.plot(x, env.sigma_c / 1e6 + env.k * x, "-",
            label=f"Mohr-Coulomb: phi {env.friction_angle:.1f} deg, "
                  f"c {env.cohesion / 1e6:.3g} MPa")
    sci = env.sigma_ci / 1e6
    ax.plot(x, x + sci * np.sqrt(np.maximum(env.m_i * x / sci + 1, 0)), "--",
            label=f"Hoek-Brown: m_i {env.m_i:.3g}, sigma_ci {sci:.4g} MPa")
    ax.set_xlabel("confinement sigma_3 (MPa, compression)")
    ax.set_ylabel("peak sigma_1 (MPa, compression)")
    ax.set_title(f"strength envelope of '{env.subdomain}'")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
