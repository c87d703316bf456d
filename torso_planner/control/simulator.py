"""Fixed-step simulation of the coupled torso under the repulsion controller.

Plant: the reduced rigid-body dynamics of ``torso_planner.model.dynamics.TorsoDynamics`` (Pinocchio,
S-projection), ``M(q) qdd = tau - n(q, qd) + J^T f_ext``, q = (q1, q2, q3), with an external
force f_ext (x, z) [N] at the TCP (the user's hand) and an optional extra joint torque profile
(experiment 2). The plant has the *true* dynamics (inertia, Coriolis, the user's force); the
controller only assumes the static load of its ``RepulsionField``.

Integrator (documented step): semi-implicit (symplectic) Euler with a zero-order hold on the
controller, as a 1 kHz torque controller would run:

    tau_k   = sat(controller(q_k, qd_k) + tau_extra(t_k))
    qdd_k   = FD(q_k, qd_k, tau_k, f_ext_k)
    qd_k+1  = qd_k + dt qdd_k
    q_k+1   = q_k + dt qd_k+1

The run length is bounded: at most ``MAX_STEPS`` steps (every step is recorded, about 0.3 kB).
An optional ``progress(t_s, duration_s)`` callback is called about every 10 % of the run (the
library does not print; the CLI shows it on stderr).

First order; for the mass-spring part (k <= 1400 N/m on 48 kg, omega <= 5.4 rad/s) and dt = 1 ms
the step is about 1/1000 of a period. ``sat`` clips tau2, tau3 to the *actuator* limits (default:
the limits of the simulated torso, ``dynamics.torso.tau_limits_nm``); the experiments simulate the
conservative boundary limits of Sec. III-A on actuators with Justin's own limits, so the boundary
limits are not enforced by the plant and their excursions can be measured. A singular mass matrix
(the stretched pose q3 = 0) stops the run with a status, not an exception.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from torso_planner.validate import as_points, finite_scalar, torque_limits
from torso_planner.errors import InvalidInputError

from torso_planner.control.law import RepulsionController

log = logging.getLogger(__name__)

MAX_STEPS = 10_000_000
"""Most simulation steps of one run (every step is recorded: about 3 GB of ``SimResult`` arrays)."""

PROGRESS_STEPS = 10
"""``progress`` is called this many times per run (every ~10 % of the steps) [-]."""


@dataclass(frozen=True)
class SimResult:
    """A simulated run, sampled at every step (T samples).

    Attributes:
        dt_s: step [s]. status: ``"ok"`` or ``"stopped: <reason>"``.
        t_s: (T,) [s]; q, qd: (T, 3) [rad, rad/s]; tau_nm: (T, 3) commanded (saturated) torque [N m].
        tcp_m, tcp_vel_m_s: (T, 2) TCP position and velocity (x, z).
        f_ext_n: (T, 2) external (user) force at the TCP [N]; tau_extra_nm: (T, 3) extra torque profile.
        f_rep_n, f_damp_n: (T, 2) repulsive force (eq. 23) and Cartesian damping force [N].
        d_min_m: (T,) eq. (22) [m]; active: (T,) repulsion active; binding: (T,) nearest boundary name.
        damping_power_w: (T,) power dissipated by the eq. (17) damping [W].
        base_damping_power_w: (T,) power dissipated by the baseline damping c_0 [W].
        distances_m: {boundary name: (T,) d_i (eq. 19)} [m].
    """

    dt_s: float
    status: str
    t_s: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau_nm: np.ndarray
    tcp_m: np.ndarray
    tcp_vel_m_s: np.ndarray
    f_ext_n: np.ndarray
    tau_extra_nm: np.ndarray
    f_rep_n: np.ndarray
    f_damp_n: np.ndarray
    d_min_m: np.ndarray
    active: np.ndarray
    binding: np.ndarray
    damping_power_w: np.ndarray
    base_damping_power_w: np.ndarray
    distances_m: dict = field(default_factory=dict)

    @property
    def dissipated_j(self) -> float:
        """Energy dissipated by the eq. (17) damping, sum of qd^T (D_rep + D_sing) qd dt [J]."""
        return float(np.sum(self.damping_power_w) * self.dt_s)

    @property
    def base_dissipated_j(self) -> float:
        """Energy dissipated by the baseline damping, sum of c_0 |v|^2 dt [J]."""
        return float(np.sum(self.base_damping_power_w) * self.dt_s)

    @property
    def kinetic_energy_j(self) -> np.ndarray:
        """(T,) kinetic energy of the lumped TCP mass, 0.5 m |v|^2 [J] (q1 at rest)."""
        return 0.5 * self._mass_kg * np.sum(self.tcp_vel_m_s ** 2, axis=1)

    _mass_kg: float = 0.0


def _callback_value(value, name: str, width: int, t_s: float) -> np.ndarray:
    """A caller's callback result as a finite (width,) array; a NaN, inf or wrong shape is the
    caller's error (InvalidInputError), not a simulation that "stopped"."""
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidInputError(name, f"returned {value!r} at t = {t_s:.3f} s, expected {width} numbers") from None
    if arr.shape != (width,) or not np.isfinite(arr).all():
        raise InvalidInputError(name, f"returned {arr.tolist()} at t = {t_s:.3f} s, expected {width} finite numbers")
    return arr


