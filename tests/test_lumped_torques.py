"""The closed-form torques of torso_planner.retime.lumped against Pinocchio, and the quick checks built on them."""
from __future__ import annotations

import numpy as np
import pytest

from torso_planner.model.torso import Torso
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.retime.lumped import LumpedTorques
from torso_planner.retime.quick_check import QuickLimits, quick_check


@pytest.fixture(scope="module")
def torso():
    return Torso.justin()


def _states(rng, n):
    q = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-1.5, 1.5, n), rng.uniform(0.1, 2.5, n)])
    return q, rng.uniform(-2, 2, (n, 3)), rng.uniform(-8, 8, (n, 3)), rng.uniform(-80, 80, (n, 3))


@pytest.mark.parametrize("payload", [0.0, 3.5, 14.0])
def test_closed_form_torques_equal_pinocchio_with_q1_turning(torso, payload):
    dyn = TorsoDynamics(torso, payload)
    q, qd, qdd, _ = _states(np.random.default_rng(1), 2000)
    tau = dyn.inverse_dynamics(q, qd, qdd)[:, 1:]
    cf = LumpedTorques.of(torso).per_kg(q, qd, qdd) * dyn.total_mass_kg
    assert np.abs(tau).max() > 100.0                    # a non-trivial comparison
    assert np.abs(cf - tau).max() < 1e-9


def test_closed_form_torque_rate_equals_pinocchio_central_differences(torso):
    dyn = TorsoDynamics(torso, 10.0)
    q, qd, qdd, qddd = _states(np.random.default_rng(2), 500)
    h = 1e-5

    def at(t):   # a cubic motion through (q, qd, qdd, qddd) at t = 0
        return q + qd * t + qdd * t * t / 2 + qddd * t ** 3 / 6, qd + qdd * t + qddd * t * t / 2, qdd + qddd * t

    fd = (dyn.inverse_dynamics(*at(h))[:, 1:] - dyn.inverse_dynamics(*at(-h))[:, 1:]) / (2 * h)
    tau, dtau = LumpedTorques.of(torso).rate_per_kg(q, qd, qdd, qddd)
    m = dyn.total_mass_kg
    assert np.abs(tau * m - dyn.inverse_dynamics(q, qd, qdd)[:, 1:]).max() < 1e-9
    assert np.abs(fd).max() > 1000.0
    assert np.abs(dtau * m - fd).max() < 1e-3 * np.abs(fd).max()
    # with the jerk ignored the rate is wrong: the jerk term matters
    _, dtau0 = LumpedTorques.of(torso).rate_per_kg(q, qd, qdd, np.zeros_like(qddd))
    assert np.abs(dtau0 * m - fd).max() > 100.0


def test_quick_check_agrees_with_pinocchio_on_the_interval_envelope(torso):
    """The quick check's torque overshoot is the worst of the two interval ends, as Pinocchio's models say."""
    rng = np.random.default_rng(3)
    q, qd, qdd, _ = _states(rng, 300)
    qd *= 0.2
    qdd *= 0.2
    t = np.arange(300) * 1e-3
    lo_hi = (8.0, 12.0)
    m = [torso.upper_body_mass_kg + p for p in lo_hi]
    lim = np.array([[-150.0, 150.0], [-120.0, 120.0]])
    ql = QuickLimits(LumpedTorques.of(torso), tuple(m), lim, None, np.array([10.0, 10.0, 10.0]))
    r = quick_check(t, q, qd, qdd, ql)
    taus = [TorsoDynamics(torso, p).inverse_dynamics(q, qd, qdd)[:, 1:] for p in lo_hi]
    over = max(float(np.max(np.maximum(tau - lim[:, 1], lim[:, 0] - tau))) for tau in taus)
    assert over > 0.0                                   # the case is violating: the check must see it
    assert r.tau_over_nm == pytest.approx(over, abs=1e-9)
    rate = max(float((np.abs(np.diff(tau, axis=0)) / 1e-3).max()) for tau in taus)
    assert r.peak_rate_nm_s == pytest.approx(rate, rel=1e-9)
    assert not r.limits_ok(ql)


def test_closed_form_second_torque_derivative_equals_pinocchio_differences(torso):
    dyn = TorsoDynamics(torso, 4.0)
    rng = np.random.default_rng(4)
    q, qd, qdd, qddd = _states(rng, 400)
    snap = rng.uniform(-500, 500, (400, 3))
    h = 1e-4

    def at(t):   # a quartic motion through (q, qd, qdd, qddd, snap) at t = 0
        return (q + qd * t + qdd * t ** 2 / 2 + qddd * t ** 3 / 6 + snap * t ** 4 / 24,
                qd + qdd * t + qddd * t ** 2 / 2 + snap * t ** 3 / 6, qdd + qddd * t + snap * t ** 2 / 2)

    tau = [dyn.inverse_dynamics(*at(k * h))[:, 1:] for k in (-1, 0, 1)]
    fd2 = (tau[2] - 2 * tau[1] + tau[0]) / h ** 2
    _, _, d2 = LumpedTorques.of(torso).derivatives_per_kg(q, qd, qdd, qddd, snap)
    m = dyn.total_mass_kg
    assert np.abs(fd2).max() > 1e4
    assert np.abs(d2 * m - fd2).max() < 1e-3 * np.abs(fd2).max()


def test_real_and_complex_forms_agree(torso):
    q, qd, qdd, _ = _states(np.random.default_rng(5), 1000)
    lt = LumpedTorques.of(torso)
    assert np.abs(lt.per_kg(q, qd, qdd) - lt.derivatives_per_kg(q, qd, qdd)[0]).max() < 1e-12
