"""Deprecated alias of :mod:`feasibility.validate` (the public name); kept so old imports work."""
from .validate import as_points, boolean, finite_scalar, integer, interval, number, text  # noqa: F401

__all__ = ["as_points", "boolean", "finite_scalar", "integer", "interval", "number", "text"]
