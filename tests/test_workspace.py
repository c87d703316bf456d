"""The analytic Cartesian checker against the joint-space truth, and its per-point API.

Oracle: ``torso_planner.workspace.joint_truth.joint_space_valid`` (trigonometric IK + Table I + eq. 5 with
the torque margins), an implementation that shares no arithmetic with ``Workspace.valid``.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from torso_planner.errors import InvalidInputError
from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Verdict, Workspace
from torso_planner.workspace import compiled
from torso_planner.workspace.joint_truth import joint_space_valid

D = math.radians
N_CASES = 50
N_POINTS = 100_000
BOUNDARY_EPS_M = 1e-9


def near_boundary(ws: Workspace, pts: np.ndarray) -> np.ndarray:
    """Points within 1e-9 m of some constraint boundary (|signed distance| from constraint_table)."""
    return np.abs(ws.constraint_table(pts)).min(axis=1) < BOUNDARY_EPS_M


def compare_with_truth(ws: Workspace, pts: np.ndarray) -> tuple[int, int]:
    """(disagreements excused as within 1e-9 m of a boundary, valid count) of ws.valid vs the truth.

    Raises on any other disagreement. (The boundary test is only evaluated where the two
    disagree, which gives the same verdict as excluding near-boundary points up front.)
    """
    got = ws.valid(pts)
    truth = joint_space_valid(ws.torso, ws.load, ws.tau_limits_nm, ws.margins, pts)
    differ = np.flatnonzero(got != truth)
    excused = near_boundary(ws, pts[differ]) if differ.size else np.zeros(0, dtype=bool)
    bad = differ[~excused]
    if bad.size:
        i = int(bad[0])
        raise AssertionError(f"{bad.size} mismatches for {ws!r}; first at {pts[i].tolist()}: "
                             f"analytic {got[i]}, truth {truth[i]}, binding {ws.binding(pts[i])}")
    return int(excused.sum()), int(truth.sum())


def torso_for_case(k, justin, unequal_torso):
    return unequal_torso if k % 5 == 4 else justin


def test_analytic_test_equals_joint_space_truth_without_margins(justin, unequal_torso, disc_points, random_case):
    """>= 50 random load cases x 1e5 random points in (slightly beyond) the reachable disc."""
    rng = np.random.default_rng(100)
    total_valid = total_skip = 0
    for k in range(N_CASES):
        torso = torso_for_case(k, justin, unequal_torso)
        load, limits = random_case(rng)
        if k == 0:
            load = Load(0.0)                                        # no load: only the kinematics
        pts = disc_points(rng, N_POINTS, 1.02 * (torso.l2_m + torso.l3_m))
        ws = Workspace(torso, load, limits, Margins.none())
        skip, nvalid = compare_with_truth(ws, pts)
        total_valid += nvalid
        total_skip += skip
    assert total_valid > N_CASES * N_POINTS * 0.05                 # the sample is not trivially empty
    assert total_skip < 100


def test_analytic_test_equals_joint_space_truth_with_random_margins(justin, unequal_torso, disc_points,
                                                                    random_case, random_margins):
    """Same with random non-zero accel/force/torque/q3 margins (the truth ignores clearance)."""
    rng = np.random.default_rng(101)
    total_valid = 0
    for k in range(N_CASES):
        torso = torso_for_case(k, justin, unequal_torso)
        load, limits = random_case(rng)
        load = Load(load.force_n, load.alpha_deg, mass_kg=float(rng.uniform(0.0, 120.0)))
        pts = disc_points(rng, N_POINTS, 1.02 * (torso.l2_m + torso.l3_m))
        ws = Workspace(torso, load, limits, random_margins(rng))
        assert ws.rho_n > 0.0
        total_valid += compare_with_truth(ws, pts)[1]
    assert total_valid > N_CASES * N_POINTS * 0.02


def test_paper_load_cases_equal_truth_on_a_fine_grid(justin):
    """The paper's Fig. 4d case and the 140 N m experiments on a 2 mm grid (structured points)."""
    g = np.arange(-0.61, 0.61, 0.002)
    pts = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    for load, t in ((Load(550.0, 90.0), 230.0), (Load.upper_body(), 140.0), (Load(1500.0, 45.0), 230.0)):
        ws = Workspace(justin, load, ((-t, t), (-t, t)), Margins.none())
        compare_with_truth(ws, pts)


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_big_batches_on_one_workspace_equal_truth(backend, justin, disc_points, random_case, random_margins):
    """Repeated big batches on one Workspace == truth: on the numpy path (which builds its cell
    lookup table past a threshold and then answers through it) and on the default path (compiled
    when numba is installed)."""
    rng = np.random.default_rng(108)
    with compiled.backend(backend):
        for k in range(3):
            load, limits = random_case(rng)
            ws = Workspace(justin, load, limits, Margins.none() if k == 0 else random_margins(rng))
            for _ in range(6):                                      # 6 x 1e5 points: past the table's threshold
                compare_with_truth(ws, disc_points(rng, N_POINTS, 0.62))
            assert ws.cell_table_built == (not compiled.available())
            compare_with_truth(ws, disc_points(rng, N_POINTS, 0.62))   # through the table on the numpy path


