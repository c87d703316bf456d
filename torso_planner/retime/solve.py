"""``retime``: time-optimal rest-to-rest retiming of a joint path under speed, torque (and acceleration) limits."""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import toppra.algorithm as ta_algo
import toppra.constraint as ta_constraint
from toppra.constants import MAX_TRIES, SMALL, TINY
from toppra.solverwrapper.cy_seidel_solverwrapper import seidelWrapper

from torso_planner.errors import BackendError, InvalidInputError

from torso_planner.plan.joint_spline import joint_spline
from torso_planner.status import Status
from torso_planner.retime.constraints import BatchedTorqueConstraint, SpeedConstraint
from torso_planner.retime.inputs import as_waypoints, fmt_s, path_parameter, positive3, tau_limits
from torso_planner.retime import compiled_passes
from torso_planner.retime.passes import controllable_sets, forward_pass, stage_rows
from torso_planner.retime.precheck import static_precheck
from torso_planner.retime.result import RetimeResult
from torso_planner.retime.trajectory import Trajectory

logger = logging.getLogger("torso_planner.retime")
logging.getLogger("toppra").setLevel(logging.ERROR)   # its warnings/debug output cost time and say little


def retime(waypoints, dynamics, tau_limits_nm, speed_limits_rad_s, *, s=None, accel_limits_rad_s2=None,
           gridpoints: int = 200, tau_backoff_nm: float = 0.2, speed_backoff: float = 0.995,
           backend: str = "compiled", grid_spacing: str = "cosine", tau_shift_nm=None,
           refine_grid: bool = False, kink_knots: float | None = None) -> RetimeResult:
    """Retime a joint path rest to rest, time-optimally under speed, torque (and acceleration) limits.

    Args:
        waypoints: (M, 3) joint positions (q1, q2, q3) [rad], M >= 2.
        dynamics: ``TorsoDynamics`` (or any object with batch ``inverse_dynamics`` and ``gravity``), or
            a sequence of them: the limits must then hold for every model (for a payload interval,
            the models at its two ends; torques are affine in the payload).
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
        backend: "compiled" (default: the passes compiled with our own stage solver,
            ``retime/passes_jit.py``), "fast" (a tight loop over toppra's seidel solver wrapper, the
            same arithmetic as toppra's loop) or "toppra" (its ``compute_parameterization``).
        tau_shift_nm: optional callable (N, 3) joint positions -> (N, 2) non-negative amounts [N m]
            by which the tau2, tau3 limits are shrunk at those positions (robustness: controller
            headroom + |J_i(q)| times the bound on an external TCP force, ``torso_planner.retime.robust``).
        refine_grid: False (default): the grid of ``grid_spacing`` alone, the limits enforced at its
            points (the Interpolation scheme: the torque at both ends of each interval). True: a grid
            on which the law keeps the limits between the gridpoints too, for paths whose torque
            varies fast along s (scene paths: waypoints every 1 cm, |q''| up to ~200, q1 moving):
            (1) the interior knots of the path spline are added to the grid (a grid point closer than
            ``KNOT_SNAP`` of the local spacing to a knot gives way to it): d^3q/ds^3 jumps at a knot,
            so the torque has a kink there, and inside an interval it rises above the chord of its
            end values by O(ds) times the jump (instead of O(ds^2)); (2) the speed limits hold over
            whole intervals (``SpeedConstraint(over_intervals=True)``, exact); (3) after each
            TOPP-RA run the torque is evaluated inside every interval (``REFINE_FRACTIONS``; exact
            torque of the law there, ``BatchedTorqueConstraint.excess_between_nm``) and the intervals
            where it comes closer than half ``tau_backoff_nm`` to the limits are split (the rise
            shrinks as ds^2), up to ``REFINE_PASSES`` more runs. ``timings["refine_passes"]`` counts
            them; N (``gridpoints`` of the result) grows accordingly.
        kink_knots: None (default), or with ``refine_grid`` False: only the knots where the spline
            kinks by more than this ratio are added to the grid (``kinked_knots``; nothing else of
            ``refine_grid``). The empty-world lift's path (at most 0.09) gains none at 0.1.
    Returns:
        RetimeResult (``Status.OK`` with a Trajectory, or ``Status.RETIME_INFEASIBLE`` with a reason
        naming the joint, the path position and the torque).
    Raises:
        InvalidInputError: malformed arguments.
        BackendError: TOPP-RA failed in an unexpected way (an exception, not a return code).
    """
    t0 = time.perf_counter()
    if backend not in ("compiled", "fast", "toppra"):
        raise InvalidInputError("backend", f"expected 'compiled', 'fast' or 'toppra', got {backend!r}")
    w = as_waypoints(waypoints)
    sv = path_parameter(w, s)
    lim = _limits(gridpoints, tau_limits_nm, speed_limits_rad_s, accel_limits_rad_s2, tau_backoff_nm, speed_backoff)
    path, grid = _path_and_grid(sv, w, int(gridpoints), grid_spacing, refine_grid)
    if kink_knots is not None and not refine_grid:
        grid = _with_knots(grid, kinked_knots(path, grid, float(kink_knots)))
    torque, tau_static, tau_static_hi = _static_torques(dynamics, lim.shrunk, tau_shift_nm, path, grid)
    pre = static_precheck(grid, tau_static, lim.shrunk, lim.backoff, tau_static_hi)
    if pre is not None:
        reason, s_fail = pre
        logger.info("retime infeasible: %s", reason)
        return RetimeResult(Status.RETIME_INFEASIBLE, reason, None, grid.size - 1,
                            _timings(t0, time.perf_counter() - t0, 0.0), return_code="static_precheck", failing_s=s_fail)

    runs = _topp_runs(path, grid, torque, lim, backend, refine_grid, t0)
    n = runs.grid.size - 1
    if runs.sd is None or not np.isfinite(runs.sd).all() or runs.code_name != "Ok":
        reason, i = _infeasible_reason(runs, tau_static, tau_static_hi, lim.shrunk)
        logger.info("retime infeasible: %s", reason)
        return RetimeResult(Status.RETIME_INFEASIBLE, reason, None, n, _timings(t0, runs.t_setup, runs.t_solve),
                            return_code=runs.code_name, failing_s=float(runs.grid[i]))
    return _retimed(path, runs, t0, refine_grid, w.shape[0])


