"""Can I lift it from here? The largest payload liftable from the floor, for every object distance.

For each object distance d on a fine grid and each setting (margins, torque limits, robustness):

1. Lower bound, exact and achieved: the largest payload over the grasp poses of a TCP grid
   (default 1 mm) inside the reach disc of d that are valid for the approach load case, using the
   closed-form capacity of each pose (``torso_planner.workspace.capacity``), in one pass over the grid
   (``torso_planner.tasks.capability_grid``).
2. Upper bound, certified: the certified grasp test (``torso_planner.tasks.grasp.grasp_exists``, a branch and
   bound on 1-Lipschitz clearances, no sampling) at the lower bound + ``CERTIFY_STEP_KG`` proves
   that no pose holds a heavier payload; where it finds one (a region thinner than the grid), the
   payload is raised by bisection with the same test.
3. Confirmation by planning: at distances on a coarser grid, the lift at the found payload is
   planned, retimed and verified (``solve_lift``); where the motion fails although the grasp
   holds, the payload at which the motion succeeds is found by bisection ("motion payload").

With robust retiming the grasp must hold for the payload interval's top, m (1 + tolerance), so the
largest *nominal* payload is the capacity / (1 + tolerance).
"""
from __future__ import annotations

import csv
import logging
import multiprocessing as mp
import re
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace import compiled, parallel
from torso_planner.workspace.workspace import Workspace

from torso_planner.verify.check_basis import MAX_PAYLOAD_KG
from torso_planner.tasks.capability_grid import grid_lower_bound, refine_locally
from torso_planner.tasks.grasp import ReachModel, grasp_exists, grasp_search
from torso_planner.retime.robust import DEFAULT_PAYLOAD_TOLERANCE
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.files import atomic_output

log = logging.getLogger(__name__)

CERTIFY_STEP_KG = 0.05
"""The certified upper bound is the lower bound plus this [kg] (unless a heavier pose is found)."""


@dataclass(frozen=True)
class CapabilitySetting:
    """One curve of the map.

    Attributes:
        name: label, e.g. "default margins".
        margins: "default", "none" or a Margins.
        tau_limit_nm: symmetric motor limit [N m] (None: the torso's).
        robust: plan robustly (the grasp holds for payload * (1 + payload_tolerance)).
        payload_tolerance: relative payload tolerance of robust planning (fraction).
        payload_tolerance_kg: an absolute tolerance instead [kg] (None: the relative one).
    """

    name: str
    margins: str | Margins = "default"
    tau_limit_nm: float | None = None
    robust: bool = True
    payload_tolerance: float = DEFAULT_PAYLOAD_TOLERANCE
    payload_tolerance_kg: float | None = None

    def nominal_of_top(self, top_kg):
        """The largest nominal payload whose robust interval's top is ``top_kg`` (array or float) [kg]."""
        if not self.robust:
            return top_kg
        if self.payload_tolerance_kg is not None:
            return np.maximum(np.asarray(top_kg, dtype=float) - self.payload_tolerance_kg, 0.0)
        return np.asarray(top_kg, dtype=float) / (1.0 + self.payload_tolerance)

    @classmethod
    def of_task(cls, task) -> "CapabilitySetting":
        """The setting of a ``LiftTask`` (its margins, torque limit and robustness)."""
        m = task.margins if isinstance(task.margins, str) else "custom"
        lim = "" if task.tau_limit_nm is None else f", +-{task.tau_limit_nm:g} N m"
        return cls(f"this task ({m} margins{lim}, {'robust' if task.robust else 'nominal'})", task.margins,
                   task.tau_limit_nm, task.robust, DEFAULT_PAYLOAD_TOLERANCE, task.payload_tolerance_kg)

    def margins_obj(self) -> Margins:
        return Margins.named(self.margins) if isinstance(self.margins, str) else self.margins

    def torso(self, base: Torso) -> Torso:
        if self.tau_limit_nm is None:
            return base
        lim = float(self.tau_limit_nm)
        return base.with_tau_limits(((-lim, lim), (-lim, lim)))