def _actuator_limits(value) -> np.ndarray | None:
    """``simulate``'s ``actuator_limit_nm`` as (2, 2) [[tau2_lo, tau2_hi], [tau3_lo, tau3_hi]] [N m]:
    a number v -> +-v on both motors, a pair of (lo, hi) pairs as given; None stays None (the torso's)."""
    if value is None:
        return None
    if np.ndim(value) == 0:
        v = finite_scalar(value, "actuator_limit_nm", positive=True)
        return np.array([[-v, v], [-v, v]])
    return np.asarray(torque_limits(value, "actuator_limit_nm"), dtype=float)


def simulate(dynamics, controller: RepulsionController, q0, duration_s: float, *, dt_s: float = 1e-3,
             qd0=None, external_force=None, extra_torque=None, actuator_limit_nm=None, progress=None) -> SimResult:
    """Simulate the closed loop for ``duration_s``.

    Args:
        dynamics: ``TorsoDynamics``, the plant.
        controller: the control law (16).
        q0, qd0: (3,) initial state (q1, q2, q3) [rad], [rad/s] (qd0 default zero).
        duration_s: simulated time [s]; dt_s: fixed step [s] (default 1 ms).
        external_force: optional callable ``(t_s, tcp_m (2,), tcp_vel_m_s (2,)) -> (2,)`` force at the TCP [N].
        extra_torque: optional callable ``t_s -> (3,)`` joint torque added to the control law [N m].
        actuator_limit_nm: saturation of tau2, tau3 [N m] (the actuators, not the experiment limits):
            v (+-v), ((lo2, hi2), (lo3, hi3)), or None: the simulated ``dynamics.torso.tau_limits_nm``.
        progress: optional callable ``(t_s, duration_s) -> None``, called about every 10 % of the
            steps and once at the end (also when the run stops early) with the simulated time [s].

    Raises:
        InvalidInputError: a bad state or limit, a non-positive or non-finite duration / step, or more
            than ``MAX_STEPS`` steps (duration_s / dt_s).
    """
    q, _ = as_points(q0, "q0", width=3)
    qd, _ = as_points(np.zeros(3) if qd0 is None else qd0, "qd0", width=3)
    q, qd = q[0].copy(), qd[0].copy()
    duration = finite_scalar(duration_s, "duration_s", positive=True)
    dt = finite_scalar(dt_s, "dt_s", positive=True)
    sat = _actuator_limits(actuator_limit_nm)
    steps = duration / dt
    if not steps <= MAX_STEPS:
        raise InvalidInputError("duration_s", f"{duration:g} s at dt_s = {dt:g} s is {steps:.3g} steps; "
                                f"at most {MAX_STEPS:.0e} are allowed")
    if progress is not None and not callable(progress):
        raise InvalidInputError("progress", f"expected a callable (t_s, duration_s), got {type(progress).__name__}")
    n = int(round(steps)) + 1
    every = max(1, (n - 1) // PROGRESS_STEPS)
    torso = dynamics.torso
    sat_lo, sat_hi = (np.asarray(torso.tau_limits_nm, dtype=float) if sat is None else sat).T   # (2,) each [N m]
    rec = {k: np.zeros((n, w)) for k, w in (("q", 3), ("qd", 3), ("tau", 3), ("tcp", 2), ("vel", 2),
                                            ("fext", 2), ("textra", 3), ("frep", 2), ("fdamp", 2))}
    d_min, active, power, base_power = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n), np.zeros(n)
    binding = np.empty(n, dtype=object)
    dist: dict[str, np.ndarray] = {}
    status, last = "ok", n
    for k in range(n):
        t = k * dt
        out = controller(q, qd)
        extra = np.zeros(3) if extra_torque is None else _callback_value(extra_torque(t), "extra_torque", 3, t)
        tau = out.tau_nm + extra
        tau[1:] = np.clip(tau[1:], sat_lo, sat_hi)
        p, v = torso.fk(q[1:]), torso.jacobian(q[1:]) @ qd[1:]
        f = np.zeros(2) if external_force is None else _callback_value(external_force(t, p, v), "external_force", 2, t)
        for key, val in (("q", q), ("qd", qd), ("tau", tau), ("tcp", p), ("vel", v), ("fext", f),
                         ("textra", extra), ("frep", out.f_rep_n), ("fdamp", out.f_damp_n)):
            rec[key][k] = val
        rep = out.repulsion
        d_min[k], active[k], binding[k], power[k] = rep.d_min_m, rep.active, rep.binding, out.damping_power_w
        base_power[k] = out.base_damping_power_w
        for term in rep.terms:
            dist.setdefault(term.name, np.full(n, np.nan))[k] = term.distance_m
        if progress is not None and k > 0 and (k % every == 0 or k == n - 1):
            progress(t, duration)
        if k == n - 1:
            break
        try:
            qdd = dynamics.forward_dynamics(q, qd, tau, f)
        except InvalidInputError as exc:
            status, last = f"stopped: at t = {t:.3f} s: {exc}", k + 1
            log.warning("simulation %s", status)
            break
        qd = qd + dt * qdd
        q = q + dt * qd
        if not np.all(np.isfinite(q)):
            status, last = f"stopped: at t = {t:.3f} s: state not finite", k + 1
            break
    if progress is not None and last < n:
        progress((last - 1) * dt, duration)
    sl = slice(0, last)
    return SimResult(dt, status, np.arange(last) * dt, rec["q"][sl], rec["qd"][sl], rec["tau"][sl], rec["tcp"][sl],
                     rec["vel"][sl], rec["fext"][sl], rec["textra"][sl], rec["frep"][sl], rec["fdamp"][sl],
                     d_min[sl], active[sl], binding[sl], power[sl], base_power[sl], {k: v[sl] for k, v in dist.items()},
                     _mass_kg=dynamics.total_mass_kg)
