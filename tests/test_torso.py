"""Torso model: FK / Jacobian against finite differences, IK round trips, Table I, bad input."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.model.load import Load
from torso_planner.model.torso import Torso

D = math.radians


def table1_q(rng, n):
    """(n, 2) joint vectors uniformly inside Table I (rejection sampling), [rad]."""
    q2 = rng.uniform(D(-90), D(90), 4 * n)
    q3 = rng.uniform(0.0, D(135), 4 * n)
    ok = (q3 >= np.maximum(0.0, -q2)) & (q3 <= np.minimum(D(135), D(135) - q2))
    return np.column_stack([q2, q3])[ok][:n]


def test_justin_preset_matches_design_table(justin):
    assert (justin.l2_m, justin.l3_m) == (0.30, 0.30)
    assert np.allclose(np.degrees(justin.q1_range_rad), (-140, 200))
    assert np.allclose(np.degrees(justin.q2_range_rad), (-90, 90))
    assert justin.tau_limits_nm == ((-230.0, 230.0), (-230.0, 230.0))
    assert np.allclose(np.degrees(justin.speed_limits_rad_s), 100.0)
    assert math.isclose(justin.upper_body_mass_kg * 9.81, 470.0)
    assert Torso.preset("justin-conservative").tau_limits_nm == ((-140.0, 140.0), (-140.0, 140.0))


@pytest.mark.parametrize("torso_name", ["justin", "unequal"])
def test_fk_matches_eq2_and_jacobian_matches_finite_differences(torso_name, justin, unequal_torso):
    torso = justin if torso_name == "justin" else unequal_torso
    rng = np.random.default_rng(1)
    q = rng.uniform(-math.pi, math.pi, (500, 2))
    l2, l3 = torso.l2_m, torso.l3_m
    p = torso.fk(q)
    expect = np.column_stack([l2 * np.sin(q[:, 0]) + l3 * np.sin(q.sum(1)),
                              l2 * np.cos(q[:, 0]) + l3 * np.cos(q.sum(1))])
    assert np.allclose(p, expect, atol=1e-15)
    h = 1e-6
    j = torso.jacobian(q)
    assert j.shape == (500, 2, 2)
    for k in range(2):
        dq = np.zeros(2)
        dq[k] = h
        fd = (torso.fk(q + dq) - torso.fk(q - dq)) / (2 * h)
        assert np.abs(j[:, :, k] - fd).max() < 1e-9
    # docs/model.md §1: column 1 of J is (z, -x), column 2 has norm l3
    assert np.allclose(j[:, 0, 0], p[:, 1]) and np.allclose(j[:, 1, 0], -p[:, 0])
    assert np.allclose(np.linalg.norm(j[:, :, 1], axis=1), l3)


def test_single_point_in_single_answer_out(justin):
    q = np.array([0.3, 0.5])
    assert justin.fk(q).shape == (2,)
    assert justin.jacobian(q).shape == (2, 2)
    qi, ok = justin.ik(justin.fk(q))
    assert qi.shape == (2,) and ok is True
    assert np.allclose(qi, q, atol=1e-12)
    assert math.isclose(float(Torso.q4(q)), -0.8)


@pytest.mark.parametrize("torso_name", ["justin", "unequal"])
def test_ik_round_trips(torso_name, justin, unequal_torso):
    torso = justin if torso_name == "justin" else unequal_torso
    rng = np.random.default_rng(2)
    q = table1_q(rng, 20000)
    q_back, reach = torso.ik(torso.fk(q))
    assert reach.all()
    # q3 near 0 is ill-conditioned for arccos; the sample has q3 > 1e-4 rad in practice
    assert np.abs(q_back - q).max() < 1e-9, np.abs(q_back - q).max()
    lo, hi = abs(torso.l2_m - torso.l3_m), torso.l2_m + torso.l3_m
    r = rng.uniform(lo + 1e-6, hi - 1e-6, 20000)
    t = rng.uniform(-math.pi, math.pi, 20000)
    p = np.column_stack([r * np.sin(t), r * np.cos(t)])
    qp, reach = torso.ik(p)
    assert reach.all()
    assert (qp[:, 1] >= 0).all() and (qp[:, 1] <= math.pi).all()
    assert np.abs(torso.fk(qp) - p).max() < 1e-12


def test_ik_flags_unreachable_points(unequal_torso):
    torso = unequal_torso                     # |l2 - l3| = 0.10 m hole at the hip
    p = np.array([[0.0, 0.61], [0.05, 0.0], [0.0, 0.0], [0.4, 0.0]])
    q, reach = torso.ik(p)
    assert reach.tolist() == [False, False, False, True]
    assert np.isnan(q[:3]).all() and np.isfinite(q[3]).all()


def test_q4_keeps_the_chest_upright(justin):
    rng = np.random.default_rng(3)
    q = table1_q(rng, 100)
    full = justin.joint_path_full(0.2, q)
    assert full.shape == (100, 4)
    assert np.allclose(full[:, 1:].sum(axis=1), 0.0, atol=1e-15)   # eq. (1): q2 + q3 + q4 = 0
    assert np.allclose(Torso.q4(q), -(q[:, 0] + q[:, 1]))


def test_within_joint_limits_is_table_1(justin):
    rng = np.random.default_rng(4)
    q = rng.uniform(D(-120), D(160), (50000, 2))
    q2, q3 = q[:, 0], q[:, 1]
    table1 = ((q2 >= D(-90)) & (q2 <= D(90))
              & (q3 >= np.maximum(0.0, -q2)) & (q3 <= np.minimum(D(135), D(135) - q2)))
    assert (justin.within_joint_limits(q) == table1).all()
    assert table1.sum() > 5000 and (~table1).sum() > 5000
    # hand-picked corners of the coupled range
    assert justin.within_joint_limits(np.array([D(-90), D(90)])) is True
    assert justin.within_joint_limits(np.array([D(-90), D(89.9)])) is False
    assert justin.within_joint_limits(np.array([D(45), D(90)])) is True
    assert justin.within_joint_limits(np.array([D(45), D(90.1)])) is False
    assert justin.within_joint_limits(np.array([D(10), D(4)]), q3_min_rad=D(5)) is False
    assert justin.within_joint_limits(np.array([np.nan, 0.0]).reshape(1, 2)).tolist() == [False]


def test_q1_within_is_table_1_for_floats_and_arrays(justin):
    lo, hi = justin.q1_range_rad
    assert justin.q1_within(lo) is True and justin.q1_within(hi) is True and justin.q1_within(0) is True
    assert justin.q1_within(hi + 1e-12) is False and justin.q1_within(lo - 1e-12) is False
    assert justin.q1_within(hi + 1e-3, tol_rad=2e-3) is True
    assert justin.q1_within(float("nan")) is False
    q = np.array([lo - 0.1, lo, 0.5 * (lo + hi), hi, hi + 0.1, np.nan])
    np.testing.assert_array_equal(justin.q1_within(q), [False, True, True, True, False, False])
    assert justin.q1_within(q.reshape(2, 3)).shape == (2, 3)
    assert justin.q1_within(np.float64(hi)) is True and justin.q1_within(np.array(hi + 1.0)) is False


def test_radius_at_q3_is_the_law_of_cosines(unequal_torso):
    q3 = np.linspace(0, math.pi, 7)
    p = unequal_torso.fk(np.column_stack([np.zeros(7), q3]))
    assert np.allclose(unequal_torso.radius_at_q3(q3), np.hypot(p[:, 0], p[:, 1]))


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("bad, match", [
    (np.zeros(3), r"got shape \(3,\)"),
    (np.zeros((4, 3)), r"got shape \(4, 3\)"),
    (np.zeros((2, 2, 2)), r"got shape \(2, 2, 2\)"),
    (np.array([0.1, np.nan]), "NaN"),
    (np.array([[0.1, 0.2], [np.inf, 0.0]]), "row 1"),
    ("abc", "expected numbers"),
])
def test_bad_joint_input_raises(justin, bad, match):
    for fn in (justin.fk, justin.jacobian, justin.ik):
        with pytest.raises(InvalidInputError, match=match):
            fn(bad)


@pytest.mark.parametrize("field, value, match", [
    ("l2_m", 0.0, "l2_m: must be > 0"),
    ("l2_m", -0.3, "l2_m: must be > 0"),
    ("l3_m", float("nan"), "l3_m: must be finite"),
    ("q3_range_rad", (-0.1, 1.0), "q3_range_rad"),
    ("q2_range_rad", (1.0, 0.0), "lower bound 1 above upper bound 0"),
    ("tau_limits_nm", ((-1, 1),), "expected two"),
    ("speed_limits_rad_s", (1.0, -1.0, 1.0), "must be > 0"),
])
def test_bad_torso_parameters_raise(justin, field, value, match):
    with pytest.raises(InvalidInputError, match=match):
        replace(justin, **{field: value})


def test_unknown_preset_lists_the_choices():
    with pytest.raises(UnknownNameError, match="unknown preset 'rollin'; choose one of justin, justin-conservative"):
        Torso.preset("rollin")


@pytest.mark.parametrize("kwargs, match", [
    ({"force_n": -1.0}, "force_n: must be >= 0"),
    ({"force_n": float("nan")}, "force_n: must be finite"),
    ({"force_n": 10.0, "alpha_deg": float("inf")}, "alpha_deg"),
    ({"force_n": 10.0, "mass_kg": -2.0}, "mass_kg"),
    ({"force_n": "heavy"}, "expected a number"),
])
def test_bad_load_raises(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        Load(**kwargs)


def test_load_vector_and_lift():
    f = Load(550.0, 90.0).force_vector
    assert np.allclose(f, (0.0, -550.0), atol=1e-12)               # eq. (4), straight down
    assert np.allclose(Load(100.0, 0.0).force_vector, (100.0, 0.0))
    lift = Load.lift(10.0)
    assert math.isclose(lift.force_n, 470.0 + 98.1)
    assert math.isclose(lift.mass_kg, 470.0 / 9.81 + 10.0)
    with pytest.raises(InvalidInputError, match="payload_kg"):
        Load.lift(-1.0)