DEFAULT_SETTINGS = (CapabilitySetting("default margins"), CapabilitySetting("no margins (paper)", "none", robust=False),
                    CapabilitySetting("+-140 N m, default margins", tau_limit_nm=140.0))
"""The three curves users compare: the planner's defaults, the paper's exact region, the
conservative limits of the paper's experiments."""


@dataclass(frozen=True)
class CapabilityCurve:
    """The largest payload vs object distance for one setting.

    Attributes:
        setting: the setting.
        distances_m: (N,) object distances [m].
        payload_kg: (N,) largest nominal payload [kg] with a valid grasp pose (a pose that holds it
            was found); NaN where no pose is valid even without a payload.
        upper_kg: (N,) certified upper bound [kg]: no grasp pose holds more (NaN where none holds 0).
        binding: (N,) what limits the payload at the best pose (e.g. "tau2_min"), or why no pose
            exists (e.g. "reach", "arc3 q2+q3=135deg").
        pose_m: (N, 2) the best grasp pose (x, z) [m] (NaN where none).
        confirm: {distance [m]: (status of the planned lift at the found payload, motion payload [kg])}.
        timings: seconds: grid_s, certify_s, confirm_s.
    """

    setting: CapabilitySetting
    distances_m: np.ndarray
    payload_kg: np.ndarray
    upper_kg: np.ndarray
    binding: tuple[str, ...]
    pose_m: np.ndarray
    confirm: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)

    def range_for(self, payload_kg: float) -> tuple[float, float] | None:
        """(nearest, farthest) distance [m] at which ``payload_kg`` can be lifted, or None."""
        ok = np.nan_to_num(self.payload_kg, nan=-1.0) >= payload_kg
        if not ok.any():
            return None
        d = self.distances_m[ok]
        return float(d.min()), float(d.max())


def capability_curve(setting: CapabilitySetting, distances_m, *, torso: Torso | None = None,
                     reach: ReachModel | None = None, step_m: float = 0.001, certify: bool = True) -> CapabilityCurve:
    """The largest payload for each distance of ``distances_m`` (evenly spaced, increasing) [m].

    ``torso``: the robot (None: Justin); ``reach``: None takes the robot's reach model."""
    base, reach = _robot(torso, reach)
    d = np.asarray(distances_m, dtype=float)
    cap, pose, t_grid = _lower_bound(setting, d, base, reach, step_m)
    return _certified(setting, d, cap, pose, base, reach, certify, t_grid)


def _robot(torso: Torso | None, reach: ReachModel | None) -> tuple[Torso, ReachModel]:
    """(the robot, None: Justin; its reach model, Justin's if it has none, unless ``reach`` is given)."""
    base = Torso.justin() if torso is None else torso
    return base, ((base.reach or ReachModel()) if reach is None else reach)


def _lower_bound(setting: CapabilitySetting, d: np.ndarray, base: Torso, reach: ReachModel, step_m: float):
    """Step 1 for every distance of ``d`` at once: (top payload [kg] (N,), grasp pose (N, 2), seconds)."""
    torso, margins = setting.torso(base), setting.margins_obj()
    t0 = time.perf_counter()
    cap, pose = grid_lower_bound(torso, reach, margins, d, step_m)
    cap, pose = refine_locally(torso, reach, margins, d, cap, pose, step_m)
    return np.minimum(cap, MAX_PAYLOAD_KG), pose, time.perf_counter() - t0


