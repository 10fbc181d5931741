r"""Convergence and divergence criteria of the coupling iterations, on flat vectors.

Convergence (paper eq. 24, after Elleithy et al.): the interface displacements of two
consecutive iterations differ by less than a fraction ``epsilon`` of the newer ones,

.. math::

    \frac{\lVert u^{n+1} - u^{n} \rVert}{\lVert u^{n+1} \rVert} < \epsilon .

Divergence: a non-finite value, or a residual norm grown by more than a factor (default
``1e4``) over the smallest seen in the same load step.  Both raise
:class:`~bemdem.errors.SolverError` naming the iteration.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ModelError, SolverError

__all__ = ["relative_change", "force_mismatch", "DivergenceMonitor"]


def relative_change(new, old, scale: float = 0.0) -> float:
    r"""Relative change of paper eq. 24: ``|new - old| / max(|new|, scale)``.

    Parameters
    ----------
    new, old : array_like
        The newer and the older iterate, same shape (flattened; Euclidean norms).
    scale : float, optional
        A magnitude below which ``|new|`` is not trusted as the denominator, for answers
        near zero.  The default 0 is eq. 24 as printed.

    Returns
    -------
    float
        The relative change; 0 if ``new == old`` (also when both vanish), ``inf`` if the
        denominator vanishes while the change does not.

    Raises
    ------
    ModelError
        If the shapes differ or ``scale`` is negative or not finite.
    """
    new = np.asarray(new, dtype=np.float64)
    old = np.asarray(old, dtype=np.float64)
    if new.shape != old.shape:
        raise ModelError(f"relative_change: shape {new.shape} of new != shape {old.shape} of old")
    if not (math.isfinite(scale) and scale >= 0.0):
        raise ModelError(f"relative_change: scale must be finite and >= 0, got {scale!r}")
    change = float(np.linalg.norm((new - old).ravel()))
    if change == 0.0:
        return 0.0
    denominator = max(float(np.linalg.norm(new.ravel())), scale)
    return change / denominator if denominator > 0.0 else math.inf


def force_mismatch(f_a, f_b) -> float:
    """Action-reaction mismatch ``|f_a + f_b| / max(|f_a|, |f_b|)`` of interface forces.

    Parameters
    ----------
    f_a, f_b : array_like
        Forces exerted on the two sides of the interfaces (same shape, matched nodes).

    Returns
    -------
    float
        0 when the forces balance node by node (also when both vanish).
    """
    f_a = np.asarray(f_a, dtype=np.float64).ravel()
    f_b = np.asarray(f_b, dtype=np.float64).ravel()
    if f_a.shape != f_b.shape:
        raise ModelError(f"force_mismatch: shapes {f_a.shape} and {f_b.shape} differ")
    mismatch = float(np.linalg.norm(f_a + f_b))
    if mismatch == 0.0:
        return 0.0
    denominator = max(float(np.linalg.norm(f_a)), float(np.linalg.norm(f_b)))
    return mismatch / denominator if denominator > 0.0 else math.inf


class DivergenceMonitor:
    """Detect a diverging fixed-point iteration from its residual norms.

    Divergence is declared when a residual norm (or any checked value) is not finite, or when
    the residual norm exceeds ``factor`` times the smallest one seen so far.  The reference
    is not allowed below ``floor`` times the current magnitude of the iterate (``scale``),
    so that roundoff noise after an exact answer is not taken for growth.

    Parameters
    ----------
    factor : float, optional
        Admissible growth over the smallest residual norm seen, > 1 (default ``1e4``).
    floor : float, optional
        Relative roundoff floor of the reference (default ``1e-12``).
    name : str, optional
        What is iterating, for the messages (default ``"coupling"``).
    """

    def __init__(self, factor: float = 1e4, floor: float = 1e-12, name: str = "coupling"):
        if not (isinstance(factor, int | float) and math.isfinite(factor) and factor > 1.0):
            raise ModelError(
                f"{name}: divergence factor must be a finite number > 1, got {factor!r}"
            )
        if not (isinstance(floor, int | float) and math.isfinite(floor) and floor >= 0.0):
            raise ModelError(f"{name}: divergence floor must be finite and >= 0, got {floor!r}")
        self.factor = float(factor)
        self.floor = float(floor)
        self.name = name
        self.reset()

    def reset(self) -> None:
        """Forget the residual history (a new load step)."""
        self.smallest = math.inf
        self.smallest_at = 0

    def check(self, iteration: int, residual: float, *values, scale: float = 0.0) -> None:
        """Record the residual norm of ``iteration``; raise if the iteration diverges.

        Parameters
        ----------
        iteration : int
            Iteration number, for the message.
        residual : float
            Residual norm of this iteration (an absolute norm, e.g. ``|x_tilde - x|``).
        *values : array_like
            Further arrays that must be finite (e.g. the new iterate).
        scale : float, optional
            Magnitude of the iterate, for the roundoff floor.

        Raises
        ------
        SolverError
            On a non-finite residual or value, or on growth beyond ``factor``.
        """
        for v in values:
            if not np.all(np.isfinite(v)):
                raise SolverError(
                    f"{self.name} diverged at iteration {iteration}: non-finite values"
                )
        if not math.isfinite(residual):
            raise SolverError(
                f"{self.name} diverged at iteration {iteration}: non-finite residual {residual!r}"
            )
        reference = max(self.smallest, self.floor * scale)
        if residual > self.factor * reference:
            raise SolverError(
                f"{self.name} diverged at iteration {iteration}: residual {residual:.3e} grew "
                f"by more than {self.factor:.0e} over the smallest seen ({self.smallest:.3e} "
                f"at iteration {self.smallest_at})"
            )
        if residual < self.smallest:
            self.smallest, self.smallest_at = residual, iteration
