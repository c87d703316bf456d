"""Closed-form motor torques tau2, tau3 of the lumped-mass torso, and their time derivative.

The Pinocchio model (``torso_planner.model.dynamics``) has massless links and one body of total mass M
(upper body + payload) at the TCP whose orientation is R_z(q1): the chest never rotates in the
sagittal plane (q2 + q3 + q4 = 0) and its inertia is isotropic. Then, exactly (docs/model.md §5),

    tau_j = M * (dP/dq_j) . (P'' - g),    j = 2, 3,

with P the TCP in 3-D. In the sagittal frame turning with q1, with w = z + i x the TCP as a
complex number (x horizontal, z vertical) and omega = q1':

    w = l2 e^{i th1} + l3 e^{i th2},  th1 = q2, th2 = q2 + q3,
    dw/dq2 = i w,  dw/dq3 = i l3 e^{i th2},
    A = (z'' + g) + i (x'' - x omega^2)      (acceleration minus gravity, rotating frame),
    tau_j = M Re(conj(dw/dq_j) A),

and dtau_j/dt = M [Re(conj(d/dt dw/dq_j) A) + Re(conj(dw/dq_j) A')] with
A' = z''' + i (x''' - x' omega^2 - 2 x omega omega'), which needs the joint jerks.

So tau2, tau3 are proportional to M at a given state (affine in the payload): one evaluation per
state gives every payload of an interval. Used by the retiming loop for its cheap inner checks and
by ``torso_planner.verify.verify``'s between-samples bound; Pinocchio stays the reference for the final
verification. Tested against Pinocchio in tests/test_lumped_torques.py. Units: rad, rad/s,
rad/s^2, rad/s^3; torques per kg of total mass [N m/kg] (multiply by M).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.model.torso import GRAVITY_M_S2, Torso


@dataclass(frozen=True)
class LumpedTorques:
    """tau2, tau3 per kg of lumped mass for a torso geometry (l2, l3 [m]) and gravity g [m/s^2]."""

    l2_m: float
    l3_m: float
    gravity_m_s2: float = GRAVITY_M_S2

    @classmethod
    def of(cls, torso: Torso) -> "LumpedTorques":
        return cls(float(torso.l2_m), float(torso.l3_m))

    def per_kg(self, q, qd, qdd) -> np.ndarray:
        """(N, 3) q, qd, qdd -> (N, 2) tau2, tau3 per kg of lumped mass [N m/kg].

        The same as ``derivatives_per_kg(q, qd, qdd)[0]`` in real arithmetic (the inner loop's check):
        tau2 = -x (z'' + g) + z (x'' - x omega^2), tau3 = l3 (-sin th2 (z'' + g) + cos th2 (x'' - x omega^2)).
        """
        l2, l3 = self.l2_m, self.l3_m
        th1, th2 = q[:, 1], q[:, 1] + q[:, 2]
        v1, v2 = qd[:, 1], qd[:, 1] + qd[:, 2]
        u1, u2 = qdd[:, 1], qdd[:, 1] + qdd[:, 2]
        s1, c1, s2, c2 = np.sin(th1), np.cos(th1), np.sin(th2), np.cos(th2)
        x = l2 * s1 + l3 * s2
        z = l2 * c1 + l3 * c2
        xdd = l2 * (c1 * u1 - s1 * v1 * v1) + l3 * (c2 * u2 - s2 * v2 * v2)
        zdd = -l2 * (s1 * u1 + c1 * v1 * v1) - l3 * (s2 * u2 + c2 * v2 * v2)
        az = zdd + self.gravity_m_s2
        ax = xdd - x * qd[:, 0] ** 2
        out = np.empty((q.shape[0], 2))
        out[:, 0] = z * ax - x * az
        out[:, 1] = l3 * (c2 * ax - s2 * az)
        return out

    def rate_per_kg(self, q, qd, qdd, qddd) -> tuple[np.ndarray, np.ndarray]:
        """(tau, dtau/dt) per kg [N m/kg, N m/(kg s)], each (N, 2), from (N, 3) q, qd, qdd, qddd."""
        return self.derivatives_per_kg(q, qd, qdd, qddd)[:2]

    def derivatives_per_kg(self, q, qd, qdd, qddd=None, qdddd=None) -> tuple:
        """(tau, dtau/dt, d2tau/dt2) per kg, each (N, 2) [N m/kg, /s, /s^2] (None where not asked).

        ``q, qd, qdd``: (N, 3) [rad, rad/s, rad/s^2]; ``qddd`` (jerk) gives dtau/dt and ``qdddd``
        (snap, with ``qddd``) gives d2tau/dt2.
        """
        order = 0 if qddd is None else (1 if qdddd is None else 2)
        ders = [q, qd, qdd] + ([qddd] if order >= 1 else []) + ([qdddd] if order >= 2 else [])
        # complex numbers as (real, imag) pairs of arrays: real arithmetic, no complex temporaries
        # absolute link angles th1 = q2, th2 = q2 + q3 (contiguous copies: column views are strided)
        th = [(np.ascontiguousarray(d[:, 1]), d[:, 1] + d[:, 2]) for d in ders]
        e = []
        for k, L in ((0, self.l2_m), (1, self.l3_m)):
            a = [th[n][k] for n in range(len(ders))]
            base = (L * np.cos(a[0]), L * np.sin(a[0]))      # L e^{i th}
            v2 = a[1] * a[1]
            fac = [(0.0, a[1]), (-v2, a[2])]                 # d^n/dt^n e^{i th} = fac_n e^{i th}
            if order >= 1:
                fac.append((-3.0 * a[1] * a[2], a[3] - v2 * a[1]))
            if order >= 2:
                fac.append((-3.0 * a[2] * a[2] - 4.0 * a[1] * a[3] + v2 * v2, a[4] - 6.0 * v2 * a[2]))
            e.append([base] + [_mul(f, base) for f in fac])
        w = [(u[0] + v[0], u[1] + v[1]) for u, v in zip(*e)]  # w = z + i x and its time derivatives
        x = [wi[1] for wi in w]
        om = [np.ascontiguousarray(d[:, 0]) for d in ders[1:]]   # q1 speed, acceleration, jerk
        g = self.gravity_m_s2
        om2 = om[0] * om[0]
        acc = [(w[2][0] + g, x[2] - x[0] * om2)]
        if order >= 1:
            acc.append((w[3][0], x[3] - x[1] * om2 - 2.0 * x[0] * om[0] * om[1]))
        if order >= 2:
            acc.append((w[4][0], x[4] - x[2] * om2 - 4.0 * x[1] * om[0] * om[1]
                        - 2.0 * x[0] * om[1] * om[1] - 2.0 * x[0] * om[0] * om[2]))
        out = []
        for W in ([_times_i(wi) for wi in w], [_times_i(ei) for ei in e[1]]):   # dw/dq2 = i w, dw/dq3 = i e2
            col = [_dot(W[0], acc[0])]
            if order >= 1:
                col.append(_dot(W[1], acc[0]) + _dot(W[0], acc[1]))
            if order >= 2:
                col.append(_dot(W[2], acc[0]) + 2.0 * _dot(W[1], acc[1]) + _dot(W[0], acc[2]))
            out.append(col)
        res = [np.column_stack([out[0][n], out[1][n]]) for n in range(order + 1)]
        return tuple(res + [None] * (2 - order))


def _mul(f, e):
    """(f_re + i f_im) (e_re + i e_im) as a (real, imag) pair."""
    return f[0] * e[0] - f[1] * e[1], f[0] * e[1] + f[1] * e[0]


def _times_i(u):
    return -u[1], u[0]


def _dot(u, v) -> np.ndarray:
    """Re(conj(u) v): the dot product of two plane vectors given as (real, imag) pairs."""
    return u[0] * v[0] + u[1] * v[1]