# ----------------------------------------------------------- valid_xz
@pytest.mark.parametrize("margins", ["none", "default", "random"])
def test_valid_xz_agrees_exactly_with_valid(margins, justin, disc_points, random_margins):
    rng = np.random.default_rng(102)
    m = {"none": Margins.none(), "default": Margins(), "random": random_margins(rng, clearance_m=0.02)}[margins]
    ws = Workspace(justin, Load(700.0, 70.0, mass_kg=80.0), ((-230, 200), (-180, 230)), m)
    pts = disc_points(rng, N_POINTS, 0.62)
    batch = ws.valid(pts)
    scalar = np.fromiter((ws.valid_xz(float(x), float(z)) for x, z in pts), dtype=bool, count=len(pts))
    assert (batch == scalar).all(), int((batch != scalar).sum())
    assert 0.01 < batch.mean() < 0.99
    assert isinstance(ws.valid_xz(0.0, 0.5), bool)


# ------------------------------------------------ shapes, joints, torques
def test_shapes_single_and_batch(justin):
    ws = Workspace(justin, Load(550.0), margins=Margins.none())
    p = np.array([0.1, 0.5])
    assert ws.valid(p) is True and isinstance(ws.valid(p), bool)
    assert ws.valid(p[None, :]).shape == (1,)
    assert isinstance(ws.clearance(p), float)
    assert isinstance(ws.binding(p), str)
    assert ws.torques(p).shape == (2,)
    assert ws.constraint_table(np.zeros((5, 2))).shape == (5, len(ws.names))
    assert ws.valid(np.zeros((0, 2))).shape == (0,)


def test_valid_joints_equals_table1_and_the_tcp_test(justin):
    rng = np.random.default_rng(103)
    q = rng.uniform(D(-110), D(150), (50000, 2))
    ws = Workspace(justin, Load(600.0, 80.0), margins=Margins())
    expect = justin.within_joint_limits(q, q3_min_rad=D(5.0)) & ws.valid(justin.fk(q))
    got = ws.valid_joints(q)
    assert (got == expect).all()
    assert 0.03 < got.mean() < 0.97
    # q outside Table I whose TCP is valid (the other IK branch) is rejected
    q_other = np.array([D(40.0), D(-30.0)])                      # q3 < 0: mirror of a valid pose
    assert ws.valid(justin.fk(q_other)) and not ws.valid_joints(q_other)


def test_torques_are_eq5(justin):
    rng = np.random.default_rng(104)
    load = Load(777.0, 123.0)
    ws = Workspace(justin, load, margins=Margins.none())
    q = rng.uniform(0.0, D(90), (1000, 2))
    tau = ws.torques(justin.fk(q))
    a, f, l2, l3 = load.alpha_rad, load.force_n, justin.l2_m, justin.l3_m
    q2, q23 = q[:, 0], q.sum(1)
    expect = -f * np.column_stack([l3 * np.cos(q23 - a) + l2 * np.cos(q2 - a), l3 * np.cos(q23 - a)])
    assert np.allclose(tau, expect, atol=1e-9)
    assert np.isnan(ws.torques(np.array([0.0, 0.7]))).all()        # out of reach


# ---------------------------------------------------- clearance, binding
def test_clearance_sign_is_validity(justin, disc_points):
    rng = np.random.default_rng(105)
    for load, m in ((Load(550.0), Margins.none()), (Load(1500.0, 60.0), Margins.none()),
                    (Load.lift(20.0), Margins()), (Load(1000.0, 200.0), Margins(clearance_margin_m=0.03))):
        ws = Workspace(justin, load, ((-230, 230), (-200, 180)), m)
        pts = disc_points(rng, 50000, 0.62)
        c = ws.clearance(pts)
        v = ws.valid(pts)
        decided = np.abs(c) > 1e-12
        assert ((c > 0) == v)[decided].all(), ws
        assert decided.mean() > 0.999