def _retimed(path, runs: _ToppRuns, t0: float, refine_grid: bool, n_waypoints: int) -> RetimeResult:
    """The ``Status.OK`` result of the last TOPP-RA run: its time law as a ``Trajectory``."""
    n = runs.grid.size - 1
    traj = Trajectory.from_grid(path, runs.grid, np.maximum(runs.sd, 0.0))
    timings = _timings(t0, runs.t_setup, runs.t_solve)
    if refine_grid:
        timings["refine_passes"] = runs.it
    if traj.duration_s > MAX_DURATION_S:
        reason = (f"the time-optimal law lasts {traj.duration_s:.4g} s, more than the {MAX_DURATION_S:g} s a phase may "
                  "last (retime.solve.MAX_DURATION_S): check the robot's speed and torque limits")
        logger.info("retime infeasible: %s", reason)
        return RetimeResult(Status.RETIME_INFEASIBLE, reason, None, n, timings, return_code="too_long")
    res = RetimeResult(Status.OK, "", traj, n, timings, return_code=runs.code_name)
    logger.debug("retimed %d waypoints, N = %d: %.4f s in %.2f ms", n_waypoints, n, traj.duration_s,
                 1e3 * res.timings["total_s"])
    return res


class _Limits(NamedTuple):
    """The limits ``retime`` enforces: the torque back-off [N m], the shrunk (2, 2) torque limits [N m],
    the scaled speed (3,) [rad/s] and acceleration (3,) [rad/s^2] limits (None: unlimited)."""

    backoff: float
    shrunk: np.ndarray
    vmax: np.ndarray
    amax: np.ndarray | None


