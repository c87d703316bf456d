"""The robust torque shift d_i = h + f |J_i| has one evaluation (torso_planner.model.torque_shift): it is
checked against an independent brute force (finite-difference Jacobian, many force directions), and
the retimer, the between-samples bound and the duration objective are shown to take their shift
from it (a second copy that drifted would fail here)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from torso_planner.model import torque_shift as ts
from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.plan import objectives
from torso_planner.retime import robust
from torso_planner.retime.robust import Robustness
from torso_planner.verify import between
from torso_planner.workspace.workspace import Workspace

TORSOS = (Torso.justin(), replace(Torso.justin(), name="unequal", l2_m=0.35, l3_m=0.25,
                                  speed_limits_rad_s=(1.0, 1.3, 0.7)))


def _random_q23(rng, n):
    return rng.uniform([-1.5, 0.05], [1.5, 2.3], size=(n, 2))


def _fd_jacobian(torso, q23, eps=1e-6):
    """(N, 2, 2) central differences of ``torso.fk`` (independent of ``Torso.jacobian``)."""
    cols = []
    for k in range(2):
        dq = np.zeros(2)
        dq[k] = eps
        cols.append((torso.fk(q23 + dq) - torso.fk(q23 - dq)) / (2 * eps))
    return np.stack(cols, axis=2)


@pytest.mark.parametrize("torso", TORSOS, ids=lambda t: t.name)
@pytest.mark.parametrize("force_n, headroom_nm", [(0.0, 0.0), (5.0, 5.0), (44.0, 0.0), (12.5, 3.0)])
def test_the_robust_shift_is_the_worst_case_over_the_force_disc(torso, force_n, headroom_nm):
    """h + max over |f| <= f_max of (J^T f)_i, brute force over 3600 directions of a finite-difference J."""
    rng = np.random.default_rng(11)
    q = _random_q23(rng, 200)
    j = _fd_jacobian(torso, q)                                           # (N, 2, 2)
    ang = np.linspace(0.0, 2 * np.pi, 3600, endpoint=False)
    f = force_n * np.column_stack([np.cos(ang), np.sin(ang)])            # (D, 2) forces on the disc's rim
    brute = headroom_nm + np.einsum("nki,dk->ndi", j, f).max(axis=1)     # (N, 2)
    got = ts.torque_shift_nm(ts.jacobian_norms_m(torso, q), force_n, headroom_nm)
    assert got.shape == (200, 2)
    assert np.allclose(got, brute, atol=1e-6 + force_n * 0.6 * (1 - np.cos(np.pi / 3600)))
    assert (got >= brute - 1e-6).all()                                   # never below a sampled worst case
    assert np.allclose(got[:, 1], headroom_nm + force_n * torso.l3_m)    # |J_3| = l3
    assert np.allclose(got[:, 0], headroom_nm + force_n * np.linalg.norm(torso.fk(q), axis=1))   # |J_2| = |p|


@pytest.mark.parametrize("torso", TORSOS, ids=lambda t: t.name)
def test_the_shift_rate_bounds_every_motion_within_the_speed_limits(torso):
    rng = np.random.default_rng(5)
    f = 20.0
    bound = ts.torque_shift_rate_nm_s(torso, f)
    assert bound.shape == (2,) and bound[1] == 0.0
    q = _random_q23(rng, 2000)
    v = np.asarray(torso.speed_limits_rad_s)[1:] * rng.choice([-1.0, 1.0], size=(2000, 2))   # corners of the box
    dt = 1e-7
    rate = np.abs(ts.torque_shift_nm(ts.jacobian_norms_m(torso, q + v * dt), f)
                  - ts.torque_shift_nm(ts.jacobian_norms_m(torso, q), f)) / dt
    assert (rate[:, 0] <= bound[0] * (1 + 1e-6)).all() and np.allclose(rate[:, 1], 0.0, atol=1e-6)
    # the bound is f times the largest TCP speed |J qd| (|J_2| = |p| moves no faster than the TCP), reached stretched
    j = ts.jacobian_norms_m(torso, np.array([[0.3, 1e-6]]))[0]
    assert bound[0] == pytest.approx(f * (j[0] * torso.speed_limits_rad_s[1] + j[1] * torso.speed_limits_rad_s[2]))


def test_shapes_are_preserved():
    assert ts.torque_shift_nm(0.3, 5.0, 2.0) == pytest.approx(3.5)
    assert ts.torque_shift_nm(np.ones((4, 2)), 5.0).shape == (4, 2)
    assert ts.jacobian_norms_m(Torso.justin(), [0.1, 0.5]).shape == (1, 2)


@pytest.mark.parametrize("torso", TORSOS, ids=lambda t: t.name)
def test_the_robust_retiming_and_the_between_bound_use_the_same_shift(torso):
    rng = np.random.default_rng(3)
    q23 = _random_q23(rng, 500)
    q = np.column_stack([rng.uniform(-1, 1, 500), q23])
    rob = Robustness(2.0, 3.0, force_margin_n=7.0, headroom_nm=4.0)
    want = ts.torque_shift_nm(ts.jacobian_norms_m(torso, q23), 7.0, 4.0)
    assert np.array_equal(rob.shift_nm(torso, q23), want)
    assert np.array_equal(rob.shift_fn(torso)(q), want)
    shift, rate = between._limit_shift(torso, q, 7.0, 4.0)
    assert np.allclose(shift, want, rtol=0, atol=1e-12)                # closed forms |p|, l3 of the same rule
    assert np.array_equal(rate, ts.torque_shift_rate_nm_s(torso, 7.0))


def test_every_robust_consumer_takes_its_shift_from_the_one_rule(monkeypatch):
    """Replace the rule in each consumer's namespace by a marked copy: each one's result moves with it."""
    torso = Torso.justin()
    q23 = np.array([[0.2, 0.9], [-0.4, 1.3]])
    q = np.column_stack([np.zeros(2), q23])
    ws = Workspace(torso, Load.carried(torso, 5.0), margins=Margins(force_margin_n=10.0))
    model = objectives.DurationModel.from_workspace(ws)
    states = np.column_stack([np.zeros(2), torso.fk(q23)])
    d = np.array([0.0, 0.05, -0.03])
    before = (Robustness(1.0, 1.0, 10.0, 2.0).shift_nm(torso, q23), between._limit_shift(torso, q, 10.0, 2.0)[0],
              model.pace(states, d))
    calls = []

    def marked(norms, force_margin_n, headroom_nm=0.0):
        calls.append(force_margin_n)
        return ts.torque_shift_nm(norms, force_margin_n, headroom_nm) + 50.0

    for module in (robust, between, objectives):
        monkeypatch.setattr(module, "torque_shift_nm", marked)
    after = (Robustness(1.0, 1.0, 10.0, 2.0).shift_nm(torso, q23), between._limit_shift(torso, q, 10.0, 2.0)[0],
             model.pace(states, d))
    assert calls == [10.0, 10.0, 10.0]
    assert np.allclose(after[0], before[0] + 50.0) and np.allclose(after[1], before[1] + 50.0)
    assert (after[2] > before[2]).all()                                 # less headroom: a slower pace


def test_jacobian_norms_are_the_column_norms_of_the_torso_jacobian_bit_for_bit():
    """The direct evaluation gives the numbers of ``np.linalg.norm(torso.jacobian(q), axis=1)`` exactly
    (the retimer's limits, the verification and the duration estimate all use it)."""
    torso = Torso.justin()
    q = np.random.default_rng(3).uniform(-4.0, 4.0, size=(5000, 2))
    assert np.array_equal(ts.jacobian_norms_m(torso, q), np.linalg.norm(torso.jacobian(q), axis=1))


def test_jacobian_norms_reject_nan_and_inf():
    from torso_planner.errors import InvalidInputError
    for bad in ([[np.nan, 0.1]], [[0.2, np.inf]]):
        with pytest.raises(InvalidInputError, match="NaN or inf"):
            ts.jacobian_norms_m(Torso.justin(), bad)
