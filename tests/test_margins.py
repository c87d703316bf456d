"""Load-dependent safety margins (docs/model.md §2) against brute-force and literal oracles."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.workspace.workspace import Workspace

D = math.radians


def test_margins_none_is_all_zero_and_defaults_are_documented():
    assert all(v == 0.0 for v in Margins.none().as_dict().values())
    m = Margins()
    assert m == Margins.default() == Margins.named("default")
    assert Margins.named("none") == Margins.none()
    assert m.as_dict() == {"accel_margin_m_s2": 0.2, "force_margin_n": 5.0, "tau_margin_nm": 5.0,
                           "clearance_margin_m": 0.005, "q3_min_deg": 5.0}
    assert math.isclose(m.q3_min_rad, D(5.0))


def test_force_radius_grows_with_the_payload():
    m = Margins(accel_margin_m_s2=0.5, force_margin_n=7.0)
    r = [m.force_radius_n(Load.lift(kg)) for kg in (0.0, 10.0, 20.0)]
    assert math.isclose(r[0], 0.5 * 470.0 / 9.81 + 7.0)
    assert math.isclose(r[1] - r[0], 5.0) and math.isclose(r[2] - r[1], 5.0)
    assert Margins.none().force_radius_n(Load.lift(20.0)) == 0.0


@pytest.mark.parametrize("kwargs, match", [
    ({"accel_margin_m_s2": -0.1}, "accel_margin_m_s2: must be >= 0"),
    ({"tau_margin_nm": float("nan")}, "tau_margin_nm: must be finite"),
    ({"q3_min_deg": 180.0}, "q3_min_deg: must be below 180"),
    ({"clearance_margin_m": "wide"}, "expected a number"),
])
def test_bad_margins_raise(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        Margins(**kwargs)


def test_unknown_margins_name_lists_the_choices():
    with pytest.raises(UnknownNameError, match="choose one of default, none"):
        Margins.named("generous")


def paper_region(torso, load, limits, pts):
    """The paper's region written literally: IK, Table I in degrees, eq. (5) second form, eq. (6)-(7)."""
    q, reach = torso.ik(pts)
    q2, q3 = np.degrees(np.nan_to_num(q[:, 0])), np.degrees(np.nan_to_num(q[:, 1]))
    table1 = (q2 >= -90) & (q2 <= 90) & (q3 >= np.maximum(0, -q2)) & (q3 <= np.minimum(135, 135 - q2))
    a, f, l2, l3 = load.alpha_rad, load.force_n, torso.l2_m, torso.l3_m
    q2r, q23r = np.radians(q2), np.radians(q2 + q3)
    tau2 = -f * (l3 * np.cos(q23r - a) + l2 * np.cos(q2r - a))
    tau3 = -f * l3 * np.cos(q23r - a)
    (t2lo, t2hi), (t3lo, t3hi) = limits
    return reach & table1 & (tau2 >= t2lo) & (tau2 <= t2hi) & (tau3 >= t3lo) & (tau3 <= t3hi)


def test_margins_none_is_the_papers_region(justin, disc_points, random_case):
    rng = np.random.default_rng(200)
    for _ in range(12):
        load, limits = random_case(rng)
        ws = Workspace(justin, load, limits, Margins.none())
        pts = disc_points(rng, 50000, 0.62)
        got, expect = ws.valid(pts), paper_region(justin, load, limits, pts)
        differ = np.flatnonzero(got != expect)
        if differ.size:                                          # only rounding at the boundary
            assert (np.abs(ws.constraint_table(pts[differ])).min(axis=1) < 1e-9).all(), (load, limits)
    # the default margins are strictly smaller than the paper's region for a typical lift
    pts = disc_points(rng, 50000, 0.62)
    paper = Workspace(justin, Load.lift(10.0), margins=Margins.none()).valid(pts)
    safe = Workspace(justin, Load.lift(10.0), margins=Margins()).valid(pts)
    assert not (safe & ~paper).any() and (paper & ~safe).sum() > 100


@pytest.mark.parametrize("margins", ["none", "default", "large"])
def test_valid_set_shrinks_monotonically_with_the_payload(margins, justin, disc_points):
    m = {"none": Margins.none(), "default": Margins(),
         "large": Margins(accel_margin_m_s2=2.0, force_margin_n=30.0, tau_margin_nm=10.0)}[margins]
    rng = np.random.default_rng(201)
    pts = disc_points(rng, 100_000, 0.61)
    payloads = np.arange(0.0, 30.01, 2.5)
    sets = [Workspace(justin, Load.lift(kg), margins=m).valid(pts) for kg in payloads]
    for kg, big, small in zip(payloads[1:], sets[:-1], sets[1:]):
        assert not (small & ~big).any(), f"a point valid at {kg} kg is invalid at {kg - 2.5} kg"
    counts = [int(s.sum()) for s in sets]
    assert counts[0] > 10000 and counts[-1] < 0.8 * counts[0], counts
    # docs/model.md §2: the margin itself grows with the payload (same force, more mass, smaller set)
    light = Workspace(justin, Load(600.0, mass_kg=50.0), margins=Margins(accel_margin_m_s2=1.0)).valid(pts)
    heavy = Workspace(justin, Load(600.0, mass_kg=90.0), margins=Margins(accel_margin_m_s2=1.0)).valid(pts)
    assert not (heavy & ~light).any() and (light & ~heavy).sum() > 100