def _limits(gridpoints, tau_limits_nm, speed_limits_rad_s, accel_limits_rad_s2, tau_backoff_nm,
            speed_backoff) -> _Limits:
    """``retime``'s grid size and limits validated (InvalidInputError), the back-offs applied."""
    if not isinstance(gridpoints, (int, np.integer)) or isinstance(gridpoints, bool) or gridpoints < 2:
        raise InvalidInputError("gridpoints", f"expected an int >= 2 (number of grid intervals), got {gridpoints!r}")
    backoff = float(tau_backoff_nm)
    if not (math.isfinite(backoff) and backoff >= 0.0):
        raise InvalidInputError("tau_backoff_nm", f"must be finite and >= 0, got {tau_backoff_nm!r}")
    sb = float(speed_backoff)
    if not (math.isfinite(sb) and 0.0 < sb <= 1.0):
        raise InvalidInputError("speed_backoff", f"must be in (0, 1], got {speed_backoff!r}")
    shrunk = tau_limits(tau_limits_nm, backoff)
    vmax = positive3(speed_limits_rad_s, "speed_limits_rad_s") * sb
    amax = None if accel_limits_rad_s2 is None else positive3(accel_limits_rad_s2, "accel_limits_rad_s2") * sb
    return _Limits(backoff, shrunk, vmax, amax)


def _timings(t0: float, t_setup: float, t_solve: float) -> dict:
    return {"setup_s": t_setup, "solve_s": t_solve, "total_s": time.perf_counter() - t0}


def _path_and_grid(sv: np.ndarray, w: np.ndarray, n: int, grid_spacing: str, refine_grid: bool):
    """(TOPP-RA's spline through the waypoints, the (N+1,) grid of ``grid_spacing`` on its interval;
    with ``refine_grid`` the spline's interior knots added, ``_with_knots``)."""
    try:
        path = joint_spline(sv, w)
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
    if refine_grid:
        grid = _with_knots(grid, np.asarray(path.cspl.x, dtype=float)[1:-1])
    return path, grid


def _static_torques(dynamics, shrunk: np.ndarray, tau_shift_nm, path, grid: np.ndarray):
    """(the torque constraint, the smallest and largest static (tau2, tau3) over the models on the
    grid, each moved out by the shift) [N m]: for the static pre-check (where gravity alone breaks a
    limit, no time law can help; the torque constraint's own static term, closed form for the
    lumped-mass torso)."""
    models = tuple(dynamics) if isinstance(dynamics, (list, tuple)) else (dynamics,)
    q_grid = path(grid)
    try:
        torque = BatchedTorqueConstraint(models, shrunk, shift_nm=tau_shift_nm)
        statics = torque.static_torques(q_grid)
    except InvalidInputError:
        raise
    except Exception as exc:
        raise BackendError("toppra", f"{type(exc).__name__}: {exc}") from exc
    shift = 0.0 if tau_shift_nm is None else np.asarray(tau_shift_nm(q_grid), dtype=float)
    return torque, np.minimum.reduce(statics) - shift, np.maximum.reduce(statics) + shift


@dataclass(frozen=True)
class _ToppRuns:
    """What the TOPP-RA runs of one ``retime`` call left: the last grid, its path speeds ``sd`` (None
    when the forward pass failed), controllable sets ``K``, return code, refinements ``it`` and times [s]."""

    grid: np.ndarray
    sd: np.ndarray | None
    K: np.ndarray | None
    code_name: str
    it: int
    t_setup: float
    t_solve: float


def _topp_runs(path, grid: np.ndarray, torque, lim: _Limits, backend: str, refine_grid: bool, t0: float) -> _ToppRuns:
    """TOPP-RA on ``grid``; with ``refine_grid`` the intervals where the torque inside comes near the
    limits are split and TOPP-RA runs again, up to ``REFINE_PASSES`` more times (``retime``'s docstring)."""
    t_setup = t_solve = 0.0
    passes = REFINE_PASSES if refine_grid else 0
    for it in range(passes + 1):
        t_pass = time.perf_counter()
        try:
            cons = [SpeedConstraint(lim.vmax, over_intervals=refine_grid), torque]
            if lim.amax is not None:
                cons.append(ta_constraint.JointAccelerationConstraint(
                    lim.amax, discretization_scheme=ta_constraint.DiscretizationType.Interpolation))
            sd, K, code_name, t_built, solve_s = _topp_pass(cons, path, grid, backend)
            t_setup += t_built - (t0 if it == 0 else t_pass)
            t_solve += solve_s
            if it == passes or sd is None or not np.isfinite(sd).all() or code_name != "Ok":
                break
            t1 = time.perf_counter()
            finer = _split_near_limits(torque, path, grid, sd, lim.backoff)
            t_setup += time.perf_counter() - t1
            if finer is None:
                break
            grid = finer
        except InvalidInputError:
            raise
        except Exception as exc:
            raise BackendError("toppra", f"{type(exc).__name__}: {exc}") from exc
    return _ToppRuns(grid, sd, K, code_name, it, t_setup, t_solve)


