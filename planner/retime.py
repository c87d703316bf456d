"""Time-optimal retiming of a joint path with TOPP-RA under joint speed and motor torque limits.

The path (q1, q2, q3)(s) is a not-a-knot cubic spline through the waypoints (TOPP-RA's
``SplineInterpolator``). Constraints:

* joint speed limits on all three joints (limits times ``speed_backoff``; ``SpeedConstraint``, the
  bound toppra's ``JointVelocityConstraint`` computes, in numpy);
* a torque constraint on tau2, tau3 (limits shrunk by ``tau_backoff_nm``; tau1 unconstrained),
  from the Pinocchio inverse dynamics of ``feasibility.dynamics.TorsoDynamics``. It is a batched
  ``LinearConstraint``: the coefficients a(s), b(s), c(s) of tau = a sdd + b sd^2 + c come from
  one vectorized inverse-dynamics call over the whole grid, and are converted to TOPP-RA's
  *Interpolation* scheme (the default Collocation scheme violates the limits by tens to hundreds
  of N m between gridpoints, ``docs/implementation-notes.md``);
* optionally ``JointAccelerationConstraint`` (Interpolation scheme).

The solver is ``seidel`` and the time law is *constant path acceleration per grid interval*
(``ParametrizeConstAccel``); the default spline re-fit parametrizer changes qdd by several rad/s^2.
Rest to rest: sd = 0 at both ends. Before TOPP-RA, the static torques gravity(q(s)) on the grid
are checked against the (shrunk) limits, so an infeasible path says *where* it is infeasible.

The backward (controllable sets) and forward passes run as a tight loop over toppra's seidel solver
wrapper (``backend="fast"``, the same steps and constants as toppra's Python loop, which costs
about 3x more); ``backend="toppra"`` runs toppra's own ``compute_parameterization`` instead.

Expected failures are ``Status.RETIME_INFEASIBLE`` with a reason, never an exception.
``dynamics`` may be any object with batch ``inverse_dynamics(q, qd, qdd)`` and ``gravity(q)``
over (N, 3) arrays returning (N, 3) torques [N m] (``TorsoDynamics`` is the one the project uses).
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
import toppra as ta
import toppra.algorithm as ta_algo
import toppra.constraint as ta_constraint
from toppra.constants import INFTY, MAX_TRIES, SMALL, TINY
from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate
from toppra.solverwrapper.cy_seidel_solverwrapper import seidelWrapper

from feasibility.errors import BackendError, InvalidInputError

from .status import Status

logger = logging.getLogger(__name__)
logging.getLogger("toppra").setLevel(logging.ERROR)   # its warnings/debug output cost time and say little



# ---------------------------------------------------------------------------------- trajectory
@dataclass(frozen=True, eq=False)
class Trajectory:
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


# ---------------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class RetimeResult:
    """Outcome of ``retime``.

    Attributes:
        status: ``Status.OK`` or ``Status.RETIME_INFEASIBLE``.
        reason: human-readable explanation ("" when ok).
        trajectory: the ``Trajectory`` when ok, else None.
        gridpoints: number of grid intervals N used (N+1 gridpoints).
        timings: {"setup_s", "solve_s", "total_s"} wall-clock seconds.
        return_code: TOPP-RA's return code name ("Ok", "FailUncontrollable", ...) or
            "static_precheck" when the static torque check failed before TOPP-RA ran.
        failing_s: the path position where it failed (None when ok).
    """

    status: Status
    reason: str
    trajectory: Trajectory | None
    gridpoints: int
    timings: dict
    return_code: str = ""
    failing_s: float | None = None

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def duration_s(self) -> float | None:
        return None if self.trajectory is None else self.trajectory.duration_s


# ---------------------------------------------------------------------------------- constraint
class BatchedTorqueConstraint(ta_constraint.LinearConstraint):
    """tau_lo <= tau_j <= tau_hi for the joints ``rows`` (default q2, q3), Interpolation scheme.

    a, b, c come from one batched call ``dynamics.inverse_dynamics`` over 3(N+1) states:
    c = ID(q, 0, 0), a = ID(q, 0, q') - c, b = ID(q, q', q'') - c.
    """

    def __init__(self, dynamics, tau_limits_nm, rows=(1, 2)):
        super().__init__()
        self.dynamics = dynamics
        self.rows = tuple(rows)
        lim = np.asarray(tau_limits_nm, dtype=float)
        k = len(self.rows)
        self.identical = True
        self.set_discretization_type(ta_constraint.DiscretizationType.Interpolation)
        self.dof = 3
        self._F = np.vstack([np.eye(k), -np.eye(k)])
        self._g = np.concatenate([lim[:, 1], -lim[:, 0]])

    def compute_constraint_params(self, path, gridpoints):
        n = gridpoints.shape[0]
        p = path(gridpoints)
        ps = path(gridpoints, 1)
        pss = path(gridpoints, 2)
        z = np.zeros_like(p)
        tau = self.dynamics.inverse_dynamics(np.concatenate([p, p, p]), np.concatenate([z, z, ps]),
                                             np.concatenate([z, ps, pss]))[:, self.rows]
        c = tau[:n]
        a = tau[n:2 * n] - c
        b = tau[2 * n:] - c
        return canlinear_colloc_to_interpolate(a, b, c, self._F, self._g, None, None, gridpoints, identical=True)


class SpeedConstraint(ta_constraint.LinearConstraint):
    """|qd_j| <= vmax_j as the bound sd^2 <= min_j (vmax_j / |q_j'(s)|)^2 (what toppra's
    ``JointVelocityConstraint`` computes, in numpy and without its per-instance string formatting)."""

    def __init__(self, vmax_rad_s):
        super().__init__()
        self.vmax = np.asarray(vmax_rad_s, dtype=float)
        self.dof = self.vmax.size

    def compute_constraint_params(self, path, gridpoints):
        qs = path(gridpoints, 1)
        with np.errstate(divide="ignore"):
            ratio = np.where(np.abs(qs) > 0.0, (self.vmax / np.abs(qs)) ** 2, np.inf)
        xbound = np.zeros((gridpoints.shape[0], 2))
        xbound[:, 1] = np.minimum(ratio.min(axis=1), INFTY)
        return None, None, None, None, None, None, xbound


# ---------------------------------------------------------------------------------- TOPP-RA passes
def _controllable_sets(sw, n: int, sd_end: float) -> np.ndarray:
    """Backward pass, as toppra's ``compute_controllable_sets``: K (N+1, 2) of squared speeds; NaN rows on failure."""
    K = np.zeros((n + 1, 2))
    K[n] = sd_end ** 2
    g_up = np.array([1e-9, -1.0])
    g_lo = -g_up
    nan = np.nan
    solve = sw.solve_stagewise_optim
    sw.setup_solver()
    for i in range(n - 1, -1, -1):
        lo, hi = K[i + 1, 0], K[i + 1, 1]
        xu = solve(i, None, g_up, nan, nan, lo, hi)[1]
        xl = solve(i, None, g_lo, nan, nan, lo, hi)[1]
        if xl != xl or xu != xu:
            K[i] = nan
            return K
        K[i, 0] = xl if xl > 0.0 else 0.0
        K[i, 1] = xu
    sw.close_solver()
    return K