def _certified(setting: CapabilitySetting, d: np.ndarray, cap: np.ndarray, pose: np.ndarray, base: Torso,
               reach: ReachModel, certify: bool, t_grid: float) -> CapabilityCurve:
    """Step 2 from step 1's ``cap``, ``pose`` (not modified): each distance on its own, so any split of
    the distances gives the same numbers."""
    torso, margins = setting.torso(base), setting.margins_obj()
    cap, pose = np.array(cap, dtype=float), np.array(pose, dtype=float)
    ws_a = _workspace(torso, 0.0, margins)

    def holds(top_kg: float, dist: float) -> bool:
        return grasp_exists(reach, dist, ws_a, _workspace(torso, top_kg, margins), grid_m=0.05)

    def pose_for(top_kg: float, dist: float) -> np.ndarray:
        return grasp_search(reach, dist, ws_a, _workspace(torso, top_kg, margins), grid_m=0.05, stop_at_feasible=True)[1]

    upper = np.full(d.size, np.nan)
    binding = []
    n_bisect = 0
    t1 = time.perf_counter()
    for i, dist in enumerate(d):
        c = cap[i]
        if not np.isfinite(c) or c < 0.0:
            why = _why_none(reach, dist, ws_a) if certify else "no grid pose"
            if why is None:                      # a pose thinner than the grid: find it by bisection
                c = _raise_by_bisection(holds, 0.0, dist)
                pose[i] = pose_for(c, dist)
                n_bisect += 1
            else:
                cap[i] = np.nan
                binding.append(why)
                continue
        lo_top = c
        if certify and c < MAX_PAYLOAD_KG:
            if holds(c + CERTIFY_STEP_KG, dist):
                lo_top = _raise_by_bisection(holds, c + CERTIFY_STEP_KG, dist)
                pose[i] = pose_for(lo_top, dist)
                n_bisect += 1
            upper[i] = lo_top + CERTIFY_STEP_KG
        cap[i] = lo_top
        binding.append(_binding_at(torso, pose[i], lo_top, margins))
    t_cert = time.perf_counter() - t1
    payload = np.where(np.isfinite(cap), setting.nominal_of_top(np.nan_to_num(cap, nan=0.0)), np.nan)
    return CapabilityCurve(setting, d, payload, setting.nominal_of_top(upper), tuple(binding), pose,
                           timings={"grid_s": t_grid, "certify_s": t_cert, "n_raised": n_bisect})


def _raise_by_bisection(holds, start_kg: float, dist: float, tol_kg: float = CERTIFY_STEP_KG) -> float:
    """The largest top payload (>= start, which holds) that still holds, to ``tol_kg``."""
    lo, hi = start_kg, max(2.0 * start_kg, start_kg + 1.0)
    while holds(hi, dist) and hi < MAX_PAYLOAD_KG:
        lo, hi = hi, min(2.0 * hi, MAX_PAYLOAD_KG)
    return _bisect(lambda m: holds(m, dist), lo, hi, tol_kg)


def _bisect(ok, lo: float, hi: float, tol_kg: float) -> float:
    """The largest payload in [lo, hi] [kg], to ``tol_kg``, at which ``ok`` holds (it holds at ``lo``)."""
    while hi - lo > tol_kg:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _workspace(torso: Torso, payload_kg: float, margins: Margins) -> Workspace:
    """The workspace of the upper body carrying ``payload_kg`` [kg] at the torso's limits."""
    return Workspace(torso, Load.carried(torso, payload_kg), torso.tau_limits_nm, margins)


def _binding_at(torso, pose, top_kg, margins) -> str:
    if top_kg >= MAX_PAYLOAD_KG or not np.isfinite(pose).all():
        return f"none below {MAX_PAYLOAD_KG:g} kg"
    return str(_workspace(torso, top_kg + CERTIFY_STEP_KG, margins).binding(pose))


def _why_none(reach, dist, ws_a) -> str | None:
    """What fails at the pose closest to valid when no pose holds even the bare upper body (a certified
    search; ``ws_a``: the approach workspace, also the lift's at payload 0); None if a valid pose exists after all."""
    v, p = grasp_search(reach, dist, ws_a, ws_a, grid_m=0.05, stop_at_feasible=False)
    if p is None:
        return "reach"
    if v >= 0.0:
        return None
    centre, radius = reach.disc(dist)
    slack = radius - float(np.hypot(*(p - centre)))
    return "reach" if slack <= float(ws_a.clearance(p)) else str(ws_a.binding(p))


