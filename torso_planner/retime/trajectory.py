"""The retimed trajectory: the path q(s) and the time law s(t) (piecewise-constant path acceleration).

``kernel_args()`` hands the arrays of the time law and of the path to the compiled sampling
(``torso_planner.retime.sampling_jit``, which gives the values of the numpy methods here bit for
bit). ``sample`` uses it when numba is already loaded in the process (``kernels.sampling_if_numba_loaded``),
its numpy operations otherwise; ``sample_derivatives`` is numpy (the verification calls the kernel).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.retime import kernels

_NO_KNOTS = np.zeros(0)
"""The integral knots of a law that has none (the constant-sdd law's ``_law_args``)."""


def _as_float64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _spline_args(path) -> tuple | None:
    """(x (J+1,), c0 (4, J, 3), c1 (3, J, 3), c2 (2, J, 3), c3 (1, J, 3)): the knots [path parameter] and
    the coefficients of q(s) and of its first three derivatives (toppra's ``cspl``, ``cspld``,
    ``cspldd`` and ``cspl.derivative(3)``: the splines the numpy methods evaluate) of a toppra
    ``SplineInterpolator`` of three joints; None for any other path."""
    cls = type(path)
    if cls.__name__ != "SplineInterpolator" or not cls.__module__.startswith("toppra"):
        return None
    from scipy.interpolate import PPoly                 # loaded with toppra
    from toppra.interpolator import SplineInterpolator

    if cls.__call__ is not SplineInterpolator.__call__:
        return None
    polys = (getattr(path, "cspl", None), getattr(path, "cspld", None), getattr(path, "cspldd", None))
    if not all(isinstance(p, PPoly) and type(p).__call__ is PPoly.__call__ and p.extrapolate is True and p.axis == 0
               for p in polys):
        return None
    polys = polys + (_third_derivative(path),)
    x = polys[0].x
    if x.dtype != np.float64 or x.ndim != 1 or x.size < 2 or not (np.diff(x) > 0.0).all():
        return None
    coeffs = []
    for order, p in enumerate(polys):
        c = p.c
        if (c.dtype != np.float64 or c.shape != (4 - order, x.size - 1, 3)
                or (p.x is not x and not np.array_equal(p.x, x))):
            return None
        coeffs.append(_as_float64(c))
    return (_as_float64(x), *coeffs)


class TimeLawSampling:
    """Sampling of a path q(s) under a time law s(t): subclasses give ``path``, ``duration_s`` and
    ``_params(t) -> (s, sd, sdd)`` for (K,) times clamped to [0, duration]; ``_law_args()`` describes
    the law to the compiled kernels (None: a law they do not know)."""

    def _law_args(self) -> tuple | None:
        """(kind, t_grid, grid_s, sd, sdd, p_knots, window) in the layout of ``sampling_jit``, or None."""
        return None

    @cached_property
    def _kernel_args(self) -> tuple | None:
        law = self._law_args()
        spline = None if law is None else _spline_args(self.path)
        return None if spline is None else (law, spline)

    def kernel_args(self) -> tuple | None:
        """(law, spline): this trajectory's arrays for the compiled kernels of the verification
        (``torso_planner.retime.sampling_jit``: the time law as ``kind, t_grid, grid_s, sd, sdd,
        p_knots, window``, the path as ``x, c0, c1, c2, c3``; computed once), or None when the law or
        the path is of a kind they do not evaluate (then only the numpy methods sample it)."""
        return self._kernel_args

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
        k = kernels.sampling_if_numba_loaded()
        args = None if k is None else self.kernel_args()
        if args is not None:                       # compiled: the same values bit for bit
            q, qd, qdd, jerk, snap = (np.empty((t.size, 3)) for _ in range(5))
            k.sample_derivatives(*args[0], *args[1], np.ascontiguousarray(t), q, qd, qdd, jerk, snap)
        else:
            s, v, u = self._params(t)
            dq = self.path(s, 1)
            q = self.path(s)
            qd = dq * v[:, None]
            qdd = self.path(s, 2) * (v * v)[:, None] + dq * u[:, None]
        if scalar:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def _position(self, t):
        """s at (K,) times ``t`` in [0, duration] (``_params``'s first value; subclasses may compute it alone)."""
        return self._params(t)[0]

    def sample_derivatives(self, t_s):
        """Positions and their first four time derivatives at (K,) times ``t_s`` clamped to [0, duration].

        Returns (q, qd, qdd, qddd, qdddd), each (K, 3) [rad, /s, /s^2, /s^3, /s^4]. The time law is
        piecewise polynomial (``breakpoints_s``) and the path a cubic spline (knots
        ``path_knots_s``): at a breakpoint the values are the right-hand limits; between them the
        path jerk uses sddd of the piece and the snap is q3 sd^4... written with q_k = d^k q/ds^k:
        qddd = q3 sd^3 + 3 q2 sd sdd + q1 sddd, qdddd = 6 q3 sd^2 sdd + q2 (3 sdd^2 + 4 sd sddd)
        (q4 = 0: cubic spline; sdddd = 0: sddd is piecewise constant).
        """
        t = np.clip(np.atleast_1d(np.asarray(t_s, dtype=float)), 0.0, self.duration_s)
        s, v, u, j = self._params_jerk(t)
        d1, d2, d3 = self.path(s, 1), self.path(s, 2), _third_derivative(self.path)(s)
        v_, u_, j_ = v[:, None], u[:, None], j[:, None]
        qd = d1 * v_
        qdd = d2 * v_ ** 2 + d1 * u_
        qddd = d3 * (v_ * v_ * v_) + 3.0 * d2 * v_ * u_ + d1 * j_
        qdddd = 6.0 * d3 * v_ ** 2 * u_ + d2 * (3.0 * u_ ** 2 + 4.0 * v_ * j_)
        return self.path(s), qd, qdd, qddd, qdddd

    def path_knots_s(self) -> np.ndarray:
        """(J,) interior knots of the path spline, where its third derivative may jump [path parameter]."""
        x = np.asarray(self.path.cspl.x, dtype=float)
        return x[1:-1]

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

    def breakpoints_s(self) -> np.ndarray:
        """Interior times where the time law's path acceleration jumps (the grid times) [s]."""
        return np.asarray(self.t_grid_s[1:-1], dtype=float)

    def _law_args(self) -> tuple | None:
        if (type(self) is not Trajectory or self.sdd.size < 1 or self.t_grid_s.size != self.sdd.size + 1
                or self.grid_s.size != self.sdd.size + 1):
            return None                          # a subclass may evaluate its law otherwise: numpy only
        return (0, _as_float64(self.t_grid_s), _as_float64(self.grid_s), _as_float64(self.sd), _as_float64(self.sdd),
                _NO_KNOTS, 1.0)

    def _params_jerk(self, t):
        s, v, u = self._params(t)
        return s, v, u, np.zeros_like(u)

    def _params(self, t):
        idx = np.clip(np.searchsorted(self.t_grid_s, t, side="right") - 1, 0, self.sdd.size - 1)
        dt = t - self.t_grid_s[idx]
        u = self.sdd[idx]
        v = self.sd[idx] + dt * u
        s = self.grid_s[idx] + dt * self.sd[idx] + 0.5 * dt * dt * u
        # rounding can push s a hair past the end of the path interval: keep it on the path
        s = np.clip(s, self.grid_s[0], self.grid_s[-1])
        return s, np.maximum(v, 0.0), u


def _third_derivative(path):
    """Third derivative d^3 q / ds^3 of a toppra ``SplineInterpolator`` (its scipy ``CubicSpline``): piecewise constant."""
    return path.cspl.derivative(3)


@dataclass(frozen=True, eq=False)
class PiecewiseTrajectory:
    """Rest-to-rest trajectories played one after the other (a phase split at sharp corners).

    Each piece starts and ends at rest with zero acceleration (``SmoothedTrajectory``) and the end
    of one is the start of the next (the same waypoint), so q is continuous, qd = qdd = 0 at every
    junction, and the torques are continuous there (the static torques of the junction pose); each
    piece is verified on its own (``torso_planner.tasks.phase``), its torque-rate bound up to its end points,
    so the bound holds across the junctions too.

    Attributes:
        pieces: the trajectories in order (``Trajectory`` or ``SmoothedTrajectory``), each with its own path.
    """

    pieces: tuple
    _starts: np.ndarray = field(repr=False, default=None)

    def __post_init__(self):
        pieces = tuple(self.pieces)
        if not pieces:
            raise InvalidInputError("pieces", "needs at least one trajectory")
        object.__setattr__(self, "pieces", pieces)
        d = np.array([p.duration_s for p in pieces], dtype=float)
        object.__setattr__(self, "_starts", np.concatenate([[0.0], np.cumsum(d)[:-1]]))

    @property
    def duration_s(self) -> float:
        return float(self._starts[-1] + self.pieces[-1].duration_s)

    @property
    def dof(self) -> int:
        return 3

    @property
    def start_times_s(self) -> np.ndarray:
        """(P,) start time of each piece [s]."""
        return self._starts.copy()

    def _dispatch(self, t, fn):
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration_s)
        idx = np.clip(np.searchsorted(self._starts, t, side="right") - 1, 0, len(self.pieces) - 1)
        if t.size == 0:                          # no times: empty arrays of each output's shape
            return list(fn(self.pieces[0], t))
        out = None
        for k in np.unique(idx):
            sel = idx == k
            vals = fn(self.pieces[k], t[sel] - self._starts[k])
            if out is None:
                out = [np.empty((t.size, 3)) for _ in vals]
            for o, v in zip(out, vals):
                o[sel] = v
        return out

    def sample(self, t_s):
        """As ``TimeLawSampling.sample``: (q, qd, qdd) at times clamped to [0, duration]; at a junction
        the next piece's start (the same pose at rest)."""
        t = np.asarray(t_s, dtype=float)
        if t.ndim > 1:
            raise InvalidInputError("t_s", f"expected a scalar or shape (K,), got shape {t.shape}")
        if not np.isfinite(t).all():
            raise InvalidInputError("t_s", "contains NaN or inf")
        q, qd, qdd = self._dispatch(t, lambda p, tt: p.sample(tt))
        if t.ndim == 0:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def sample_derivatives(self, t_s):
        """As ``TimeLawSampling.sample_derivatives``, piece by piece."""
        return tuple(self._dispatch(t_s, lambda p, tt: p.sample_derivatives(tt)))

    sample_uniform = TimeLawSampling.sample_uniform
