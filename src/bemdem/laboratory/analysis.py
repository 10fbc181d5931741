"""What a lab curve gives: peak, elastic constants, crack initiation, platen agreement.

Conventions: the curve's stresses and strains are tension-positive; the quantities
derived here (``peak_stress``, ``crack_initiation``) are positive magnitudes, in the
direction the test loads (compression for ``ucs``, ``biaxial``, ``brazilian``; tension
for ``tension``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ElasticFit", "brazilian_strength", "crack_initiation", "elastic_fit", "elastic_window",
           "in_plane_to_material", "peak_index", "relative_difference"]

#: elastic window: the pre-peak part of the curve between these fractions of the peak
ELASTIC_WINDOW = (0.1, 0.5)

#: the elastic window's top is never put below this fraction of the peak load
SHORTEST_WINDOW = 0.2

#: crack initiation: broken bonds first reach this fraction of those broken at the peak
CRACK_FRACTION = 0.01


def brazilian_strength(force: np.ndarray | float, diameter: float, thickness: float):
    """Indirect tensile strength of a disc squeezed across a diameter, ``2 P / (pi D t)``.

    The tensile stress at the centre of an elastic disc loaded by two opposite line loads
    ``P`` (Hertz 1883; Hondros 1959; ISRM suggested method, Bieniawski & Hawkes 1978).

    Parameters
    ----------
    force : float or ndarray
        The platen force ``P``, N (a positive magnitude).
    diameter, thickness : float
        ``D`` and ``t``, m.

    Returns
    -------
    float or ndarray
        Pa.
    """
    return 2.0 * np.asarray(force, float) / (np.pi * diameter * thickness)


def relative_difference(a: np.ndarray | float, b: np.ndarray | float):
    """``|a - b| / (|a + b| / 2)``: how far two platen forces (or stresses) disagree
    (0 where both are zero)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    mean = 0.5 * np.abs(a + b)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(mean > 0, np.abs(a - b) / np.where(mean > 0, mean, 1.0), 0.0)


def peak_index(load: np.ndarray) -> int:
    """Index of the largest ``load`` (a positive magnitude), the first if it repeats."""
    return int(np.argmax(load))


def in_plane_to_material(E2: float, nu2: float, plane: str) -> tuple[float, float]:
    """Material constants ``(E, nu)`` from the in-plane (2D) moduli a test measures.

    A 2D assembly loaded in its plane has the in-plane Young's modulus ``E'`` and Poisson
    ratio ``nu'`` (``sigma_xx = 0``: ``E' = sigma_yy / eps_yy``, ``nu' = -eps_xx / eps_yy``).
    In plane stress they are the material's.  In plane strain (``eps_zz = 0``)
    ``E' = E / (1 - nu^2)`` and ``nu' = nu / (1 - nu)``, so

    ``nu = nu' / (1 + nu')``,  ``E = E' (1 - nu^2)``

    (e.g. Timoshenko & Goodier, *Theory of Elasticity*, 1970, section 16).
    """
    if plane == "stress":
        return float(E2), float(nu2)
    nu = nu2 / (1.0 + nu2)
    return float(E2 * (1.0 - nu * nu)), float(nu)


class ElasticFit(dict):
    """The elastic constants of a curve (a dict for ``lab.json``): ``E``, ``nu`` (the
    material's), ``E_plane``, ``nu_plane`` (in plane), ``window`` (stress fractions),
    ``points`` (records used), ``stress_range`` (Pa, the fitted load range)."""


def elastic_window(load: np.ndarray, ci_index: int | None, peak: int,
                   window: tuple[float, float] = ELASTIC_WINDOW,
                   shortest: float = SHORTEST_WINDOW) -> tuple[float, float]:
    """The part of a curve that is linear elastic, as fractions of the peak load: from
    ``window[0]`` to ``window[1]``, or to the crack initiation (the record
    ``ci_index``, see :func:`crack_initiation`) when it comes earlier, but not below
    ``shortest``.  Above the crack initiation the bonds breaking soften the curve, the
    lateral strain above all (Martin & Chandler 1994 mark the crack initiation as the
    end of its linear part), so that a fit through it reads a lower E and a higher nu
    than the rock's; ISRM's "average modulus of the linear portion" (Bieniawski &
    Bernede 1979) takes the linear part only."""
    load = np.asarray(load, float)
    top = window[1]
    if ci_index is not None and load[peak] > 0:
        top = min(top, max(float(load[ci_index] / load[peak]), shortest))
    return (window[0], top)


