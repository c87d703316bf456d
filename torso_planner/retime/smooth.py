"""Torque-rate limited time laws: smoothing a TOPP-RA time law along the same path.

TOPP-RA's time-optimal law is bang-bang: the path acceleration sdd jumps between gridpoints, so the
motor torques tau = a(s) sdd + b(s) sd^2 + c(s) step (by about 200 N m at the start of a lift).
``SmoothedTrajectory`` replaces the time law s(t) by its moving average over a window T:

    s_T(tau) = (1/T) * integral of s over [tau - T, tau],  tau in [0, duration + T],

with s held at rest before the start and after the end. Then, exactly,

    sd_T(tau) = (s(tau) - s(tau - T)) / T,   sdd_T(tau) = (sd(tau) - sd(tau - T)) / T,

so sd_T >= 0 (the path is followed forward, never left: q(s) is the validated path), sdd_T is
continuous and starts and ends at 0 (rest to rest with zero acceleration), and the path jerk is
bounded by (max sdd - min sdd) / T. The torques become continuous and their rate is bounded;
``torso_planner.tasks.lift`` chooses T for a torque-rate limit and re-verifies (the averaged law is not the
time-optimal one, so torque and speed limits are checked again and the TOPP-RA limits tightened
if needed). The cost is about T of duration per phase.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from torso_planner.errors import InvalidInputError

from torso_planner.retime.trajectory import TimeLawSampling, Trajectory, _as_float64


@dataclass(frozen=True, eq=False)
class SmoothedTrajectory(TimeLawSampling):
    """``base``'s time law averaged over ``window_s`` [s] (same path, same interface as ``Trajectory``)."""

    base: Trajectory = field(repr=False)
    window_s: float
    _p_knots: np.ndarray = field(repr=False, default=None)

    def __post_init__(self):
        w = float(self.window_s)
        if not (math.isfinite(w) and w > 0.0):
            raise InvalidInputError("window_s", f"must be a finite number > 0, got {self.window_s!r}")
        b = self.base
        dt = np.diff(b.t_grid_s)
        s0 = b.grid_s[:-1]
        inc = s0 * dt + 0.5 * b.sd[:-1] * dt ** 2 + b.sdd * dt ** 3 / 6.0       # integral of s per interval
        object.__setattr__(self, "_p_knots", np.concatenate([[0.0], np.cumsum(inc)]))

    @property
    def path(self):
        return self.base.path

    @property
    def duration_s(self) -> float:
        return self.base.duration_s + float(self.window_s)

    @property
    def dof(self) -> int:
        return 3

    def breakpoints_s(self) -> np.ndarray:
        """Interior times where the averaged law's path jerk sddd_T jumps: the base law's grid times
        and the same shifted by the window [s]."""
        g = np.asarray(self.base.t_grid_s, dtype=float)
        b = np.unique(np.concatenate([g, g + float(self.window_s)]))
        return b[(b > 0.0) & (b < self.duration_s)]

    def _law_args(self) -> tuple | None:
        b = self.base
        if (type(self) is not SmoothedTrajectory or type(b) is not Trajectory or b.sdd.size < 1 or b.t_grid_s.size != b.sdd.size + 1
                or b.grid_s.size != b.sdd.size + 1 or self._p_knots.size != b.sdd.size + 1):
            return None
        return (1, _as_float64(b.t_grid_s), _as_float64(b.grid_s), _as_float64(b.sd), _as_float64(b.sdd),
                _as_float64(self._p_knots), float(self.window_s))

    def _params_jerk(self, tau):
        """(s, sd, sdd, sddd) of the averaged law; sddd_T = (sdd(tau) - sdd(tau - T)) / T."""
        return self._params(tau, jerk=True)

    def _base_state(self, t):
        """(s, sd, sdd, P = integral of s from 0) of the base law at times t, extended at rest."""
        b = self.base
        T = b.duration_s
        s_lo, s_hi = b.grid_s[0], b.grid_s[-1]
        tc = np.clip(t, 0.0, T)
        idx = np.clip(np.searchsorted(b.t_grid_s, tc, side="right") - 1, 0, b.sdd.size - 1)
        d = tc - b.t_grid_s[idx]
        u = b.sdd[idx]
        v = b.sd[idx] + d * u
        s = b.grid_s[idx] + d * b.sd[idx] + 0.5 * d * d * u
        p = self._p_knots[idx] + b.grid_s[idx] * d + 0.5 * b.sd[idx] * d * d + u * (d * d * d) / 6.0
        before, after = t < 0.0, t > T
        s = np.where(before, s_lo, np.where(after, s_hi, s))
        v = np.where(before | after, 0.0, v)
        u = np.where(before | after, 0.0, u)
        p = np.where(before, s_lo * t, np.where(after, self._p_knots[-1] + s_hi * (t - T), p))
        return s, v, u, p

    def _integral(self, t):
        """P = integral of the base law's s from 0 at times t, extended at rest (``_base_state``'s P alone)."""
        b = self.base
        T = b.duration_s
        tc = np.clip(t, 0.0, T)
        idx = np.clip(np.searchsorted(b.t_grid_s, tc, side="right") - 1, 0, b.sdd.size - 1)
        d = tc - b.t_grid_s[idx]
        p = self._p_knots[idx] + b.grid_s[idx] * d + 0.5 * b.sd[idx] * d * d + b.sdd[idx] * (d * d * d) / 6.0
        return np.where(t < 0.0, b.grid_s[0] * t, np.where(t > T, self._p_knots[-1] + b.grid_s[-1] * (t - T), p))

    def _position(self, tau):
        """s of the averaged law at times ``tau`` (the first value of ``_params``, computed alone)."""
        w = float(self.window_s)
        return np.clip((self._integral(tau) - self._integral(tau - w)) / w, self.base.grid_s[0], self.base.grid_s[-1])

    def _params(self, tau, jerk: bool = False):
        w = float(self.window_s)
        tau = np.asarray(tau, dtype=float)
        k = tau.size
        both = self._base_state(np.concatenate([np.ravel(tau), np.ravel(tau - w)]))   # at tau and tau - w at once
        (s1, s0), (v1, v0), (u1, u0), (p1, p0) = ((b[:k].reshape(tau.shape), b[k:].reshape(tau.shape)) for b in both)
        s = np.clip((p1 - p0) / w, self.base.grid_s[0], self.base.grid_s[-1])
        out = (s, np.maximum((s1 - s0) / w, 0.0), (v1 - v0) / w)
        return out + ((u1 - u0) / w,) if jerk else out
