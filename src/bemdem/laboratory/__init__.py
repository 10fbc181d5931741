"""The virtual laboratory: standard rock tests on a model's bonded material.

``run_lab(test, model, subdomain)`` cuts a specimen (a 1:2 rectangle, or a disc for the
Brazilian test) from a ``dem`` or ``dem_fem`` subdomain's material, packing and bonds,
loads it with rigid platens at a quasi-static constant velocity past its peak, and
returns a :class:`LabResult`: the stress-strain curve, the strength, E and nu from the
elastic part, the crack initiation stress, broken bonds by mode, and the platens'
agreement (the loading-rate check).  Tests: ``ucs``, ``brazilian``, ``tension``,
``biaxial``.

    from bemdem.laboratory import run_lab

    res = run_lab("ucs", "my_model.yaml", "rock", width=30)
    res.summary["peak_stress"], res.E, res.nu
    res.curve            # pandas DataFrame (lab.csv)

``calibrate_strengths(model, subdomain)`` finds the bonds' tensile and shear strengths
whose UCS and Brazilian strength match the material's ``strength`` targets
(:mod:`bemdem.laboratory.calibrate`).
"""

from bemdem.laboratory.auto import Resolved, resolve_strengths
from bemdem.laboratory.calibrate import StrengthCalibration, calibrate_strengths
from bemdem.laboratory.envelope import (
    Envelope,
    fit_hoek_brown,
    fit_mohr_coulomb,
    strength_envelope,
)
from bemdem.laboratory.procedure import COLUMNS, LabResult, run_lab
from bemdem.laboratory.specimen import TESTS, Specimen, build_specimen

__all__ = ["COLUMNS", "Envelope", "LabResult", "Resolved", "Specimen", "StrengthCalibration",
           "TESTS", "build_specimen", "calibrate_strengths", "fit_hoek_brown",
           "fit_mohr_coulomb", "resolve_strengths", "run_lab", "strength_envelope"]
