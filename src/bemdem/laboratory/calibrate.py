"""Calibration of the bonds' strengths to a rock's UCS and Brazilian tensile strength.

``calibrate_strengths(model, subdomain)`` finds the bonds' tensile strength ``sigma_t``
and cohesion ``c`` (``bonds.tensile_strength``, ``bonds.shear_strength``) whose virtual
laboratory UCS and Brazilian strength (BTS), averaged over packing seeds, match the
targets (the material's ``strength`` block, or the ``ucs`` and ``tensile`` arguments).

The method, and why
-------------------
Every bond law is elastic and perfectly brittle (the flat joint element by element), and
every force in the specimen (bond springs, frictional contacts, the local damping) is
positively homogeneous of degree one in the displacements. The laboratory's platen speed
and strain limit are proportional to the smallest bond strength. Multiplying both
strengths by a factor ``k`` at fixed stiffness therefore multiplies every displacement
and force of the run, step by step, by ``k``: UCS and BTS both scale by ``k`` (exact up
to the change of the geometry with the strains, which is not small everywhere: measured
within 1-3% at range 1 on 10-12 diameters, but for a 12-diameter Brazilian disc at range
1.5 doubling both strengths gave 2.54 times the BTS, probably because the flat walls'
contact arc widens with their absolute travel, a length that does not scale). The ratio
UCS / BTS is then a function of ``q = c / sigma_t`` alone, and the calibration is

1. a 1-D root-finding of ``log R(q) = log(UCS_t / BTS_t)`` over ``log q`` in a bounded
   interval (``ratio_bounds``, default 0.5 to 20) with :func:`scipy.optimize.brentq`
   (robust to the seeds' noise once bracketed, and superlinear on the smooth ``R``),
   bracketed from the start ratio by one step of an assumed slope
   ``d log R / d log q = 0.5`` and then the interval's bound on that side;
2. one scaling: ``k = sqrt(UCS_t BTS_t / (UCS BTS))``, the least-squares factor in log
   scale, which matches both targets once the ratio is matched (and, should a small
   specimen's peak not follow the scaling closely enough, a secant on ``log(UCS BTS)``
   against ``log sigma_t`` at that ratio).

Each evaluation is already run at the scale the previous one asked for, so the last
evaluation of the search usually is the answer (no separate verification run); the
search stops as soon as both strengths are within ``tolerance``.  A least-squares fit
of both parameters (:func:`scipy.optimize.least_squares`) would spend a Jacobian of two
evaluations per iteration on a direction the scaling gives for free.

If the target ratio is outside what the law and range reach over ``ratio_bounds`` (the
contact law saturates: the UCS is capped by tensile breaks whatever ``c``), the
calibration refuses with a :class:`~bemdem.errors.ModelError` giving the reachable
interval (the ratio at both bounds and the points evaluated between).
"""

from __future__ import annotations

import json
import math
import os
import time as _time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from bemdem.errors import ModelError
from bemdem.laboratory.procedure import run_lab
from bemdem.model.load import load_model

__all__ = ["LAWS", "REACH", "StrengthCalibration", "calibrate_strengths"]

#: the assumed slope d log(UCS/BTS) / d log(c/sigma_t) of the first bracketing step
FIRST_SLOPE = 0.5

#: the bond laws ``law: auto`` chooses from, simplest first
LAWS = ("contact", "mohr_coulomb", "flat_joint")

#: the largest UCS/BTS measured for each law (``benchmarks/bond_laws.py``, E 50 GPa,
#: nu 0.2, one seed, 20 diameters) by the range it was measured at:
#: ``{law: ((range, ratio), ...)}``
REACH = {
    "contact": ((1.0, 6.35), (1.3, 8.00), (1.8, 11.09)),
    "mohr_coulomb": ((1.0, 6.06), (1.3, 8.84), (1.5, 13.70), (1.8, 13.86), (2.0, 35.37)),
    "flat_joint": ((1.0, 5.65), (1.2, 19.60), (1.3, 15.16), (1.5, 23.62), (1.8, 37.06)),
}

