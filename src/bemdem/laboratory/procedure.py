"""The virtual laboratory's procedure: build, confine, load past the peak, measure.

``run_lab(test, model, subdomain)`` cuts a specimen from a model's bonded material
(:mod:`bemdem.laboratory.specimen`), loads it with rigid platens at a constant velocity
(:mod:`bemdem.laboratory.platens`) and records, every ``interval`` steps: the axial, lateral and
volumetric strain, the axial stress, both platens' forces and the broken bonds by mode.
It stops when the load has fallen below ``post_peak`` times its peak with bonds broken
(at least 3 and 0.5% of them since the loading began),
or when the axial strain reaches ``strain_limit`` (a test with no peak then says so).

Quasi-static loading: the platen speed is chosen so that the specimen is loaded to a
reference strain over ``transits`` times the time a P wave takes to cross it,
``T = H / c`` with ``c = sqrt(E' / rho_b)`` (``E'`` the in-plane modulus, ``rho_b`` the
specimen's mass over its area and thickness): each platen moves at
``v = eps_ref c / (2 transits)``.  ``eps_ref`` is the smallest bond strength over
``E'`` (an estimate of the peak strain from below), or the strain limit when the bonds
cannot break.  It is checked, not assumed, twice: at the peak the two platens' forces must
agree within ``agreement`` (default 5%), and the peak must come after at least
``MIN_TRANSITS_TO_PEAK`` (10) P-wave transits of the specimen (time to peak
``eps_peak H / (2 v)`` over ``T``): a stress wave crosses it a few times before its
stress is uniform, so a peak reached sooner is a dynamic one, however well the two
platens agree (a stiff specimen rung fast by both platens at once reads the same force
on each).  Otherwise the test is flagged ``unbalanced`` (slow it down: a larger
``transits`` or a smaller ``velocity``).
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bemdem.dem.driver import ramp_and_hold
from bemdem.errors import ModelError
from bemdem.laboratory import analysis as A
from bemdem.laboratory.platens import LayerPlatens, WallPlatens
from bemdem.laboratory.specimen import TESTS, Specimen, build_specimen
from bemdem.model.load import load_model
from bemdem.model.schema import Model

__all__ = ["LabResult", "run_lab", "COLUMNS"]

#: the post-peak stop needs at least this fraction of the bonds (and 3) broken since the
#: start of the loading, so that a stray break and a drop of a few discs' load do not end
#: the test
MIN_BROKEN = 0.005

#: the fewest P-wave transits of the specimen before the peak of a quasi-static test
MIN_TRANSITS_TO_PEAK = 10.0

#: the curve's columns (``lab.csv``): strains and stresses tension positive
COLUMNS = ("step", "time", "axial_strain", "lateral_strain", "volumetric_strain",
           "axial_stress", "force_top", "force_bottom", "platen_difference",
           "broken_tension", "broken_shear", "broken", "gauge_axial_strain",
           "gauge_lateral_strain", "gauge_axial_stress")


@dataclass
class LabResult:
    """A laboratory test's outcome, in memory.

    Attributes
    ----------
    test : "ucs", "brazilian", "tension" or "biaxial"
    status : "ok"; "no_peak" (the strain limit came first); "unbalanced" (the platens'
        forces disagreed at the peak by more than the allowed fraction: too fast)
    message : what the status means for this test
    summary : the ``lab.json`` dict
    curve : pandas DataFrame with :data:`COLUMNS` (``lab.csv``)
    specimen : the :class:`~bemdem.laboratory.specimen.Specimen` in its final state (its
        ``sim`` holds discs, bonds, forces)
    files : paths written (empty without ``out``)
    """

    test: str
    status: str
    message: str
    summary: dict
    curve: object
    specimen: Specimen
    files: list[Path] = field(default_factory=list)

    @property
    def peak_stress(self) -> float:
        """The test's strength, Pa (a positive magnitude; see :func:`run_lab`)."""
        return self.summary["peak_stress"]

    @property
    def E(self) -> float | None:
        return self.summary["E"]

    @property
    def nu(self) -> float | None:
        return self.summary["nu"]


def _in_plane(model: Model, material: str) -> tuple[float, float]:
    m = model.materials[material]
    E, nu = float(m.E), float(m.nu)
    if model.plane == "strain":
        return E / (1 - nu * nu), nu / (1 - nu)
    return E, nu