def _topp_pass(cons: list, path, grid: np.ndarray, backend: str):
    """One TOPP-RA run rest to rest: (sd or None, K, return code name, the time its solver was set up,
    its solve time [s])."""
    n = grid.size - 1
    if backend == "compiled":
        au, ax, rhs, xlo, xhi, ulo, uhi = stage_rows(cons, path, grid)
        ds = np.diff(grid)
        t_built = t1 = time.perf_counter()
        K = compiled_passes.controllable_sets(au, ax, rhs, xlo, xhi, ulo, uhi, ds, 0.0)
        if np.isnan(K).any():
            xs, code_name = None, "FailUncontrollable"
        else:
            xs, code = compiled_passes.forward_pass(au, ax, rhs, ulo, uhi, ds, K, 0.0, MAX_TRIES, SMALL, TINY)
            code_name = ("Ok", "FailUncontrollable", "ErrUnknown")[code]
            xs = None if code == 1 else xs
        sd = None if xs is None else np.sqrt(xs)
    elif backend == "fast":
        sw = seidelWrapper(cons, path, grid, solve_lp1d=True)
        t_built = t1 = time.perf_counter()
        K = controllable_sets(sw, n, 0.0)
        if np.isnan(K).any():
            xs, code_name = None, "FailUncontrollable"
        else:
            xs, code_name = forward_pass(sw, n, K, 0.0)
        sd = None if xs is None else np.sqrt(xs)
    else:
        inst = ta_algo.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel",
                              parametrizer="ParametrizeConstAccel")
        t_built = t1 = time.perf_counter()
        _, sd, _, K = inst.compute_parameterization(0.0, 0.0, return_data=True)
        code = inst.problem_data.return_code
        code_name = getattr(code, "name", str(code))
    return sd, K, code_name, t_built, time.perf_counter() - t1


def _split_near_limits(torque, path, grid: np.ndarray, sd: np.ndarray, backoff: float) -> np.ndarray | None:
    """The torque inside each grid interval (the Interpolation scheme bounds it at the ends only):
    ``grid`` with the intervals split where it comes closer than half the backoff to the limits, or
    None when none does."""
    over = torque.excess_between_nm(path, grid, np.maximum(sd, 0.0), REFINE_FRACTIONS)
    target = max(0.5 * backoff, REFINE_MIN_TARGET_NM)
    bad = np.flatnonzero(over > backoff - target)
    if bad.size == 0:
        return None
    # the rise above the interval's end values, at most; below 0 when the backoff is smaller than the
    # target (tau_backoff_nm = 0): such an interval is split in two
    hump = np.maximum(over[bad] + backoff, 0.0)
    parts = np.clip(np.ceil(np.sqrt(hump / target)), 2, REFINE_MAX_SPLIT).astype(int)
    ds = np.diff(grid)
    extra = [grid[k] + ds[k] * np.arange(1, m) / m for k, m in zip(bad, parts)]
    return np.union1d(grid, np.concatenate(extra))


def _infeasible_reason(runs: _ToppRuns, tau_static: np.ndarray, tau_static_hi: np.ndarray,
                       shrunk: np.ndarray) -> tuple[str, int]:
    """(the reason of a failed TOPP-RA run, the grid index where it failed)."""
    K, sd, grid, code_name = runs.K, runs.sd, runs.grid, runs.code_name
    n = grid.size - 1
    if K is not None and np.isnan(K).any():
        i = int(np.flatnonzero(np.isnan(K).any(axis=1)).max())     # the backward pass stops here
        where = f"the controllable set at grid index {i} / {n} (s = {fmt_s(grid[i])}) cannot be computed"
    elif sd is not None and np.isnan(sd).any():
        i = int(np.flatnonzero(np.isnan(sd))[0])
        where = f"the forward pass failed at grid index {i} / {n} (s = {fmt_s(grid[i])})"
    else:
        i = 0
        where = f"rest is not controllable at s = {fmt_s(grid[0])}"
    peak = np.maximum(np.abs(tau_static), np.abs(tau_static_hi)).max(axis=0)
    reason = (f"TOPP-RA {code_name}: {where}; peak static |tau2| = {peak[0]:.1f}, |tau3| = {peak[1]:.1f} N m "
              f"vs limits {shrunk[0].round(1).tolist()}, {shrunk[1].round(1).tolist()} N m")
    return reason, i