#: a specimen twice as wide must read the calibrated strengths within this (relative)
SIZE_CHECK_LIMIT = 0.03

#: the bond friction angle ``law: auto`` gives the laws that use one when the model gives
#: none (the angle of the measured reach), degrees
AUTO_FRICTION_ANGLE = 45.0


@dataclass
class StrengthCalibration:
    """The outcome of :func:`calibrate_strengths`.

    Attributes
    ----------
    subdomain, material, law, range : what was calibrated (the subdomain's bond law and
        interaction range)
    target : ``{"ucs": Pa, "tensile": Pa, "ratio": UCS/BTS, "friction_angle": deg or
        None}`` (the friction angle is recorded, not calibrated)
    achieved : ``{"ucs": {...}, "tensile": {...}, "ratio": UCS/BTS, "E": Pa, "nu"}``; each
        strength ``{"mean", "std", "values" (one per seed), "error" (relative to the
        target)}``, of the best evaluation
    tensile_strength, shear_strength : the bonds' strengths found, Pa
    ratio : their ratio ``c / sigma_t``
    converged : both strengths within ``tolerance`` of their targets
    evaluations : parameter sets evaluated (each ``2 len(seeds)`` laboratory runs)
    lab_runs, seconds : laboratory runs (retries included) and wall-clock seconds
    reachable : ``(lowest, highest)`` UCS/BTS measured over the ratios evaluated
    history : one dict per evaluation: ``sigma_t``, ``c``, ``ratio_c_t``, ``ucs``,
        ``tensile``, ``ucs_over_bts``, ``statuses``
    bonds : the ``bonds`` keys to paste into the subdomain
    size_check : the found strengths on a specimen twice as wide, first seed (``width``,
        ``seed``, ``ucs``, ``tensile``, their relative ``ucs_change`` and
        ``tensile_change`` from the calibration width, ``limit`` 0.03 and
        ``representative``), None if not run (see :func:`calibrate_strengths`)
    notes : anything the user should know (lab statuses other than ok, retries, the size
        check)
    files : ``calibration.json`` when ``out`` was given
    """

    subdomain: str
    material: str
    law: str
    range: float
    target: dict
    achieved: dict
    tensile_strength: float
    shear_strength: float
    ratio: float
    converged: bool
    evaluations: int
    lab_runs: int
    seconds: float
    reachable: tuple[float, float]
    tolerance: float
    seeds: tuple[int, ...]
    width: float
    history: list[dict] = field(default_factory=list)
    bonds: dict = field(default_factory=dict)
    size_check: dict | None = None
    notes: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)

    def to_dict(self) -> dict:
        """The ``calibration.json`` dict."""
        d = asdict(self)
        d.pop("files")
        d["reachable"] = list(self.reachable)
        d["seeds"] = list(self.seeds)
        return d


class _Done(Exception):
    """Both targets met: stop the root-finding."""


class _Budget(Exception):
    """``max_evaluations`` spent."""


def _bonds_key(model, subdomain: str) -> tuple[str, object]:
    sub = model.subdomains.get(subdomain)
    if sub is None:
        raise ModelError(f"--subdomain: no subdomain {subdomain!r}; the model has "
                         f"{', '.join(repr(s) for s in model.subdomains) or '(none)'}")
    if sub.type == "dem":
        return f"subdomains.{subdomain}.bonds", sub.bonds
    if sub.type == "dem_fem":
        return f"subdomains.{subdomain}.dem.bonds", sub.dem.bonds
    raise ModelError(f"subdomains.{subdomain}.type: the strength calibration needs a dem "
                     f"or dem_fem subdomain (got {sub.type})")


def _stats(values: list[float], target: float) -> dict:
    a = np.asarray(values, float)
    mean = float(a.mean())
    return {"mean": mean, "std": float(a.std(ddof=1)) if a.size > 1 else 0.0,
            "values": [float(v) for v in a], "error": mean / target - 1.0}