def on_boundary_points(ws: Workspace, torso: Torso, rng, with_normals: bool = False):
    """Points on the boundary of the valid set, confirmed by the joint-space truth.

    Candidates are sampled on every primitive (Table II arcs, tau2 lines, tau3 semicircles);
    a candidate is kept when the truth says valid 1e-7 m to one side along the normal and
    invalid 1e-7 m to the other side. With ``with_normals`` also return the (K, 2) unit normals
    pointing into the valid set.
    """
    cands = [a.sample(400) for a in ws.kinematic_arcs + ws.tau3_arcs]
    for ln in ws.tau2_lines:
        seg = ln.clip((-0.6, 0.6, -0.6, 0.6))
        if seg is not None:
            cands.append(seg[0] + np.linspace(0, 1, 400)[:, None] * (seg[1] - seg[0]))
    # the normal: a finite-difference gradient of the primitive's own signed distance
    keep = []
    h = 1e-7
    for q, prim in zip(cands, list(ws.kinematic_arcs + ws.tau3_arcs) + list(ws.tau2_lines)):
        gx = prim.signed_distance(q + [h, 0]) - prim.signed_distance(q - [h, 0])
        gz = prim.signed_distance(q + [0, h]) - prim.signed_distance(q - [0, h])
        n = np.column_stack([gx, gz])
        norm = np.linalg.norm(n, axis=1)
        q, n = q[norm > 0], n[norm > 0] / norm[norm > 0, None]
        t_in = joint_space_valid(torso, ws.load, ws.tau_limits_nm, ws.margins, q + 1e-7 * n)
        t_out = joint_space_valid(torso, ws.load, ws.tau_limits_nm, ws.margins, q - 1e-7 * n)
        keep.append(np.hstack([q, n])[t_in & ~t_out])
    keep = np.concatenate(keep)
    return (keep[:, :2], keep[:, 2:]) if with_normals else keep[:, :2]


BOUNDARY_CASES = ((Load(550.0), 230.0), (Load(1500.0, 60.0), 230.0), (Load(1100.0, 100.0), 140.0))


def test_clearance_is_zero_on_the_boundary(justin):
    rng = np.random.default_rng(106)
    for load, lims in BOUNDARY_CASES:
        ws = Workspace(justin, load, ((-lims, lims), (-lims, lims)), Margins.none())
        pts = on_boundary_points(ws, justin, rng)
        assert len(pts) > 300
        c = ws.clearance(pts)
        assert np.abs(c).max() < 1e-12, np.abs(c).max()


def test_clearance_is_tiny_just_inside_the_boundary(justin):
    """Boundary points nudged 1e-9 m into the valid set along the normal: 0 < clearance <= 1e-9 m."""
    rng = np.random.default_rng(106)
    for load, lims in BOUNDARY_CASES:
        ws = Workspace(justin, load, ((-lims, lims), (-lims, lims)), Margins.none())
        pts, inward = on_boundary_points(ws, justin, rng, with_normals=True)
        assert len(pts) > 300
        c = ws.clearance(pts + 1e-9 * inward)
        assert (c > 0).all() and (c < 1e-9 + 1e-12).all(), (c.min(), c.max())


@pytest.mark.parametrize("q_deg, expect", [((-95.0, 100.0), "arc1 q2=-90deg"), ((-91.0, 100.0), "arc1 q2=-90deg"),
                                           ((95.0, 10.0), "arc4 q2=90deg")])
def test_binding_and_clearance_just_past_the_q2_end_stops(justin, q_deg, expect):
    ws = Workspace(justin, Load(300.0), margins=Margins.none())
    p = justin.fk(np.radians(q_deg))
    assert not ws.valid(p)
    assert ws.binding(p) == expect
    assert -0.05 < ws.clearance(p) < 0.0                           # a few degrees of 0.3 m links


def test_clearance_is_the_distance_to_the_valid_set_boundary(justin, disc_points):
    """Inside, clearance equals the distance to densely sampled boundary points (no load disc)."""
    from scipy.spatial import cKDTree
    rng = np.random.default_rng(107)
    ws = Workspace(justin, Load(800.0, 60.0), ((-230, 230), (-230, 230)), Margins.none())
    bnd = []
    for a in ws.kinematic_arcs + ws.tau3_arcs:
        bnd.append(a.sample(max(2, int(a.span_rad * a.radius_m / 2e-4))))
    for ln in ws.tau2_lines:
        seg = ln.clip((-0.7, 0.7, -0.7, 0.7))
        bnd.append(seg[0] + np.linspace(0, 1, 8000)[:, None] * (seg[1] - seg[0]))
    bnd = np.concatenate(bnd)
    bnd = bnd[np.abs(ws.clearance(bnd)) < 1e-12]                    # only the points on the valid set's boundary
    pts = disc_points(rng, 20000, 0.6)
    pts = pts[ws.valid(pts)]
    assert len(pts) > 1000
    d_sampled, _ = cKDTree(bnd).query(pts)
    c = ws.clearance(pts)
    assert (c <= d_sampled + 1e-12).all()
    assert (d_sampled - c).max() < 2e-4


