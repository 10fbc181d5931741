"""Pydantic schema of the YAML model file.

Every model forbids unknown keys. Lengths are in metres, stresses and moduli in pascals,
tension is positive. Checks that need more than one field (a material's Poisson ratio
against ``plane``, a subdomain's material, condition names, interfaces) are raised as
pydantic validation errors located at the offending key, so that
:func:`bemdem.model.load.load_model` reports them like any other key error.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from typing import Annotated, Any, ClassVar, Literal, Union

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic.types import AllowInfNan
from pydantic_core import InitErrorDetails, PydanticCustomError

__all__ = [
    "Number",
    "Point",
    "Material",
    "StrengthSpec",
    "InsituStress",
    "PolygonCurve",
    "CircleSpec",
    "CircleCurve",
    "Curve",
    "Condition",
    "BemSubdomain",
    "DemFemSubdomain",
    "Subdomain",
    "Interface",
    "Probe",
    "Output",
    "KirschReference",
    "LameReference",
    "Reference",
    "Model",
    "CHECK_ERROR_TYPE",
]

#: Most particle VTK snapshots a DEM or DEM/FEM subdomain may ask for.
MAX_SNAPSHOTS = 1000

#: pydantic error type of the cross-field checks written here.
CHECK_ERROR_TYPE = "bemdem_check"

_NAME_RE = re.compile(r"^[A-Za-z0-9._-]+$")


def _reject_bool(value: Any) -> Any:
    # YAML turns `yes`/`true` into bools, and pydantic would quietly read them as 1.0 / 0.0.
    if isinstance(value, bool):
        raise ValueError("expected a number, not a boolean")
    return value


#: A finite float; ints and numeric strings such as ``"1e9"`` are accepted, booleans are not.
Number = Annotated[float, BeforeValidator(_reject_bool), AllowInfNan(False)]

#: A point ``(x, y)`` in metres.
Point = tuple[Number, Number]


def _problem(loc: tuple[str | int, ...], message: str, value: Any) -> InitErrorDetails:
    return InitErrorDetails(
        type=PydanticCustomError(CHECK_ERROR_TYPE, "{detail}", {"detail": message}),
        loc=loc,
        input=value,
    )


def _raise_problems(title: str, problems: list[InitErrorDetails]) -> None:
    # A ValidationError raised inside a validator is merged into the outer one with its
    # locations prefixed, so each problem is reported at its own key.
    if problems:
        raise ValidationError.from_exception_data(title, problems)


def _on_key(data: Any) -> Any:
    # YAML 1.1 (PyYAML's safe_load) reads the bare key `on` as the boolean True.
    if isinstance(data, dict) and True in data and "on" not in data:
        data = {("on" if k is True else k): v for k, v in data.items()}
    return data


def _join(names: Iterable[str]) -> str:
    names = sorted(names)
    return ", ".join(repr(n) for n in names) if names else "(none)"


class _Strict(BaseModel):
    """Base of every schema model: unknown keys are rejected."""

    model_config = ConfigDict(extra="forbid")


# --------------------------------------------------------------------------- materials


class StrengthSpec(_Strict):
    """A rock's measured strengths: the targets of the bonds' strength calibration
    (:func:`bemdem.laboratory.calibrate_strengths`), which finds the bonds'
    ``tensile_strength`` and ``shear_strength`` whose virtual laboratory UCS and
    Brazilian strength match them.  ``tensile`` is the Brazilian (indirect) tensile
    strength, the test the calibration runs, not the direct tension."""

    ucs: Number = Field(gt=0, description="Unconfined compressive strength, Pa (> 0).")
    tensile: Number = Field(
        gt=0, description="Brazilian tensile strength, Pa (> 0, below ucs).")
    friction_angle: Number | None = Field(
        default=None, gt=0, lt=90,
        description="Macroscopic friction angle, degrees (0 to 90), optional; recorded, "
        "not yet calibrated.")
    seeds: int = Field(
        default=3, ge=1, le=20,
        description="Packing seeds the calibration of `auto` bonds averages over.")
    width: Number = Field(
        default=20.0, ge=4.0,
        description="Width of the calibration's specimens, in mean particle diameters.")
    tolerance: Number = Field(
        default=0.05, gt=0.0, lt=1.0,
        description="Largest relative error of the calibrated UCS and Brazilian strength.")

    @model_validator(mode="after")
    def _ordered(self) -> StrengthSpec:
        if not self.tensile < self.ucs:
            _raise_problems("StrengthSpec", [_problem(
                ("tensile",), f"must be below ucs ({self.ucs:g} Pa): rock is weaker in "
                "tension", self.tensile)])
        return self


class Material(_Strict):
    """Linear elastic isotropic material.

    The admissible range of ``nu`` depends on ``Model.plane`` and is checked by
    :class:`Model`: ``-1 < nu < 0.5`` in plane strain, ``-1 < nu <= 0.5`` in plane stress.
    ``strength`` (optional) holds the rock's UCS and Brazilian tensile strength, Pa, the
    targets of :func:`bemdem.laboratory.calibrate_strengths`.
    """

    E: Number = Field(gt=0, description="Young's modulus in Pa (> 0).")
    nu: Number = Field(description="Poisson's ratio (range depends on `plane`).")
    density: Number | None = Field(
        default=None, gt=0, description="Mass density in kg/m^3 (> 0), optional."
    )
    strength: StrengthSpec | None = Field(
        default=None, description="Strength targets {ucs, tensile (Brazilian), "
        "friction_angle}: Pa, Pa, degrees; optional.")


class InsituStress(_Strict):
    """Uniform initial (far-field) stress, tension positive, in Pa."""

    sxx: Number = Field(default=0.0, description="Initial normal stress sigma_xx in Pa.")
    syy: Number = Field(default=0.0, description="Initial normal stress sigma_yy in Pa.")
    sxy: Number = Field(default=0.0, description="Initial shear stress sigma_xy in Pa.")


# --------------------------------------------------------------------------- boundary


class PolygonCurve(_Strict):
    """Closed polygonal boundary curve.

    Edge ``k`` runs from vertex ``k`` to vertex ``k + 1``; the closing edge (last vertex
    back to the first) is the last edge, so a polygon of ``n`` vertices has ``n`` edges.
    Use :meth:`edge_names` rather than ``names``/``name`` to get the name of each edge.
    """

    polygon: list[Point] = Field(
        min_length=3, description="Vertices [x, y] in m; closed automatically (>= 3)."
    )
    names: list[str] | None = Field(
        default=None, description="One name per edge (edge k from vertex k to k+1)."
    )
    name: str | None = Field(default=None, description="One name for all edges.")
    element: Literal["quadratic", "linear"] = Field(
        default="quadratic", description="Boundary element type."
    )
    size: Number | None = Field(
        default=None, gt=0, description="Target element length in m (None: builder chooses)."
    )

    default_name: ClassVar[str] = "boundary"

    @model_validator(mode="after")
    def _check(self) -> PolygonCurve:
        problems: list[InitErrorDetails] = []
        n = len(self.polygon)
        if self.names is not None and self.name is not None:
            problems.append(
                _problem(
                    ("names",),
                    "give either `names` (one per edge) or `name` (all edges), not both",
                    self.names,
                )
            )
        elif self.names is not None and len(self.names) != n:
            problems.append(
                _problem(
                    ("names",),
                    f"needs one name per edge: the polygon has {n} edges "
                    f"but {len(self.names)} names are given",
                    self.names,
                )
            )
        if self.polygon[0] == self.polygon[-1]:
            problems.append(
                _problem(
                    ("polygon", n - 1),
                    "the last vertex repeats the first; polygons are closed automatically, "
                    "drop the last vertex",
                    list(self.polygon[-1]),
                )
            )
        else:
            for k in range(n - 1):
                if self.polygon[k] == self.polygon[k + 1]:
                    problems.append(
                        _problem(
                            ("polygon", k + 1),
                            f"vertex {k + 1} repeats vertex {k} (zero-length edge)",
                            list(self.polygon[k + 1]),
                        )
                    )
        for k, edge_name in enumerate(self.names or []):
            if not edge_name:
                problems.append(_problem(("names", k), "edge names must not be empty", edge_name))
        if self.name is not None and not self.name:
            problems.append(_problem(("name",), "must not be empty", self.name))
        _raise_problems("PolygonCurve", problems)
        return self

    def edge_names(self) -> list[str]:
        """Name of each edge, in edge order.

        Returns
        -------
        list of str
            ``len(polygon)`` names; from ``names``, else ``name`` repeated, else
            ``"boundary"`` repeated.
        """
        if self.names is not None:
            return list(self.names)
        return [self.name or self.default_name] * len(self.polygon)


class CircleSpec(_Strict):
    """Centre and radius of a circular boundary curve."""

    center: Point = Field(description="Centre [x, y] in m.")
    radius: Number = Field(gt=0, description="Radius in m (> 0).")


class CircleCurve(_Strict):
    """Circular boundary curve, one named edge."""

    circle: CircleSpec = Field(description="Centre and radius of the circle.")
    name: str = Field(default="circle", min_length=1, description="Name of the circle's edge.")
    element: Literal["quadratic", "linear"] = Field(
        default="quadratic", description="Boundary element type."
    )
    size: Number | None = Field(
        default=None, gt=0, description="Target element length in m (None: builder chooses)."
    )

    def edge_names(self) -> list[str]:
        """Name of the single edge, as a one-element list (same API as PolygonCurve).

        Returns
        -------
        list of str
            ``[name]``.
        """
        return [self.name]


def _curve_kind(value: Any) -> str | None:
    if isinstance(value, PolygonCurve):
        return "polygon"
    if isinstance(value, CircleCurve):
        return "circle"
    if isinstance(value, dict):
        kinds = [k for k in ("polygon", "circle") if k in value]
        if len(kinds) == 1:
            return kinds[0]
    return None


#: A boundary curve, told apart by its ``polygon`` or ``circle`` key.
Curve = Annotated[
    Union[Annotated[PolygonCurve, Tag("polygon")], Annotated[CircleCurve, Tag("circle")]],  # noqa: UP007
    Discriminator(
        _curve_kind,
        custom_error_type="curve_kind",
        custom_error_message="a boundary curve needs exactly one of the keys `polygon` or `circle`",
    ),
]


# --------------------------------------------------------------------------- conditions


class Condition(_Strict):
    """Boundary condition on every edge carrying the name ``on``.

    Exactly one of ``traction``, ``displacement`` and ``pressure`` is given. A
    displacement component that is ``None`` is left free.
    """

    on: str = Field(description="Edge name the condition applies to.")
    traction: tuple[Number, Number] | None = Field(
        default=None, description="Prescribed traction [tx, ty] in Pa."
    )
    displacement: tuple[Number | None, Number | None] | None = Field(
        default=None, description="Prescribed displacement [ux, uy] in m; null = free."
    )
    pressure: Number | None = Field(
        default=None, description="Normal pressure in Pa, positive pushing into the region."
    )

    KINDS: ClassVar[tuple[str, ...]] = ("traction", "displacement", "pressure")

    @model_validator(mode="before")
    @classmethod
    def _fix_on(cls, data: Any) -> Any:
        return _on_key(data)

    @model_validator(mode="after")
    def _check(self) -> Condition:
        given = [k for k in self.KINDS if getattr(self, k) is not None]
        problems: list[InitErrorDetails] = []
        if not given:
            problems.append(
                _problem((), "needs exactly one of `traction`, `displacement`, `pressure`", self)
            )
        elif len(given) > 1:
            problems.append(
                _problem(
                    (given[1],),
                    f"give exactly one of `traction`, `displacement`, `pressure` "
                    f"(found {', '.join(given)})",
                    getattr(self, given[1]),
                )
            )
        if self.displacement is not None and all(c is None for c in self.displacement):
            problems.append(
                _problem(
                    ("displacement",),
                    "both components are null: give at least one, or drop the condition",
                    list(self.displacement),
                )
            )
        _raise_problems("Condition", problems)
        return self

    @property
    def kind(self) -> Literal["traction", "displacement", "pressure"]:
        """Which of ``traction``, ``displacement``, ``pressure`` this condition prescribes."""
        for k in self.KINDS:
            if getattr(self, k) is not None:
                return k  # type: ignore[return-value]
        raise AssertionError("validated Condition without a kind")  # pragma: no cover


# --------------------------------------------------------------------------- subdomains


def _duplicate_conditions(conditions, names) -> list[InitErrorDetails]:
    """A problem for every second displacement, or second traction or pressure, on one edge
    name (of ``names``): an edge takes at most one of each, as a BEM edge does."""
    problems: list[InitErrorDetails] = []
    displacement_at: dict[str, int] = {}
    load_at: dict[str, int] = {}
    for k, cond in enumerate(conditions):
        if cond.on not in names:
            continue
        seen = displacement_at if cond.kind == "displacement" else load_at
        what = "a displacement" if cond.kind == "displacement" else "a traction or pressure"
        if cond.on in seen:
            problems.append(
                _problem(
                    ("conditions", k, "on"),
                    f"edge name {cond.on!r} already has {what} condition "
                    f"(conditions.{seen[cond.on]})",
                    cond.on,
                )
            )
        else:
            seen[cond.on] = k
    return problems



class BemSubdomain(_Strict):
    """Boundary element region bounded by closed curves.

    Conditions refer to edge names; each edge name takes at most one displacement
    condition and at most one of traction / pressure (a displacement with a null
    component may be combined with a traction or pressure on the same name).
    """

    type: Literal["bem"] = Field(description="Subdomain type.")
    region: Literal["finite", "infinite"] = Field(
        default="finite",
        description="finite: the region inside the curves; infinite: the region outside.",
    )
    material: str = Field(description="Key of `materials`.")
    boundary: list[Curve] = Field(
        min_length=1, description="Closed boundary curves (a single mapping is accepted)."
    )
    conditions: list[Condition] = Field(
        default_factory=list, description="Boundary conditions by edge name."
    )

    @field_validator("conditions", mode="before")
    @classmethod
    def _null_conditions(cls, value: Any) -> Any:
        return [] if value is None else value

    @field_validator("boundary", mode="before")
    @classmethod
    def _wrap_single(cls, value: Any) -> Any:
        return [value] if isinstance(value, dict) else value

    @model_validator(mode="after")
    def _check(self) -> BemSubdomain:
        names = self.edge_names()
        problems = [_problem(("conditions", k, "on"),
                             f"no edge named {c.on!r} in this subdomain; edge names: "
                             f"{_join(names)}", c.on)
                    for k, c in enumerate(self.conditions) if c.on not in names]
        problems += _duplicate_conditions(self.conditions, names)
        _raise_problems("BemSubdomain", problems)
        return self

    def bonds_spec(self) -> None:
        """A BEM region has no bonds."""
        return None

    def edge_names(self) -> set[str]:
        """All edge names over the subdomain's curves.

        Returns
        -------
        set of str
        """
        return {n for curve in self.boundary for n in curve.edge_names()}


# --------------------------------------------------------------------------- DEM subdomain


def _unknown_edges(conditions, names, what: str) -> list[InitErrorDetails]:
    """A problem for every condition ``on`` an edge not in ``names`` ("{what} named ...")."""
    return [_problem(("conditions", k, "on"),
                     f"{what} named {c.on!r}; edge names: {_join(sorted(names))}", c.on)
            for k, c in enumerate(conditions) if c.on not in names]


class AnnulusSpec(_Strict):
    """An annulus (a disc when ``inner`` is 0)."""

    center: Point = Field(default=(0.0, 0.0), description="Centre [x, y] in m.")
    inner: Number = Field(ge=0, description="Inner radius in m (>= 0).")
    outer: Number = Field(gt=0, description="Outer radius in m (> inner).")

    @model_validator(mode="after")
    def _check(self) -> AnnulusSpec:
        if not self.outer > self.inner:
            _raise_problems("AnnulusSpec", [_problem(("outer",), "must exceed `inner`",
                                                     self.outer)])
        return self


class DemRegionSpec(_Strict):
    """The region filled with discs: a polygon (optionally with polygonal holes) or an
    annulus; its edges are named for the conditions (polygon: one name per edge, or one
    for all; annulus: [inner, outer])."""

    polygon: list[Point] | None = Field(default=None, min_length=3, description="Vertices.")
    holes: list[list[Point]] = Field(default_factory=list, description="Polygonal holes.")
    annulus: AnnulusSpec | None = Field(default=None, description="Annulus instead.")
    names: list[str] | None = Field(default=None, description="Edge names.")
    name: str | None = Field(default=None, description="One name for every edge.")

    @model_validator(mode="after")
    def _check(self) -> DemRegionSpec:
        problems: list[InitErrorDetails] = []
        if (self.polygon is None) == (self.annulus is None):
            problems.append(_problem((), "give exactly one of `polygon` and `annulus`", None))
        elif self.names is not None:
            want = len(self.polygon) if self.polygon is not None else 2
            if len(self.names) != want:
                problems.append(_problem(("names",), f"needs {want} names", self.names))
        _raise_problems("DemRegionSpec", problems)
        return self

    def edge_names(self) -> list[str]:
        """Names per polygon edge (holes' edges are named ``hole``), or [inner, outer]."""
        n = len(self.polygon) if self.polygon is not None else 2
        if self.names is not None:
            names = list(self.names)
        else:
            names = [self.name or "boundary"] * n
        if self.polygon is not None and self.holes:
            names.append("hole")
        return names


class PackingSpec(_Strict):
    """How the region is filled: a lattice of equal discs or a dense random packing."""

    kind: Literal["square", "hexagonal", "random"] = Field(
        default="hexagonal", description="Packing kind."
    )
    radius: Number | None = Field(default=None, gt=0, description="Disc radius (lattices), m.")
    r_min: Number | None = Field(default=None, gt=0, description="Random: smallest radius, m.")
    r_max: Number | None = Field(default=None, gt=0, description="Random: largest radius, m.")
    seed: int = Field(default=0, description="Random: seed (same seed, same packing).")
    generator: Literal["front", "compaction"] = Field(
        default="front",
        description="Random: the advancing front grown from the region's deepest point "
        "(front) or a compaction by radius expansion in a periodic box, isotropic and "
        "homogeneous (compaction); docs/packings.md.")

    @model_validator(mode="after")
    def _check(self) -> PackingSpec:
        problems: list[InitErrorDetails] = []
        if self.kind != "random" and self.generator != "front":
            problems.append(_problem(
                ("generator",), f"applies to random packings only (a {self.kind} lattice "
                "has no generator; remove `generator` or use kind: random)", self.generator))
        if self.kind == "random":
            if self.r_min is None or self.r_max is None:
                problems.append(_problem((), "a random packing needs `r_min` and `r_max`", None))
            elif self.r_min > self.r_max:
                problems.append(_problem(("r_min",), "must not exceed `r_max`", self.r_min))
        elif self.radius is None:
            problems.append(_problem(("radius",), f"a {self.kind} lattice needs `radius`", None))
        _raise_problems("PackingSpec", problems)
        return self


class BondSpec(_Strict):
    """Bond springs, law and strengths.  ``auto`` stiffnesses are calibrated to the
    material's E and nu; strengths are stresses over each bond's own section
    ``2 min(r_i, r_j) t``; null never breaks.  ``law: contact`` is Onate & Rojek's bond
    (2004): broken when ``f_n > sigma_t A`` or ``|f_t| > tau A``; ``law: mohr_coulomb``
    adds the bond friction angle, ``|f_t| > tau A + tan(phi_b) max(-f_n, 0)``
    (Scholtès & Donzé 2013); ``law: flat_joint`` cuts each bond's face into ``elements``
    that carry force and moment and break one by one by the Mohr-Coulomb criterion,
    broken faces still resisting closure (Potyondy 2012)."""

    law: Literal["contact", "mohr_coulomb", "flat_joint", "auto"] = Field(
        default="contact",
        description="Bond law: contact, mohr_coulomb, flat_joint, or auto (the simplest "
        "that reaches the material's strength).")
    elements: int = Field(
        default=4, ge=1, le=16,
        description="Elements per bond face (law: flat_joint).")
    width: Number = Field(
        default=1.0, gt=0.0, le=3.0,
        description="Face width over the smaller disc's diameter (law: flat_joint).")

    kn: Number | Literal["auto"] = Field(default="auto", description="Normal stiffness, N/m.")
    kt: Number | Literal["auto"] = Field(default="auto", description="Tangential, N/m.")
    tensile_strength: Number | Literal["auto"] | None = Field(
        default=None, description="Pa, null (never breaks) or auto (calibrated to the "
        "material's strength).")
    shear_strength: Number | Literal["auto"] | None = Field(
        default=None, description="Pa, null (never breaks) or auto (calibrated to the "
        "material's strength).")
    friction: Number = Field(default=0.5, ge=0, description="Coulomb coefficient.")
    tolerance: Number | None = Field(
        default=None, ge=0,
        description="Bond pairs with a gap up to this, m (default 5% of the smallest radius).",
    )
    range: Number = Field(
        default=1.0, ge=1.0, le=2.0,
        description="Interaction range: also bond pairs closer than range (r_i + r_j).")
    friction_angle: Number = Field(
        default=0.0, ge=0.0, lt=90.0,
        description="Bond friction angle phi_b, degrees (mohr_coulomb, flat_joint).")
    strength_scatter: Number = Field(
        default=0.0, ge=0.0, lt=1.0,
        description="Coefficient of variation of the bonds' strengths (Weibull).")
    strength_seed: int = Field(default=0, ge=0, description="Seed of the strength scatter.")

    @model_validator(mode="after")
    def _law_keys(self) -> BondSpec:
        if self.law == "contact" and self.friction_angle != 0:
            _raise_problems("BondSpec", [_problem(
                ("friction_angle",), "needs law: mohr_coulomb or flat_joint (the contact "
                "law's shear strength does not depend on the normal force)",
                self.friction_angle)])
        for key, default in (("elements", 4), ("width", 1.0)):
            if self.law != "flat_joint" and getattr(self, key) != default:
                _raise_problems("BondSpec", [_problem(
                    (key,), "needs law: flat_joint (the other laws' bonds have no face)",
                    getattr(self, key))])
        return self

    @field_validator("kn", "kt")
    @classmethod
    def _positive(cls, value: Any) -> Any:
        if value != "auto" and not value > 0:
            raise ValueError("must be positive or `auto`")
        return value

    @field_validator("tensile_strength", "shear_strength")
    @classmethod
    def _strength(cls, value: Any) -> Any:
        if value is not None and value != "auto" and not value > 0:
            raise ValueError("must be positive, null or `auto`")
        return value

    @property
    def calibrated(self) -> bool:
        """Whether the law or a strength is ``auto`` (calibrated to the material's
        strength by the laboratory before a run)."""
        return "auto" in (self.law, self.tensile_strength, self.shear_strength)


class DampingSpec(_Strict):
    """local: Cundall's non-viscous damping (coefficient alpha in [0, 1)); viscous: contact
    dashpots (critical-damping ratio); none."""

    kind: Literal["local", "viscous", "none"] = Field(default="local", description="Kind.")
    coefficient: Number = Field(default=0.7, ge=0, description="alpha, or damping ratio.")


class QuasiStaticSpec(_Strict):
    """Loads ramped linearly to ``ramp`` s and held to ``total`` s (the paper's protocol),
    or, with ``tolerance``, run until the unbalanced-force ratio falls below it."""

    ramp: Number | None = Field(default=0.01, ge=0, description="Ramp time, s.")
    total: Number | None = Field(default=0.02, gt=0, description="Total time, s.")
    tolerance: Number | None = Field(default=None, gt=0, description="Equilibrium ratio.")
    max_steps: int = Field(default=2_000_000, gt=0, description="Step limit (tolerance).")

    @model_validator(mode="after")
    def _check(self) -> QuasiStaticSpec:
        if self.tolerance is None and (self.ramp is None or self.total is None
                                       or self.ramp > self.total):
            _raise_problems("QuasiStaticSpec", [_problem(
                ("ramp",), "give 0 <= ramp <= total, or a `tolerance`", self.ramp)])
        return self


class TimeStepSpec(_Strict):
    """Explicit time step: ``dt`` (refused above the critical step) or a ``safety``
    fraction of the critical step."""

    dt: Number | None = Field(default=None, gt=0, description="Time step, s.")
    safety: Number = Field(default=0.8, gt=0, le=1, description="Fraction of dt_crit.")


class DemSubdomain(_Strict):
    """A region of bonded discs, solved alone by explicit dynamics to quasi-static
    equilibrium (paper section 3)."""

    type: Literal["dem"] = Field(description="Subdomain type.")
    material: str = Field(description="Key of `materials` (E, nu targets; density).")
    region: DemRegionSpec = Field(description="The region the discs fill.")
    packing: PackingSpec = Field(default_factory=PackingSpec, description="Packing.")
    bonds: BondSpec = Field(default_factory=BondSpec, description="Bonds.")
    damping: DampingSpec = Field(default_factory=DampingSpec, description="Damping.")
    quasi_static: QuasiStaticSpec = Field(
        default_factory=QuasiStaticSpec, description="Load protocol."
    )
    time_step: TimeStepSpec = Field(default_factory=TimeStepSpec, description="Time step.")
    conditions: list[Condition] = Field(
        default_factory=list,
        description="Per edge name: displacement (discs within a radius of the edge), "
        "traction or pressure (forces on those discs, by tributary length).",
    )
    snapshots: int = Field(default=1, ge=1, le=MAX_SNAPSHOTS,
                           description="VTK snapshots over the run (at most 1000).")

    @model_validator(mode="after")
    def _check(self) -> DemSubdomain:
        names = self.edge_names()
        _raise_problems("DemSubdomain", _unknown_edges(self.conditions, names, "no edge")
                        + _duplicate_conditions(self.conditions, names))
        return self

    def edge_names(self) -> set[str]:
        return set(self.region.edge_names())

    def bonds_spec(self) -> BondSpec:
        """The discs' bonds."""
        return self.bonds


class DemPartSpec(_Strict):
    """The particles of a ``dem_fem`` subdomain."""

    region: DemRegionSpec = Field(description="The region the discs fill.")
    packing: PackingSpec = Field(default_factory=PackingSpec, description="Packing.")
    bonds: BondSpec = Field(default_factory=BondSpec, description="Bonds.")
    damping: DampingSpec = Field(default_factory=DampingSpec, description="Damping.")


class FemPartSpec(_Strict):
    """The FEM zone of a ``dem_fem`` subdomain: a polygon (structured for a convex
    quadrilateral), an annulus, or a mesh file read by meshio."""

    boundary: DemRegionSpec | None = Field(default=None, description="Polygon or annulus.")
    mesh: str | None = Field(default=None, description="Mesh file (meshio) instead.")
    element: Literal["quad4", "tri3"] = Field(default="quad4", description="Element kind.")
    size: Number | None = Field(default=None, gt=0, description="Element size, m.")
    edges: dict[str, list[Point]] = Field(
        default_factory=dict,
        description="Mesh file: edge name -> the two end points [a, b] of a straight edge.")

    @model_validator(mode="after")
    def _check(self) -> FemPartSpec:
        problems: list[InitErrorDetails] = []
        if (self.boundary is None) == (self.mesh is None):
            problems.append(_problem((), "give exactly one of `boundary` and `mesh`", None))
        elif self.boundary is not None and self.size is None:
            problems.append(_problem(("size",), "a meshed boundary needs an element `size`",
                                     None))
        for name, pts in self.edges.items():
            if len(pts) != 2:
                problems.append(_problem(("edges", name), "needs its two end points", pts))
        _raise_problems("FemPartSpec", problems)
        return self

    def edge_names(self) -> list[str]:
        if self.boundary is not None:
            return self.boundary.edge_names()
        return list(self.edges)


class OverlapSpec(_Strict):
    """How the particles are tied to the FEM zone where both exist (bridging domain)."""

    weighting: Literal["linear", "smooth", "none"] = Field(
        default="linear", description="DEM weight alpha across the overlap (none: unweighted).")
    constraint: Literal["lagrange", "penalty"] = Field(
        default="lagrange", description="Tie by velocity-level multipliers or a penalty.")
    penalty: Number = Field(default=1.0, gt=0, description="Penalty, in bond stiffnesses.")


class ExcavationSpec(_Strict):
    """An opening excavated in stages from the DEM region (convergence-confinement).

    The discs whose centres lie inside are removed; their action on the wall at the
    in-situ state (the forces of the bonds cut) becomes a support load, released in
    ``stages`` (the fraction of it left at each stage)."""

    circle: CircleSpec | None = Field(default=None, description="A circular opening.")
    polygon: list[Point] | None = Field(default=None, min_length=3,
                                        description="A polygonal opening (a horseshoe, say).")
    name: str = Field(default="wall", min_length=1,
                      description="Name of the opening's wall (for probes and outputs).")
    stages: list[Number] = Field(default_factory=lambda: [1.0, 0.7, 0.4, 0.1, 0.0],
                                 min_length=1,
                                 description="Support left at each stage, from 1 to 0.")
    full: bool = Field(default=True, description="The last stage leaves no support.")

    @model_validator(mode="after")
    def _check(self) -> ExcavationSpec:
        problems: list[InitErrorDetails] = []
        if (self.circle is None) == (self.polygon is None):
            problems.append(_problem((), "give exactly one of `circle` and `polygon`", None))
        st = [float(s) for s in self.stages]
        bad = [k for k, s in enumerate(st) if not 0.0 <= s <= 1.0]
        if bad:
            problems.append(_problem(("stages", bad[0]), "a support fraction lies in [0, 1]",
                                     st[bad[0]]))
        elif any(b >= a for a, b in zip(st, st[1:], strict=False)):
            problems.append(_problem(("stages",), "must decrease from stage to stage", st))
        elif self.full and st[-1] != 0.0:
            problems.append(_problem(
                ("stages",), "full excavation (`full: true`) must end at zero support; end "
                "the list with 0.0, or set `full: false` to stop with support left", st))
        _raise_problems("ExcavationSpec", problems)
        return self


class DemFemSubdomain(_Strict):
    """Bonded discs with an overlapping explicit FEM zone, one subdomain (paper 4.2)."""

    type: Literal["dem_fem"] = Field(description="Subdomain type.")
    material: str = Field(description="Key of `materials` (both parts; density needed).")
    fem: FemPartSpec = Field(description="The FEM zone.")
    dem: DemPartSpec = Field(description="The particles.")
    overlap: OverlapSpec = Field(default_factory=OverlapSpec, description="The tie.")
    quasi_static: QuasiStaticSpec = Field(
        default_factory=QuasiStaticSpec, description="Load protocol."
    )
    time_step: TimeStepSpec = Field(default_factory=TimeStepSpec, description="Time step.")
    conditions: list[Condition] = Field(
        default_factory=list,
        description="Per edge name (of either part): displacement (FE nodes on the edge, and "
        "the disc layer next to it, anchored at the edge), traction or pressure (nodal forces "
        "and disc forces by tributary length, shared by the bridging weights).",
    )
    snapshots: int = Field(default=1, ge=1, le=MAX_SNAPSHOTS,
                           description="VTK snapshots over the run (at most 1000).")
    excavation: ExcavationSpec | None = Field(
        default=None, description="An opening excavated in stages (needs an in-situ stress "
        "and an infinite BEM neighbour).")

    @model_validator(mode="after")
    def _check(self) -> DemFemSubdomain:
        names = self.edge_names()
        _raise_problems("DemFemSubdomain",
                        _unknown_edges(self.conditions, names, "neither mesh has an edge")
                        + _duplicate_conditions(self.conditions, names))
        return self

    def bonds_spec(self) -> BondSpec:
        """The discs' bonds."""
        return self.dem.bonds

    def edge_names(self) -> set[str]:
        names = set(self.fem.edge_names()) | set(self.dem.region.edge_names())
        if self.excavation is not None:
            names.add(self.excavation.name)
        return names


#: A subdomain, discriminated by ``type``.
Subdomain = Annotated[Union[BemSubdomain, DemSubdomain, DemFemSubdomain],  # noqa: UP007
                      Field(discriminator="type")]


class Interface(_Strict):
    """Bonded interface between two subdomains along the edges named ``on``."""

    between: tuple[str, str] = Field(description="The two subdomain names.")
    on: str = Field(description="Edge name shared by both subdomains.")

    @model_validator(mode="before")
    @classmethod
    def _fix_on(cls, data: Any) -> Any:
        return _on_key(data)


# --------------------------------------------------------------------------- coupling


def _reject_bool_int(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError("expected an integer, not a boolean")
    return value


#: An integer; booleans are not.
Count = Annotated[int, BeforeValidator(_reject_bool_int)]


class ConstantAccelerator(_Strict):
    """Constant under-relaxation (paper eq. 25): :class:`bemdem.coupling.Constant`."""

    type: Literal["constant"] = Field(description="Accelerator type.")
    alpha: Number = Field(gt=0, le=1, description="Relaxation factor, 0 < alpha <= 1.")


class AitkenAccelerator(_Strict):
    """Aitken's dynamic relaxation: :class:`bemdem.coupling.Aitken`."""

    type: Literal["aitken"] = Field(description="Accelerator type.")
    initial: Number = Field(default=0.5, gt=0, le=1,
                            description="First relaxation factor, 0 < initial <= 1.")
    max_omega: Number | None = Field(default=None, gt=0,
                                     description="Clip |omega| to this (> 0), or null.")


class IqnIlsAccelerator(_Strict):
    """Interface quasi-Newton, least-squares inverse Jacobian: :class:`bemdem.coupling.IQNILS`."""

    type: Literal["iqn-ils"] = Field(description="Accelerator type.")
    initial_relaxation: Number = Field(
        default=0.1, gt=0, le=1, description="Relaxation without columns, 0 < . <= 1.")
    reuse: Count = Field(default=0, ge=0, description="Load steps whose columns are kept.")
    filter_eps: Number = Field(default=1e-8, ge=0, lt=1,
                               description="QR1 filter threshold, 0 <= . < 1.")
    max_columns: Count | None = Field(default=None, ge=1,
                                      description="Most columns kept (>= 1), or null.")


#: Accelerator type -> the schema of its keys (those of the class's constructor).
ACCELERATORS: dict[str, type[_Strict]] = {
    "constant": ConstantAccelerator, "aitken": AitkenAccelerator, "iqn-ils": IqnIlsAccelerator}


def _accelerator_problems(value: dict[str, Any]) -> tuple[dict[str, Any], list]:
    """The accelerator mapping with its values checked (only the keys given), and the
    problems, located under ``coupling.accelerator``."""
    kind = value.get("type")
    types_ = ", ".join(ACCELERATORS)
    if kind is None:
        return value, [_problem(("type",), f"required key missing (one of: {types_})", value)]
    if not isinstance(kind, str) or kind not in ACCELERATORS:
        return value, [_problem(("type",), f"unknown accelerator type (one of: {types_})",
                                kind)]
    spec = ACCELERATORS[kind]
    try:
        checked = spec.model_validate(value)
    except ValidationError as exc:
        problems: list[InitErrorDetails] = []
        for err in exc.errors(include_url=False):
            if err["type"] == "extra_forbidden":
                problems.append(_problem(
                    err["loc"], f"unknown key for type {kind!r} (allowed: "
                    f"{', '.join(spec.model_fields)})", err["input"]))
            else:
                detail: InitErrorDetails = {"type": err["type"], "loc": err["loc"],
                                            "input": err["input"]}
                if err.get("ctx"):
                    detail["ctx"] = err["ctx"]
                problems.append(detail)
        return value, problems
    return checked.model_dump(exclude_unset=True), []


class CouplingSpec(_Strict):
    """The iterative coupling of the subdomains (paper section 4.3)."""

    mode: Literal["iterative", "condensed"] = Field(
        default="iterative", description="Iterate the subdomains (condensed: not yet).")
    accelerator: dict[str, Any] = Field(
        default_factory=lambda: {"type": "iqn-ils"},
        description="{type: constant, alpha} (eq. 25) | {type: aitken, initial, max_omega} | "
                    "{type: iqn-ils, initial_relaxation, reuse, filter_eps, max_columns}; "
                    "the keys are checked against the type's (ACCELERATORS).")
    beta: Number = Field(default=1.0, gt=0, le=1,
                         description="Relaxation of the interface forces (eq. 26).")
    tolerance: Number = Field(default=1.0e-4, gt=0, description="Eq. 24 tolerance.")
    max_iterations: int = Field(default=50, ge=1, description="Iteration limit.")

    @field_validator("accelerator")
    @classmethod
    def _check_accelerator(cls, value: dict[str, Any]) -> dict[str, Any]:
        # kept a mapping (the runner hands it to accelerator_from_config), checked here so
        # that a typo fails `bemdem check` at its key, not the run after the build
        checked, problems = _accelerator_problems(value)
        _raise_problems("accelerator", problems)
        return checked


# --------------------------------------------------------------------------- output


class Probe(_Strict):
    """Named set of points where results are sampled."""

    name: str = Field(min_length=1, description="Probe name (unique).")
    points: list[Point] = Field(min_length=1, description="Points [x, y] in m.")


class Output(_Strict):
    """What to write besides the summary."""

    probes: list[Probe] = Field(default_factory=list, description="Point probes.")
    vtk: bool = Field(default=True, description="Write VTK files.")
    figures: bool = Field(default=True, description="Write figures.")
    field: bool = Field(
        default=True,
        description="Sample displacement and stress on a grid over each region (VTK, figures).",
    )
    field_points: int = Field(
        default=2500, ge=100, le=1_000_000, description="About how many grid points per region."
    )
    measure_radius: Number | None = Field(
        default=None, gt=0,
        description="DEM probes: radius of the measurement circle, m (default 3 diameters).",
    )

    @model_validator(mode="after")
    def _check(self) -> Output:
        first: dict[str, int] = {}
        problems: list[InitErrorDetails] = []
        for k, probe in enumerate(self.probes):
            if probe.name in first:
                problems.append(
                    _problem(
                        ("probes", k, "name"),
                        f"duplicate probe name (also probes.{first[probe.name]})",
                        probe.name,
                    )
                )
            else:
                first[probe.name] = k
        _raise_problems("Output", problems)
        return self


# --------------------------------------------------------------------------- reference


class KirschReference(_Strict):
    """Kirsch solution: circular hole of ``radius`` in an infinite plate under
    ``Model.insitu_stress``."""

    kind: Literal["kirsch"] = Field(description="Analytic solution.")
    center: Point = Field(default=(0.0, 0.0), description="Hole centre [x, y] in m.")
    radius: Number = Field(gt=0, description="Hole radius in m (> 0).")


class LameReference(_Strict):
    """Lame solution: thick-walled cylinder under inner and outer pressure."""

    kind: Literal["lame"] = Field(description="Analytic solution.")
    center: Point = Field(default=(0.0, 0.0), description="Cylinder centre [x, y] in m.")
    inner: Number = Field(gt=0, description="Inner radius in m (> 0).")
    outer: Number = Field(description="Outer radius in m (> inner).")
    p_inner: Number = Field(default=0.0, description="Inner pressure in Pa (compression > 0).")
    p_outer: Number = Field(default=0.0, description="Outer pressure in Pa (compression > 0).")

    @model_validator(mode="after")
    def _check(self) -> LameReference:
        if not self.outer > self.inner:
            _raise_problems(
                "LameReference",
                [_problem(("outer",), f"must be greater than inner ({self.inner:g})", self.outer)],
            )
        return self


class UniaxialReference(_Strict):
    """A column under a uniform pressure on top: ``u_y = -p (y - base) / E'`` with
    ``E' = E / (1 - nu^2)`` (plane strain) or ``E`` (plane stress): exact for nu = 0 with a
    fixed base, or for any nu on a roller base."""

    kind: Literal["uniaxial"] = Field(description="Analytic solution.")
    base: Number = Field(default=0.0, description="y of the base, m.")
    pressure: Number = Field(description="Pressure on top, Pa (compression > 0).")
    material: str = Field(description="Key of `materials`.")


#: Analytic reference solution, discriminated by ``kind``.
Reference = Annotated[Union[KirschReference, LameReference, UniaxialReference],  # noqa: UP007
                      Field(discriminator="kind")]


# --------------------------------------------------------------------------- model


class Model(_Strict):
    """A complete bemdem model as read from YAML.

    Cross-checks: each material's ``nu`` against ``plane``; each subdomain's ``material``
    exists; each interface joins two different existing subdomains and names an edge of
    both.
    """

    name: str = Field(
        description="Model name: letters, digits, '-', '_', '.'; names the output folder."
    )
    description: str | None = Field(default=None, description="Free text, optional.")
    plane: Literal["strain", "stress"] = Field(
        default="strain", description="Plane strain or plane stress."
    )
    thickness: Number = Field(default=1.0, gt=0, description="Out-of-plane thickness in m.")
    materials: dict[str, Material] = Field(min_length=1, description="Materials by name.")
    insitu_stress: InsituStress = Field(
        default_factory=InsituStress, description="Initial stress, tension positive."
    )
    subdomains: dict[str, Subdomain] = Field(min_length=1, description="Subdomains by name.")
    interfaces: list[Interface] = Field(
        default_factory=list, description="Interfaces joining subdomains."
    )
    coupling: CouplingSpec = Field(default_factory=CouplingSpec,
                                   description="Iterative coupling options.")
    output: Output = Field(default_factory=Output, description="Output options.")
    reference: Reference | None = Field(
        default=None, description="Analytic solution to validate against, optional."
    )

    @field_validator("insitu_stress", "output", "interfaces", mode="before")
    @classmethod
    def _null_is_default(cls, value: Any, info: ValidationInfo) -> Any:
        # `insitu_stress:` with nothing after it is null in YAML: read it as the default.
        if value is None:
            return cls.model_fields[info.field_name].get_default(call_default_factory=True)
        return value

    @field_validator("name")
    @classmethod
    def _check_name(cls, value: str) -> str:
        if not value:
            raise ValueError("must not be empty")
        if not _NAME_RE.match(value):
            raise ValueError(
                "only letters, digits, '-', '_' and '.' are allowed (it names the output folder)"
            )
        if set(value) == {"."}:
            raise ValueError("must not be only dots (it names the output folder)")
        return value

    @model_validator(mode="after")
    def _check(self) -> Model:
        problems = (self._material_problems() + self._reference_problems()
                    + self._interface_problems() + self._strength_problems())
        _raise_problems("Model", problems)
        return self

    def _material_problems(self) -> list[InitErrorDetails]:
        """Poisson's ratios admissible in the plane, subdomains' materials that exist."""
        problems: list[InitErrorDetails] = []
        for mat_name, mat in self.materials.items():
            nu = mat.nu
            if self.plane == "strain":
                ok, rule = -1.0 < nu < 0.5, "-1 < nu < 0.5"
            else:
                ok, rule = -1.0 < nu <= 0.5, "-1 < nu <= 0.5"
            if not ok:
                problems.append(
                    _problem(
                        ("materials", mat_name, "nu"),
                        f"Poisson's ratio must satisfy {rule} in plane {self.plane}",
                        nu,
                    )
                )
        for sub_name, sub in self.subdomains.items():
            if sub.material not in self.materials:
                problems.append(
                    _problem(
                        ("subdomains", sub_name, sub.type, "material"),
                        f"no material named {sub.material!r}; materials: {_join(self.materials)}",
                        sub.material,
                    )
                )
        return problems

    def _strength_problems(self) -> list[InitErrorDetails]:
        """``auto`` bond strengths or law need the material's ``strength`` targets."""
        problems: list[InitErrorDetails] = []
        for sub_name, sub in self.subdomains.items():
            bonds = sub.bonds_spec()
            mat = self.materials.get(sub.material)
            if bonds is None or mat is None or not bonds.calibrated or mat.strength:
                continue
            keys = [k for k in ("law", "tensile_strength", "shear_strength")
                    if getattr(bonds, k) == "auto"]
            problems.append(_problem(
                ("materials", sub.material, "strength"),
                f"missing: subdomain {sub_name!r} has bonds.{', bonds.'.join(keys)}: auto, "
                "calibrated to the rock's {ucs: Pa, tensile: Pa} given here", None))
        return problems

    def _reference_problems(self) -> list[InitErrorDetails]:
        """A uniaxial reference names an existing material."""
        ref = self.reference
        if ref is not None and ref.kind == "uniaxial" and ref.material not in self.materials:
            return [_problem(
                ("reference", ref.kind, "material"),
                f"no material named {ref.material!r}; materials: {_join(self.materials)}",
                ref.material)]
        return []

    def _interface_problems(self) -> list[InitErrorDetails]:
        """Interfaces between two existing, different subdomains, along an edge both name,
        never a ``dem`` one, and with no displacement condition on that edge."""
        problems: list[InitErrorDetails] = []
        for k, iface in enumerate(self.interfaces):
            a, b = iface.between
            missing = [s for s in (a, b) if s not in self.subdomains]
            if missing:
                problems.append(
                    _problem(
                        ("interfaces", k, "between"),
                        f"no subdomain named {', '.join(repr(s) for s in missing)}; "
                        f"subdomains: {_join(self.subdomains)}",
                        list(iface.between),
                    )
                )
                continue
            if a == b:
                problems.append(
                    _problem(
                        ("interfaces", k, "between"),
                        "an interface joins two different subdomains",
                        list(iface.between),
                    )
                )
                continue
            for s in (a, b):
                names = self.subdomains[s].edge_names()
                if iface.on not in names:
                    problems.append(
                        _problem(
                            ("interfaces", k, "on"),
                            f"subdomain {s!r} has no edge named {iface.on!r}; "
                            f"its edge names: {_join(names)}",
                            iface.on,
                        )
                    )
                    continue
                sub = self.subdomains[s]
                if sub.type == "dem":
                    problems.append(_problem(
                        ("interfaces", k, "between"),
                        f"subdomain {s!r} is of type dem; a `dem` subdomain has no FEM zone "
                        "to couple through, use `dem_fem`", list(iface.between)))
                for j, cond in enumerate(sub.conditions):
                    if cond.on == iface.on and cond.displacement is not None:
                        problems.append(_problem(
                            ("subdomains", s, sub.type, "conditions", j, "on"),
                            f"a displacement condition on edge {iface.on!r}, which is also "
                            f"the interface interfaces.{k} (between {a!r} and {b!r}): the "
                            "coupling sets the displacement there; drop the condition or the "
                            "interface", cond.on))
        return problems