def calibrate_strengths(model, subdomain: str, *, ucs: float | None = None,
                        tensile: float | None = None, seeds=(1,), width: float = 20.0,
                        tolerance: float = 0.05, max_evaluations: int = 12,
                        out: str | Path | None = None,
                        ratio_bounds: tuple[float, float] = (0.5, 20.0),
                        threads: int | None = None,
                        progress: Callable[[dict], None] | None = None,
                        workers: int | None = None, client=None, size_check: bool = True
                        ) -> StrengthCalibration:
    """Find the bonds' tensile and shear strengths that give a rock's UCS and BTS.

    Parameters
    ----------
    model : path, example name, mapping or Model
        As :func:`bemdem.load_model` takes it.
    subdomain : str
        A ``dem`` or ``dem_fem`` subdomain: its material, packing, bond law, range,
        stiffnesses, friction angle and scatter are kept; only ``tensile_strength`` and
        ``shear_strength`` change.  Their values in the model (if both set) are the
        starting point (ratio and scale).
    ucs, tensile : float, optional
        Targets, Pa: the UCS and the Brazilian tensile strength.  Default: the
        material's ``strength`` block (``materials.NAME.strength: {ucs, tensile}``).
    seeds : sequence of int
        Random packing seeds; the strengths matched are the means over them.
    width : float
        Specimens' width (the Brazilian disc's diameter), in mean particle diameters.
    tolerance : float
        Largest relative difference of the mean UCS and BTS from their targets.
    max_evaluations : int
        Most parameter sets evaluated (each is a UCS and a Brazilian test per seed).
    out : path, optional
        Folder for ``calibration.json``; None writes nothing.
    ratio_bounds : (float, float)
        The interval of ``c / sigma_t`` searched.
    threads : int, optional
        Numba threads of each laboratory run (see :func:`run_lab`).
    progress : callable, optional
        Called with each evaluation's record (a dict as in ``history``).
    workers : int, optional
        Worker processes of an embedded Dask cluster that runs each evaluation's
        ``2 len(seeds)`` tests side by side (one numba thread each); default one per
        core when there are several seeds, else none (the tests run here, one after the
        other).  ``1`` runs them here too.
    client : distributed.Client, optional
        An existing Dask client to run the tests on instead (``workers`` is then
        ignored).
    size_check : bool
        Once converged, test the strengths found on a specimen twice as wide (the first
        seed, UCS and Brazilian): the calibration's width is representative when both
        read within :data:`SIZE_CHECK_LIMIT` (3%) of the calibration width's values for
        that seed (``size_check`` of the result, and a note either way).

    Returns
    -------
    StrengthCalibration
        ``converged`` is False when the budget ran out before the tolerance was met (the
        best evaluation is returned).

    Raises
    ------
    ModelError
        No targets (the message names ``materials.NAME.strength``), a subdomain that is
        not dem or dem_fem, bad options, or a target ratio UCS/BTS outside the reachable
        interval (the message gives it and what to change: ``bonds.law: mohr_coulomb``
        and a larger ``bonds.range``; the error's ``history`` and ``reachable``
        attributes hold the evaluations).
    """
    t_start = _time.perf_counter()
    m = load_model(model)
    prefix, spec = _bonds_key(m, subdomain)
    mat_name = m.subdomains[subdomain].material
    block = m.materials[mat_name].strength
    ucs_t, bts_t = _targets(mat_name, block, ucs, tensile)
    if spec.law == "auto":
        return _auto_law(m, subdomain, prefix, spec, ucs_t, bts_t, mat_name,
                         dict(seeds=seeds, width=width, tolerance=tolerance,
                              max_evaluations=max_evaluations, out=out,
                              ratio_bounds=ratio_bounds, threads=threads,
                              progress=progress, workers=workers, client=client,
                              size_check=size_check))
    seeds = tuple(int(s) for s in seeds)
    lo_q, hi_q = (float(b) for b in ratio_bounds)
    for name, val, ok in (("seeds", seeds, len(seeds) >= 1),
                          ("tolerance", tolerance, 0 < tolerance < 1),
                          ("max_evaluations", max_evaluations, int(max_evaluations) >= 2),
                          ("width", width, math.isfinite(width) and width > 0),
                          ("ratio_bounds", ratio_bounds, 0 < lo_q < hi_q)):
        if not ok:
            raise ModelError(f"{name}: out of range (got {val})")
    n = (os.cpu_count() or 1) if workers is None and len(seeds) > 1 else (workers or 1)
    if client is None and n > 1:
        from bemdem.sweep.execute import connect

        with connect(workers=n) as conn:
            return calibrate_strengths(
                m, subdomain, ucs=ucs_t, tensile=bts_t, seeds=seeds, width=width,
                tolerance=tolerance, max_evaluations=max_evaluations, out=out,
                ratio_bounds=ratio_bounds, threads=1, progress=progress, client=conn.client,
                size_check=size_check)
    search = _Search(m, subdomain, prefix, ucs_t, bts_t, seeds, width, threads, tolerance,
                     max_evaluations, progress, (lo_q, hi_q), client)
    # starting point: the model's strengths, else BTS-sized bonds at c = 3 sigma_t
    if all(v not in (None, "auto") for v in (spec.tensile_strength, spec.shear_strength)):
        search.scale = float(spec.tensile_strength)
        q0 = float(np.clip(spec.shear_strength / spec.tensile_strength, lo_q, hi_q))
    else:
        search.scale, q0 = bts_t, float(np.clip(3.0, lo_q, hi_q))
    refused = search.find_ratio(math.log(q0))
    if not refused:
        search.match_strengths()
    if refused:
        raise search.refusal(spec, mat_name)
    result = search.result(spec, mat_name, block, t_start)
    if size_check and result.converged:
        result.size_check = search.size_check(result)
        result.lab_runs = search.runs
        result.seconds = _time.perf_counter() - t_start
    if out is not None:
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "calibration.json"
        path.write_text(json.dumps(result.to_dict(), indent=2) + "\n")
        result.files = [path]
    return result


