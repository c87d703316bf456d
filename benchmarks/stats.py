"""Summary statistics of a benchmark's samples: median, p95, min, max and count.

Every distribution in the benchmark reports (times, counts, rates, % differences) is summarized
by ``summary``; ``summary_ms`` is the same for durations measured in seconds and reported in ms.
Missing samples (``None``) and non-finite ones (NaN, inf: a step that did not run) are left out,
so ``n`` is the number of samples that were really measured.
"""
from __future__ import annotations

import math

import numpy as np

STAT_KEYS = ("n", "median", "p95", "min", "max")
"""Keys of a summary, in order."""


def summary(values, scale: float = 1.0) -> dict:
    """``{n, median, p95, min, max}`` of the finite ``values`` times ``scale`` (NaN for all but n when none).

    Args:
        values: iterable of numbers (any length; ``None`` and non-finite entries are skipped).
        scale: unit factor applied to every sample before the statistics (1e3: s -> ms).

    Returns:
        ``n`` (int) and floats ``median``, ``p95`` (numpy's linear percentile), ``min``, ``max``, in the
        unit of ``values`` times ``scale``.
    """
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float) * scale
    if v.size == 0:
        return {"n": 0, "median": math.nan, "p95": math.nan, "min": math.nan, "max": math.nan}
    return {"n": int(v.size), "median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
            "min": float(v.min()), "max": float(v.max())}


def summary_ms(values_s) -> dict:
    """``summary`` of durations given in seconds, reported in milliseconds."""
    return summary(values_s, 1e3)