def _reference_strain(spec, E2: float) -> float | None:
    b = spec.bonds
    strengths = [s for s in (b.tensile_strength, b.shear_strength) if s is not None]
    return float(min(strengths)) / E2 if strengths else None


def run_lab(test: str, model, subdomain: str, *, out: str | Path | None = None,
            overrides=(), width: float = 30.0, confinement: float | None = None,
            seed: int | None = None, velocity: float | None = None,
            transits: float = 40.0, strain_limit: float | None = None,
            post_peak: float = 0.7, agreement: float = 0.05, records: int = 400,
            threads: int | None = None,
            progress: Callable[[dict], None] | None = None) -> LabResult:
    """Run a virtual laboratory test on a model's bonded material.

    Parameters
    ----------
    test : {"ucs", "brazilian", "tension", "biaxial"}
        ``ucs``: uniaxial compression of a 1:2 rectangle, sides free; ``biaxial``: the
        same under a lateral pressure ``confinement`` (applied to all four sides first,
        then held on the sides while the platens load); ``tension``: direct tension,
        the platens glued to the end discs pulling apart; ``brazilian``: a disc of
        diameter ``width`` squeezed between two flat rigid walls.
    model : path, example name, mapping or Model
        As :func:`bemdem.load_model` takes it; ``overrides`` are its ``--set`` items.
    subdomain : str
        A ``dem`` or ``dem_fem`` subdomain: material, packing, bonds, damping and time
        step of the specimen.
    out : path, optional
        Folder for ``lab.json``, ``lab.csv``, ``lab.png`` and ``lab_damage.png``;
        None writes nothing.
    width : float
        Specimen width (the disc's diameter) in mean particle diameters.
    confinement : float, optional
        Biaxial test only: lateral pressure, Pa (> 0, compressive).
    seed : int, optional
        Random packing seed (default the subdomain's).
    velocity : float, optional
        Speed of each platen, m/s (default: from ``transits``, see the module docstring).
    transits : float
        P-wave transit times over which the reference strain is reached.
    strain_limit : float, optional
        Largest axial strain magnitude (default: 20 reference strains; 1e-3 with
        unbreakable bonds).
    post_peak : float
        Stop when the load falls below this fraction of the peak (with bonds broken).
    agreement : float
        Largest relative difference of the two platens' forces at the peak.
    records : int
        About how many records up to the reference strain.
    threads : int, optional
        Numba threads for the run (restored afterwards).  Default: numba's count, but 1
        when the machine's one-minute load average leaves less than 1.5 cores idle: the
        DEM kernels' OpenMP threads wait for each other by spinning, and on a busy
        machine two threads ran 10 to 30 times slower than one.
    progress : callable, optional
        Called with each record (a dict of :data:`COLUMNS`).

    Returns
    -------
    LabResult
        ``summary["peak_stress"]`` is a positive magnitude: the axial stress at the peak
        (ucs, biaxial: compressive ``sigma_1``), the tensile strength (tension), or
        ``2 P / (pi D t)`` (brazilian, ``P`` the platen force at the peak).  ``E`` and
        ``nu`` are the material's (see :func:`bemdem.laboratory.analysis.in_plane_to_material`:
        in plane strain ``nu = nu' / (1 + nu')``, ``E = E' (1 - nu^2)`` from the
        measured in-plane ``E'``, ``nu'``), fitted over the linear part of the curve,
        from 10% of the peak load (the deviator in biaxial) to 50% or the crack
        initiation if earlier (:func:`bemdem.laboratory.analysis.elastic_window`); none
        for brazilian.  ``crack_initiation`` is defined
        in :func:`bemdem.laboratory.analysis.crack_initiation`.  ``auto`` bond laws and
        strengths are calibrated first (:func:`bemdem.laboratory.resolve_strengths`).

    Raises
    ------
    ModelError
        Unknown test, a subdomain that is not dem or dem_fem, ``confinement`` with a test
        other than biaxial, a width that is not positive (the message names the option).
    """
    t_start = _time.perf_counter()
    if test not in TESTS:
        raise ModelError(f"TEST: unknown test {test!r}; choose one of {', '.join(TESTS)}")
    if confinement is not None and test != "biaxial":
        raise ModelError(f"--confinement: only the biaxial test is confined (got {test})")
    if confinement is not None and not (np.isfinite(confinement) and confinement >= 0):
        raise ModelError(f"--confinement: a pressure >= 0 Pa (got {confinement:g})")
    if not (np.isfinite(width) and width > 0):
        raise ModelError(f"--width: must be a positive number of particle diameters "
                         f"(got {width:g})")
    for name, val, ok in (("velocity", velocity, velocity is None or velocity > 0),
                          ("transits", transits, transits > 0),
                          ("strain_limit", strain_limit, strain_limit is None
                           or strain_limit > 0),
                          ("post_peak", post_peak, 0 < post_peak < 1),
                          ("agreement", agreement, agreement > 0),
                          ("records", records, records >= 10)):
        if not ok:
            raise ModelError(f"--{name.replace('_', '-')}: out of range (got {val})")
    m = model if isinstance(model, Model) and not overrides else load_model(model, overrides)
    if any(sub.bonds_spec() is not None and sub.bonds_spec().calibrated
           for sub in m.subdomains.values()):
        from bemdem.laboratory.auto import resolve_strengths  # it runs this module's tests

        m = resolve_strengths(m, threads=threads).model
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(_threads(threads, before))
    try:
        return _run(test, m, subdomain, out, width, confinement, seed, velocity, transits,
                    strain_limit, post_peak, agreement, records, progress, t_start)
    finally:
        numba.set_num_threads(before)


