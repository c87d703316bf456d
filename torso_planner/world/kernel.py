"""Compiled (numba) per-state clearance, loaded on first use: the entry points of ``torso_planner.world.kernel_jit``.

``from torso_planner.world import kernel`` costs nothing; the first attribute taken from it
(``kernel.clearance_tcp(...)``, ...) imports ``kernel_jit`` and numba (about 0.3 s, then the
machine code from numba's cache on the first call) and binds every name of ``kernel_jit`` here,
so later lookups are plain module attributes (no cost in the OMPL callback). A command that never
checks a scene (``torso check`` of an empty-world lift, ``torso lift`` without ``--scene``) never
loads numba for it. The kernels, their parameter vector and their return values are documented in
``torso_planner.world.kernel_jit``.
"""
from __future__ import annotations

import importlib

IMPLEMENTATION = "torso_planner.world.kernel_jit"
"""The module that defines the kernels (numba-compiled)."""


def __getattr__(name: str):
    """Bind the names of ``IMPLEMENTATION`` here on the first lookup of one of them (PEP 562)."""
    if name.startswith("__") and name.endswith("__"):      # module protocol lookups (copy, pickle, inspect)
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    impl = importlib.import_module(IMPLEMENTATION)
    names = {k: v for k, v in vars(impl).items() if not (k.startswith("__") and k.endswith("__"))}
    globals().update(names)
    try:
        return names[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__():
    return sorted(set(globals()) | set(dir(importlib.import_module(IMPLEMENTATION))))
