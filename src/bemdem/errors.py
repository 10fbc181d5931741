"""Exceptions that reach the user with a message naming the culprit."""

__all__ = ["BemdemError", "ModelError", "GeometryError", "SolverError"]


class BemdemError(Exception):
    """Base of every error that the command line reports without a traceback."""


class ModelError(BemdemError):
    """The model file is wrong: a key, value or reference names something impossible."""


class GeometryError(ModelError):
    """A boundary curve or element cannot be used (open, self-intersecting, degenerate)."""


class SolverError(BemdemError):
    """A solve cannot give a meaningful answer (singular, floating, NaN, divergence)."""