def confirm_by_planning(curve: CapabilityCurve, distances_m, *, torso: Torso | None = None, tol_kg: float = 0.1,
                        jobs: int = 1) -> dict:
    """Plan, retime and verify the lift at the found payload at each of ``distances_m``; where that
    fails, bisect the payload down with ``solve_lift``. Returns {d: (status at the found payload,
    largest payload whose lift succeeds [kg] or None)}. ``jobs`` > 1: the distances in worker processes."""
    return confirm_curves([curve], [distances_m], torso=torso, tol_kg=tol_kg, jobs=jobs)[0]


def confirm_curves(curves, distances, *, torso: Torso | None = None, tol_kg: float = 0.1, jobs: int = 1) -> list:
    """``confirm_by_planning`` of each curve at its distances (``distances[k]`` for ``curves[k]``), every
    confirmation a task of its own (on ``jobs`` worker processes): the same dicts for any ``jobs``."""
    work, where = [], []
    for k, (curve, ds) in enumerate(zip(curves, distances)):
        seen = set()
        for dist in np.asarray(ds, dtype=float):
            i = int(np.argmin(np.abs(curve.distances_m - dist)))
            m = curve.payload_kg[i]
            if np.isfinite(m) and i not in seen:          # a repeated distance: the same confirmation
                seen.add(i)
                work.append((curve.setting, float(curve.distances_m[i]), float(m), torso, tol_kg))
                where.append((k, float(curve.distances_m[i])))
    if jobs <= 1 or len(work) < 2:
        results = [_confirm_task(*w) for w in work]
    else:
        with _pool(min(jobs, len(work))) as pool:
            results = list(pool.map(_in_worker, [_confirm_task] * len(work), *zip(*work)))
    out = [{} for _ in curves]
    for (k, dist), r in zip(where, results):
        out[k][dist] = r
    return out


def _confirm_task(s: CapabilitySetting, dist: float, m: float, torso, tol_kg: float) -> tuple[str, float | None]:
    """(status of the lift at payload ``m``, largest payload whose lift succeeds [kg] or None) at one distance."""

    def ok(p):
        task = LiftTask(object_distance_m=dist, payload_kg=float(p), margins=s.margins,
                        torso="justin" if torso is None else torso,
                        tau_limit_nm=s.tau_limit_nm, robust=s.robust,
                        payload_tolerance_kg=s.payload_tolerance * float(p) if s.robust else None)
        return solve_lift(task, export_rate_hz=1000.0)
    first = ok(m)
    motion = m if first.ok else None
    if not first.ok and ok(0.0).ok:
        motion = _bisect(lambda p: ok(p).ok, 0.0, m, tol_kg)
    return str(first.status), motion


def _pool(jobs: int) -> ProcessPoolExecutor:
    """Worker processes, forked: they start with this process's imports and its compiled run time."""
    compiled.warm_up()
    return ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("fork"))


CERTIFY_TASKS_PER_JOB = 4
"""With worker processes, each curve's certification is split into this many tasks per worker (the
distances differ in cost: small tasks balance the load)."""


def _in_worker(fn, *args):
    """``fn(*args)`` in a worker process: one feasibility thread (the processes use the cores)."""
    with parallel.configure(n_threads=1):
        return fn(*args)


