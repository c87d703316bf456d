"""The control law (16) with the damping design (17).

    tau = J^T F_rep  +  tau_sing  -  D(q) qd  +  g(q)  +  tau_q1                                (16)

* ``J^T F_rep = -(dV_rep,total/dq)^T``: the combined repulsive force of eq. (23) mapped by the
  TCP Jacobian J (2 x 3, columns q1, q2, q3; the q1 column is zero in the sagittal plane).
* ``tau_sing``: the paper's "additional singularity avoidance" (Sec. III-A), a cubic joint
  potential on q3 (``JointLimitPotential``) that keeps the torso away from the stretched,
  singular pose q3 = 0, where no Cartesian force can move q3.
* ``g(q)``: gravity compensation from the dynamics model (``TorsoDynamics.gravity``).
* ``tau_q1``: q1 is not part of the paper's planar problem; it is held at its initial value by a
  joint PD term (``q1_stiffness_nm_rad``, ``q1_damping_nms_rad``).

Damping design (17), the exact formula used here. With n the repulsion direction (eq. 21),
k = K(d_min) the potential stiffness along n (eq. 24), and M(q) the reduced mass matrix:

    Lambda_n = 1 / (n^T J M^-1 J^T n)        effective TCP mass along n            [kg]
    c        = 2 xi sqrt(k Lambda_n)         damping of a mass-spring-damper        [N s/m]
    D_rep    = c J^T n n^T J                 (3 x 3, PSD, rank 1: damps only along n)

so the TCP motion along n sees m x'' + c x' + k x = 0 with damping ratio xi. The singularity
potential gets the same design on q3: m_3 = 1 / (e3^T M^-1 e3), c_3 = 2 xi sqrt(k_3 m_3),
D_sing = c_3 e3 e3^T.

Baseline damping (design choice). The paper calls D(q) positive definite; D_rep + D_sing is only
rank 1 or 2 and zero outside every field, so without more the gravity-compensated torso never
comes to rest (the eq. 21-23 combination is not a gradient field, and nothing dissipates outside
the fields), and a push builds up speed in free space that the potential (barrier V(0) =
f_max d_start / 3 = 1.7 J at the paper's parameters) cannot absorb. So D also has an always-on
isotropic Cartesian damping at the TCP, D_0 = c_0 J^T J with c_0 = ``base_damping_n_s_m``
(default 40 N s/m: time constant M / c_0 = 1.2 s on the 47.9 kg body, 12 N against a hand moving
at 0.3 m/s), which makes D positive definite wherever J has full rank:

    D = D_rep + D_sing + c_0 J^T J + diag(q1 damping, 0, 0).

The reported Cartesian damping force is F_damp = -c (n . v) n (eq. 17 part, what Fig. 6 / 8 plot)
with v = J qd the TCP velocity; the baseline part -c_0 v is reported separately.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.validate import as_points, expect_type, finite_scalar
from torso_planner.errors import InvalidInputError

from torso_planner.control.potential import JointLimitPotential
from torso_planner.control.repulsion import Repulsion, RepulsionField

DEFAULT_SINGULARITY = JointLimitPotential(index=2, lower_rad=0.0, tau_max_nm=50.0, start_rad=math.radians(20.0))
"""Singularity avoidance used by default: 50 N m at q3 = 0, field over q3 < 20 deg (documented choice)."""


@dataclass(frozen=True)
class ControlOutput:
    """One evaluation of the control law; all torques (3,) (tau1, tau2, tau3) [N m], forces (2,) (x, z) [N].

    Attributes:
        tau_nm: total commanded motor torque (eq. 16).
        tau_repulsion_nm: J^T F_rep.
        tau_singularity_nm: singularity avoidance torque.
        tau_damping_nm: -D(q) qd.
        tau_gravity_nm: g(q).
        f_rep_n: F_rep (eq. 23).
        f_damp_n: Cartesian damping force -c (n . v) n along the repulsion direction (eq. 17).
        f_base_damp_n: baseline Cartesian damping force -c_0 v.
        damping_n_s_m: c of eq. (17) [N s/m] (0 when inactive).
        damping_power_w: qd^T (D_rep + D_sing) qd [W] (>= 0), the power the eq. (17) damping dissipates.
        base_damping_power_w: c_0 |v|^2 [W], the power of the baseline damping.
        repulsion: the full ``Repulsion`` (per-boundary terms, d_min, binding).
    """

    tau_nm: np.ndarray
    tau_repulsion_nm: np.ndarray
    tau_singularity_nm: np.ndarray
    tau_damping_nm: np.ndarray
    tau_gravity_nm: np.ndarray
    f_rep_n: np.ndarray
    f_damp_n: np.ndarray
    f_base_damp_n: np.ndarray
    damping_n_s_m: float
    damping_power_w: float
    base_damping_power_w: float
    repulsion: Repulsion


def damping_matrix(jac, mass, direction, stiffness_n_m: float, xi: float) -> tuple[np.ndarray, float]:
    """Eq. (17): D_rep = c J^T n n^T J with c = 2 xi sqrt(k / (n^T J M^-1 J^T n)).

    Args:
        jac: (2, n) TCP Jacobian [m/rad]; mass: (n, n) joint mass matrix [kg m^2];
        direction: (2,) unit repulsion direction; stiffness_n_m: k >= 0 [N/m]; xi: damping ratio >= 0.
    Returns:
        (D (n, n) [N m s/rad], c [N s/m]).
    """
    jac, mass, n = np.asarray(jac, float), np.asarray(mass, float), np.asarray(direction, float)
    if stiffness_n_m <= 0.0 or xi == 0.0 or not np.any(n):
        return np.zeros((jac.shape[1], jac.shape[1])), 0.0
    jn = jac.T @ n                                          # (n,) = J^T n
    inv_lambda = float(jn @ np.linalg.solve(mass, jn))     # n^T J M^-1 J^T n [1/kg]
    if not inv_lambda > 0.0:
        return np.zeros((jac.shape[1], jac.shape[1])), 0.0
    c = 2.0 * xi * math.sqrt(stiffness_n_m / inv_lambda)
    return c * np.outer(jn, jn), c


class RepulsionController:
    """Control law (16) for the reduced coordinates q = (q1, q2, q3).

    Args:
        dynamics: ``torso_planner.model.dynamics.TorsoDynamics`` (mass matrix and gravity of the model).
        field: the ``RepulsionField`` (boundaries for the assumed static load, eq. 18-23).
        xi: damping ratio along the repulsion direction (eq. 17), >= 0.
        singularity: joint potential on q3 (default ``DEFAULT_SINGULARITY``), or None.
        base_damping_n_s_m: c_0, the always-on Cartesian damping at the TCP [N s/m], >= 0 (module docstring).
        q1_ref_rad: q1 set point; q1_stiffness_nm_rad, q1_damping_nms_rad: its PD gains.
    """

    def __init__(self, dynamics, field: RepulsionField, xi: float = 0.3,
                 singularity: JointLimitPotential | None = DEFAULT_SINGULARITY,
                 base_damping_n_s_m: float = 40.0,
                 q1_ref_rad: float = 0.0, q1_stiffness_nm_rad: float = 100.0, q1_damping_nms_rad: float = 20.0):
        expect_type(field, RepulsionField, "field")
        td, tf = dynamics.torso, field.torso
        if (td.l2_m, td.l3_m) != (tf.l2_m, tf.l3_m):
            raise InvalidInputError("dynamics", f"link lengths of the dynamics model ({td.l2_m}, {td.l3_m}) m "
                                                f"differ from the field's ({tf.l2_m}, {tf.l3_m}) m")
        self.dynamics, self.field = dynamics, field
        self.xi = finite_scalar(xi, "xi", nonnegative=True)
        self.singularity = singularity
        self.base_damping_n_s_m = finite_scalar(base_damping_n_s_m, "base_damping_n_s_m", nonnegative=True)
        self.q1_ref_rad = finite_scalar(q1_ref_rad, "q1_ref_rad")
        self.q1_k = finite_scalar(q1_stiffness_nm_rad, "q1_stiffness_nm_rad", nonnegative=True)
        self.q1_d = finite_scalar(q1_damping_nms_rad, "q1_damping_nms_rad", nonnegative=True)

    def __call__(self, q, qd) -> ControlOutput:
        """Evaluate (16) at one state: ``q``, ``qd`` (3,) (q1, q2, q3) [rad, rad/s]."""
        q, sq = as_points(q, "q", width=3)
        qd, sqd = as_points(qd, "qd", width=3)
        if not (sq and sqd):
            raise InvalidInputError("q", f"expected one state of shape (3,), got {q.shape} and {qd.shape}")
        q, qd = q[0], qd[0]
        dyn = self.dynamics
        jac = dyn.tcp_jacobian(q)                           # (2, 3)
        mass = dyn.mass_matrix(q)                           # (3, 3)
        grav = dyn.gravity(q)                               # (3,)
        rep = self.field.evaluate(q[1:])
        tau_rep = jac.T @ rep.force_n
        d_rep, c = damping_matrix(jac, mass, rep.direction, rep.stiffness_n_m, self.xi)
        damp = d_rep.copy()
        tau_sing = np.zeros(3)
        if self.singularity is not None:
            i = self.singularity.index
            _, torque, k_s = self.singularity.evaluate(q[i])
            tau_sing[i] = float(torque)
            if k_s > 0.0 and self.xi > 0.0:
                m_s = 1.0 / float(np.linalg.solve(mass, np.eye(3)[i])[i])
                damp[i, i] += 2.0 * self.xi * math.sqrt(float(k_s) * m_s)
        v = jac @ qd
        power = float(qd @ damp @ qd)                       # eq. (17) part (rep + singularity)
        c0 = self.base_damping_n_s_m
        damp += c0 * (jac.T @ jac)
        damp[0, 0] += self.q1_d
        tau_q1 = np.array([-self.q1_k * (q[0] - self.q1_ref_rad), 0.0, 0.0])
        tau_damp = -damp @ qd
        tau = tau_rep + tau_sing + tau_damp + grav + tau_q1
        f_damp = -c * float(rep.direction @ v) * rep.direction
        return ControlOutput(tau, tau_rep, tau_sing, tau_damp, grav, rep.force_n, f_damp, -c0 * v, c, power,
                             c0 * float(v @ v), rep)
