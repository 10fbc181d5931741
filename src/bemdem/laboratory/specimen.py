"""Lab specimens cut from a model's bonded material.

A specimen takes a ``dem`` or ``dem_fem`` subdomain's material (E, nu, density), packing
kind and radii, bonds (stiffnesses, ``auto`` calibrated exactly as the model would,
strengths, friction), damping and time step, and fills a new region with them: a 1:2
(width:height) rectangle for the ``ucs``, ``tension`` and ``biaxial`` tests, a disc for the
``brazilian`` test.  The specimen is built as a one-subdomain ``type: dem`` model through
the model builder (:func:`bemdem.model.build_dem.build_dem`), so that packing, bonding and
calibration are those of a model run.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bemdem.dem.measure import packing_fraction
from bemdem.errors import ModelError
from bemdem.model.build_dem import DemSetup, build_dem
from bemdem.model.load import load_model
from bemdem.model.schema import DemFemSubdomain, DemSubdomain, Model

__all__ = ["TESTS", "Specimen", "build_specimen", "source_part"]

#: the laboratory tests
TESTS = ("ucs", "brazilian", "tension", "biaxial")

#: name of the specimen's subdomain in the specimen model
SPECIMEN = "specimen"


@dataclass
class Specimen:
    """A built specimen.

    Attributes
    ----------
    test : the test it is cut for
    setup : the built DEM subdomain (discs, bonds, simulation, edges)
    model : the one-subdomain specimen model it was built from
    shape : ``"rectangle"`` or ``"disc"``
    width, height : m (the disc: its diameter, twice)
    diameter : mean particle diameter, m
    source : name of the subdomain the material comes from
    notes : builder's notes (a square lattice's radius fitted to whole columns, ...)
    """

    test: str
    setup: DemSetup
    model: Model
    shape: str
    width: float
    height: float
    diameter: float
    source: str
    notes: list[str] = field(default_factory=list)

    @property
    def sim(self):
        """The specimen's :class:`~bemdem.dem.simulation.Simulation`."""
        return self.setup.sim

    def summary(self) -> dict:
        """Discs, bonds, size, packing fraction and mean coordination (for ``lab.json``)."""
        s = self.setup
        d = s.sim.discs
        cal = s.calibration
        law = s.sim.law
        return {
            "source": self.source,
            "shape": self.shape,
            "width": self.width,
            "height": self.height,
            "thickness": float(d.thickness),
            "discs": int(d.n),
            "bonds": int(s.sim.bonds.n),
            "packing": s.spec.packing.kind,
            "mean_diameter": self.diameter,
            "width_in_diameters": self.width / self.diameter,
            "packing_fraction": packing_fraction(d.x0, d.radius),
            "coordination": float(s.coordination),
            "kn": float(law.kn),
            "kt": float(law.kt),
            "calibration": None if cal is None else {
                "method": cal.method, "E": cal.achieved[0], "nu": cal.achieved[1]},
            "time_step": float(s.sim.dt),
            "notes": list(self.notes),
        }


def source_part(model: Model, subdomain: str):
    """The material name and the ``(packing, bonds, damping, time_step)`` specs of a
    ``dem`` or ``dem_fem`` subdomain.

    Raises
    ------
    ModelError
        Naming the option when the subdomain is missing or of another type.
    """
    subs = model.subdomains
    if subdomain not in subs:
        dem = sorted(k for k, v in subs.items() if isinstance(v, DemSubdomain | DemFemSubdomain))
        raise ModelError(f"--subdomain: no subdomain {subdomain!r} in model {model.name!r} "
                         f"(its dem and dem_fem subdomains: {', '.join(dem) or 'none'})")
    spec = subs[subdomain]
    if isinstance(spec, DemSubdomain):
        part = spec
    elif isinstance(spec, DemFemSubdomain):
        part = spec.dem
    else:
        raise ModelError(f"--subdomain: {subdomain!r} is a {spec.type} subdomain; the lab "
                         "needs a dem or dem_fem subdomain (bonded discs)")
    return spec.material, part.packing, part.bonds, part.damping, spec.time_step


def _mean_diameter(packing) -> float:
    if packing.kind == "random":
        return float(packing.r_min + packing.r_max)
    return 2.0 * float(packing.radius)


def build_specimen(model: Model, subdomain: str, test: str, width: float = 30.0,
                   seed: int | None = None, confinement: float = 0.0) -> Specimen:
    """Cut a specimen for ``test`` from subdomain ``subdomain`` of ``model``.

    Parameters
    ----------
    model : Model
        The source model (its ``plane``, ``thickness`` and materials are kept).
    subdomain : str
        A ``dem`` or ``dem_fem`` subdomain.
    test : {"ucs", "brazilian", "tension", "biaxial"}
    width : float
        Specimen width (the disc's diameter for ``brazilian``) in mean particle diameters
        (``2 r`` for a lattice, ``r_min + r_max`` for a random packing); the rectangle is
        twice as high, its lower-left corner at the origin; the disc is centred there.
    seed : int, optional
        Random packing seed (default: the subdomain's).
    confinement : float
        Biaxial test: pressure (Pa, > 0 compressive) applied to all four edges by
        tributary length, ``F_i = p l_i t`` (the hydrostatic phase; the platens then
        take over the top and bottom).

    Returns
    -------
    Specimen
    """
    if test not in TESTS:
        raise ModelError(f"TEST: unknown test {test!r}; choose one of {', '.join(TESTS)}")
    if not (np.isfinite(width) and width > 0):
        raise ModelError(f"--width: must be a positive number of particle diameters "
                         f"(got {width:g})")
    material, packing, bonds, damping, time_step = source_part(model, subdomain)
    pk = packing.model_dump(mode="json")
    if seed is not None:
        pk["seed"] = int(seed)
    dia = _mean_diameter(packing)
    w = float(width) * dia
    if test == "brazilian":
        region = {"annulus": {"center": [0.0, 0.0], "inner": 0.0, "outer": 0.5 * w},
                  "names": ["inner", "outer"]}
        shape, h = "disc", w
    else:
        region = {"polygon": [[0.0, 0.0], [w, 0.0], [w, 2 * w], [0.0, 2 * w]],
                  "names": ["base", "right", "top", "left"]}
        shape, h = "rectangle", 2 * w
    conditions = []
    if test == "biaxial" and confinement > 0:
        conditions = [{"on": e, "pressure": float(confinement)}
                      for e in ("base", "right", "top", "left")]
    src = model.model_dump(mode="json")
    data = {
        "name": f"{model.name}-lab-{test}",
        "plane": src["plane"],
        "thickness": src["thickness"],
        "materials": {material: src["materials"][material]},
        "subdomains": {SPECIMEN: {
            "type": "dem",
            "material": material,
            "region": region,
            "packing": pk,
            "bonds": bonds.model_dump(mode="json"),
            "damping": damping.model_dump(mode="json"),
            "time_step": time_step.model_dump(mode="json"),
            "conditions": conditions,
        }},
        "output": {"vtk": False, "figures": False, "field": False},
    }
    try:
        spec_model = load_model(data)
        setup = build_dem(spec_model, SPECIMEN)
    except ModelError as exc:
        raise ModelError(f"specimen from subdomain {subdomain!r}: {exc}") from None
    return Specimen(test, setup, spec_model, shape, w, h, dia, subdomain, list(setup.notes))
