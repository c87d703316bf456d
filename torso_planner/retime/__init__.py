"""Time-optimal retiming of a joint path with TOPP-RA under joint speed and motor torque limits.

The path (q1, q2, q3)(s) is a not-a-knot cubic spline through the waypoints (TOPP-RA's
``SplineInterpolator``). Constraints:

* joint speed limits on all three joints (limits times ``speed_backoff``; ``SpeedConstraint``, the
  bound toppra's ``JointVelocityConstraint`` computes, in numpy);
* a torque constraint on tau2, tau3 (limits shrunk by ``tau_backoff_nm``; tau1 unconstrained),
  from the Pinocchio inverse dynamics of ``torso_planner.model.dynamics.TorsoDynamics``. It is a batched
  ``LinearConstraint``: the coefficients a(s), b(s), c(s) of tau = a sdd + b sd^2 + c come from
  one vectorized inverse-dynamics call over the whole grid, and are converted to TOPP-RA's
  *Interpolation* scheme (the default Collocation scheme violates the limits by tens to hundreds
  of N m between gridpoints, ``docs/implementation-notes.md``);
* optionally ``JointAccelerationConstraint`` (Interpolation scheme).

The solver is ``seidel`` and the time law is *constant path acceleration per grid interval*
(``ParametrizeConstAccel``); the default spline re-fit parametrizer changes qdd by several rad/s^2.
Rest to rest: sd = 0 at both ends. Before TOPP-RA, the static torques gravity(q(s)) on the grid
are checked against the (shrunk) limits, so an infeasible path says *where* it is infeasible.

The backward (controllable sets) and forward passes run compiled, each stage's two-variable program
solved by our own solver (``backend="compiled"``, the default: ``retime/passes_jit.py``, the steps
and constants of toppra's loop); ``backend="fast"`` runs them as a tight loop over toppra's seidel
solver wrapper (the same arithmetic as toppra's Python loop, which costs about 3x more), and
``backend="toppra"`` runs toppra's own ``compute_parameterization``.

Expected failures are ``Status.RETIME_INFEASIBLE`` with a reason, never an exception.
``dynamics`` may be any object with batch ``inverse_dynamics(q, qd, qdd)`` and ``gravity(q)``
over (N, 3) arrays returning (N, 3) torques [N m] (``TorsoDynamics`` is the one the project uses).
"""
from __future__ import annotations

from torso_planner.lazy import lazy_exports

_EXPORTS = {"retime": "torso_planner.retime.solve", "RetimeResult": "torso_planner.retime.result",
            "Trajectory": "torso_planner.retime.trajectory",
            "BatchedTorqueConstraint": "torso_planner.retime.constraints",
            "SpeedConstraint": "torso_planner.retime.constraints"}
"""Names imported from their module on first use (PEP 562): importing ``torso_planner.retime.robust``
(what a margin means, which the file check needs) does not load TOPP-RA, scipy and matplotlib."""
__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