def _reach(law: str, bond_range: float) -> float:
    """The largest UCS/BTS measured for ``law`` at ``bond_range`` or below (0: none)."""
    return max((r for rng, r in REACH[law] if rng <= bond_range + 1e-9), default=0.0)


def _candidates(spec, ratio: float) -> list[dict]:
    """The laws ``law: auto`` tries, simplest first: those of :data:`LAWS` whose measured
    reach (:data:`REACH`) at the subdomain's range comes within a fifth of the target
    ``ratio`` (the last law always), with :data:`AUTO_FRICTION_ANGLE` where the model
    gives no friction angle."""
    out = []
    for law in LAWS:
        if _reach(law, float(spec.range)) >= 0.8 * ratio or law == LAWS[-1]:
            opts = {"law": law}
            if law != "contact" and spec.friction_angle == 0:
                opts["friction_angle"] = AUTO_FRICTION_ANGLE
            out.append(opts)
    return out


def _auto_law(m, subdomain, prefix, spec, ucs_t, bts_t, mat_name, options
              ) -> StrengthCalibration:
    """``law: auto``: the calibration of the first candidate law (:func:`_candidates`)
    that reaches the targets; refused with every candidate's reach when none does."""
    refusals = []
    for opts in _candidates(spec, ucs_t / bts_t):
        trial = load_model(m, {f"{prefix}.{k}": v for k, v in opts.items()})
        try:
            return calibrate_strengths(trial, subdomain, ucs=ucs_t, tensile=bts_t, **options)
        except ModelError as exc:
            if not hasattr(exc, "reachable"):
                raise
            refusals.append(f"{opts['law']} UCS/BTS {exc.reachable[0]:.3g} to "
                            f"{exc.reachable[1]:.3g}")
    err = ModelError(
        f"{prefix}.law: auto: no bond law reaches the target UCS/BTS = {ucs_t / bts_t:.3g} "
        f"of materials.{mat_name}.strength at bonds.range {float(spec.range):g} "
        f"({'; '.join(refusals)}); a larger bonds.range raises the ratio "
        "(docs/bond_laws.md)")
    err.reachable = None
    raise err