def brute_force_robust(torso, load, limits, margins, pts, n_dirs=360):
    """Kinematic test + torques -J^T F' for F' on 360 points of the load disc' rim.

    Returns (valid, worst torque slack over the sampled directions [N m], rim sampling error bound [N m]).
    """
    q, reach = torso.ik(pts)
    kin = reach & torso.within_joint_limits(np.where(reach[:, None], q, 0.0), q3_min_rad=margins.q3_min_rad)
    j = torso.jacobian(np.nan_to_num(q))                               # (N, 2, 2)
    rho = margins.force_radius_n(load)
    th = np.linspace(0.0, 2 * math.pi, n_dirs, endpoint=False)
    fprime = load.force_vector + rho * np.column_stack([np.cos(th), np.sin(th)])   # (K, 2)
    tau = -np.einsum("nij,ki->nkj", j, fprime)                        # (N, K, 2)
    tm = margins.tau_margin_nm
    slack = np.full(len(pts), np.inf)
    for i, (lo, hi) in enumerate(limits):
        slack = np.minimum(slack, (tau[:, :, i] - (lo + tm)).min(axis=1))
        slack = np.minimum(slack, ((hi - tm) - tau[:, :, i]).min(axis=1))
    err = rho * np.linalg.norm(j, axis=1).max(axis=1) * (1.0 - math.cos(math.pi / n_dirs))
    return kin & (slack >= 0.0), slack, err


def test_robust_torque_test_equals_brute_force_over_360_disc_directions(justin, unequal_torso, disc_points, random_case):
    rng = np.random.default_rng(202)
    decided_valid = 0
    for k in range(8):
        torso = justin if k % 2 == 0 else unequal_torso
        load, limits = random_case(rng)
        load = Load(load.force_n, load.alpha_deg, mass_kg=float(rng.uniform(20, 120)))
        m = Margins(accel_margin_m_s2=float(rng.uniform(0.5, 3.0)), force_margin_n=float(rng.uniform(0, 60)),
                    tau_margin_nm=float(rng.uniform(0, 20)), clearance_margin_m=0.0,
                    q3_min_deg=float(rng.uniform(0, 15)))
        ws = Workspace(torso, load, limits, m)
        pts = disc_points(rng, 5000, 0.61)
        brute, slack, err = brute_force_robust(torso, load, limits, m, pts)
        got = ws.valid(pts)
        undecided = (np.abs(slack) <= err + 1e-9)
        bad = (got != brute) & ~undecided
        if bad.any():                                              # a kinematic edge within 1e-9 m?
            assert (np.abs(ws.constraint_table(pts[bad])).min(axis=1) < 1e-9).all(), (ws, pts[bad][:3])
        assert undecided.mean() < 0.01
        decided_valid += int((got & ~undecided).sum())
    assert decided_valid > 1000


def table2_samples(torso, spacing_m=4e-5):
    """Dense TCP samples of the six Table II boundaries from joint values on each Table I edge."""
    out = []
    edges_deg = [(lambda t: (np.full_like(t, -90.0), 90.0 + 45.0 * t)),
                 (lambda t: (-90.0 + 90.0 * t, np.full_like(t, 135.0))),
                 (lambda t: (90.0 * t, 135.0 - 90.0 * t)),
                 (lambda t: (np.full_like(t, 90.0), 45.0 * t)),
                 (lambda t: (90.0 * t, np.zeros_like(t))),
                 (lambda t: (-90.0 * t, 90.0 * t))]
    n = int(0.6 * math.pi / spacing_m)                             # >= arc length / spacing for every edge
    t = np.linspace(0.0, 1.0, n)
    for edge in edges_deg:
        q2, q3 = edge(t)
        out.append(torso.fk(np.radians(np.column_stack([q2, q3]))))
    return np.concatenate(out)


@pytest.mark.parametrize("clearance_m", [0.005, 0.02, 0.06])
def test_clearance_margin_against_brute_force_distance_to_table2(clearance_m, justin, disc_points):
    samples = table2_samples(justin)
    tree = cKDTree(samples)
    spacing = np.max(np.linalg.norm(np.diff(samples, axis=0), axis=1)[:1000])
    rng = np.random.default_rng(203)
    load = Load(500.0, 90.0)
    paper = Workspace(justin, load, margins=Margins.none())
    ws = Workspace(justin, load, margins=Margins(0.0, 0.0, 0.0, clearance_m, 0.0))
    pts = disc_points(rng, 20000, 0.61)
    d, _ = tree.query(pts, distance_upper_bound=clearance_m + 1e-3)   # inf beyond: fast, and >= margin
    expect = paper.valid(pts) & (d >= clearance_m)
    got = ws.valid(pts)
    undecided = np.abs(d - clearance_m) < spacing
    assert ((got == expect) | undecided).all(), pts[(got != expect) & ~undecided][:5]
    assert (paper.valid(pts) & ~got).sum() > 50                      # the margin really removed points
    # valid_xz uses the same clearance test
    sub = pts[:3000]
    assert all(ws.valid_xz(float(x), float(z)) == v for (x, z), v in zip(sub, ws.valid(sub)))


def test_q3_singularity_margin_removes_exactly_the_stretched_poses(justin):
    rng = np.random.default_rng(204)
    q = np.column_stack([rng.uniform(D(-90), D(90), 20000), rng.uniform(0.0, D(20), 20000)])
    ws = Workspace(justin, Load(300.0), margins=Margins(0.0, 0.0, 0.0, 0.0, 8.0))
    paper = Workspace(justin, Load(300.0), margins=Margins.none())
    p = justin.fk(q)
    assert (ws.valid(p) == (paper.valid(p) & (q[:, 1] >= D(8.0)))).all()
