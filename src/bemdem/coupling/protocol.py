"""What the coupling loop knows of a subdomain: the partner protocol and its data.

A *partner* is any subdomain solver (BEM region, DEM/FEM region, a fake in a test) that
answers interface conditions with interface states.  The loop never looks further.

Exchanged fields are nodal displacements ``u`` and nodal forces ``f`` (per unit thickness)
on the interface nodes, as in the paper (section 4: forces, not tractions, are transferred).
A force is always the force exerted **on** the subdomain that reports or receives it; on an
interface between ``a`` and ``b`` action and reaction give ``f_a = -f_b`` node by node.
Both sides list the same nodes in the same order (matched one to one).

Arrays are float64 ``[n, 2]``: one row per interface node, columns ``(x, y)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol, runtime_checkable

import numpy as np

from ..errors import ModelError

__all__ = ["DIRICHLET", "NEUMANN", "Condition", "State", "Interface", "Partner"]

Kind = Literal["dirichlet", "neumann"]
"""The type of a condition kind: :data:`DIRICHLET` or :data:`NEUMANN`."""

DIRICHLET: Literal["dirichlet"] = "dirichlet"
"""Condition kind: prescribed interface displacements."""

NEUMANN: Literal["neumann"] = "neumann"
"""Condition kind: prescribed interface nodal forces."""

_KINDS = (DIRICHLET, NEUMANN)


def as_nodal(values, what: str) -> np.ndarray:
    """``values`` as a C-contiguous float64 ``[n, 2]`` array, or ModelError naming ``what``."""
    arr = np.ascontiguousarray(values, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ModelError(f"{what}: expected an array [n, 2], got shape {arr.shape}")
    return arr


@dataclass(frozen=True, eq=False)
class Condition:
    """A boundary condition handed to a partner on one interface.

    Attributes
    ----------
    kind : {DIRICHLET, NEUMANN}
        :data:`DIRICHLET`: prescribed displacements; :data:`NEUMANN`: prescribed nodal
        forces.
    values : ndarray, shape [n, 2]
        Nodal displacements [m] (Dirichlet) or nodal forces per unit thickness [N/m] exerted
        on the partner (Neumann), one row per interface node.
    """

    kind: Kind
    values: np.ndarray

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ModelError(
                f"condition kind {self.kind!r} is not one of {DIRICHLET!r}, {NEUMANN!r}"
            )
        object.__setattr__(self, "values", as_nodal(self.values, f"{self.kind} condition"))


@dataclass(frozen=True, eq=False)
class State:
    """What a partner reports on one interface after a solve.

    Attributes
    ----------
    u : ndarray, shape [n, 2]
        Interface nodal displacements [m].
    f : ndarray, shape [n, 2]
        Nodal forces per unit thickness [N/m] exerted **on** the partner at those nodes: the
        reaction for a Dirichlet solve, the applied force for a Neumann solve.
    """

    u: np.ndarray
    f: np.ndarray

    def __post_init__(self) -> None:
        u = as_nodal(self.u, "state displacements u")
        f = as_nodal(self.f, "state forces f")
        if u.shape != f.shape:
            raise ModelError(f"state: u has shape {u.shape} but f has shape {f.shape}")
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "f", f)


@dataclass(frozen=True)
class Interface:
    """An interface shared by two subdomains.

    Attributes
    ----------
    key : str
        Name of the interface, used by both partners (``interface_nodes(key)``, the keys of
        the condition and state dictionaries).
    a, b : str
        Names of the two subdomains; their nodes on the interface match one to one, in the
        same order, and the force on ``a`` at a node is minus the force on ``b``.
    """

    key: str
    a: str
    b: str

    def __post_init__(self) -> None:
        for field, value in (("key", self.key), ("a", self.a), ("b", self.b)):
            if not isinstance(value, str) or not value:
                raise ModelError(f"interface {field} must be a non-empty string, got {value!r}")
        if self.a == self.b:
            raise ModelError(f"interface {self.key!r} joins subdomain {self.a!r} to itself")

    @property
    def sides(self) -> tuple[str, str]:
        """``(a, b)``."""
        return (self.a, self.b)

    def other(self, name: str) -> str:
        """The subdomain across the interface from ``name``."""
        if name == self.a:
            return self.b
        if name == self.b:
            return self.a
        raise ModelError(f"subdomain {name!r} is not a side of interface {self.key!r}")


@runtime_checkable
class Partner(Protocol):
    """The protocol every coupled subdomain implements.

    Attributes
    ----------
    name : str
        Unique name of the subdomain (the key under which the loop knows it).

    Notes
    -----
    An optional method ``last_cost() -> dict`` (for instance ``{"steps": ..., "seconds":
    ...}``) describes the cost of the latest solve; the loop records it when present.
    """

    name: str

    def is_supported(self) -> bool:
        """True if the subdomain has enough displacement conditions of its own to exclude
        rigid-body motion, or is of infinite extent (paper section 4.3)."""
        ...

    def interface_nodes(self, key: str) -> np.ndarray:
        """Coordinates ``[n, 2]`` [m] of the subdomain's nodes on interface ``key``."""
        ...

    def solve(self, conditions: dict[str, Condition]) -> dict[str, State]:
        """Solve the subdomain under one condition per interface.

        Parameters
        ----------
        conditions : dict of str to Condition
            One entry per interface of this subdomain: prescribed displacements
            (:data:`DIRICHLET`) or nodal forces exerted on it (:data:`NEUMANN`), ``[n, 2]``.

        Returns
        -------
        dict of str to State
            For each of its interfaces, the interface displacements and the nodal forces
            exerted on the subdomain, ``[n, 2]`` each.  A solve may start from the state the
            previous solve left (partners keep state).
        """
        ...
