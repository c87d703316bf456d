"""An independent reference: the minimum time along a joint path under torque, speed and torque-rate limits.

Direct transcription in the path parameter, solved with IPOPT (CasADi), on a grid much finer than
the retimer's and with none of its code: on K + 1 nodes s_k (half uniform, half cosine-spaced: denser at the ends,
where the law leaves and reaches rest and the jerk-limited speed grows like s^(2/3)), the path speed v_k = ds/dt >= 0
and the path acceleration a_k = d2s/dt2 are the unknowns, with v_{k+1}^2 - v_k^2 = ds_k (a_k + a_{k+1})
(the acceleration linear in s between nodes, so continuous); rest to rest with zero acceleration
(v_0 = v_K = a_0 = a_K = 0). At every node and for every model (the payload interval's ends), the
motor torques tau = A a + B v^2 + C (A, B, C from Pinocchio's inverse dynamics along the path,
``TorsoDynamics.inverse_dynamics``) stay inside the limits shrunk by headroom + |J_i(q)| f_ext
(|J_2| = |p| from the forward kinematics, |J_3| = l3); |q_j'| v_k <= the speed limits; between
neighbouring nodes |tau_{k+1} - tau_k| <= R dt_k with dt_k = 2 ds_k / (v_k + v_{k+1}) the time between
them. Objective: the total time sum_k dt_k. Needs ``casadi`` (``pip install casadi``), used by the
benchmarks only.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ReferenceOptimum:
    """The reference solution: duration [s], IPOPT's return status, nodes K, solve wall time [s]."""

    duration_s: float
    status: str
    nodes: int
    solve_s: float

    @property
    def ok(self) -> bool:
        return self.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def torque_terms(path, s: np.ndarray, models) -> list:
    """Per model, (A, B, C) each (K+1, 2) [N m per unit] of tau2, tau3 = A a + B v^2 + C along ``path``
    at the path positions ``s``, from the model's (Pinocchio) inverse dynamics."""
    q, dq, ddq = path(s), path(s, 1), path(s, 2)
    z = np.zeros_like(q)
    out = []
    for m in models:
        c = np.asarray(m.inverse_dynamics(q, z, z))[:, 1:3]
        a = np.asarray(m.inverse_dynamics(q, z, dq))[:, 1:3] - c
        b = np.asarray(m.inverse_dynamics(q, dq, ddq))[:, 1:3] - c
        out.append((a, b, c))
    return out


def limit_shrink_nm(torso, q: np.ndarray, force_margin_n: float, headroom_nm: float) -> np.ndarray:
    """(K+1, 2) headroom + f_ext |J_i(q)| [N m]: |J_2| = |p| (TCP from the forward kinematics), |J_3| = l3."""
    p = np.asarray(torso.fk(q[:, 1:3]), dtype=float)
    j2 = np.linalg.norm(p, axis=1)
    return headroom_nm + force_margin_n * np.column_stack([j2, np.full(j2.size, float(torso.l3_m))])


def third_order_optimum(path, torso, models, tau_limits_nm, speed_limits_rad_s, rate_nm_s: float | None, *,
                        force_margin_n: float = 0.0, headroom_nm: float = 0.0, nodes: int = 1000,
                        guess=None) -> ReferenceOptimum:
    """Minimum time along ``path`` (a ``toppra.SplineInterpolator``, s in its interval) rest to rest.

    ``rate_nm_s`` None: no torque-rate limit (the second-order problem, for comparison). ``guess``:
    IPOPT's starting point, a callable s -> (v, a) on the nodes (e.g. a feasible retimed law's path
    speed and acceleration); None: a slow bell-shaped profile. Only the start: the optimum is the
    programme's.
    """
    import casadi as ca

    lo_s, hi_s = path.path_interval
    u = np.linspace(0.0, 1.0, nodes + 1)
    s = lo_s + (hi_s - lo_s) * (0.5 * u + 0.25 * (1.0 - np.cos(np.pi * u)))
    ds = np.diff(s)
    q, dq = path(s), path(s, 1)
    terms = torque_terms(path, s, models)
    shrink = limit_shrink_nm(torso, q, force_margin_n, headroom_nm)
    lim = np.asarray(tau_limits_nm, dtype=float)
    lo = lim[:, 0][None, :] + shrink
    hi = lim[:, 1][None, :] - shrink
    vmax = np.asarray(speed_limits_rad_s, dtype=float)
    with np.errstate(divide="ignore"):
        v_cap = np.min(np.where(np.abs(dq) > 0, vmax / np.abs(dq), np.inf), axis=1)

    opti = ca.Opti()
    v = opti.variable(nodes + 1)
    a = opti.variable(nodes + 1)
    opti.subject_to([v[0] == 0, v[nodes] == 0, a[0] == 0, a[nodes] == 0])
    opti.subject_to(v[1:nodes] >= 1e-6)
    opti.subject_to(v <= np.minimum(v_cap, 1e3))
    opti.subject_to(v[1:] ** 2 - v[:-1] ** 2 == ds * (a[:-1] + a[1:]))
    b = v ** 2
    dt = 2.0 * ds / (v[:-1] + v[1:])
    for A, B, C in terms:
        for j in range(2):
            tau = A[:, j] * a + B[:, j] * b + C[:, j]
            opti.subject_to(opti.bounded(lo[:, j], tau, hi[:, j]))
            if rate_nm_s is not None:
                d_tau = tau[1:] - tau[:-1]
                opti.subject_to(opti.bounded(-float(rate_nm_s) * dt, d_tau, float(rate_nm_s) * dt))
    opti.minimize(ca.sum1(dt))
    if guess is not None:
        v0, a0 = (np.asarray(g, dtype=float) for g in guess(s))
    else:
        v0 = 0.3 * np.minimum(v_cap, 10.0) * np.sin(np.pi * (s - lo_s) / (hi_s - lo_s)) ** 2
        a0 = np.gradient(v0 ** 2, s) / 2.0
    v0 = np.minimum(v0, np.minimum(v_cap, 1e3))
    v0[1:-1] = np.maximum(v0[1:-1], 1e-6)
    v0[0] = v0[-1] = 0.0
    opti.set_initial(v, v0)
    opti.set_initial(a, a0)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "max_iter": 3000, "tol": 1e-9,
                                                   "acceptable_tol": 1e-7, "mu_strategy": "adaptive",
                                                   "max_wall_time": 300.0})
    t0 = time.perf_counter()
    try:
        sol = opti.solve()
        stats = sol.stats()
        vv = np.asarray(sol.value(v), dtype=float)
    except RuntimeError:
        stats = opti.stats()
        vv = np.asarray(opti.debug.value(v), dtype=float)
    solve_s = time.perf_counter() - t0
    dur = float(np.sum(2.0 * ds / np.maximum(vv[:-1] + vv[1:], 1e-300)))
    return ReferenceOptimum(dur, str(stats.get("return_status", "unknown")), nodes, solve_s)
