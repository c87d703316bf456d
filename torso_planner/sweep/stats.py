"""Statistics of sweep outcomes: the Wilson score interval of a success rate, and counting successes."""
from __future__ import annotations

import numpy as np

from torso_planner.errors import InvalidInputError

Z95 = 1.959963984540054
"""Standard normal quantile for a two-sided 95 % interval."""


def wilson_interval(successes, trials, z: float = Z95) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of a binomial proportion.

    Args:
        successes, trials: (N,) counts (or scalars), 0 <= successes <= trials, trials >= 1.
        z: normal quantile (1.96 for 95 %).

    Returns:
        (lo, hi): (N,) bounds in [0, 1] (scalars for scalar input).
    """
    k = np.asarray(successes, dtype=float)
    n = np.asarray(trials, dtype=float)
    if np.any(n < 1) or np.any(k < 0) or np.any(k > n) or not np.all(np.isfinite(k)):
        raise InvalidInputError("successes/trials", f"need 0 <= successes <= trials and trials >= 1, got {k} / {n}")
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo = np.where(k == 0, 0.0, np.clip(centre - half, 0.0, 1.0))        # exact at the ends (no rounding)
    hi = np.where(k == n, 1.0, np.clip(centre + half, 0.0, 1.0))
    return (float(lo), float(hi)) if lo.ndim == 0 else (lo, hi)


def tally(cell: list, ok) -> None:
    """Count one trial in ``cell`` = [successes, trials], a success if ``ok``."""
    cell[0] += bool(ok)
    cell[1] += 1


def rate_arrays(by_x: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """{x: [successes, trials]} -> (xs (P,) in increasing order, successes (P,), trials (P,))."""
    xs = np.array(sorted(by_x))
    return xs, np.array([by_x[x][0] for x in xs]), np.array([by_x[x][1] for x in xs])


def n_label(trials: np.ndarray) -> str:
    """The trials (P,) of a plotted rate for its label: "20", or "18..20" when they differ."""
    lo, hi = int(trials.min()), int(trials.max())
    return f"{lo}" if lo == hi else f"{lo}..{hi}"
