"""Exact segment validity versus a 10^4-point dense check (the independent oracle).

Properties, per load case: (1) the validator never accepts a segment that the dense check
rejects; (2) every rejection has a witness point that ``Workspace.valid`` rejects, so the
validator rejects only truly invalid segments (a dense check may step over a thin sliver);
(3) the pure-Python single-segment path and the numpy batch path decide identically.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.workspace.workspace import Workspace
from torso_planner.errors import InvalidInputError
from torso_planner.plan.motion_validator import ExactMotionValidator, SegmentChecker
from torso_planner.plan.ompl_adapter import set_state, space_information

N_DENSE = 10_000
S_DENSE = np.linspace(0.0, 1.0, N_DENSE)


def dense_valid(ws: Workspace, a: np.ndarray, b: np.ndarray, chunk: int = 100) -> np.ndarray:
    """(m,) bool: all of N_DENSE equally spaced points (ends included) valid."""
    out = np.empty(len(a), dtype=bool)
    for i in range(0, len(a), chunk):
        aa, bb = a[i:i + chunk], b[i:i + chunk]
        pts = aa[:, None, :] + S_DENSE[None, :, None] * (bb - aa)[:, None, :]
        out[i:i + chunk] = ws.valid(pts.reshape(-1, 2)).reshape(len(aa), N_DENSE).all(axis=1)
    return out


def random_segments(ws: Workspace, rng: np.random.Generator, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Mixture of m segments: valid-valid pairs of many lengths; valid-valid pairs that a coarse
    32-point check finds blocked (the non-convex cases); short segments at valid points;
    valid-random pairs."""
    box = rng.uniform(-0.62, 0.62, (200_000, 2))
    good = box[ws.valid(box)]
    assert len(good) > 500, "empty workspace for this case"
    k1, k_hard, k2 = 3 * m // 8, m // 8, m // 4
    a = good[rng.integers(0, len(good), m)]
    b = np.empty_like(a)
    scale = rng.choice([0.03, 0.1, 0.3, 1.0], k1)[:, None]
    b[:k1] = a[:k1] + scale * (good[rng.integers(0, len(good), k1)] - a[:k1])
    ca, cb = good[rng.integers(0, len(good), 5000)], good[rng.integers(0, len(good), 5000)]
    s = np.linspace(0.0, 1.0, 32)
    coarse = ws.valid((ca[:, None, :] + s[None, :, None] * (cb - ca)[:, None, :]).reshape(-1, 2))
    blocked = np.flatnonzero(~coarse.reshape(-1, 32).all(axis=1))[:k_hard]
    k_hard = blocked.size
    a[k1:k1 + k_hard], b[k1:k1 + k_hard] = ca[blocked], cb[blocked]
    j = k1 + k_hard
    ang = rng.uniform(-math.pi, math.pi, k2)
    ln = rng.uniform(0.002, 0.05, k2)[:, None]
    b[j:j + k2] = a[j:j + k2] + ln * np.column_stack([np.sin(ang), np.cos(ang)])
    b[j + k2:] = rng.uniform(-0.62, 0.62, (m - j - k2, 2))
    return a, b


