"""TorsoDynamics (Pinocchio, S-projection) against closed-form oracles of the lumped model.

Oracles that do not use Pinocchio: eq. (5) statics -J^T F, the TCP acceleration derived by hand
from eq. (2) (checked against finite differences of ``Torso.fk``), the rotating-frame equations for
q1, and the analytic inertia (m J^T J, Izz + m x^2).
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from torso_planner.model.torso import GRAVITY_M_S2, Torso
from torso_planner.errors import InvalidInputError
from torso_planner.model.dynamics import S_MATRIX, TorsoDynamics

TOL = 1e-9
G = np.array([0.0, -GRAVITY_M_S2])


def _torsos():
    j = Torso.justin()
    return [j, replace(j, name="unequal", l2_m=0.35, l3_m=0.25)]


@pytest.fixture(params=[(0, 0.0), (0, 10.0), (1, 20.0)], ids=["justin-0kg", "justin-10kg", "unequal-20kg"])
def dyn(request):
    i, payload = request.param
    return TorsoDynamics(_torsos()[i], payload)


def _random_state(rng, n, *, q3_min=0.0):
    q = np.column_stack([rng.uniform(-3.0, 3.0, n), rng.uniform(-1.6, 1.6, n), rng.uniform(q3_min, 2.4, n)])
    qd = rng.uniform(-2.0, 2.0, (n, 3))
    qdd = rng.uniform(-5.0, 5.0, (n, 3))
    return q, qd, qdd


def _tcp_kinematics(torso, q, qd, qdd):
    """In-plane TCP position, velocity, acceleration from eq. (2) by hand: (N, 2) each."""
    l2, l3 = torso.l2_m, torso.l3_m
    q2, q23 = q[:, 1], q[:, 1] + q[:, 2]
    w2, w23 = qd[:, 1], qd[:, 1] + qd[:, 2]
    a2, a23 = qdd[:, 1], qdd[:, 1] + qdd[:, 2]
    s2, c2, s23, c23 = np.sin(q2), np.cos(q2), np.sin(q23), np.cos(q23)
    p = np.column_stack([l2 * s2 + l3 * s23, l2 * c2 + l3 * c23])
    v = np.column_stack([l2 * c2 * w2 + l3 * c23 * w23, -l2 * s2 * w2 - l3 * s23 * w23])
    a = np.column_stack([l2 * (c2 * a2 - s2 * w2 ** 2) + l3 * (c23 * a23 - s23 * w23 ** 2),
                         l2 * (-s2 * a2 - c2 * w2 ** 2) + l3 * (-s23 * a23 - c23 * w23 ** 2)])
    return p, v, a


def test_hand_derived_tcp_acceleration_matches_finite_differences_of_fk():
    torso = Torso.justin()
    rng = np.random.default_rng(0)
    q, qd, qdd = _random_state(rng, 50)
    h = 1e-4
    fk = lambda t: torso.fk(q[:, 1:] + qd[:, 1:] * t + 0.5 * qdd[:, 1:] * t * t)
    a_fd = (fk(h) - 2 * fk(0.0) + fk(-h)) / h ** 2
    v_fd = (fk(h) - fk(-h)) / (2 * h)
    p, v, a = _tcp_kinematics(torso, q, qd, qdd)
    assert np.allclose(p, fk(0.0), atol=1e-15)
    assert np.allclose(v, v_fd, atol=1e-7)
    assert np.allclose(a, a_fd, atol=1e-5)


def test_static_gravity_equals_minus_jT_F(dyn):
    rng = np.random.default_rng(1)
    q, _, _ = _random_state(rng, 1000)
    tau = dyn.gravity(q)
    F = np.array([0.0, -dyn.total_mass_kg * GRAVITY_M_S2])
    expect = -np.einsum("nij,i->nj", dyn.torso.jacobian(q[:, 1:]), F)
    assert np.abs(tau[:, 1:] - expect).max() < TOL
    assert np.abs(tau[:, 0]).max() < TOL
    # same through inverse_dynamics at rest, and one sample in -> one answer out
    z = np.zeros_like(q)
    assert np.array_equal(dyn.inverse_dynamics(q, z, z), tau)
    assert dyn.gravity(q[3]).shape == (3,)
    assert np.allclose(dyn.gravity(q[3]), tau[3], atol=1e-12)


def test_dynamic_torques_equal_jT_m_a_minus_g_with_q1_at_rest(dyn):
    rng = np.random.default_rng(2)
    q, qd, qdd = _random_state(rng, 1000)
    qd[:, 0] = 0.0                             # q1 at rest (qdd1 arbitrary: out of plane)
    tau = dyn.inverse_dynamics(q, qd, qdd)
    _, _, a = _tcp_kinematics(dyn.torso, q, qd, qdd)
    J = dyn.torso.jacobian(q[:, 1:])
    expect = np.einsum("nij,ni->nj", J, dyn.total_mass_kg * (a - G))
    assert np.abs(tau[:, 1:] - expect).max() < TOL
    # and with q1 fully at rest, the dynamic load is the only thing changing the torque
    qdd[:, 0] = 0.0
    tau0 = dyn.inverse_dynamics(q, qd, qdd)
    assert np.abs(tau0[:, 0]).max() < TOL


def test_q1_turning_uses_rotating_frame_acceleration_and_vertical_inertia(dyn):
    rng = np.random.default_rng(3)
    q, qd, qdd = _random_state(rng, 1000)
    tau = dyn.inverse_dynamics(q, qd, qdd)
    p, v, a = _tcp_kinematics(dyn.torso, q, qd, qdd)
    m, izz = dyn.total_mass_kg, dyn.upper_body_izz_kgm2
    w1, a1 = qd[:, 0], qdd[:, 0]
    a_rot = np.column_stack([a[:, 0] - p[:, 0] * w1 ** 2, a[:, 1]])          # centripetal term
    expect23 = np.einsum("nij,ni->nj", dyn.torso.jacobian(q[:, 1:]), m * (a_rot - G))
    expect1 = (izz + m * p[:, 0] ** 2) * a1 + 2.0 * m * p[:, 0] * v[:, 0] * w1
    assert np.abs(tau[:, 1:] - expect23).max() < TOL
    assert np.abs(tau[:, 0] - expect1).max() < TOL
    # ignoring the centripetal term would be wrong by far more than the tolerance
    naive = np.einsum("nij,ni->nj", dyn.torso.jacobian(q[:, 1:]), m * (a - G))
    assert np.abs(tau[:, 1:] - naive).max() > 1.0


def test_mass_matrix_symmetric_pd_and_equals_difference_of_inverse_dynamics(dyn):
    rng = np.random.default_rng(4)
    q, qd, qdd = _random_state(rng, 300, q3_min=0.15)
    M = dyn.mass_matrix(q)
    assert M.shape == (300, 3, 3)
    assert np.abs(M - M.transpose(0, 2, 1)).max() < 1e-12
    assert (np.linalg.eigvalsh(M)[:, 0] > 0.0).all()
    base = dyn.inverse_dynamics(q, qd, qdd)
    for k in range(3):
        step = np.zeros(3)
        step[k] = 1.0                                    # ID is affine in qdd: the difference is exact
        col = dyn.inverse_dynamics(q, qd, qdd + step) - base
        assert np.abs(col - M[:, :, k]).max() < TOL
    # analytic inertia of the lumped body
    p, _, _ = _tcp_kinematics(dyn.torso, q, qd, qdd)
    J = dyn.torso.jacobian(q[:, 1:])
    m = dyn.total_mass_kg
    assert np.abs(M[:, 1:, 1:] - m * np.einsum("nki,nkj->nij", J, J)).max() < TOL
    assert np.abs(M[:, 0, 0] - (dyn.upper_body_izz_kgm2 + m * p[:, 0] ** 2)).max() < TOL
    assert np.abs(M[:, 0, 1:]).max() < TOL
    assert dyn.mass_matrix(q[0]).shape == (3, 3)


def test_nonlinear_effects_is_inverse_dynamics_at_zero_acceleration(dyn):
    rng = np.random.default_rng(5)
    q, qd, _ = _random_state(rng, 200)
    assert np.allclose(dyn.nonlinear_effects(q, qd), dyn.inverse_dynamics(q, qd, np.zeros_like(q)), atol=1e-12)


def test_forward_dynamics_inverts_inverse_dynamics_with_external_force(dyn):
    rng = np.random.default_rng(6)
    q, qd, qdd = _random_state(rng, 300, q3_min=0.2)
    tau = dyn.inverse_dynamics(q, qd, qdd)
    assert np.abs(dyn.forward_dynamics(q, qd, tau) - qdd).max() < 1e-8
    f = rng.uniform(-200.0, 200.0, (300, 2))
    qdd_f = dyn.forward_dynamics(q, qd, tau, f_ext_tcp_n=f)
    jt_f = np.einsum("nij,ni->nj", dyn.tcp_jacobian(q), f)
    assert np.abs(dyn.inverse_dynamics(q, qd, qdd_f) - (tau + jt_f)).max() < 1e-8
    # an upward push of exactly the weight at the TCP holds the torso at rest with zero motor torque
    z = np.zeros_like(q)
    up = np.array([0.0, dyn.total_mass_kg * GRAVITY_M_S2])
    assert np.abs(dyn.forward_dynamics(q, z, z, f_ext_tcp_n=up)).max() < 1e-9
    assert dyn.forward_dynamics(q[0], qd[0], tau[0]).shape == (3,)


def test_tcp_jacobian_matches_pinocchio_frame_jacobian_in_the_chest_plane(dyn):
    rng = np.random.default_rng(7)
    q, _, _ = _random_state(rng, 50)
    J = dyn.tcp_jacobian(q)
    assert J.shape == (50, 2, 3)
    model = dyn.model
    data = model.createData()
    for i in range(50):
        qf = S_MATRIX @ q[i]
        pin.framesForwardKinematics(model, data, qf)
        Jw = pin.computeFrameJacobian(model, data, qf, dyn.tcp_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3] @ S_MATRIX
        c, s = math.cos(q[i, 0]), math.sin(q[i, 0])
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        Jc = Rz.T @ Jw                                # into the chest's sagittal frame
        assert np.abs(Jc[[0, 2]] - J[i]).max() < 1e-12
        x_sag = dyn.torso.fk(q[i, 1:])[0]
        assert abs(Jc[1, 0] - x_sag) < 1e-12          # q1 moves the TCP sideways only, by x per rad
    assert np.array_equal(J[:, :, 0], np.zeros((50, 2)))


def test_with_payload_returns_a_new_model_and_the_object_is_immutable():
    d0 = TorsoDynamics(Torso.justin())
    d10 = d0.with_payload(10.0)
    assert math.isclose(d10.total_mass_kg - d0.total_mass_kg, 10.0)
    assert d0.payload_kg == 0.0
    q = np.array([0.0, 0.4, 0.9])
    ratio = d10.gravity(q)[1:] / d0.gravity(q)[1:]
    assert np.allclose(ratio, d10.total_mass_kg / d0.total_mass_kg, rtol=1e-12)
    with pytest.raises(AttributeError, match="immutable"):
        d0._payload_kg = 5.0


def test_bad_inputs_raise_clear_errors():
    d = TorsoDynamics(Torso.justin())
    with pytest.raises(InvalidInputError, match=r"q: expected shape \(3,\) or \(N, 3\), got shape \(2,\)"):
        d.gravity([0.1, 0.2])
    with pytest.raises(InvalidInputError, match="qd: contains NaN"):
        d.inverse_dynamics([0, 0.1, 0.2], [0, np.nan, 0], [0, 0, 0])
    with pytest.raises(InvalidInputError, match="qdd: shape"):
        d.inverse_dynamics(np.zeros((4, 3)), np.zeros((4, 3)), np.zeros((5, 3)))
    with pytest.raises(InvalidInputError, match="payload_kg: must be >= 0"):
        TorsoDynamics(Torso.justin(), -1.0)
    with pytest.raises(InvalidInputError, match="torso: expected a torso_planner.Torso"):
        TorsoDynamics("justin")
    with pytest.raises(InvalidInputError, match="singular at row 1"):
        d.forward_dynamics([[0, 0.2, 0.5], [0, 0.2, 0.0]], np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(InvalidInputError, match=r"f_ext_tcp_n: expected shape \(2,\) or \(2, 2\)"):
        d.forward_dynamics(np.full((2, 3), 0.5), np.zeros((2, 3)), np.zeros((2, 3)), f_ext_tcp_n=np.zeros((3, 2)))