def _forward_pass(sw, n: int, K: np.ndarray, sd_start: float):
    """Forward pass, as toppra's ``compute_parameterization``: (xs (N+1,), code) with code "Ok",
    "FailUncontrollable" (start speed outside K[0]) or "ErrUnknown" (NaN: the pass failed)."""
    x0 = sd_start ** 2
    if x0 + SMALL < K[0, 0] or K[0, 1] + SMALL < x0:
        return None, "FailUncontrollable"
    deltas = np.asarray(sw.get_deltas(), dtype=float)
    xs = np.zeros(n + 1)
    xs[0] = x0
    g = np.array([0.0, -1.0])
    solve = sw.solve_stagewise_optim
    tries = 0
    sw.setup_solver()
    i = 0
    while i < n:
        g[0] = -2.0 * deltas[i]
        u = solve(i, None, g, xs[i], xs[i], K[i + 1, 0], K[i + 1, 1])[0]
        if u != u:
            if tries < MAX_TRIES:
                xs[i] = max(xs[i] - TINY, 0.999 * xs[i])
                tries += 1
                continue
            xs[i + 1:] = np.nan
            break
        tries = 0
        x_next = xs[i] + 2.0 * deltas[i] * u
        x_next = max(x_next - TINY, 0.9999 * x_next)
        xs[i + 1] = min(K[i + 1, 1], max(K[i + 1, 0], x_next))
        i += 1
    sw.close_solver()
    return xs, ("ErrUnknown" if np.isnan(xs).any() else "Ok")