CASES = {
    "20kg-default": lambda t, u: Workspace(t, Load.lift(20.0)),
    "10kg-none": lambda t, u: Workspace(t, Load.lift(10.0), margins=Margins.none()),
    "0kg-default": lambda t, u: Workspace(t, Load.lift(0.0)),
    "ub-140nm-default": lambda t, u: Workspace(t, Load.upper_body(), tau_limits_nm=((-140, 140), (-140, 140))),
    "ub-140nm-none": lambda t, u: Workspace(t, Load.upper_body(), tau_limits_nm=((-140, 140), (-140, 140)),
                                            margins=Margins.none()),
    "oblique-wide-margins": lambda t, u: Workspace(t, Load(600.0, alpha_deg=70.0),
                                                   tau_limits_nm=((-230, 200), (-180, 230)),
                                                   margins=Margins(0.5, 10.0, 5.0, 0.02, 10.0)),
    "unequal-links-5kg": lambda t, u: Workspace(u, Load.lift(5.0)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_validator_never_accepts_what_dense_rejects(case, justin, unequal_torso):
    ws = CASES[case](justin, unequal_torso)
    sc = SegmentChecker(ws)
    rng = np.random.default_rng(sorted(CASES).index(case) + 100)
    a, b = random_segments(ws, rng, 600)
    ok = sc.valid(a, b)
    dense = dense_valid(ws, a, b)
    false_accepts = np.flatnonzero(ok & ~dense)
    assert false_accepts.size == 0, f"accepted but dense-invalid: {np.c_[a, b][false_accepts[:3]].tolist()}"
    # every rejection is justified by a point the exact point checker rejects
    w = sc.witness(a, b)
    rej = np.flatnonzero(~ok)
    assert np.isfinite(w[rej]).all() and np.isnan(w[ok]).all()
    wp = a[rej] + w[rej, None] * (b[rej] - a[rej])
    assert not ws.valid(wp).any()
    # the scalar (OMPL callback) path decides exactly like the batch path
    scalar = np.array([sc.valid_xz_segment(*ai, *bi) for ai, bi in zip(a.tolist(), b.tolist())])
    np.testing.assert_array_equal(scalar, ok)
    # the full curve superset (no pruning of convex constraints) decides the same
    full = SegmentChecker(ws, prune=False)
    assert len(full.circles) >= len(sc.circles)
    np.testing.assert_array_equal(full.valid(a, b), ok)
    # the set is not trivial: valid ends with an invalid interior occur, and agreement is near total
    ends_ok = ws.valid(a) & ws.valid(b)
    assert (ends_ok & ~dense).sum() >= 10
    assert (ends_ok & dense).sum() >= 150
    assert (ok == dense).mean() >= 0.99


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_random_load_cases(seed, justin, random_case, random_margins):
    rng = np.random.default_rng(seed)
    for _ in range(20):                       # draw until the workspace is not (nearly) empty
        load, lims = random_case(rng)
        ws = Workspace(justin, load, tau_limits_nm=lims, margins=random_margins(rng, clearance_m=0.01))
        if ws.valid(rng.uniform(-0.6, 0.6, (20_000, 2))).mean() > 0.03:
            break
    else:
        pytest.skip("no non-empty random case")
    a, b = random_segments(ws, rng, 300)
    dense = dense_valid(ws, a, b)
    for prune in (True, False):
        sc = SegmentChecker(ws, prune=prune)
        ok = sc.valid(a, b)
        assert not (ok & ~dense).any()
        w = sc.witness(a, b)
        assert not ws.valid(a[~ok] + w[~ok, None] * (b[~ok] - a[~ok])).any()


def _tangent_segment(ws, which, theta_frac, offset_m, length_m, shift):
    """A segment tangent to a boundary curve, pushed off it by offset_m (radially / along the normal)."""
    curves = list(ws.kinematic_arcs) + list(ws.tau3_arcs)
    if which < len(curves):
        arc = curves[which % len(curves)]
        th = arc.theta_start_rad + theta_frac * arc.span_rad
        radial = np.array([math.sin(th), math.cos(th)])
        p = np.asarray(arc.center) + (arc.radius_m + offset_m) * radial
        tangent = np.array([radial[1], -radial[0]])
    else:
        line = ws.tau2_lines[which % len(ws.tau2_lines)]
        n = np.asarray(line.normal)
        tangent = np.array([n[1], -n[0]])
        p = n * (line.offset_m + offset_m) + (theta_frac - 0.5) * 0.6 * tangent
    a = p + (shift - 0.5) * length_m * tangent
    return a, a + length_m * tangent


@pytest.mark.parametrize("case", ["20kg-default", "ub-140nm-none"])
def test_tangent_segments_property(case, justin, unequal_torso):
    ws = CASES[case](justin, unequal_torso)
    sc = SegmentChecker(ws)
    n_curves = len(ws.kinematic_arcs) + len(ws.tau3_arcs) + len(ws.tau2_lines)
    dm = ws.margins.clearance_margin_m

    @settings(max_examples=250, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
    @given(which=st.integers(0, n_curves - 1), theta_frac=st.floats(0.0, 1.0),
           offset=st.sampled_from([0.0, 1e-12, -1e-12, 1e-9, -1e-9, 1e-7, -1e-7, 1e-6, -1e-6, 1e-4, -1e-4, 1e-3, -1e-3]),
           sign=st.sampled_from([0.0, 1.0, -1.0]), length=st.floats(1e-4, 0.3), shift=st.floats(0.0, 1.0))
    def prop(which, theta_frac, offset, sign, length, shift):
        a, b = _tangent_segment(ws, which, theta_frac, offset + sign * dm, length, shift)
        ok = sc.valid(a, b)
        assert ok == sc.valid_batch(a, b)
        if not ok:                                    # a rejection always has an invalid witness point
            t = sc.witness(a, b)
            assert not ws.valid(a + t * (b - a))
        elif abs(offset) >= 1e-7:
            # Within ~1e-8 m of a curve the point checker's own answer is rounding noise (speckled
            # along an exact tangency), which no finite test can reproduce: measure-zero tangencies.
            assert dense_valid(ws, a[None], b[None])[0]

    prop()


def test_ompl_check_motion_uses_the_exact_validator(justin):
    ws = CASES["20kg-default"](justin, None)
    sc = SegmentChecker(ws)
    for with_q1 in (False, True):
        si, _, mv = space_information(ws, with_q1, sc)
        assert isinstance(mv, ExactMotionValidator)
        rng = np.random.default_rng(5)
        a, b = random_segments(ws, rng, 200)
        expected = sc.valid(a, b)
        s1, s2 = si.allocState(), si.allocState()
        got = []
        for ai, bi in zip(a.tolist(), b.tolist()):
            set_state(s1, ([0.5] if with_q1 else []) + ai)
            set_state(s2, ([-0.5] if with_q1 else []) + bi)
            got.append(si.checkMotion(s1, s2))
        np.testing.assert_array_equal(got, expected)
        assert mv.n_checks == 200
        if with_q1:                                   # q1 out of range at one end -> rejected
            i = int(np.flatnonzero(expected)[0])
            set_state(s1, [0.0] + a[i].tolist())
            set_state(s2, [math.radians(210.0)] + b[i].tolist())
            assert not si.checkMotion(s1, s2)


def test_degenerate_and_invalid_input(justin):
    ws = CASES["20kg-default"](justin, None)
    sc = SegmentChecker(ws)
    p = np.array([0.0, 0.55])
    assert sc.valid(p, p) is True                     # a point segment: its validity
    assert sc.valid(np.array([0.5, 0.1]), np.array([0.5, 0.1])) is False
    assert sc.valid_path(np.array([[0.0, 0.55]])).shape == (0,)
    with pytest.raises(InvalidInputError, match="NaN or inf"):
        sc.valid(np.array([np.nan, 0.5]), p)
    with pytest.raises(InvalidInputError, match="equal shape"):
        sc.valid_batch(np.zeros((3, 2)), np.zeros((2, 2)))
    with pytest.raises(InvalidInputError, match="expected a Workspace"):
        SegmentChecker(object())