MAX_DURATION_S = 600.0
"""Longest phase the retimer returns [s]: every phase is sampled at 1 kHz for its verification and
the file, so a longer one costs unbounded time and memory (a robot file with speed limits of
0.001 deg/s made a lift take 26 s and 8 GB before this bound); a real torso motion lasts seconds."""
REFINE_PASSES = 4
"""``refine_grid``: at most this many refinements of the grid (each a TOPP-RA run more)."""
REFINE_FRACTIONS = np.arange(1, 8) / 8.0
"""``refine_grid``: where inside each grid interval the torque is evaluated (fractions of the interval)."""
REFINE_MAX_SPLIT = 16
"""``refine_grid``: an interval is split into at most this many in one refinement."""
REFINE_MIN_TARGET_NM = 0.01
"""``refine_grid``: the smallest distance to the (backed-off) limits the refinement aims at [N m]."""
KNOT_SNAP = 0.25
"""``refine_grid``: a grid point closer to a path knot than this fraction of the grid spacing there
is dropped (the knot replaces it), so that the grid gains no tiny intervals."""


def kinked_knots(path, grid: np.ndarray, ratio: float) -> np.ndarray:
    """The interior knots of ``path`` (a toppra ``SplineInterpolator``: its scipy ``CubicSpline``) where
    the jump of d^3q/ds^3 (largest over the joints) times the grid spacing there exceeds ``ratio``
    times the largest |q''| (or |q'|^2, if larger) at the (N+1,) gridpoints: where q'', and with it
    the torque's dependence on s, changes its slope by a noticeable part of its range within one
    grid interval."""
    x = np.asarray(path.cspl.x, dtype=float)
    c = np.asarray(path.cspl.c, dtype=float)
    c = c.reshape(c.shape[0], c.shape[1], -1)
    if x.size < 3:
        return x[:0]
    jump = 6.0 * np.abs(np.diff(c[0], axis=0)).max(axis=1)            # (pieces - 1,) at x[1:-1]
    knots = x[1:-1]
    k = np.clip(np.searchsorted(grid, knots) - 1, 0, grid.size - 2)
    spacing = grid[k + 1] - grid[k]
    # the scale of q'' against which a kink counts; |q'|^2 (the velocity-product terms' scale) keeps a
    # straight joint-space line (q'' = 0 up to rounding) from taking its rounding noise for kinks
    d1, d2 = (np.asarray(path(grid, order), dtype=float) for order in (1, 2))
    scale = max(np.abs(d2).max(), (d1 ** 2).max())
    if not scale > 0.0:
        return x[:0]
    return knots[jump * spacing > ratio * scale]


def _with_knots(grid: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """(N+1,) increasing grid with the interior ``knots`` added; interior grid points closer to a knot
    than ``KNOT_SNAP`` times their smaller neighbouring spacing are dropped (the ends are kept)."""
    kn = knots[(knots > grid[0]) & (knots < grid[-1])]
    if kn.size == 0:
        return grid
    spacing = np.diff(grid)
    local = np.minimum(np.concatenate([[np.inf], spacing]), np.concatenate([spacing, [np.inf]]))
    j = np.searchsorted(kn, grid)                       # kn[j - 1] < grid <= kn[j]
    left = kn[np.clip(j - 1, 0, kn.size - 1)]
    right = kn[np.clip(j, 0, kn.size - 1)]
    dist = np.minimum(np.abs(grid - left), np.abs(grid - right))
    keep = dist >= KNOT_SNAP * local
    keep[0] = keep[-1] = True
    return np.union1d(grid[keep], kn)
