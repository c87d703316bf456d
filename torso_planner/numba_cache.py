"""numba's on-disk cache keyed by every source file a module's kernels are compiled from.

numba invalidates a cached kernel only when the file that defines it changes; a kernel that calls
jitted functions of another file would keep stale machine code when only that file changes.
``key_cache(module, files)`` makes the cache of ``module``'s kernels depend on a hash of ``files``.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

_STAMPS: dict[str, str] = {}
"""Module name -> hash of the sources its cached kernels depend on."""


def fingerprint(files) -> str:
    """sha256 over the bytes of ``files`` (paths), in order."""
    h = hashlib.sha256()
    for f in files:
        h.update(Path(f).read_bytes())
    return h.hexdigest()


def key_cache(numba, module: str, files) -> bool:
    """Key the on-disk cache of the kernels defined in ``module`` by ``fingerprint(files)``.

    ``numba`` is the imported package (optional: callers import it). Returns False (use no cache)
    when this numba has no cache locators to extend."""
    try:
        from numba.core import caching
        impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
        bases = [getattr(caching, n, None) or getattr(caching, "_" + n) for n in ("InTreeCacheLocator", "UserWideCacheLocator")]
    except (ImportError, AttributeError):
        return False
    _STAMPS[module] = fingerprint(files)
    if any(c.__name__.startswith("Keyed") for c in impl._locator_classes):
        return True
    ours = []
    for base in bases:
        def from_function(cls, py_func, py_file, _base=base):
            if getattr(py_func, "__module__", None) not in _STAMPS:
                return None
            loc = _base.from_function.__func__(cls, py_func, py_file)
            if loc is not None:
                loc._keyed_stamp = _STAMPS[py_func.__module__]
            return loc
        ours.append(type(f"Keyed{base.__name__}", (base,), {
            "get_source_stamp": lambda self: self._keyed_stamp, "from_function": classmethod(from_function)}))
    impl._locator_classes[:0] = ours
    return True


def keyed_njit(module: str, files):
    """numba's ``njit`` (nogil, no fastmath) for the kernels of ``module`` (its ``__name__``), their
    on-disk cache keyed by ``files`` (``key_cache``); without numba, the identity (plain Python)."""
    try:
        import numba
    except ImportError:             # pragma: no cover - numba is a dependency
        return lambda f: f
    return numba.njit(cache=key_cache(numba, module, files), nogil=True, fastmath=False)