def _targets(mat_name: str, block, ucs, tensile) -> tuple[float, float]:
    """The target UCS and Brazilian strength (Pa): the arguments, else the material's
    ``strength`` block."""
    if ucs is None or tensile is None:
        if block is None:
            raise ModelError(
                f"materials.{mat_name}.strength: missing; the strength calibration needs "
                f"the targets there ({{ucs: Pa, tensile: Pa}}, tensile the Brazilian "
                f"strength) or the ucs= and tensile= arguments")
        ucs = block.ucs if ucs is None else ucs
        tensile = block.tensile if tensile is None else tensile
    ucs_t, bts_t = float(ucs), float(tensile)
    for name, val in (("ucs", ucs_t), ("tensile", bts_t)):
        if not (math.isfinite(val) and val > 0):
            raise ModelError(f"{name}: a strength > 0 Pa (got {val:g})")
    if not bts_t < ucs_t:
        raise ModelError(f"tensile: must be below ucs ({ucs_t:g} Pa) (got {bts_t:g})")
    return ucs_t, bts_t


def lab_test(test: str, model, subdomain: str, width: float, seed: int,
             threads: int | None) -> dict:
    """One laboratory test of a calibration, rerun at half the platen speed if unbalanced,
    and to three times the strain limit if a UCS test found no peak (a wide range
    strengthens past the default 20 reference strains; the longer run keeps the scaling).

    Returns
    -------
    dict
        ``peak`` (Pa), ``status``, ``E``, ``nu`` (None for a Brazilian test), ``runs``
        (lab runs, reruns included) and ``notes`` (one per rerun): plain values, so that
        the test runs on a Dask worker as well.
    """
    opts = {"width": width, "seed": seed, "threads": threads}
    sigma = _bonds_key(model, subdomain)[1].tensile_strength
    res = run_lab(test, model, subdomain, **opts)
    runs, notes = 1, []
    if res.status == "unbalanced":
        notes.append(f"{test} seed {seed} sigma_t {sigma:.4g}: unbalanced, rerun at half "
                     "the platen speed")
        opts["transits"] = 80.0
        res = run_lab(test, model, subdomain, **opts)
        runs += 1
    if res.status == "no_peak" and test == "ucs":
        limit = 60.0 * res.summary["loading_rate"]["reference_strain"]
        notes.append(f"ucs seed {seed} sigma_t {sigma:.4g}: no peak within the strain "
                     f"limit, rerun to {limit:.3g}")
        res = run_lab(test, model, subdomain, strain_limit=limit, **opts)
        runs += 1
    return {"peak": float(res.peak_stress), "status": res.status, "E": res.E, "nu": res.nu,
            "runs": runs, "notes": notes}


