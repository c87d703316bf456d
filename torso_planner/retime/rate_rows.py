"""Compiled rows of the near-optimal law's linear programs, loaded on first use: the entry points of
``torso_planner.retime.rate_rows_jit`` (``program_rows``, ``slack``, ``box_slack``, ``csr_rows``, ``times``).

``from torso_planner.retime import rate_rows`` costs nothing; the first use of a name imports
``rate_rows_jit`` and numba (then the machine code from numba's cache) and binds the name here.
The kernels and their array layout are documented in ``rate_rows_jit``.
"""
from __future__ import annotations

from torso_planner.lazy import lazy_exports

IMPLEMENTATION = "torso_planner.retime.rate_rows_jit"
"""The module that defines the kernels (numba-compiled)."""

__getattr__, __dir__ = lazy_exports(__name__, dict.fromkeys(("program_rows", "slack", "box_slack", "csr_rows", "times"),
                                                             IMPLEMENTATION), globals())
