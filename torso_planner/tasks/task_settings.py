"""What every task kind shares: the robot, the margins, the robustness, the planner and the retiming
settings, validated once (``check_settings``) and read through one set of methods (``TaskSettings``).

Task files are user input: fields are typed and bounded (no "5" -> 5 kg, no "no" -> True), and every
duration-like value has an upper bound so that no task can ask for unbounded memory.
"""
from __future__ import annotations

from torso_planner.errors import InvalidInputError
from torso_planner.model.margins import Margins
from torso_planner.model.robot_file import torso_from_dict
from torso_planner.model.torso import Torso
from torso_planner.plan.objectives import check_objective_name
from torso_planner.plan.registry import check_planner_name
from torso_planner.retime.robust import DEFAULT_PAYLOAD_TOLERANCE, Robustness, default_torque_rate_nm_s
from torso_planner.tasks.rate_limited import RETIME_METHODS
from torso_planner.validate import boolean, integer, number, text
from torso_planner.verify.check_basis import MAX_PAYLOAD_KG

MAX_TAU_LIMIT_NM = 1e6
"""Largest torque limit accepted [N m]."""
MAX_TIME_LIMIT_S = 3600.0
"""Largest planning time limit per phase [s]."""
MIN_DWELL_S, MAX_DWELL_S = 0.05, 60.0
"""Range of a dwell [s]: hands need time to close, and the exported table grows with it."""
MAX_ACCEL_RAD_S2 = 1e6
"""Largest joint acceleration limit accepted [rad/s^2]."""
MAX_GRIDPOINTS = 20000
"""Most TOPP-RA gridpoints per phase (time and memory grow linearly)."""


def check_settings(task) -> None:
    """Validate and normalise the shared fields of a frozen task in place: payload_tolerance_kg,
    robust, torque_rate_limit_nm_s, tau_limit_nm, margins, planner, seed, time_limit_s, allow_direct,
    accel_limit_rad_s2, gridpoints, retime_method, torso, objective (its name). InvalidInputError naming the field."""
    set_ = lambda name, v: object.__setattr__(task, name, v)  # noqa: E731
    if task.payload_tolerance_kg is not None:
        set_("payload_tolerance_kg", number(task.payload_tolerance_kg, "payload_tolerance_kg", lo=0.0,
                                            hi=MAX_PAYLOAD_KG, unit="kg"))
    set_("robust", boolean(task.robust, "robust"))
    if task.torque_rate_limit_nm_s is not None and task.torque_rate_limit_nm_s != "default":
        set_("torque_rate_limit_nm_s", number(task.torque_rate_limit_nm_s, "torque_rate_limit_nm_s", lo=0.0,
                                              lo_open=True, hi=1e7, unit="N m/s"))
    if task.tau_limit_nm is not None:
        set_("tau_limit_nm", number(task.tau_limit_nm, "tau_limit_nm", lo=0.0, lo_open=True, hi=MAX_TAU_LIMIT_NM,
                                    unit="N m"))
    if isinstance(task.margins, str):
        Margins.named(task.margins)
    elif isinstance(task.margins, dict):
        set_("margins", Margins.from_dict(task.margins))
    elif not isinstance(task.margins, Margins):
        raise InvalidInputError("margins", f"expected 'default', 'none' or a table of Margins fields, "
                                           f"got {task.margins!r}")
    check_planner_name(text(task.planner, "planner"))     # an excluded planner keeps its reason
    set_("seed", integer(task.seed, "seed", lo=0, hi=2 ** 31 - 1))
    set_("time_limit_s", number(task.time_limit_s, "time_limit_s", lo=0.0, lo_open=True, hi=MAX_TIME_LIMIT_S,
                                unit="s"))
    set_("allow_direct", boolean(task.allow_direct, "allow_direct"))
    if task.accel_limit_rad_s2 is not None:
        set_("accel_limit_rad_s2", number(task.accel_limit_rad_s2, "accel_limit_rad_s2", lo=0.0, lo_open=True,
                                          hi=MAX_ACCEL_RAD_S2, unit="rad/s^2"))
    set_("gridpoints", integer(task.gridpoints, "gridpoints", lo=10, hi=MAX_GRIDPOINTS))
    method = text(task.retime_method, "retime_method")
    if method not in RETIME_METHODS:
        raise InvalidInputError("retime_method", f"expected one of {', '.join(RETIME_METHODS)}, got {method!r}")
    if isinstance(task.torso, dict):
        set_("torso", torso_from_dict(task.torso, "task.torso"))
    elif not isinstance(task.torso, Torso):
        text(task.torso, "torso")
    if task.objective is not None:
        check_objective_name(text(task.objective, "objective"))


class TaskSettings:
    """The methods every task kind reads its shared settings with (a mixin of the task dataclasses)."""

    def robot(self) -> Torso:
        """The robot description of the task (its file is read once per version: cached)."""
        return Torso.load(self.torso)

    def torso_model(self) -> Torso:
        """The robot with the task's torque limit applied (``tau_limit_nm``)."""
        t = self.robot()
        if self.tau_limit_nm is not None:
            lim = float(self.tau_limit_nm)
            t = t.with_tau_limits(((-lim, lim), (-lim, lim)))
        return t

    def margins_obj(self) -> Margins:
        return Margins.named(self.margins) if isinstance(self.margins, str) else self.margins

    def tolerance_kg(self, payload_kg: float) -> float:
        """The payload tolerance [kg] applied when carrying ``payload_kg``: 0 for a nominal task or no
        payload, else the task's (None: 10 % of the payload)."""
        m = float(payload_kg)
        if not self.robust or m == 0.0:
            return 0.0
        return DEFAULT_PAYLOAD_TOLERANCE * m if self.payload_tolerance_kg is None else float(self.payload_tolerance_kg)

    def robustness_of(self, payload_kg: float) -> Robustness:
        """What a phase carrying ``payload_kg`` must tolerate."""
        m = float(payload_kg)
        if not self.robust:
            return Robustness.nominal(m)
        return Robustness.of(m, self.tolerance_kg(m), self.margins_obj())

    @property
    def torque_rate_nm_s(self) -> float | None:
        """The torque-rate bound applied [N m/s] (None: none), resolving "default"."""
        if self.torque_rate_limit_nm_s == "default":
            return default_torque_rate_nm_s(self.robust, self.margins_obj().tau_margin_nm)
        return self.torque_rate_limit_nm_s
