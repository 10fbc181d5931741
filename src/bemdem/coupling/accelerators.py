r"""Relaxation and acceleration of the coupling fixed point, on flat vectors.

The coupling iteration is a fixed-point map ``x_tilde = H(x)`` on the interface
displacements ``x`` handed to the Dirichlet sides; its residual is ``r = x_tilde - x``.  An
accelerator turns the history of ``(x, x_tilde)`` pairs into the next iterate; it knows
nothing of the solvers.  Common interface:

``update(x, x_tilde) -> x_next``
    ``x`` the current iterate, ``x_tilde = H(x)`` (flat float vectors of equal length).
``new_step()``
    A new load step begins: forget the last iterate, keep what the scheme may reuse.
``to_dict()``
    A JSON-ready description (``type`` and parameters).

Schemes
-------
:class:`Constant`
    Constant under-relaxation, paper eq. 25: ``x_next = alpha x_tilde + (1 - alpha) x``.
    The loop relaxes the forces handed to the Neumann sides separately, with ``beta``
    (paper eq. 26).
:class:`Aitken`
    Aitken's dynamic relaxation factor (Irons & Tuck 1969; Küttler & Wall 2008).
:class:`IQNILS`
    Interface quasi-Newton with an inverse Jacobian from least squares (Degroote et al.
    2009), QR1 filter (Haelterman et al. 2016), reuse of previous load steps (Degroote et
    al. 2010; ``reused-time-windows`` in preCICE).

References
----------
.. [1] B. M. Irons, R. C. Tuck, "A version of the Aitken accelerator for computer
   iteration", Int. J. Numer. Methods Eng. 1 (1969) 275-277.
.. [2] U. Küttler, W. A. Wall, "Fixed-point fluid-structure interaction solvers with
   dynamic relaxation", Comput. Mech. 43 (2008) 61-72.
.. [3] J. Degroote, K.-J. Bathe, J. Vierendeels, "Performance of a new partitioned
   procedure versus a monolithic procedure in fluid-structure interaction", Comput. Struct.
   87 (2009) 793-801.
.. [4] J. Degroote, R. Haelterman, S. Annerel, P. Bruggeman, J. Vierendeels, "Performance
   of partitioned procedures in fluid-structure interaction", Comput. Struct. 88 (2010)
   446-457.
.. [5] R. Haelterman, A. E. J. Bogaers, K. Scheufele, B. Uekermann, M. Mehl, "Improving the
   performance of the partitioned QN-ILS procedure for fluid-structure interaction problems:
   filtering", Comput. Struct. 171 (2016) 9-17.
.. [6] preCICE, "Acceleration configuration" (IQN-ILS, ``filter`` QR1, ``reused-time-
   windows``), https://precice.org/configuration-acceleration.html.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import ModelError, SolverError

__all__ = ["Accelerator", "Constant", "Aitken", "IQNILS", "accelerator_from_config"]


@runtime_checkable
class Accelerator(Protocol):
    """What the coupling loop asks of an accelerator."""

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        """Next iterate from the current one ``x`` and ``x_tilde = H(x)``."""
        ...

    def new_step(self) -> None:
        """Start a new load step."""
        ...

    def to_dict(self) -> dict:
        """JSON-ready description."""
        ...


def _number(owner: str, name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ModelError(f"{owner}: {name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ModelError(f"{owner}: {name} = {value!r} is not finite")
    return value


def _relaxation(owner: str, name: str, value) -> float:
    """A relaxation factor in ``(0, 1]``."""
    value = _number(owner, name, value)
    if not 0.0 < value <= 1.0:
        raise ModelError(f"{owner}: {name} = {value!r} is not admissible (0 < {name} <= 1)")
    return value


def _count(owner: str, name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ModelError(f"{owner}: {name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _pair(owner: str, x, x_tilde) -> tuple[np.ndarray, np.ndarray]:
    """``x`` and ``x_tilde`` as flat float64 arrays of one length, finite."""
    x = np.array(x, dtype=np.float64).ravel()
    x_tilde = np.array(x_tilde, dtype=np.float64).ravel()
    if x.shape != x_tilde.shape:
        raise ModelError(f"{owner}: x has shape {x.shape} but x_tilde has shape {x_tilde.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(x_tilde))):
        raise SolverError(f"{owner}: non-finite values in the iterate")
    return x, x_tilde


class Constant:
    r"""Constant under-relaxation, paper eq. 25.

    .. math:: x^{n+1} = \alpha \tilde{x}^{n+1} + (1 - \alpha) x^{n}

    with ``x`` the displacements handed to the Dirichlet sides and ``x_tilde`` those the
    Neumann sides computed.  For the scalar map ``x = a x + b`` the residual contracts by
    ``|1 - alpha (1 - a)|`` per iteration.

    Parameters
    ----------
    alpha : float
        Relaxation factor, ``0 < alpha <= 1`` (1: plain substitution).

    Raises
    ------
    ModelError
        If ``alpha`` is not admissible (the message names the value).
    """

    type = "constant"

    def __init__(self, alpha: float):
        self.alpha = _relaxation("constant relaxation", "alpha", alpha)

    def update(self, x, x_tilde) -> np.ndarray:
        """``alpha x_tilde + (1 - alpha) x`` (eq. 25)."""
        x, x_tilde = _pair("constant relaxation", x, x_tilde)
        return self.alpha * x_tilde + (1.0 - self.alpha) * x

    def new_step(self) -> None:
        """Nothing to forget."""

    def to_dict(self) -> dict:
        """``{"type": "constant", "alpha": ...}``."""
        return {"type": self.type, "alpha": self.alpha}


class Aitken:
    r"""Aitken's dynamic relaxation (Irons & Tuck 1969; Küttler & Wall 2008).

    With ``r_k = x_tilde_k - x_k``,

    .. math::

        \omega_k = -\omega_{k-1}
            \frac{r_{k-1} \cdot (r_k - r_{k-1})}{\lVert r_k - r_{k-1} \rVert^2},
        \qquad x_{k+1} = x_k + \omega_k r_k .

    On a scalar linear map the factor after one secant step is the exact ``1 / (1 - a)``.

    The first iteration of the first load step uses ``initial``.  The first iteration of a
    later load step uses the last factor of the previous step if it lies in ``(0,
    initial)``, else ``initial`` (the cap of Kratos' Aitken accelerator: a large factor
    learnt near the end of one step is not trusted at the start of the next).  When
    ``r_k = r_{k-1}`` the factor is kept.

    Parameters
    ----------
    initial : float, optional
        First relaxation factor, ``0 < initial <= 1`` (default 0.5).
    max_omega : float or None, optional
        If given, ``|omega|`` is clipped to it (> 0); default None: no clipping.
    """

    type = "aitken"

    def __init__(self, initial: float = 0.5, max_omega: float | None = None):
        self.initial = _relaxation("Aitken", "initial", initial)
        if max_omega is not None:
            max_omega = _number("Aitken", "max_omega", max_omega)
            if max_omega <= 0.0:
                raise ModelError(f"Aitken: max_omega = {max_omega!r} must be > 0")
        self.max_omega = max_omega
        self.omega = self.initial
        self._start = self.initial
        self._r_prev: np.ndarray | None = None

    def update(self, x, x_tilde) -> np.ndarray:
        """``x + omega_k r_k`` with the Aitken factor of this iteration."""
        x, x_tilde = _pair("Aitken", x, x_tilde)
        r = x_tilde - x
        if self._r_prev is None:
            omega = self._start
        else:
            if self._r_prev.shape != r.shape:
                raise ModelError(
                    f"Aitken: the iterate changed length from {self._r_prev.size} to {r.size} "
                    "within a load step"
                )
            dr = r - self._r_prev
            denominator = float(dr @ dr)
            omega = self.omega
            if denominator > 0.0:
                omega = -self.omega * float(self._r_prev @ dr) / denominator
            if self.max_omega is not None:
                omega = float(np.clip(omega, -self.max_omega, self.max_omega))
        self.omega = omega
        self._r_prev = r
        return x + omega * r

    def new_step(self) -> None:
        """Forget the last residual; start the next step from the capped last factor."""
        if self._r_prev is not None:
            self._start = self.omega if 0.0 < self.omega < self.initial else self.initial
        self._r_prev = None

    def to_dict(self) -> dict:
        """Type, parameters and the last factor ``omega``."""
        return {
            "type": self.type,
            "initial": self.initial,
            "max_omega": self.max_omega,
            "omega": float(self.omega),
        }


class IQNILS:
    r"""Interface quasi-Newton, inverse Jacobian from least squares (IQN-ILS).

    Degroote, Bathe & Vierendeels (2009).  With ``r = x_tilde - x``, the columns of ``V``
    are differences of successive residuals and those of ``W`` the matching differences of
    ``x_tilde``, newest first.  The next iterate is

    .. math::

        x_{k+1} = \tilde{x}_k + W c, \qquad c = \arg\min_c \lVert V c + r_k \rVert ,

    solved through the economy QR decomposition ``V = Q R`` (``R c = -Q^T r_k``).  Without
    columns (the first iteration of a step without reused columns) it relaxes:
    ``x_{k+1} = x_k + initial_relaxation r_k``.  On an affine map in ``n`` unknowns it is
    exact after ``n + 1`` updates (it then equals GMRES).

    QR1 filter (Haelterman et al. 2016; preCICE ``QR1``): while some ``|R_ii| <
    filter_eps ||R||_F``, the first such column (the newest of the nearly dependent ones is
    kept, the older dropped) is removed for good and ``V`` refactorised.

    Reuse (Degroote et al. 2010; preCICE ``reused-time-windows``): the columns of the last
    ``reuse`` load steps are kept after the current one, so a later step of a similar
    problem starts with a Jacobian approximation (already at its first iteration).

    Parameters
    ----------
    initial_relaxation : float, optional
        Relaxation factor of an iteration without columns, ``0 < . <= 1`` (default 0.1).
    reuse : int, optional
        Number of previous load steps whose columns are kept (default 0).
    filter_eps : float, optional
        QR1 filter threshold, ``0 <= filter_eps < 1`` (default ``1e-8``).
    max_columns : int or None, optional
        Most columns kept, oldest dropped first (default None: no limit but the number of
        unknowns, beyond which columns are necessarily dependent).
    """

    type = "iqn-ils"

    def __init__(
        self,
        initial_relaxation: float = 0.1,
        reuse: int = 0,
        filter_eps: float = 1e-8,
        max_columns: int | None = None,
    ):
        owner = "IQN-ILS"
        self.initial_relaxation = _relaxation(owner, "initial_relaxation", initial_relaxation)
        self.reuse = _count(owner, "reuse", reuse, 0)
        self.filter_eps = _number(owner, "filter_eps", filter_eps)
        if not 0.0 <= self.filter_eps < 1.0:
            raise ModelError(f"{owner}: filter_eps = {self.filter_eps!r} is not in [0, 1)")
        self.max_columns = (
            None if max_columns is None else _count(owner, "max_columns", max_columns, 1)
        )
        self.filtered = 0
        self._step = 0
        self._updates_in_step = 0
        self._r_prev: np.ndarray | None = None
        self._xt_prev: np.ndarray | None = None
        # newest first: (v, w, load step index)
        self._columns: list[tuple[np.ndarray, np.ndarray, int]] = []

    @property
    def columns(self) -> int:
        """Number of secant columns currently kept (current and reused steps)."""
        return len(self._columns)

    def update(self, x, x_tilde) -> np.ndarray:
        """``x_tilde + W c`` with ``c`` from the filtered least-squares problem."""
        x, x_tilde = _pair("IQN-ILS", x, x_tilde)
        r = x_tilde - x
        if self._columns and self._columns[0][0].shape != r.shape:
            raise ModelError(
                f"IQN-ILS: the iterate has {r.size} entries but the kept columns have "
                f"{self._columns[0][0].size}"
            )
        if self._r_prev is not None:
            self._columns.insert(0, (r - self._r_prev, x_tilde - self._xt_prev, self._step))
        self._r_prev, self._xt_prev = r, x_tilde
        self._updates_in_step += 1
        limit = r.size if self.max_columns is None else min(self.max_columns, r.size)
        del self._columns[limit:]
        if self._columns:
            V = np.column_stack([v for v, _, _ in self._columns])
            Q, R = self._filter(V)
            if self._columns:
                W = np.column_stack([w for _, w, _ in self._columns])
                c = np.linalg.solve(R, -(Q.T @ r))
                return x_tilde + W @ c
        return x + self.initial_relaxation * r

    def _filter(self, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """QR1 filter: drop columns with ``|R_ii| < eps ||R||_F`` (or ``R_ii = 0``)."""
        while True:
            Q, R = np.linalg.qr(V)
            diagonal = np.abs(np.diag(R))
            bad = np.flatnonzero((diagonal < self.filter_eps * np.linalg.norm(R)) | (diagonal == 0))
            if bad.size == 0:
                return Q, R
            del self._columns[bad[0]]
            self.filtered += 1
            V = np.delete(V, bad[0], axis=1)
            if V.shape[1] == 0:
                return Q[:, :0], R[:0, :0]

    def new_step(self) -> None:
        """Keep the columns of the last ``reuse`` load steps (if this one made updates)."""
        if self._updates_in_step:
            self._step += 1
            oldest = self._step - self.reuse
            self._columns = [col for col in self._columns if col[2] >= oldest]
        self._updates_in_step = 0
        self._r_prev = self._xt_prev = None

    def to_dict(self) -> dict:
        """Type, parameters, columns kept and columns filtered so far."""
        return {
            "type": self.type,
            "initial_relaxation": self.initial_relaxation,
            "reuse": self.reuse,
            "filter_eps": self.filter_eps,
            "max_columns": self.max_columns,
            "columns": self.columns,
            "filtered": self.filtered,
        }


_TYPES: dict[str, type] = {"constant": Constant, "aitken": Aitken, "iqn-ils": IQNILS}


def accelerator_from_config(config: Mapping) -> Accelerator:
    """Build an accelerator from a mapping such as ``{"type": "iqn-ils", "reuse": 2}``.

    Parameters
    ----------
    config : mapping
        ``type`` (``"constant"``, ``"aitken"`` or ``"iqn-ils"``) and the keyword arguments
        of that class; each class owns its defaults.

    Returns
    -------
    Accelerator

    Raises
    ------
    ModelError
        On a missing or unknown type, an unknown or missing key (named), or a bad value.
    """
    params = dict(config)
    kind = params.pop("type", None)
    if kind is None:
        raise ModelError(f"accelerator: missing 'type' (one of {', '.join(_TYPES)})")
    if kind not in _TYPES:
        raise ModelError(f"accelerator: unknown type {kind!r} (one of {', '.join(_TYPES)})")
    cls = _TYPES[kind]
    known = inspect.signature(cls).parameters
    for key in params:
        if key not in known:
            raise ModelError(
                f"accelerator {kind!r}: unknown key {key!r} (known: {', '.join(known)})"
            )
    for name, p in known.items():
        if p.default is inspect.Parameter.empty and name not in params:
            raise ModelError(f"accelerator {kind!r}: missing key {name!r}")
    return cls(**params)