def capability_map(settings, distances_m, *, step_m: float = 0.001, certify: bool = True, jobs: int = 1,
                   torso: Torso | None = None) -> list:
    """``capability_curve`` for each setting (on ``torso``, None: Justin). With ``jobs`` > 1, on worker
    processes: each setting's grid lower bound over all distances is one task, then its certification
    is split into contiguous chunks of distances; the curves are the same for any ``jobs``."""
    d = np.asarray(distances_m, dtype=float)
    if jobs <= 1 or d.size < 2:
        return [capability_curve(s, d, step_m=step_m, certify=certify, torso=torso) for s in settings]
    base, reach = _robot(torso, None)
    n_chunks = min(d.size, CERTIFY_TASKS_PER_JOB * jobs)
    parts: list[list] = [[] for _ in settings]
    t_grid = [0.0] * len(settings)
    with _pool(jobs) as pool:
        grids = {pool.submit(_in_worker, _lower_bound, s, d, base, reach, step_m): k for k, s in enumerate(settings)}
        certs = []
        for f in as_completed(grids):                 # certify a setting as soon as its lower bound is known
            k = grids[f]
            cap, pose, t_grid[k] = f.result()
            for idx in np.array_split(np.arange(d.size), n_chunks):
                certs.append((k, pool.submit(_in_worker, _certified, settings[k], d[idx], cap[idx], pose[idx], base,
                                             reach, certify, 0.0)))
        for k, f in certs:
            parts[k].append(f.result())
    return [_joined(s, ps, t_grid[k]) for k, (s, ps) in enumerate(zip(settings, parts))]


def _joined(setting: CapabilitySetting, ps: list, t_grid: float) -> CapabilityCurve:
    """One curve of the parts of a curve (``CapabilityCurve``s of consecutive distances, in order)."""
    t = {"grid_s": t_grid, "certify_s": sum(p.timings["certify_s"] for p in ps),
         "n_raised": sum(p.timings["n_raised"] for p in ps)}
    return CapabilityCurve(setting, np.concatenate([p.distances_m for p in ps]),
                           np.concatenate([p.payload_kg for p in ps]), np.concatenate([p.upper_kg for p in ps]),
                           tuple(b for p in ps for b in p.binding), np.concatenate([p.pose_m for p in ps]),
                           timings=t)


def write_csv(curves, path):
    """One row per distance: distance_m, then per setting: payload, certified upper bound, binding."""
    path = Path(path)
    d = curves[0].distances_m
    with atomic_output(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        head = ["distance_m"]
        for c in curves:
            tag = _tag(c.setting)
            head += [f"{tag}_payload_kg", f"{tag}_upper_kg", f"{tag}_binding", f"{tag}_grasp_x_m", f"{tag}_grasp_z_m"]
        w.writerow(head)
        for i in range(d.size):
            row = [f"{d[i]:.4f}"]
            for c in curves:
                row += [_fmt(c.payload_kg[i]), _fmt(c.upper_kg[i]), c.binding[i], _fmt(c.pose_m[i, 0], 4),
                        _fmt(c.pose_m[i, 1], 4)]
            w.writerow(row)
    return path


def _fmt(v, nd: int = 3) -> str:
    return "" if not np.isfinite(v) else f"{v:.{nd}f}"


def _tag(s: CapabilitySetting) -> str:
    return re.sub(r"[^a-z0-9]+", "_", s.name.lower()).strip("_")


def capability_hint(task) -> str:
    """For an unliftable task: "the largest liftable payload at 0.50 m is 21.3 kg with these settings"
    (a certified capability at the task's distance; about 0.2 s, so reports call it, not the solver)."""
    try:
        c = capability_curve(CapabilitySetting.of_task(task), [task.object_distance_m], torso=task.torso_model(),
                             reach=task.reach_model)
    except Exception:       # a hint must never hide the real reason
        log.debug("capability hint failed", exc_info=True)
        return ""
    m = c.payload_kg[0]
    if not np.isfinite(m):
        return (f"at {task.object_distance_m:.2f} m no grasp pose holds even the bare upper body with these "
                f"settings ({c.binding[0]}); `torso capability` shows where lifting is possible")
    return (f"the largest liftable payload at {task.object_distance_m:.2f} m is {m:.1f} kg with these settings "
            f"(`torso capability` maps every distance)")