@pytest.mark.parametrize("q_deg, load, expect", [
    ((60.0, 30.0), Load.lift(20.0), "tau2_min"),                 # far forward with 20 kg
    ((-70.0, 80.0), Load(1200.0), "tau2_max"),                    # leaning back under 1200 N
    ((-30.0, 120.0), Load(1000.0, 90.0), "tau3_min"),             # q2 + q3 = 90 deg, tau3 = -300 N m
    ((-45.0, 134.0), Load(300.0), "arc2 q3=135deg"),              # folded up, near the q3 end stop
    ((-89.0, 110.0), Load(300.0), "arc1 q2=-90deg"),              # leaning back at the q2 stop
    ((80.0, 50.0), Load(300.0), "arc3 q2+q3=135deg"),             # bent forward, chest over the hip axis limit
    ((89.0, 20.0), Load(100.0), "arc4 q2=90deg"),
    ((20.0, 0.5), Load(100.0), "arc5 q3=0deg"),                   # stretched (no singularity margin)
    ((-20.0, 20.5), Load(100.0), "arc6 q2+q3=0deg"),
])
def test_binding_names_the_expected_constraint(justin, q_deg, load, expect):
    ws = Workspace(justin, load, ((-230, 230), (-230, 230)), Margins.none())
    p = justin.fk(np.radians(q_deg))
    assert ws.binding(p) == expect, (ws.binding(p), ws.constraint_table(p[None]))
    v = ws.explain(p)
    assert isinstance(v, Verdict) and v.constraint == expect
    assert v.valid == ws.valid(p)


def test_binding_q3_singularity_margin(justin):
    ws = Workspace(justin, Load(100.0), margins=Margins(clearance_margin_m=0.0, q3_min_deg=10.0))
    p = justin.fk(np.radians([20.0, 3.0]))
    assert ws.binding(p).startswith("q3_min") and not ws.valid(p)
    assert "singularity" in ws.explain(p).message


def test_explain_messages_carry_the_amount(justin):
    ws = Workspace(justin, Load.lift(20.0), ((-230, 230), (-230, 230)), Margins.none())
    p = justin.fk(np.radians([60.0, 30.0]))
    v = ws.explain(p)
    assert not v.valid and v.clearance_m < 0
    tau2 = ws.torques(p)[0]
    assert f"tau2 = {tau2:.1f} N m below -230.0 N m" in v.message and "666 N" in v.message
    far = ws.explain(np.array([0.0, 0.8]))
    assert not far.valid and "out of reach" in far.message
    with pytest.raises(InvalidInputError, match=r"got shape \(2, 2\)"):
        ws.explain(np.zeros((2, 2)))


# ------------------------------------------------------------- bad input
@pytest.mark.parametrize("bad, match", [
    (np.zeros(3), r"got shape \(3,\)"),
    (np.zeros((10, 3)), r"got shape \(10, 3\)"),
    (np.array([[0.1, np.nan]]), "NaN"),
    (np.array([0.1, np.inf]), "NaN or inf"),
    ([["a", "b"]], "expected numbers"),
])
def test_bad_points_raise(justin, bad, match):
    ws = Workspace(justin, Load(550.0))
    for fn in (ws.valid, ws.clearance, ws.binding, ws.valid_joints, ws.torques, ws.constraint_table):
        with pytest.raises(InvalidInputError, match=match):
            fn(bad)


@pytest.mark.parametrize("kwargs, match", [
    ({"tau_limits_nm": ((-1, 1),)}, "expected two"),
    ({"tau_limits_nm": ((1, -1), (-1, 1))}, "lower bound 1 above upper bound -1"),
    ({"tau_limits_nm": 5}, "expected"),
    ({"tau_limits_nm": ((-1, float("nan")), (-1, 1))}, "finite"),
    ({"margins": "default"}, "expected Margins"),
])
def test_bad_workspace_arguments_raise(justin, kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        Workspace(justin, Load(550.0), **kwargs)
    with pytest.raises(InvalidInputError, match="expected a Torso"):
        Workspace("justin", Load(550.0))
    with pytest.raises(InvalidInputError, match="expected a Load"):
        Workspace(justin, 550.0)
