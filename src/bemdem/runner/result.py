"""The in-memory result of a run (:func:`bemdem.run`).

Everything ``bemdem run`` writes is here too, as Python objects: the summary dict, the
probes as a :class:`pandas.DataFrame`, each excavation stage's records and probes, and each
subdomain's arrays; :meth:`Result.evaluate` measures the solved model at any points.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Result", "SubdomainResult"]


class SubdomainResult(dict):
    """One subdomain's arrays by name (a dict of numpy arrays), with its ``type``.

    BEM (``type`` ``"bem"``): ``nodes`` [N, 2] and the induced displacement ``u`` [N, 2]
    there (m); ``traction_points`` [Nt, 2] (one per side of a polygon corner) and the total
    ``traction`` [Nt, 2] (Pa).  DEM (``"dem"``) and DEM/FEM (``"dem_fem"``): discs'
    ``positions`` (current) and ``reference_positions`` [n, 2], ``radius``, ``displacement``,
    ``velocity`` [n, 2], ``rotation`` [n] (rad), Love-Weber ``stress`` [n, 3] (xx, yy, xy,
    Pa); ``bonds`` [b, 2] (disc pairs), ``bond_state`` (0 intact, 1 broken in tension, 2 in
    shear), ``bond_normal_force``, ``bond_tangential_force`` (N); a DEM/FEM subdomain adds
    its FEM zone: ``fem_nodes``, ``fem_elements``, ``fem_displacement``, ``fem_stress``
    [e, 3] (element centres).
    """

    def __init__(self, type_: str, arrays: dict):
        super().__init__(arrays)
        self.type = type_

    def __repr__(self) -> str:
        shapes = ", ".join(f"{k}: {np.shape(v)}" for k, v in self.items())
        return f"SubdomainResult({self.type!r}, {{{shapes}}})"


@dataclass
class Result:
    """What a run returns.

    Attributes
    ----------
    summary : the ``summary.json`` dict (``status`` is ``ok``, ``not_converged``,
        ``failed`` or ``interrupted``)
    probes : a DataFrame with ``probes.csv``'s columns (``probe, x, y, ux, uy, sxx, syy,
        sxy``; induced displacement in m, total stress in Pa), None without probes
    stages : per excavation stage, its record (support, convergence, iterations, wall
        displacements, bonds) with its ``probes`` DataFrame; empty for other models
    subdomains : name -> :class:`SubdomainResult`
    out : the output folder, or None when nothing was written
    """

    summary: dict
    probes: object = None
    stages: list = field(default_factory=list)
    subdomains: dict = field(default_factory=dict)
    out: object = None
    _evaluate: object = field(default=None, repr=False)

    @property
    def status(self) -> str:
        """``ok``, ``not_converged`` (a coupled run or an excavation stage that did not
        converge; ``summary["message"]`` says which), ``failed`` or ``interrupted``."""
        return self.summary.get("status", "ok")

    @property
    def ok(self) -> bool:
        """True when the run finished, converged where it is coupled (``status`` ``ok``)."""
        return self.status == "ok"

    def evaluate(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Induced displacement [n, 2] (m) and total stress [n, 3] (xx, yy, xy, Pa) at
        ``points`` [n, 2], each measured by the subdomain holding it as the probes are
        (BEM interior formulas; discs' fitted displacement and Love-Weber stress; the FE
        field); points outside every subdomain are NaN."""
        if self._evaluate is None:
            raise RuntimeError("this result holds no solved model (the run failed before "
                               "its subdomains were solved, or it is a finished run read "
                               "back by resume)")
        pts = np.atleast_2d(np.asarray(points, float))
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"points: expected an array [n, 2], got shape {pts.shape}")
        return self._evaluate(pts)
