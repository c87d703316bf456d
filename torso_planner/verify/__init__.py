"""Checking trajectories: dense verification (torques, limits, collisions), the trajectory table (CSV), its sidecar and the file check ``torso check``.

``write_junit`` (``verify.junit``) is imported on first use (PEP 562): its XML escaping pulls in
``urllib.request`` and ``email`` (about 20 ms), which ``torso check`` without ``--junit`` does not need.
"""
from __future__ import annotations

from torso_planner.lazy import lazy_exports

_EXPORTS = {"write_junit": "torso_planner.verify.junit"}

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
