"""Checking trajectories: dense verification (torques, limits, collisions), the trajectory table (CSV), its sidecar and the file check ``torso check``.

``write_junit`` (``verify.junit``) is imported on first use (PEP 562): its XML escaping pulls in
``urllib.request`` and ``email`` (about 20 ms), which ``torso check`` without ``--junit`` does not need.
"""
from __future__ import annotations

import importlib

_EXPORTS = {"write_junit": "torso_planner.verify.junit"}


def __getattr__(name: str):
    """Import a name from the module that defines it, on first use (PEP 562)."""
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