# ---------------------------------------------------------------------------------- validation
def _as_waypoints(waypoints) -> np.ndarray:
    try:
        w = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError("waypoints", f"expected numbers of shape (M, 3), got {type(waypoints).__name__}") from exc
    if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 2:
        raise InvalidInputError("waypoints", f"expected shape (M, 3) with M >= 2 (q1, q2, q3) [rad], got shape {w.shape}")
    if not np.isfinite(w).all():
        bad = int(np.flatnonzero(~np.isfinite(w).all(axis=1))[0])
        raise InvalidInputError("waypoints", f"contains NaN or inf (first at row {bad}: {w[bad].tolist()})")
    return w


def _path_parameter(w: np.ndarray, s) -> np.ndarray:
    if s is None:
        seg = np.linalg.norm(np.diff(w, axis=0), axis=1)
        if (seg <= 0.0).any():
            i = int(np.flatnonzero(seg <= 0.0)[0])
            raise InvalidInputError("waypoints", f"rows {i} and {i + 1} are identical ({w[i].tolist()}); "
                                                 "model a dwell as separate rest-to-rest segments")
        return np.concatenate([[0.0], np.cumsum(seg)]) / seg.sum()
    sv = np.asarray(s, dtype=float)
    if sv.shape != (w.shape[0],):
        raise InvalidInputError("s", f"expected shape ({w.shape[0]},) to match the waypoints, got {sv.shape}")
    if not np.isfinite(sv).all():
        raise InvalidInputError("s", "contains NaN or inf")
    if (np.diff(sv) <= 0.0).any():
        i = int(np.flatnonzero(np.diff(sv) <= 0.0)[0])
        raise InvalidInputError("s", f"must increase strictly, got s[{i}] = {sv[i]:g}, s[{i + 1}] = {sv[i + 1]:g}")
    return sv