def _threads(asked: int | None, available: int) -> int:
    """The numba threads to use (see :func:`run_lab`)."""
    import os

    if asked is not None:
        if not 1 <= int(asked) <= available:
            raise ModelError(f"--threads: between 1 and {available} (got {asked})")
        return int(asked)
    try:
        idle = (os.cpu_count() or 1) - os.getloadavg()[0]
    except OSError:
        return available
    return available if idle >= 1.5 else 1


def _run(test, m, subdomain, out, width, confinement, seed, velocity, transits,
         strain_limit, post_peak, agreement, records, progress, t_start) -> LabResult:
    """:func:`run_lab` once the input is checked and the threads set."""
    p_conf = float(confinement or 0.0)
    spec = build_specimen(m, subdomain, test, width, seed, p_conf)
    s = spec.setup
    sim = s.sim
    d = sim.discs
    t = float(d.thickness)
    E2, _ = _in_plane(m, s.spec.material)
    platens, sim, length, area = _platens(test, spec)
    rho_b = float(d.mass.sum()) / (area * t)
    c = float(np.sqrt(E2 / rho_b))
    transit = length / c
    eps_ref = _reference_strain(s.spec, E2)
    breakable = eps_ref is not None
    if strain_limit is None:
        strain_limit = 20 * eps_ref if breakable else 1e-3
    if eps_ref is None:
        eps_ref = strain_limit
    v = float(velocity) if velocity is not None else eps_ref * c / (2 * transits)
    steps_ref = eps_ref * length / (2 * v * sim.dt)
    interval = max(5, int(round(steps_ref / records)))
    notes = list(spec.notes)

    # ----------------------------------------------------------------- confinement
    stress0 = 0.0
    if test == "biaxial" and p_conf > 0:
        notes.append(_confine(sim, p_conf, transit, interval))
    platens.reset()
    c0 = sim.bonds.counts()
    broken0 = c0["broken_tension"] + c0["broken_shear"]
    sign = 1.0 if test == "tension" else -1.0
    platens.start(sign * v)
    sim.step(1, load=1.0)
    f0 = platens.forces()
    if test != "brazilian":
        stress0 = 0.5 * (f0[0] + f0[1]) / (spec.width * t)

    # ----------------------------------------------------------------- loading
    rows, peak_row, reason = _load(test, sim, platens, spec, sign, v, length, t, stress0,
                                   broken0, strain_limit, interval, post_peak, progress)
    sim.hold()

    import pandas as pd

    curve = pd.DataFrame(rows, columns=list(COLUMNS))
    for col in ("step", "broken_tension", "broken_shear", "broken"):
        curve[col] = curve[col].astype(np.int64)
    summary = _summarise(test, m, spec, curve, peak_row, reason, sign, stress0, p_conf,
                         length, t, v, transit, eps_ref, strain_limit, agreement, interval,
                         post_peak, broken0)
    summary["specimen"]["time_step"] = float(sim.dt)
    summary["notes"] = notes
    status, message = summary["status"], summary["message"]
    summary["seconds"] = _time.perf_counter() - t_start
    result = LabResult(test, status, message, summary, curve, spec)
    if test == "brazilian":
        result.specimen.setup.sim = sim  # the simulation with the walls
    if out is not None:
        from bemdem.laboratory.report import write_lab

        result.files = write_lab(Path(out), result)
    return result