def elastic_fit(load: np.ndarray, axial: np.ndarray, lateral: np.ndarray | None,
                peak: int, plane: str, window: tuple[float, float] = ELASTIC_WINDOW,
                stress: np.ndarray | None = None) -> ElasticFit:
    """Young's modulus and Poisson ratio from the elastic part of a curve.

    The records before the peak whose load lies between ``window[0]`` and ``window[1]``
    times the peak load are fitted by least squares: ``E' = d load / d eps_a`` and
    ``nu' = -d eps_l / d eps_a`` (tangent moduli over the window, Bieniawski & Bernede
    1979, ISRM "average modulus of the linear portion"), then converted to the
    material's by :func:`in_plane_to_material`.

    Parameters
    ----------
    load : ndarray [m]
        Axial stress increment as a positive magnitude (the deviator in a biaxial test),
        Pa.
    axial, lateral : ndarray [m]
        Axial and lateral strain in the same sign as the load (axial shortening positive
        in compression); ``lateral`` None: no Poisson ratio.
    peak : int
        Index of the peak record.
    plane : "strain" or "stress"
    window : (low, high)
        Fractions of the peak load.
    stress : ndarray [m], optional
        The stress fitted against ``axial`` (default ``load``): an interior gauge's own
        stress, the records still chosen by ``load``.

    Returns
    -------
    ElasticFit
        With ``E`` and ``nu`` None when fewer than three records fall in the window.
    """
    load = np.asarray(load, float)
    top = load[peak]
    pre = np.arange(peak + 1)
    sel = pre[(load[pre] >= window[0] * top) & (load[pre] <= window[1] * top)]
    out = ElasticFit(E=None, nu=None, E_plane=None, nu_plane=None, window=list(window),
                     points=int(sel.size), stress_range=None)
    if sel.size < 3 or not top > 0:
        return out
    ea = np.asarray(axial, float)[sel]
    if np.ptp(ea) <= 0:
        return out
    fitted = load if stress is None else np.asarray(stress, float)
    E2 = float(np.polyfit(ea, fitted[sel], 1)[0])
    nu2 = None
    if lateral is not None:
        nu2 = float(-np.polyfit(ea, np.asarray(lateral, float)[sel], 1)[0])
    if nu2 is None:
        E, nu = (E2 if plane == "stress" else None), None
    else:
        E, nu = in_plane_to_material(E2, nu2, plane)
    out.update(E=E, nu=nu, E_plane=E2, nu_plane=nu2,
               stress_range=[float(fitted[sel].min()), float(fitted[sel].max())])
    return out


def crack_initiation(load: np.ndarray, broken: np.ndarray, peak: int,
                     fraction: float = CRACK_FRACTION) -> dict:
    """The load at which broken bonds start to accumulate.

    Definition: the load of the first record at which the number of bonds broken (both
    modes) since the start of the axial loading reaches
    ``n_ci = max(1, ceil(fraction * n_peak))``, with ``n_peak`` the number broken since
    then at the peak record (``fraction`` = 1% by default).  Bond breaks in a DEM start
    at isolated bonds long before the macroscopic peak; the 1% threshold skips a few
    stray breaks in a large specimen and is the first break in a small one.  (Compare
    the acoustic-emission onset of crack initiation, Brace, Paulding & Scholz 1966;
    Martin & Chandler 1994; and PFC's crack-count criterion, Potyondy & Cundall 2004.)

    Returns
    -------
    dict
        ``stress`` (Pa, the load there, a positive magnitude; None when no bond broke
        before the peak), ``ratio`` (to the peak load), ``bonds`` (``n_ci``), ``index``.
    """
    load = np.asarray(load, float)
    broken = np.asarray(broken)
    n_peak = int(broken[peak])
    if n_peak == 0:
        return {"stress": None, "ratio": None, "bonds": 0, "index": None,
                "definition": _CI_DEFINITION.format(fraction * 100)}
    n_ci = max(1, int(np.ceil(fraction * n_peak)))
    k = int(np.flatnonzero(broken >= n_ci)[0])
    return {"stress": float(load[k]), "ratio": float(load[k] / load[peak]), "bonds": n_ci,
            "index": k, "definition": _CI_DEFINITION.format(fraction * 100)}


_CI_DEFINITION = ("axial stress where the broken bonds first reach max(1, {:g}% of those "
                  "broken at the peak)")
