"""Planning for the coupled torso: OMPL TCP paths -> joint paths -> TOPP-RA retiming -> dense verification.

Data flow (one file per step): ``ompl_adapter`` / ``motion_validator`` / ``registry`` (validity
and planners) -> ``tcp_plan`` (TCP path) -> ``joint_path`` (IK) -> ``retime`` (TOPP-RA with
Pinocchio torques) -> ``verify`` (dense re-check) -> ``lift`` (the lift-from-floor task) ->
``export`` (CSV/JSON/figures) and ``check`` (re-verify a trajectory file); ``cli`` is ``torso``.
"""
from .errors import PlannerError
from .status import Status

__all__ = ["PlannerError", "Status"]