def _platens(test: str, spec):
    """The platens of a test (walls for the Brazilian disc, the end layers otherwise), the
    simulation they drive, the loaded length (m) and the specimen's area (m^2)."""
    s = spec.setup
    if test == "brazilian":
        platens = WallPlatens(s.sim)
        return platens, platens.sim, platens.diameter, np.pi * 0.25 * platens.diameter**2
    e = s.edges
    platens = LayerPlatens(s.sim, e["top"], e["base"], e["left"], e["right"],
                           s.area_per_particle)
    return platens, s.sim, spec.height, spec.width * spec.height


def _confine(sim, p_conf: float, transit: float, interval: int) -> str:
    """Ramp the biaxial test's confinement (its pressure conditions) over 20 transit
    times, hold it as long, and start the axial loading from rest; returns the note."""
    n_ramp = 20 * transit
    ramp_and_hold(sim, n_ramp, 2 * n_ramp, interval=max(interval, 100))
    sim.discs.v[:] = 0.0
    sim.discs.omega[:] = 0.0
    sim.step(1, load=1.0)
    return (f"confinement {p_conf:g} Pa ramped over {n_ramp:.3g} s and held as long; the "
            "strains count from the start of the axial loading")


def _load(test, sim, platens, spec, sign, v, length, t, stress0, broken0, strain_limit,
          interval, post_peak, progress):
    """Drive the platens, recording every ``interval`` steps, until the load falls below
    ``post_peak`` of its peak with bonds broken, or the strain limit.  Returns the rows
    (:data:`COLUMNS`), the peak's row and the reason it stopped."""
    rows: list[tuple] = []
    peak_mag, peak_row = -np.inf, 0
    reason = "strain_limit"
    min_broken = max(3, int(np.ceil(MIN_BROKEN * sim.bonds.n)))
    max_records = int(np.ceil(strain_limit * length / (2 * v * sim.dt) / interval)) + 2
    for _ in range(max_records):
        sim.step(interval, load=1.0)
        ft, fb = platens.forces()
        ea, el = platens.strains()
        fmean = 0.5 * (ft + fb)
        if test == "brazilian":
            stress = fmean / (spec.width * t)  # nominal; the strength is 2P / (pi D t)
        else:
            stress = fmean / (spec.width * t)
        cnt = sim.bonds.counts()
        bt, bs = cnt["broken_tension"], cnt["broken_shear"]
        gauge = (np.nan,) * 3 if test == "brazilian" else platens.gauge()
        row = (sim.steps, sim.time, ea, el, ea + el, stress, ft, fb,
               float(A.relative_difference(ft, fb)), bt, bs, bt + bs) + gauge
        rows.append(row)
        if progress is not None:
            progress(dict(zip(COLUMNS, row, strict=True)))
        mag = sign * (fmean if test == "brazilian" else stress - stress0)
        if mag > peak_mag:
            peak_mag, peak_row = mag, len(rows) - 1
        if (bt + bs - broken0 >= min_broken and peak_mag > 0
                and mag < post_peak * peak_mag):
            reason = "post_peak"
            break
        if abs(ea) >= strain_limit * (1 - 1e-9):
            break
    return rows, peak_row, reason



