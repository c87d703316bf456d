"""Timing one call: wall clock and CPU time of the process, taken around it.

Wall time is ``time.perf_counter``; CPU time is ``time.process_time`` (all threads of the
process). On a shared machine CPU time well below wall time means the process waited for a core.
"""
from __future__ import annotations

import time
from typing import Any, Callable, NamedTuple


class Timed(NamedTuple):
    """Result of ``timed``: the call's return value, its wall time [s] and CPU time [s]."""

    value: Any
    wall_s: float
    cpu_s: float


def timed(fn: Callable[[], Any]) -> Timed:
    """Call ``fn()`` once; return its value with the wall and CPU seconds it took (unpacks as a 3-tuple)."""
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    w1, c1 = time.perf_counter(), time.process_time()
    return Timed(out, w1 - w0, c1 - c0)
