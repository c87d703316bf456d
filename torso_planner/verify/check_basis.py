"""What ``torso check`` holds a trajectory to, and where each number comes from.

Precedence, highest first: an explicit flag (``--torso FILE|NAME``, ``--tau-limit-nm``,
``--payload-kg``, ``--accel-limit-rad-s2``), then the JSON sidecar next to the file, then the
default robot ``justin``.

The robot: ``--torso``, else the sidecar task's robot (a shipped name or a robot file; it must
still resolve, else the sidecar is unreadable), else ``justin``. The sidecar also records the full
robot description the trajectory was planned with (``robot``). Its geometry, ranges, masses, reach
and standing pose must equal the robot's (else the file was planned for another robot: exit 2,
naming the key; ``--torso`` chooses the robot explicitly). A sidecar can only make the limits
*stricter* than the robot's: recorded torque or speed limits looser than the robot's are noted and
the robot's apply; only an explicit ``--tau-limit-nm`` checks against limits other than the robot's.
A task that carried its own robot table (no file) is checked against that table, with a note.

The scene (tasks in a scene): ``--scene FILE|NAME``, else the sidecar task's scene (a shipped name
or a scene file). The sidecar records the full scene table the task was planned in (``scene``);
it must equal the named scene when that exists, else the file was planned among other obstacles
(exit 2, naming the solid; ``--scene`` chooses the scene explicitly). When the named file is not
found from here (a relative path, run from another directory) the recorded table is used, and the
basis says so. A task that carried its own scene table is checked against it, with a note. A
table taken from the sidecar (inline or recorded) must hold every solid its own ``[family]``
record implies (``torso_planner.world.families.replay``), else collisions are not checked and the
basis says why (``collision_unchecked``: ``torso check`` then exits 1). ``scene=NO_COLLISION``
(``torso check --no-collision``) checks without the scene. The phases follow from the task (with or
without a place target), the payload holds from the sidecar, but not trusted: the carry offset must
be the robot's (its collision geometry's), every offset within the arms' reach, the holds continuous,
the blends over their phases' recorded states, the payload at the object at the grasp and at the
target at the release, and clear of the robot's own body (``torso_planner.verify.holds``,
``torso_planner.verify.scene_verify``, docs/scenes.md §7).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

from torso_planner.errors import InvalidInputError, TorsoError, TrajectoryFileError
from torso_planner.model.shipped import shipped_names
from torso_planner.model.torso import Torso
from torso_planner.verify.sidecar import LIFT_PHASES, Sidecar, family_gap, scene_difference
from torso_planner.world import Scene, load_scene, shipped_names as scene_names
from torso_planner.world.clearance import DEFAULT_MARGIN_M


class _NoCollision:
    """The ``scene`` of ``resolve_basis`` (``check_file``) that checks without collisions (``--no-collision``)."""

    def __repr__(self) -> str:
        return "NO_COLLISION"


NO_COLLISION = _NoCollision()
MAX_PAYLOAD_KG = 1000.0
"""Largest payload accepted anywhere [kg]: far beyond any torso (1000 kg at 0.5 m needs ~5 kN m),
and it keeps every force finite."""


@dataclass(frozen=True)
class CheckBasis:
    """The robot, limits and payloads a check applies, each with its source.

    Attributes:
        torso: the robot model, with the torque limits that are applied.
        torso_source, tau_source, accel_source, payload_source: where each came from.
        accel_limit_rad_s2: symmetric joint acceleration limit (q1..q3) [rad/s^2] or None.
        payload_override_kg: a payload for every row [kg] (``--payload-kg``) or None.
        task_payload_kg: the task's payload [kg] when a sidecar names it (a general task: its largest).
        phase_loads: the ``PhaseLoad`` of every phase the file must hold, in order (None: no task known).
        sidecar: the validated sidecar, or None.
        notes: what was overridden or ignored, for the user.
        robust_kwargs: the robustness the file is checked against (``check_table``'s
            payload_tolerance_kg, force_margin_n, headroom_nm), and robust_source where it came from.
        collision_unchecked: why the collisions of a scene task were not checked though they should
            have been (then the file is not valid), or None; no_collision: ``--no-collision`` asked.
    """

    torso: Torso
    torso_source: str
    tau_source: str
    accel_limit_rad_s2: float | None = None
    accel_source: str = "none"
    payload_override_kg: float | None = None
    task_payload_kg: float | None = None
    payload_source: str = "the file's payload_kg column"
    sidecar: Sidecar | None = None
    notes: tuple[str, ...] = ()
    robust_kwargs: dict | None = None
    robust_source: str = "none (the nominal model only)"
    torque_rate_limit_nm_s: float | None = None
    torque_rate_source: str = "none"
    phases: tuple[str, ...] = LIFT_PHASES
    scene: object = None
    scene_source: str = "none (the empty world)"
    place: str | None = None
    holds: dict | None = None
    collision_unchecked: str | None = None
    no_collision: bool = False
    phase_loads: tuple | None = None

    def describe(self) -> list[str]:
        """Lines for humans: what was checked against and where from."""
        (a, b), (c, d) = self.torso.tau_limits_nm
        v = ", ".join(f"{math.degrees(x):g}" for x in self.torso.speed_limits_rad_s)
        lines = [f"robot: {self.torso.name} ({self.torso_source}); speed limits q1..q3 {v} deg/s",
                 f"torque limits: tau2 [{a:g}, {b:g}] N m, tau3 [{c:g}, {d:g}] N m ({self.tau_source})",
                 "acceleration limit: " + ("none" if self.accel_limit_rad_s2 is None else
                                           f"{self.accel_limit_rad_s2:g} rad/s^2 ({self.accel_source})")]
        if self.phase_loads is not None:
            per = ", ".join(f"{p.name} {p.from_kg:g}" + (f"-{p.to_kg:g}" if p.transfer else "") + " kg"
                            for p in self.phase_loads)
            lines.append(f"payload per phase: {per} ({self.payload_source})")
        else:
            lines.append(f"payload: {self.payload_source}")
        rk = self.robust_kwargs or {}
        if rk:
            lines.append(f"robustness: payload +-{rk['payload_tolerance_kg']:g} kg, |f_ext| <= {rk['force_margin_n']:g} N "
                         f"at the TCP, headroom {rk['headroom_nm']:g} N m ({self.robust_source})")
        else:
            lines.append(f"robustness: {self.robust_source}")
        lines.append("torque-rate limit: " + ("none" if self.torque_rate_limit_nm_s is None else
                                              f"{self.torque_rate_limit_nm_s:g} N m/s ({self.torque_rate_source})"))
        if self.scene is not None:
            lines.append(f"scene: {self.scene.name} ({self.scene_source}); clearance >= {DEFAULT_MARGIN_M * 1e3:g} mm "
                         f"at every sample" + (f"; place target {self.place}" if self.place else ""))
        elif self.no_collision or self.collision_unchecked:
            lines.append(f"collision clearance: NOT CHECKED ({self.collision_unchecked or self.scene_source})")
        return lines


def _payload(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidInputError(what, f"expected a number [kg], got {value!r}")
    v = float(value)
    if not (0.0 <= v <= MAX_PAYLOAD_KG):
        raise InvalidInputError(what, f"must be in [0, {MAX_PAYLOAD_KG:g}] kg, got {v:g}")
    return v


def resolve_basis(sidecar: Sidecar | None, *, torso: str | Torso | None = None, tau_limit_nm: float | None = None,
                  payload_kg: float | None = None, accel_limit_rad_s2: float | None = None,
                  robust: bool | None = None, payload_tolerance_kg: float | None = None,
                  force_margin_n: float | None = None, headroom_nm: float | None = None,
                  torque_rate_limit_nm_s: float | None = None, scene=None) -> CheckBasis:
    """Combine the flags (None: not given) with the sidecar (None: none) into a ``CheckBasis``.

    Robustness: ``robust=False`` (``--robust none``) checks the nominal model only; any of
    ``payload_tolerance_kg``, ``force_margin_n``, ``headroom_nm`` given sets that value (the others
    from the sidecar's robust task, else 0); otherwise the sidecar's robust task, else none.
    """
    notes = []
    robot, torso_src = _robot(sidecar, torso, notes)
    robot, tau_src = _tau_limits(robot, sidecar, tau_limit_nm, notes)
    acc, acc_src = _accel_limit(sidecar, accel_limit_rad_s2)
    override, task_payload, pay_src = _payloads(sidecar, payload_kg)
    rob_kw, rob_src = _robust(sidecar, robust, payload_tolerance_kg, force_margin_n, headroom_nm)
    if rob_kw:
        smallest = min(abs(v) for pair in robot.tau_limits_nm for v in pair)
        if rob_kw["headroom_nm"] >= smallest:
            raise InvalidInputError("--headroom-nm", f"{rob_kw['headroom_nm']:g} N m leaves no torque band inside "
                                                     f"the limits {_fmt(robot.tau_limits_nm)}")
    if torque_rate_limit_nm_s is not None:
        rate, rate_src = float(torque_rate_limit_nm_s), "--torque-rate-limit-nm-s"
    elif sidecar is not None and sidecar.torque_rate_limit_nm_s is not None:
        rate, rate_src = sidecar.torque_rate_limit_nm_s, "sidecar task.torque_rate_limit_nm_s"
    else:
        rate, rate_src = None, "none"
    sc, sc_src, scene_notes, unchecked = _scene(sidecar, scene)
    notes += scene_notes
    tol, loads = (0.0 if rob_kw is None else rob_kw["payload_tolerance_kg"]), None
    if sidecar is not None and override is None:       # a general task's own tolerances unless overridden
        loads = tuple(replace(p, tolerance_kg=tol) if sidecar.moves and (rob_kw is None or payload_tolerance_kg
                                                                         is not None) else p for p in sidecar.loads(tol))
    return CheckBasis(torso=robot, torso_source=torso_src, tau_source=tau_src, accel_limit_rad_s2=acc,
                      accel_source=acc_src, payload_override_kg=override, task_payload_kg=task_payload,
                      payload_source=pay_src, sidecar=sidecar, notes=tuple(notes), robust_kwargs=rob_kw,
                      robust_source=rob_src, torque_rate_limit_nm_s=rate, torque_rate_source=rate_src,
                      phases=LIFT_PHASES if sidecar is None else sidecar.phases, scene=sc, scene_source=sc_src,
                      place=None if sidecar is None else sidecar.place,
                      holds=None if sidecar is None else sidecar.holds, collision_unchecked=unchecked,
                      no_collision=scene is NO_COLLISION, phase_loads=loads)


def _robot(sidecar: Sidecar | None, torso, notes: list) -> tuple[Torso, str]:
    """(robot, source): ``--torso`` (or a given Torso), else the sidecar task's robot, else justin; its
    speed limits tightened to the sidecar's recorded robot's (``notes`` gets what was ignored)."""
    if isinstance(torso, Torso):
        robot, torso_src = torso, "given"
    elif torso is not None:
        robot, torso_src = Torso.load(torso), "--torso"
    elif sidecar is not None:
        robot, torso_src = _sidecar_robot(sidecar, notes)
    else:
        robot, torso_src = Torso.preset("justin"), "default robot"
    if sidecar is not None and sidecar.robot is not None and torso is not None and not isinstance(torso, Torso):
        note = _same_robot(sidecar, robot, explicit=True)
        if note:
            notes.append(note)
    if sidecar is not None and sidecar.robot is not None:
        own, side = robot.speed_limits_rad_s, sidecar.robot.speed_limits_rad_s
        tight = tuple(min(o, v) for o, v in zip(own, side))
        if any(v > o for o, v in zip(own, side)):
            notes.append(f"the sidecar robot's speed limits {_deg_s(side)} are looser than the robot's {_deg_s(own)} "
                         f"on some joint; the robot's apply there")
        if tight != own:
            robot = replace(robot, speed_limits_rad_s=tight)
    return robot, torso_src


def _sidecar_robot(sidecar: Sidecar, notes: list) -> tuple[Torso, str]:
    """(robot, source) the sidecar's task names (no ``--torso``), checked against its recorded robot."""
    if isinstance(sidecar.torso, Torso) and sidecar.torso.name in shipped_names():
        # a table that carries a shipped robot's name is held to that robot: it cannot loosen
        # Justin's limits by being written inline (geometry etc. must match, limits only tighten)
        robot = Torso.preset(sidecar.torso.name)
        torso_src = f"shipped robot {robot.name!r} (named by the sidecar task's robot table)"
        _same_robot(replace(sidecar, robot=sidecar.torso), robot, explicit=False)
        robot = _tightened(robot, sidecar.torso, notes)
    elif isinstance(sidecar.torso, Torso):
        robot, torso_src = sidecar.torso, "the sidecar task's own robot table"
        notes.append("the robot is the table recorded in the sidecar's task (no robot file to compare it "
                     "with; give --torso FILE|NAME to check against a robot file)")
    else:
        try:
            robot = Torso.load(sidecar.torso)
        except TorsoError as exc:
            raise TrajectoryFileError(sidecar.path, f"task.torso: {exc} (a relative robot file is looked up "
                                      f"from the current directory; give --torso FILE|NAME to choose the "
                                      f"robot to check against)") from None
        torso_src = f"sidecar task.torso {sidecar.torso!r}"
    if sidecar.robot is not None:
        _same_robot(sidecar, robot, explicit=False)
    return robot, torso_src


def _tau_limits(robot: Torso, sidecar: Sidecar | None, tau_limit_nm, notes: list) -> tuple[Torso, str]:
    """(robot with the torque limits applied, their source): ``--tau-limit-nm``, else the robot's,
    tightened to the sidecar's."""
    if tau_limit_nm is not None:
        lim = float(tau_limit_nm)
        if not (0.0 < lim < math.inf):
            raise InvalidInputError("--tau-limit-nm", f"must be a positive number [N m], got {tau_limit_nm!r}")
        return robot.with_tau_limits(((-lim, lim), (-lim, lim))), "--tau-limit-nm"
    tau_src = f"robot {robot.name}"
    if sidecar is not None:
        own = robot.tau_limits_nm
        side = sidecar.tau_limits_nm
        tight = tuple((max(o[0], s[0]), min(o[1], s[1])) for o, s in zip(own, side))
        if any(s[0] < o[0] or s[1] > o[1] for o, s in zip(own, side)):
            notes.append(f"the sidecar's torque limits {_fmt(side)} are looser than the robot's {_fmt(own)} "
                         f"on some side; the robot's apply there (give --tau-limit-nm to check other limits)")
        if tight != own:
            robot = robot.with_tau_limits(tight)
            tau_src = f"sidecar tau_limits_nm, stricter than robot {robot.name}"
    return robot, tau_src


def _accel_limit(sidecar: Sidecar | None, accel_limit_rad_s2):
    """(acceleration limit [rad/s^2] or None, its source)."""
    if accel_limit_rad_s2 is not None:
        acc = float(accel_limit_rad_s2)
        if not (0.0 < acc < math.inf):
            raise InvalidInputError("--accel-limit-rad-s2", f"must be a positive number, got {accel_limit_rad_s2!r}")
        return acc, "--accel-limit-rad-s2"
    if sidecar is not None and sidecar.accel_limit_rad_s2 is not None:
        return sidecar.accel_limit_rad_s2, "sidecar task.accel_limit_rad_s2"
    return None, "none"


def _payloads(sidecar: Sidecar | None, payload_kg):
    """(payload for every row or None, the task's payload or None, their source) [kg]."""
    if payload_kg is not None:
        override = _payload(payload_kg, "--payload-kg")
        return override, None, (f"--payload-kg {override:g} for every row (the file's column and the sidecar's "
                                f"task are not used)")
    if sidecar is not None:
        task_payload = sidecar.payload_kg
        if task_payload > MAX_PAYLOAD_KG:
            raise TrajectoryFileError(sidecar.path, f"task.payload_kg must be at most {MAX_PAYLOAD_KG:g} kg, "
                                                    f"got {task_payload:g}")
        src = "sidecar phase_loads" if sidecar.moves else "sidecar task.payload_kg"
        return None, task_payload, f"{src}; the file must hold the phases {', '.join(sidecar.phases)}"
    return None, None, "the file's payload_kg column"


def _robust(sidecar, robust, tol, force, headroom):
    flags = {"payload_tolerance_kg": tol, "force_margin_n": force, "headroom_nm": headroom}
    for name, v in flags.items():
        if v is not None and not (0.0 <= float(v) < math.inf):
            raise InvalidInputError("--" + name.replace("_", "-"), f"must be a finite number >= 0, got {v!r}")
    if robust is False:
        if any(v is not None for v in flags.values()):
            raise InvalidInputError("--robust", "'none' cannot be combined with --payload-tolerance-kg, "
                                                "--force-margin-n or --headroom-nm")
        return None, "none (--robust none: the nominal model only)"
    side = None if sidecar is None or sidecar.robust is None else sidecar.robust.check_kwargs(sidecar.payload_kg)
    if all(v is None for v in flags.values()):
        if side is None:
            return None, "none (the nominal model only)" + ("" if sidecar is None else ": the sidecar's task is not robust")
        return side, "sidecar task (robust)"
    base = side or {"payload_tolerance_kg": 0.0, "force_margin_n": 0.0, "headroom_nm": 0.0}
    given = {k: float(v) for k, v in flags.items() if v is not None}
    return dict(base, **given), "flags" + (", the rest from the sidecar task" if side else "")


def _scene(sidecar: Sidecar | None, scene):
    """(scene, source, notes, why collisions are not checked) the samples' clearance is checked against
    (scene None: no scene check; the reason None unless the check should have seen a scene but cannot)."""
    if scene is NO_COLLISION:
        planned = None if sidecar is None or sidecar.scene is None else sidecar.scene.name
        return None, "--no-collision" + (f"; the task was planned in scene {planned!r}" if planned else ""), [], None
    if scene is not None and (sidecar is None or sidecar.scene is None):
        raise InvalidInputError("--scene", "needs the sidecar of a task planned in a scene (its phases and payload "
                                           "holds); this file has none")
    if sidecar is None or sidecar.scene is None:
        return None, "none (the empty world)", [], None
    if scene is not None:
        sc = scene if isinstance(scene, Scene) else load_scene(scene)
        diff = scene_difference(sidecar.scene, sc)
        note = [] if diff is None else [f"the trajectory was planned in a scene where {diff}; it is checked "
                                        f"against --scene {sc.name!r}"]
        return sc, "--scene", note, None
    if isinstance(sidecar.scene_ref, Scene):
        if scene_difference(sidecar.scene, sidecar.scene_ref) is not None:
            raise TrajectoryFileError(sidecar.path, "scene: the recorded scene differs from the task's own scene "
                                                    f"table ({scene_difference(sidecar.scene, sidecar.scene_ref)})")
        return _recorded(sidecar, sidecar.scene_ref, "the sidecar task's own scene table", [
            "the scene is the table recorded in the sidecar's task (no scene file to compare it with; give "
            "--scene FILE|NAME to check against a scene file)"])
    ref = sidecar.scene_ref
    if ref not in scene_names() and not Path(ref).is_file():      # e.g. a relative file, checked from elsewhere
        return _recorded(sidecar, sidecar.scene, f"the scene table recorded in the sidecar: task.scene {ref!r} is "
                                                 f"not found from {Path.cwd()} (no such file or shipped scene)", [])
    try:
        sc = load_scene(sidecar.scene_ref)
    except TorsoError as exc:
        raise TrajectoryFileError(sidecar.path, f"task.scene: {exc} (give --scene FILE|NAME to choose the scene "
                                                f"to check against)") from None
    diff = scene_difference(sidecar.scene, sc)
    if diff is not None:
        raise TrajectoryFileError(sidecar.path, f"scene: the trajectory was planned in a scene where {diff}, unlike "
                                                f"scene {sidecar.scene_ref!r} (a changed scene file?); give --scene "
                                                f"FILE|NAME to check it against another scene explicitly")
    return sc, f"sidecar task.scene {sidecar.scene_ref!r}", [], None


def _recorded(sidecar: Sidecar, table: Scene, source: str, notes: list):
    """``_scene``'s answer for a table taken from the sidecar: not checked against when it lacks a solid
    its own ``[family]`` record implies."""
    try:
        gap = family_gap(table)
    except TorsoError as exc:
        raise TrajectoryFileError(sidecar.path, f"scene.family: the record does not replay: {exc}") from None
    if gap is not None:
        return None, source, notes, (f"{gap}, so the recorded table ({source}) is not the scene it was generated "
                                     f"as; give --scene FILE|NAME to check against a scene")
    return table, source, notes, None


IDENTITY_FIELDS = ("l2_m", "l3_m", "q1_range_rad", "q2_range_rad", "q3_range_rad", "q23_range_rad",
                   "upper_body_mass_kg", "upper_body_izz_kgm2", "reach", "stand_q_deg", "collision")
"""The parts of a robot description a sidecar must agree on with the robot it is checked against
(the limits may differ: a sidecar can only tighten them)."""


def _tightened(robot: Torso, table: Torso, notes: list) -> Torso:
    """``robot`` with the speed and torque limits of ``table`` where they are stricter (looser ones are
    noted; the robot's apply there)."""
    speeds = tuple(min(o, v) for o, v in zip(robot.speed_limits_rad_s, table.speed_limits_rad_s))
    taus = tuple((max(o[0], t[0]), min(o[1], t[1])) for o, t in zip(robot.tau_limits_nm, table.tau_limits_nm))
    if speeds != table.speed_limits_rad_s or taus != table.tau_limits_nm:
        notes.append(f"the sidecar task's robot table has limits looser than robot {robot.name}'s on some joint or "
                     f"side (torque {_fmt(table.tau_limits_nm)} N m); the robot's apply there")
    return replace(robot, speed_limits_rad_s=speeds).with_tau_limits(taus)


def _same_robot(sidecar: Sidecar, robot: Torso, *, explicit: bool) -> str | None:
    """Whether the sidecar's recorded robot has the robot's geometry, ranges, masses, reach and stand
    pose: None if so; with ``explicit`` (``--torso``) a note saying where they differ; else an error."""
    rec = sidecar.robot
    for f in IDENTITY_FIELDS:
        a, b = getattr(rec, f), getattr(robot, f)
        if a != b:
            if explicit:     # --torso chose the robot on purpose: check against it, and say so
                return (f"the trajectory was planned for a robot with {f} = {a!r}; it is checked against "
                        f"--torso {robot.name!r} with {b!r}")
            raise TrajectoryFileError(sidecar.path, f"robot.{f}: the trajectory was planned for a robot with "
                                      f"{f} = {a!r}, but {robot.name!r} has {b!r} (a changed robot file?); give "
                                      f"--torso FILE|NAME to check it against another robot explicitly")
    return None


def _deg_s(v) -> str:
    return "[" + ", ".join(f"{math.degrees(x):g}" for x in v) + "] deg/s"


def _fmt(lims) -> str:
    return "[" + ", ".join(f"[{a:g}, {b:g}]" for a, b in lims) + "] N m"