class _Search:
    """The calibration's search: lab evaluations at a ratio ``q = c / sigma_t`` and a scale
    ``sigma_t``, the root of ``log(UCS/BTS / target)`` in ``log q``, then the scaling.

    Attributes
    ----------
    history : one record per evaluation; notes : remarks; runs : lab tests run
    scale : the tensile strength of the next evaluation, Pa
    """

    def __init__(self, m, subdomain, prefix, ucs_t, bts_t, seeds, width, threads, tolerance,
                 max_evaluations, progress, bounds, client=None):
        self.m, self.subdomain, self.prefix = m, subdomain, prefix
        self.ucs_t, self.bts_t, self.r_t = ucs_t, bts_t, ucs_t / bts_t
        self.seeds, self.width, self.threads = seeds, width, threads
        self.tolerance, self.max_evaluations, self.progress = (tolerance, max_evaluations,
                                                               progress)
        self.bounds = bounds
        self.history: list[dict] = []
        self.notes: list[str] = []
        self.runs = 0
        self.cache: dict[float, dict] = {}
        self.scale = 0.0
        self.client = client

    def run_tests(self, args: list[tuple]) -> list[dict]:
        """:func:`lab_test` of each argument tuple, here or on the Dask client."""
        if self.client is None:
            return [lab_test(*a) for a in args]
        return self.client.gather(self.client.map(lab_test, *zip(*args, strict=True),
                                                  pure=False))

    def evaluate(self, q: float) -> dict:
        """UCS and BTS (mean over the seeds) at ratio ``q`` and the current scale, the
        tests run by :func:`lab_test` (on the Dask client when there is one)."""
        if len(self.history) >= self.max_evaluations:
            raise _Budget
        s = self.scale
        c = q * s
        mm = load_model(self.m, {f"{self.prefix}.tensile_strength": s,
                                 f"{self.prefix}.shear_strength": c})
        tasks = [(test, seed) for seed in self.seeds for test in ("ucs", "brazilian")]
        args = [(test, mm, self.subdomain, self.width, seed, self.threads)
                for test, seed in tasks]
        outs = self.run_tests(args)
        u, b, statuses, E, nu = [], [], [], [], []
        for (test, _seed), o in zip(tasks, outs, strict=True):
            self.runs += o["runs"]
            self.notes += o["notes"]
            statuses.append(o["status"])
            (u if test == "ucs" else b).append(o["peak"])
            if test == "ucs" and o["E"] is not None:
                E.append(o["E"])
                nu.append(o["nu"])
        rec = {"sigma_t": s, "c": c, "ratio_c_t": q,
               "ucs": _stats(u, self.ucs_t), "tensile": _stats(b, self.bts_t),
               "ucs_over_bts": float(np.mean(u) / np.mean(b)),
               "E": float(np.mean(E)) if E else None,
               "nu": float(np.mean(nu)) if nu else None,
               "statuses": statuses}
        bad = sorted({st for st in statuses if st != "ok"})
        if bad:
            self.notes.append(f"evaluation {len(self.history) + 1} (c/sigma_t {q:.4g}): lab "
                              f"status {', '.join(bad)}")
        self.history.append(rec)
        if self.progress is not None:
            self.progress(rec)
        # the next evaluation at the scale this one asks for (the ratio does not depend
        # on it)
        self.scale = s * math.sqrt(self.ucs_t * self.bts_t / (np.mean(u) * np.mean(b)))
        return rec

    def met(self, rec) -> bool:
        """Both strengths within the tolerance."""
        return max(abs(rec["ucs"]["error"]), abs(rec["tensile"]["error"])) <= self.tolerance

    def f(self, x: float) -> float:
        """``log(UCS/BTS / target)`` at ``q = exp(x)`` (cached); raises ``_Done`` when the
        targets or the ratio are met."""
        q = float(math.exp(x))
        key = round(x, 12)
        if key not in self.cache:
            self.cache[key] = self.evaluate(q)
        rec = self.cache[key]
        if self.met(rec):
            raise _Done
        g = math.log(rec["ucs_over_bts"] / self.r_t)
        # matched ratio: one scaling finishes (each strength then within |g| / 2)
        if abs(g) <= 2 * math.log1p(self.tolerance) * 0.8:
            raise _Done
        return g

    def gap(self, x: float) -> float:
        return math.log(self.cache[round(x, 12)]["ucs_over_bts"] / self.r_t)

    def bracket(self) -> tuple[float, float] | None:
        """Two neighbouring ratios evaluated on either side of the target."""
        pts = sorted(self.cache)
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            if self.gap(a) * self.gap(b) < 0:
                return a, b
        return None

    def find_ratio(self, x0: float) -> bool:
        """Root-find the ratio from ``log q0``: a first step at :data:`FIRST_SLOPE`, the
        bounds, an interior extreme, then ``brentq``.  Returns True when the target ratio
        is beyond the interval (refused)."""
        from scipy.optimize import brentq, minimize_scalar

        xs = (math.log(self.bounds[0]), math.log(self.bounds[1]))
        searched = False   # the whole interval looked at (both bounds, an interior extreme)
        try:
            g0 = self.f(x0)
            x1 = float(np.clip(x0 - g0 / FIRST_SLOPE, *xs))
            if x1 == x0:
                x1 = xs[1] if g0 < 0 else xs[0]
            if x1 != x0:
                self.f(x1)
            if self.bracket() is None:
                # toward the bound in the direction of the target, then the other bound
                for xb in ((xs[1], xs[0]) if x1 > x0 else (xs[0], xs[1])):
                    self.f(xb)
                    if self.bracket() is not None:
                        break
            if self.bracket() is None:
                # the ratio may peak (or dip) inside the interval: look for its extreme
                sign = 1.0 if g0 < 0 else -1.0
                left = self.max_evaluations - len(self.history)
                if left > 0:
                    minimize_scalar(lambda x: -sign * self.f(x), bounds=xs, method="bounded",
                                    options={"xatol": 0.1, "maxiter": left})
                searched = True
            ab = self.bracket()
            if ab is not None:
                brentq(self.f, *ab, xtol=0.01, maxiter=self.max_evaluations)
        except _Done:
            pass
        except (_Budget, RuntimeError):
            searched = searched or (round(xs[0], 12) in self.cache
                                    and round(xs[1], 12) in self.cache)
        tol = math.log1p(self.tolerance)
        return (self.bracket() is None and searched
                and not any(self.met(r) for r in self.history)
                and not any(abs(math.log(r["ucs_over_bts"] / self.r_t)) <= tol
                            for r in self.history))

    def match_strengths(self) -> None:
        """The ratio matched but not yet both strengths: scale.  UCS BTS grows as the
        square of the common factor; two runs at the ratio measure that exponent (a small
        specimen's peak is sensitive to its crack path), kept within [1, 4]."""
        goal = math.log(self.ucs_t * self.bts_t)

        def lp(r):
            return math.log(r["ucs"]["mean"] * r["tensile"]["mean"])

        try:
            while self.history and not any(self.met(r) for r in self.history):
                q = min(self.history,
                        key=lambda r: abs(math.log(r["ucs_over_bts"] / self.r_t)))["ratio_c_t"]
                same = sorted((r for r in self.history if r["ratio_c_t"] == q),
                              key=lambda r: abs(lp(r) - goal))
                slope = 2.0
                if len(same) >= 2 and same[0]["sigma_t"] != same[1]["sigma_t"]:
                    slope = float(np.clip((lp(same[0]) - lp(same[1]))
                                          / math.log(same[0]["sigma_t"] / same[1]["sigma_t"]),
                                          1.0, 4.0))
                s_new = same[0]["sigma_t"] * math.exp((goal - lp(same[0])) / slope)
                if any(abs(r["sigma_t"] / s_new - 1) < 1e-3 for r in same):
                    break  # this very point was already run
                self.scale = s_new
                self.evaluate(q)
        except _Budget:
            pass

    def reachable(self) -> tuple[float, float]:
        ratios = [r["ucs_over_bts"] for r in self.history]
        return float(min(ratios)), float(max(ratios))

    def refusal(self, spec, mat_name: str) -> ModelError:
        """The error of a target ratio beyond reach, with the reachable range and a hint."""
        law, rng = spec.law, float(spec.range)
        reachable, r_t = self.reachable(), self.r_t
        lo_q, hi_q = self.bounds
        pts = ", ".join(f"{r['ucs_over_bts']:.3g} at c/sigma_t = {r['ratio_c_t']:.3g}"
                        for r in sorted(self.history, key=lambda r: r["ratio_c_t"]))
        where = (f"bonds.law: {law}, bonds.range: {rng:g}"
                 + (f", bonds.friction_angle: {spec.friction_angle:g}"
                    if law != "contact" else ""))
        if r_t > reachable[1]:
            hint = ("a higher ratio needs "
                    + ("bonds.law: flat_joint (or auto) or "
                       if law != "flat_joint" else "")
                    + "a larger bonds.range (docs/bond_laws.md: the contact law at range "
                    "1.0 reaches UCS/BTS about 9, mohr_coulomb at range 1.8 about 14, "
                    "flat_joint about 12 at range 1.0 and 22 at 1.2, with nu 0.2)")
        else:
            hint = "a lower ratio needs a smaller bonds.range or the contact law"
        err = ModelError(
            f"materials.{mat_name}.strength: the target UCS/BTS = {r_t:.3g} "
            f"({self.ucs_t:.4g} / {self.bts_t:.4g} Pa) is beyond what subdomain "
            f"{self.subdomain!r} "
            f"reaches with {where}: UCS/BTS from {reachable[0]:.3g} to "
            f"{reachable[1]:.3g} over c/sigma_t in [{lo_q:g}, {hi_q:g}] ({pts}; width "
            f"{self.width:g} diameters, seeds {list(self.seeds)}); {hint}")
        err.history, err.reachable = self.history, reachable
        return err

    def size_check(self, result: StrengthCalibration) -> dict:
        """UCS and Brazilian strength of the found bonds at twice the width (first seed),
        against that seed's values at the calibration width; a note either way."""
        mm = load_model(self.m, {f"{self.prefix}.tensile_strength": result.tensile_strength,
                                 f"{self.prefix}.shear_strength": result.shear_strength})
        seed, wide = self.seeds[0], 2.0 * self.width
        args = [(test, mm, self.subdomain, wide, seed, self.threads)
                for test in ("ucs", "brazilian")]
        outs = self.run_tests(args)
        self.runs += sum(o["runs"] for o in outs)
        self.notes += [n for o in outs for n in o["notes"]]
        base = {"ucs": result.achieved["ucs"]["values"][0],
                "tensile": result.achieved["tensile"]["values"][0]}
        got = {"ucs": outs[0]["peak"], "tensile": outs[1]["peak"]}
        change = {k: got[k] / base[k] - 1.0 for k in got}
        ok = all(abs(v) <= SIZE_CHECK_LIMIT for v in change.values())
        self.notes.append(
            f"size check, seed {seed}: a specimen of {wide:g} diameters reads UCS "
            f"{100 * change['ucs']:+.1f}%, BTS {100 * change['tensile']:+.1f}% from "
            f"{self.width:g} diameters: " + ("representative (within "
                                               f"{100 * SIZE_CHECK_LIMIT:g}%)" if ok else
                                               "not representative; a wider specimen "
                                               "(the strength block's width) is needed"))
        return {"width": wide, "seed": seed, "ucs": got["ucs"], "tensile": got["tensile"],
                "ucs_change": change["ucs"], "tensile_change": change["tensile"],
                "limit": SIZE_CHECK_LIMIT, "representative": ok,
                "statuses": [o["status"] for o in outs]}

    def result(self, spec, mat_name: str, block, t_start: float) -> StrengthCalibration:
        """The best evaluation as a :class:`StrengthCalibration`."""
        law, rng = spec.law, float(spec.range)
        best = min(self.history, key=lambda r: max(abs(r["ucs"]["error"]),
                                                   abs(r["tensile"]["error"])))
        s_best, c_best = best["sigma_t"], best["c"]
        bonds = {"law": law, "range": rng, "tensile_strength": float(f"{s_best:.4g}"),
                 "shear_strength": float(f"{c_best:.4g}")}
        if law != "contact":
            bonds["friction_angle"] = float(spec.friction_angle)
        if law == "flat_joint":
            bonds["elements"] = int(spec.elements)
            bonds["width"] = float(spec.width)
        if not self.met(best):
            self.notes.append(f"not converged within {self.max_evaluations} evaluations: the "
                              f"best is {100 * best['ucs']['error']:+.1f}% (UCS), "
                              f"{100 * best['tensile']['error']:+.1f}% (BTS)")
        return StrengthCalibration(
            subdomain=self.subdomain, material=mat_name, law=law, range=rng,
            target={"ucs": self.ucs_t, "tensile": self.bts_t, "ratio": self.r_t,
                    "friction_angle": None if block is None else block.friction_angle},
            achieved={"ucs": best["ucs"], "tensile": best["tensile"],
                      "ratio": best["ucs_over_bts"], "E": best["E"], "nu": best["nu"]},
            tensile_strength=s_best, shear_strength=c_best, ratio=best["ratio_c_t"],
            converged=self.met(best), evaluations=len(self.history), lab_runs=self.runs,
            seconds=_time.perf_counter() - t_start, reachable=self.reachable(),
            tolerance=float(self.tolerance), seeds=self.seeds, width=float(self.width),
            history=self.history, bonds=bonds, notes=self.notes)