def _summarise(test, model, spec, curve, peak, reason, sign, stress0, p_conf, length, t,
               v, transit, eps_ref, strain_limit, agreement, interval, post_peak,
               broken0) -> dict:
    """The ``lab.json`` dict."""
    sim = spec.sim
    ft, fb = curve["force_top"].to_numpy(), curve["force_bottom"].to_numpy()
    ea = curve["axial_strain"].to_numpy()
    el = curve["lateral_strain"].to_numpy()
    sa = curve["axial_stress"].to_numpy()
    broken = curve["broken"].to_numpy()
    n = len(curve)
    if test == "brazilian":
        load = sign * 0.5 * (ft + fb)          # P, N
        strength = A.brazilian_strength(load, spec.width, t)  # the specimen's diameter
        peak_stress = float(strength[peak])
        ci_load = strength
        fit = A.ElasticFit(E=None, nu=None, E_plane=None, nu_plane=None, window=None,
                           points=0, stress_range=None,
                           note="no elastic constants from a Brazilian test")
        inner = None
    else:
        load = sign * (sa - stress0)
        peak_stress = float(sign * sa[peak])
        ci_load = sign * sa
        window = A.elastic_window(load, A.crack_initiation(ci_load, broken - broken0,
                                                           peak)["index"], peak)
        fit = A.elastic_fit(load, sign * ea, sign * el, peak, model.plane, window)
        gs = curve["gauge_axial_stress"].to_numpy()
        inner = A.elastic_fit(load, sign * curve["gauge_axial_strain"].to_numpy(),
                              sign * curve["gauge_lateral_strain"].to_numpy(), peak,
                              model.plane, window, stress=sign * (gs - gs[0]))
    if fit.get("window"):
        # bonds already broken at the top of the elastic window: a fit through damage
        top = np.flatnonzero(load[: peak + 1] <= fit["window"][1] * load[peak])
        fit["broken_in_window"] = int(broken[top[-1]] - broken0) if top.size else 0
    diff = float(A.relative_difference(ft[peak], fb[peak]))
    to_peak = abs(float(ea[peak])) * length / (2 * v) / transit
    ci = A.crack_initiation(ci_load, broken - broken0, peak)
    ci.pop("index")
    cal = spec.setup.calibration
    mat = model.materials[spec.setup.spec.material]
    rate = {
        "platen_velocity": v,
        "axial_strain_rate": 2 * v / length,
        "transit_time": transit,
        "transits_to_reference_strain": eps_ref * length / (2 * v) / transit,
        "reference_strain": eps_ref,
        "relative_difference_at_peak": diff,
        "max_relative_difference_before_peak": float(
            np.max(curve["platen_difference"].to_numpy()[: peak + 1][
                np.abs(load[: peak + 1]) >= 0.1 * abs(load[peak])], initial=0.0)),
        "limit": agreement,
        "transits_to_peak": to_peak,
        "min_transits_to_peak": MIN_TRANSITS_TO_PEAK,
        "ok": bool(diff <= agreement and to_peak >= MIN_TRANSITS_TO_PEAK),
    }
    peak_found = reason == "post_peak"
    if not rate["ok"] and diff <= agreement:
        status = "unbalanced"
        message = (f"the peak came after {to_peak:.2g} P-wave transits of the specimen "
                   f"(fewer than {MIN_TRANSITS_TO_PEAK}): the loading is not quasi-static; "
                   "slow it down (more transits or a smaller velocity)")
    elif not rate["ok"]:
        status = "unbalanced"
        message = (f"the platens' forces differ by {100 * diff:.1f}% at the peak (more than "
                   f"{100 * agreement:g}%): the loading is not quasi-static; slow it down "
                   f"(more transits or a smaller velocity)")
    elif not peak_found:
        status = "no_peak"
        message = (f"no peak: the load did not fall below {100 * post_peak:g}% of its "
                   f"largest value before the axial strain reached {strain_limit:.3g}; "
                   "peak_stress is the largest value reached")
    else:
        status, message = "ok", "peak found; the platens agree"
    counts = sim.bonds.counts()
    return {
        "test": test,
        "status": status,
        "message": message,
        "model": model.name,
        "plane": model.plane,
        "peak_stress": peak_stress,
        "peak_found": peak_found,
        "stopped_by": reason,
        "peak_axial_strain": float(ea[peak]),
        "E": fit["E"],
        "nu": fit["nu"],
        "elastic_fit": dict(fit),
        "elastic_fit_interior": None if inner is None else dict(inner),
        "target": {"E": float(mat.E), "nu": float(mat.nu),
                   "calibrated": None if cal is None else {"E": cal.achieved[0],
                                                           "nu": cal.achieved[1]}},
        "crack_initiation": ci,
        "bonds_broken": {
            "at_peak": {"tension": int(curve["broken_tension"].iloc[peak]),
                        "shear": int(curve["broken_shear"].iloc[peak])},
            "at_end": {"tension": counts["broken_tension"], "shear": counts["broken_shear"]},
            "before_loading": int(broken0),
            "total": int(sim.bonds.n),
        },
        "loading_rate": rate,
        "confinement": p_conf if test == "biaxial" else None,
        "specimen": spec.summary(),
        "steps": int(curve["step"].iloc[-1]) if n else 0,
        "records": n,
        "record_interval": interval,
    }
