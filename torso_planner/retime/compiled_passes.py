"""The compiled TOPP-RA passes, loaded on first use: ``controllable_sets`` and ``forward_pass`` of
``torso_planner.retime.passes_jit`` (which documents them). Importing this module costs nothing; the
first use of a name imports ``passes_jit`` and numba (then the machine code from numba's cache)."""
from __future__ import annotations

from torso_planner.lazy import lazy_exports

IMPLEMENTATION = "torso_planner.retime.passes_jit"
"""The module that defines the kernels (numba-compiled)."""

__getattr__, __dir__ = lazy_exports(__name__, dict.fromkeys(("controllable_sets", "forward_pass"), IMPLEMENTATION),
                                    globals())
