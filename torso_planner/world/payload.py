"""Where the hands hold the payload: its centre's offset from the TCP, fixed or blended along a phase.

The payload box is held in the chest frame at an offset (forward, up) [m] from the TCP. A fixed
hold keeps one offset (the arms still relative to the chest). A *blended* hold moves the arms while
the torso moves: the offset goes from ``offset_a`` at state ``state_a`` to ``offset_b`` at state
``state_b`` in proportion to the progress lambda(s) = clip((s - state_a) . w, 0, 1),
w = (state_b - state_a) / |state_b - state_a|^2 (states (q1 [rad], x [m], z [m]), the planner's
state units). The offset is then a function of the state, so validity stays a property of the
state; both ends within the arms' reach disc keep every blend within it (the disc is convex).

Per unit of an edge's parameter the offset moves at most |offset_b - offset_a| |(b - a) . w|
(lambda is 1-Lipschitz in (s . w) and clipping does not increase it): the certified edge check
adds this to the payload's speed bound.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.validate import as_points, finite_scalar


def _pair(v, name: str) -> tuple[float, float]:
    try:
        a, b = v
    except (TypeError, ValueError):
        raise InvalidInputError(name, f"expected (forward, up) [m], got {v!r}") from None
    return (finite_scalar(a, f"{name}[0]"), finite_scalar(b, f"{name}[1]"))


@dataclass(frozen=True)
class PayloadHold:
    """A fixed (``offset_b`` None) or blended hold; see the module docstring."""

    offset_a: tuple[float, float]
    offset_b: tuple[float, float] | None = None
    state_a: tuple[float, float, float] | None = None
    state_b: tuple[float, float, float] | None = None

    def __post_init__(self):
        object.__setattr__(self, "offset_a", _pair(self.offset_a, "offset_a"))
        if self.offset_b is None:
            return
        object.__setattr__(self, "offset_b", _pair(self.offset_b, "offset_b"))
        for n in ("state_a", "state_b"):
            v = getattr(self, n)
            if v is None:
                raise InvalidInputError(n, "a blended hold needs both states")
            arr, single = as_points(v, n, width=3)
            if not single:
                raise InvalidInputError(n, f"expected one state (q1, x, z), got shape {arr.shape}")
            object.__setattr__(self, n, tuple(float(x) for x in arr[0]))
        if math.dist(self.state_a, self.state_b) == 0.0:
            raise InvalidInputError("state_b", "equals state_a: a blend needs two distinct states")

    @property
    def blended(self) -> bool:
        return self.offset_b is not None

    @property
    def w(self) -> np.ndarray:
        """(3,) progress direction (state_b - state_a) / |state_b - state_a|^2."""
        d = np.subtract(self.state_b, self.state_a)
        return d / float(d @ d)

    def progress(self, states: np.ndarray) -> np.ndarray:
        """lambda (N,) in [0, 1] for (N, 3) states."""
        return np.clip((np.asarray(states, float) - np.asarray(self.state_a)) @ self.w, 0.0, 1.0)

    def offsets(self, states: np.ndarray) -> np.ndarray:
        """(N, 2) (forward, up) offsets [m] for (N, 3) TCP states."""
        n = np.asarray(states).shape[0]
        a = np.asarray(self.offset_a)
        if not self.blended:
            return np.tile(a, (n, 1))
        lam = self.progress(states)
        return a + lam[:, None] * (np.asarray(self.offset_b) - a)

    def max_forward_m(self) -> float:
        """Largest |forward| offset of the hold [m]."""
        return max(abs(self.offset_a[0]), abs(self.offset_b[0])) if self.blended else abs(self.offset_a[0])

    def kernel_params(self) -> list[float]:
        """The 9 kernel entries 16-24: blend flag, offset_b (2), state_a (3), w (3)."""
        if not self.blended:
            return [0.0] * 9
        return [1.0, *self.offset_b, *self.state_a, *self.w.tolist()]
