"""The retimed trajectory: the path q(s) and the time law s(t) (piecewise-constant path acceleration)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from feasibility.errors import InvalidInputError


class TimeLawSampling:
    """Sampling of a path q(s) under a time law s(t): subclasses give ``path``, ``duration_s`` and
    ``_params(t) -> (s, sd, sdd)`` for (K,) times clamped to [0, duration]."""

    def sample(self, t_s):
        """Positions, velocities, accelerations at times ``t_s``, clamped to [0, duration].

        ``t_s``: scalar or (K,) [s] -> (q, qd, qdd), each (3,) or (K, 3) [rad, rad/s, rad/s^2].
        """
        t = np.asarray(t_s, dtype=float)
        scalar = t.ndim == 0
        t = np.atleast_1d(t)
        if t.ndim != 1:
            raise InvalidInputError("t_s", f"expected a scalar or shape (K,), got shape {t.shape}")
        if not np.isfinite(t).all():
            raise InvalidInputError("t_s", "contains NaN or inf")
        t = np.clip(t, 0.0, self.duration_s)
        s, v, u = self._params(t)
        dq = self.path(s, 1)
        q = self.path(s)
        qd = dq * v[:, None]
        qdd = self.path(s, 2) * (v * v)[:, None] + dq * u[:, None]
        if scalar:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def sample_uniform(self, rate_hz: float):
        """Samples at a uniform spacing <= 1/rate_hz including both endpoints.

        Returns (t, q, qd, qdd): t (K,) [s], the others (K, 3).
        """
        rate = float(rate_hz)
        if not (math.isfinite(rate) and rate > 0.0):
            raise InvalidInputError("rate_hz", f"must be a finite number > 0, got {rate_hz!r}")
        n = max(2, int(math.ceil(self.duration_s * rate - 1e-9)) + 1)
        t = np.linspace(0.0, self.duration_s, n)
        q, qd, qdd = self.sample(t)
        return t, q, qd, qdd


@dataclass(frozen=True, eq=False)
class Trajectory(TimeLawSampling):
    """A retimed joint trajectory: path q(s) and a piecewise constant-sdd time law s(t).

    Attributes:
        path: the geometric path (a ``toppra.SplineInterpolator``), q(s) of shape (3,) per s.
        grid_s: (N+1,) gridpoints of the path parameter.
        sd: (N+1,) path speed ds/dt at the gridpoints [1/s]; 0 at both ends (rest to rest).
        sdd: (N,) constant path acceleration on each interval [1/s^2].
        t_grid_s: (N+1,) times at the gridpoints [s].
    """

    path: object = field(repr=False)
    grid_s: np.ndarray = field(repr=False)
    sd: np.ndarray = field(repr=False)
    sdd: np.ndarray = field(repr=False)
    t_grid_s: np.ndarray = field(repr=False)

    @classmethod
    def from_grid(cls, path, grid_s, sd) -> "Trajectory":
        """Build the constant-acceleration time law (same formulas as toppra's ParametrizeConstAccel)."""
        grid_s = np.asarray(grid_s, dtype=float)
        sd = np.asarray(sd, dtype=float)
        ds = np.diff(grid_s)
        sdd = 0.5 * (sd[1:] ** 2 - sd[:-1] ** 2) / ds
        dt = 2.0 * ds / (sd[:-1] + sd[1:])
        t = np.concatenate([[0.0], np.cumsum(dt)])
        for a in (grid_s, sd, sdd, t):
            a.setflags(write=False)
        return cls(path=path, grid_s=grid_s, sd=sd, sdd=sdd, t_grid_s=t)

    @property
    def duration_s(self) -> float:
        return float(self.t_grid_s[-1])

    @property
    def dof(self) -> int:
        return 3

    def _params(self, t):
        idx = np.clip(np.searchsorted(self.t_grid_s, t, side="right") - 1, 0, self.sdd.size - 1)
        dt = t - self.t_grid_s[idx]
        u = self.sdd[idx]
        v = self.sd[idx] + dt * u
        s = self.grid_s[idx] + dt * self.sd[idx] + 0.5 * dt * dt * u
        # rounding can push s a hair past the end of the path interval: keep it on the path
        s = np.clip(s, self.grid_s[0], self.grid_s[-1])
        return s, np.maximum(v, 0.0), u