def _tau_limits(tau_limits_nm, backoff: float) -> np.ndarray:
    try:
        lim = np.asarray(tau_limits_nm, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError("tau_limits_nm", f"expected ((lo, hi), (lo, hi)) [N m], got {tau_limits_nm!r}") from exc
    if lim.shape != (2, 2) or not np.isfinite(lim).all():
        raise InvalidInputError("tau_limits_nm", f"expected finite ((tau2_lo, tau2_hi), (tau3_lo, tau3_hi)) [N m], got {tau_limits_nm!r}")
    shrunk = lim + np.array([backoff, -backoff])
    for j in range(2):
        if not shrunk[j, 0] < shrunk[j, 1]:
            raise InvalidInputError("tau_limits_nm", f"tau{j + 2} limits {lim[j].tolist()} N m leave no room after "
                                                     f"the {backoff:g} N m backoff")
    return shrunk


def _positive3(value, name: str) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(name, f"expected 3 positive numbers, got {value!r}") from exc
    if v.shape != (3,) or not np.isfinite(v).all() or (v <= 0.0).any():
        raise InvalidInputError(name, f"expected 3 finite positive numbers (q1, q2, q3), got {np.asarray(value).tolist()}")
    return v


def _fmt_s(x: float) -> str:
    return f"{x:.3g}" if abs(x) < 1e3 else f"{x:.4g}"


def _static_precheck(grid, tau_static, shrunk, backoff):
    """First (by s) stretch of the grid where a static torque leaves the shrunk limits, or None."""
    first = None
    for j in range(2):
        t = tau_static[:, j]
        for side, bad in (("below", t < shrunk[j, 0]), ("above", t > shrunk[j, 1])):
            if not bad.any():
                continue
            i0 = int(np.flatnonzero(bad)[0])
            i1 = i0
            while i1 + 1 < bad.size and bad[i1 + 1]:
                i1 += 1
            k = i0 + int(np.argmax(np.abs(t[i0:i1 + 1])))
            if first is None or i0 < first[0]:
                first = (i0, i1, k, j, side)
    if first is None:
        return None
    i0, i1, k, j, side = first
    lim = shrunk[j, 0] if side == "below" else shrunk[j, 1]
    orig = lim - backoff if side == "below" else lim + backoff
    extra = f" ({orig:.1f} N m limit with a {backoff:g} N m backoff)" if backoff else ""
    reason = (f"static tau{j + 2} = {tau_static[k, j]:.1f} N m {side} {lim:.1f} N m{extra} "
              f"at s in [{_fmt_s(grid[i0])}, {_fmt_s(grid[i1])}]")
    return reason, float(grid[k])


# ---------------------------------------------------------------------------------- retime
def retime(waypoints, dynamics, tau_limits_nm, speed_limits_rad_s, *, s=None, accel_limits_rad_s2=None,
           gridpoints: int = 200, tau_backoff_nm: float = 0.2, speed_backoff: float = 0.995,
           backend: str = "fast", grid_spacing: str = "cosine") -> RetimeResult:
    """Retime a joint path rest to rest, time-optimally under speed, torque (and acceleration) limits.

    Args:
        waypoints: (M, 3) joint positions (q1, q2, q3) [rad], M >= 2.
        dynamics: ``TorsoDynamics`` (or any object with batch ``inverse_dynamics`` and ``gravity``).
        tau_limits_nm: ((tau2_lo, tau2_hi), (tau3_lo, tau3_hi)) motor torque limits [N m].
        speed_limits_rad_s: (3,) symmetric joint speed limits (q1, q2, q3) [rad/s].
        s: (M,) strictly increasing path parameter of the waypoints; default: cumulative joint-space
            arc length normalised to [0, 1].
        accel_limits_rad_s2: optional (3,) symmetric joint acceleration limits [rad/s^2].
        gridpoints: number of grid intervals N (N+1 gridpoints).
        grid_spacing: "cosine" (default: s_k = (1 - cos(pi k / N)) / 2, dense at both ends) or
            "uniform". A rest-to-rest motion spends much of its time at low path speed near the
            ends, where the Interpolation scheme's O(ds) conservatism costs the most time; the
            cosine grid puts the points there. Measured on lift phases at N = 200: duration
            within 0.01-0.5 % of a 3200-point uniform grid, against 1.5-3 % for a uniform grid.
        tau_backoff_nm: the torque limits are shrunk by this much for TOPP-RA [N m] (between
            gridpoints the torque exceeds the enforced bound by O(1/N^2)).
        speed_backoff: the speed (and acceleration) limits are scaled by this factor.
        backend: "fast" (default: the TOPP-RA backward/forward passes as a tight loop over toppra's
            seidel solver wrapper, the same arithmetic as toppra's own loop) or "toppra"
            (``toppra.algorithm.TOPPRA.compute_parameterization``, the reference).
    Returns:
        RetimeResult (``Status.OK`` with a Trajectory, or ``Status.RETIME_INFEASIBLE`` with a reason
        naming the joint, the path position and the torque).
    Raises:
        InvalidInputError: malformed arguments.
        BackendError: TOPP-RA failed in an unexpected way (an exception, not a return code).
    """
    t0 = time.perf_counter()
    if backend not in ("fast", "toppra"):
        raise InvalidInputError("backend", f"expected 'fast' or 'toppra', got {backend!r}")
    w = _as_waypoints(waypoints)
    sv = _path_parameter(w, s)
    if not isinstance(gridpoints, (int, np.integer)) or isinstance(gridpoints, bool) or gridpoints < 2:
        raise InvalidInputError("gridpoints", f"expected an int >= 2 (number of grid intervals), got {gridpoints!r}")
    backoff = float(tau_backoff_nm)
    if not (math.isfinite(backoff) and backoff >= 0.0):
        raise InvalidInputError("tau_backoff_nm", f"must be finite and >= 0, got {tau_backoff_nm!r}")
    sb = float(speed_backoff)
    if not (math.isfinite(sb) and 0.0 < sb <= 1.0):
        raise InvalidInputError("speed_backoff", f"must be in (0, 1], got {speed_backoff!r}")
    shrunk = _tau_limits(tau_limits_nm, backoff)
    vmax = _positive3(speed_limits_rad_s, "speed_limits_rad_s") * sb
    amax = None if accel_limits_rad_s2 is None else _positive3(accel_limits_rad_s2, "accel_limits_rad_s2") * sb
    n = int(gridpoints)

    def _timings(t_setup, t_solve):
        return {"setup_s": t_setup, "solve_s": t_solve, "total_s": time.perf_counter() - t0}

    try:
        path = ta.SplineInterpolator(sv, w)
    except Exception as exc:
        raise BackendError("toppra", f"SplineInterpolator failed: {exc}") from exc
    lo, hi = path.path_interval
    if grid_spacing == "uniform":
        grid = np.linspace(lo, hi, n + 1)
    elif grid_spacing == "cosine":
        grid = lo + (hi - lo) * 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, n + 1)))
    else:
        raise InvalidInputError("grid_spacing", f"expected 'uniform' or 'cosine', got {grid_spacing!r}")
    grid[0], grid[-1] = lo, hi

    # static pre-check: where gravity alone breaks a limit, no time law can help
    tau_static = np.asarray(dynamics.gravity(path(grid)))[:, 1:]
    pre = _static_precheck(grid, tau_static, shrunk, backoff)
    if pre is not None:
        reason, s_fail = pre
        logger.info("retime infeasible: %s", reason)
        return RetimeResult(Status.RETIME_INFEASIBLE, reason, None, n, _timings(time.perf_counter() - t0, 0.0),
                            return_code="static_precheck", failing_s=s_fail)

    try:
        cons = [SpeedConstraint(vmax), BatchedTorqueConstraint(dynamics, shrunk)]
        if amax is not None:
            cons.append(ta_constraint.JointAccelerationConstraint(
                amax, discretization_scheme=ta_constraint.DiscretizationType.Interpolation))
        if backend == "fast":
            sw = seidelWrapper(cons, path, grid, solve_lp1d=True)
            t_setup = time.perf_counter() - t0
            t1 = time.perf_counter()
            K = _controllable_sets(sw, n, 0.0)
            if np.isnan(K).any():
                xs, code_name = None, "FailUncontrollable"
            else:
                xs, code_name = _forward_pass(sw, n, K, 0.0)
            sd = None if xs is None else np.sqrt(xs)
        else:
            inst = ta_algo.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel",
                                  parametrizer="ParametrizeConstAccel")
            t_setup = time.perf_counter() - t0
            t1 = time.perf_counter()
            _, sd, _, K = inst.compute_parameterization(0.0, 0.0, return_data=True)
            code = inst.problem_data.return_code
            code_name = getattr(code, "name", str(code))
        t_solve = time.perf_counter() - t1
    except InvalidInputError:
        raise
    except Exception as exc:
        raise BackendError("toppra", f"{type(exc).__name__}: {exc}") from exc

    if sd is None or not np.isfinite(sd).all() or code_name != "Ok":
        if K is not None and np.isnan(K).any():
            i = int(np.flatnonzero(np.isnan(K).any(axis=1)).max())     # the backward pass stops here
            where = f"the controllable set at grid index {i} / {n} (s = {_fmt_s(grid[i])}) cannot be computed"
        elif sd is not None and np.isnan(sd).any():
            i = int(np.flatnonzero(np.isnan(sd))[0])
            where = f"the forward pass failed at grid index {i} / {n} (s = {_fmt_s(grid[i])})"
        else:
            i = 0
            where = f"rest is not controllable at s = {_fmt_s(grid[0])}"
        peak = np.abs(tau_static).max(axis=0)
        reason = (f"TOPP-RA {code_name}: {where}; peak static |tau2| = {peak[0]:.1f}, |tau3| = {peak[1]:.1f} N m "
                  f"vs limits {shrunk[0].round(1).tolist()}, {shrunk[1].round(1).tolist()} N m")
        logger.info("retime infeasible: %s", reason)
        return RetimeResult(Status.RETIME_INFEASIBLE, reason, None, n, _timings(t_setup, t_solve),
                            return_code=code_name, failing_s=float(grid[i]))

    traj = Trajectory.from_grid(path, grid, np.maximum(sd, 0.0))
    res = RetimeResult(Status.OK, "", traj, n, _timings(t_setup, t_solve), return_code=code_name)
    logger.debug("retimed %d waypoints, N = %d: %.4f s in %.2f ms", w.shape[0], n, traj.duration_s,
                 1e3 * res.timings["total_s"])
    return res


__all__ = ["retime", "RetimeResult", "Trajectory", "BatchedTorqueConstraint", "SpeedConstraint"]
