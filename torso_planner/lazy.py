"""A package's public names imported from the modules that define them, on first use (PEP 562).

``lazy_exports(__name__, EXPORTS, globals())`` gives a package its module-level ``__getattr__`` and
``__dir__``: ``EXPORTS`` maps each name to ``"module"`` (the same name there) or ``"module:attribute"``;
the first access imports that module and binds the name in the package, so later accesses are plain
attribute lookups. A package that re-exports heavy modules this way costs nothing to import.
"""
from __future__ import annotations

import importlib


def lazy_exports(package: str, exports: dict, namespace: dict):
    """(``__getattr__``, ``__dir__``) of ``package`` (its ``__name__``), binding into ``namespace`` (its ``globals()``)."""

    def __getattr__(name: str):
        try:
            module, _, attr = exports[name].partition(":")
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(module), attr or name)
        namespace[name] = value
        return value

    def __dir__():
        return sorted(set(namespace) | set(exports))

    return __getattr__, __dir__
