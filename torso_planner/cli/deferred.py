"""Deferred imports of the command line: ``defer_pyplot`` (``torso_planner.cli.main`` calls it first).

TOPP-RA imports ``matplotlib.pyplot`` at its own import (for plotting helpers that are never called
here); the figure, axes and backend modules it brings cost about 0.3 s, which a command that draws
nothing (``torso lift --no-figures``, ``torso plan --no-figures``) should not pay. This module imports
only the standard library, so that ``torso --help`` stays light.
"""
from __future__ import annotations

import importlib.machinery
import sys
import types


class _DeferredModule(types.ModuleType):
    """A module whose code has not run yet: any attribute but the import system's bookkeeping
    (``__spec__``, ``__name__``) runs it first (then the object is a plain module)."""

    def __getattribute__(self, attr):
        if attr in ("__spec__", "__name__", "__class__", "__dict__"):
            return types.ModuleType.__getattribute__(self, attr)
        object.__setattr__(self, "__class__", types.ModuleType)       # from here on a plain module
        self.__spec__.loader.exec_module(self)
        return getattr(self, attr)

    def __setattr__(self, attr, value):
        getattr(self, "__file__", None)         # run the code first, so that it cannot overwrite ``value``
        types.ModuleType.__setattr__(self, attr, value)


class _DeferredLoader:
    """Loads a module as a ``_DeferredModule`` that runs ``loader``'s code on first use."""

    def __init__(self, loader):
        self.loader = loader

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module):
        module.__spec__.loader = self.loader
        module.__loader__ = self.loader
        module.__class__ = _DeferredModule


class _DeferPyplot:
    """A ``sys.meta_path`` finder (the protocol of ``importlib.abc.MetaPathFinder``, whose module costs
    20 ms to import): finds ``matplotlib.pyplot`` once, with ``_DeferredLoader``, and leaves ``sys.meta_path``.

    Not ``importlib.util.LazyLoader``: its module runs its code when the import system merely reads
    ``__spec__``, which a second ``import matplotlib.pyplot`` statement does (TOPP-RA has two)."""

    def find_spec(self, fullname, path, target=None):
        if fullname != "matplotlib.pyplot":
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is None or not hasattr(spec.loader, "exec_module") or not hasattr(spec.loader, "create_module"):
            return None             # not a plain file: the other finders import it as usual
        spec.loader = _DeferredLoader(spec.loader)
        return spec


def defer_pyplot() -> None:
    """Make the next ``import matplotlib.pyplot`` of this process deferred: the module object is
    created but its code (about 0.3 s: figure, axes, backends) runs on the first use of one of its names.

    A figure is drawn exactly as before: ``torso_planner.plotting.pyplot()`` (every figure of the
    project goes through it) uses the module and so loads it, in the main thread (as with
    ``importlib.util.LazyLoader``, the deferred loading is not made thread-safe). Does nothing once
    pyplot is imported; idempotent."""
    if "matplotlib.pyplot" in sys.modules or any(isinstance(f, _DeferPyplot) for f in sys.meta_path):
        return
    sys.meta_path.insert(0, _DeferPyplot())
