"""One source of truth for the upper body: the Torso's mass drives the workspace, the lift and Pinocchio."""
from dataclasses import replace

import numpy as np

from torso_planner.model.load import Load
from torso_planner.model.torso import Torso
from torso_planner.workspace.workspace import Workspace
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.model.torso import GRAVITY_M_S2


def test_a_heavier_upper_body_moves_the_workspace_torques_and_pinocchio_alike():
    torso = replace(Torso.justin(), upper_body_mass_kg=60.0)
    load = Load.carried(torso, 5.0)
    assert np.isclose(load.force_n, 65.0 * GRAVITY_M_S2) and np.isclose(load.mass_kg, 65.0)
    q = np.radians([[10.0, 40.0], [-30.0, 80.0], [45.0, 10.0]])
    tcp = torso.fk(q)
    tau_ws = Workspace(torso, load).torques(tcp)
    tau_pin = TorsoDynamics(torso, payload_kg=5.0).gravity(np.column_stack([np.zeros(3), q]))[:, 1:]
    assert np.allclose(tau_ws, tau_pin, atol=1e-9)
    # the default preset still gives the paper's 470 N
    assert np.isclose(Load.carried(Torso.justin()).force_n, 470.0)


def test_the_lift_uses_the_torsos_upper_body():
    from torso_planner.tasks.lift import LiftTask, solve_lift
    from torso_planner.workspace import cache as models
    seen = []
    orig = models.workspace

    def spy(torso, load, tau, margins):
        seen.append((torso.upper_body_mass_kg, load.mass_kg))
        return orig(torso, load, tau, margins)
    models.workspace = spy
    try:
        solve_lift(LiftTask(payload_kg=3.0))
    finally:
        models.workspace = orig
    ub = Torso.justin().upper_body_mass_kg
    hi = LiftTask(payload_kg=3.0).robustness().payload_hi_kg          # the grasp holds for the interval's top
    assert hi > 3.0 and [m for _, m in seen] == [ub, ub + hi]


# ---------------------------------------------------------------------------------------------------
# Every number of the robot file, changed in a copy of the file, reaches every consumer.
# The expectations are computed here from the edited file's raw numbers (closed forms, no project code).
import math as _math
import tomllib as _tomllib

import pytest as _pytest

from torso_planner.model.shipped import shipped_path as _shipped_path

from robot_fixtures import edit_file_copy

G = GRAVITY_M_S2
EDITS = [   # (key, new value as TOML): every number of justin.toml
    ("l2_m", "0.33"), ("l3_m", "0.27"),
    ("q1_range_deg", "[-120.0, 200.0]"), ("q1_range_deg", "[-140.0, 170.0]"),
    ("q2_range_deg", "[-60.0, 90.0]"), ("q2_range_deg", "[-90.0, 50.0]"),
    ("q3_range_deg", "[12.0, 135.0]"), ("q3_range_deg", "[0.0, 110.0]"),
    ("q23_range_deg", "[8.0, 135.0]"), ("q23_range_deg", "[0.0, 100.0]"),
    ("speed_limits_deg_s", "[70.0, 100.0, 100.0]"), ("speed_limits_deg_s", "[100.0, 60.0, 100.0]"),
    ("speed_limits_deg_s", "[100.0, 100.0, 130.0]"),
    ("tau2_limits_nm", "[-150.0, 230.0]"), ("tau2_limits_nm", "[-230.0, 120.0]"),
    ("tau3_limits_nm", "[-160.0, 230.0]"), ("tau3_limits_nm", "[-230.0, 90.0]"),
    ("upper_body_weight_n", "560.0"), ("upper_body_izz_kgm2", "2.5"),
    ("hip_height_m", "0.9"), ("shoulder_forward_m", "0.12"), ("shoulder_up_m", "0.25"), ("arm_reach_m", "0.75"),
    ("hand_lateral_m", "0.15"), ("grasp_height_m", "0.3"),
    ("q_deg", "[0.0, 30.0]"),
]


def _raw(text: str) -> dict:
    d = _tomllib.loads(text)
    j, a, m = d["joints"], d["actuators"], d["mass"]
    return {"l2": d["geometry"]["l2_m"], "l3": d["geometry"]["l3_m"],
            "ranges": [np.radians(j[k]) for k in ("q1_range_deg", "q2_range_deg", "q3_range_deg", "q23_range_deg")],
            "speeds": np.radians(j["speed_limits_deg_s"]), "tau": (tuple(a["tau2_limits_nm"]), tuple(a["tau3_limits_nm"])),
            "m_ub": m["upper_body_weight_n"] / G, "izz": m["upper_body_izz_kgm2"], "reach": d["reach"],
            "stand": tuple(d["stand"]["q_deg"])}


def _jac(r, q):
    l2, l3, q2, q23 = r["l2"], r["l3"], q[:, 0], q[:, 0] + q[:, 1]
    return np.stack([np.stack([l2 * np.cos(q2) + l3 * np.cos(q23), l3 * np.cos(q23)], -1),
                     np.stack([-l2 * np.sin(q2) - l3 * np.sin(q23), -l3 * np.sin(q23)], -1)], 1)


def _static_tau(r, q, payload):
    f = np.array([0.0, -(r["m_ub"] + payload) * G])
    return -np.einsum("nij,i->nj", _jac(r, q), f)


def _oracle_valid(r, pts, payload):
    """Table I + eq. (5) with the raw numbers: IK on q3 >= 0 by the law of cosines."""
    l2, l3 = r["l2"], r["l3"]
    c3 = (pts[:, 0] ** 2 + pts[:, 1] ** 2 - l2 ** 2 - l3 ** 2) / (2 * l2 * l3)
    ok = np.abs(c3) <= 1.0
    q3 = np.arccos(np.clip(c3, -1, 1))
    q2 = np.arctan2(pts[:, 0], pts[:, 1]) - np.arctan2(l3 * np.sin(q3), l2 + l3 * np.cos(q3))
    q2 = np.where(q2 <= -np.pi, q2 + 2 * np.pi, q2)
    (a0, a1), (b0, b1), (s0, s1) = r["ranges"][1:]
    ok &= (q2 >= a0) & (q2 <= a1) & (q3 >= b0) & (q3 <= b1) & (q2 + q3 >= s0) & (q2 + q3 <= s1)
    tau = _static_tau(r, np.column_stack([q2, q3]), payload)
    for i, (lo, hi) in enumerate(r["tau"]):
        ok &= (tau[:, i] >= lo) & (tau[:, i] <= hi)
    return ok


def _bound_poses(r, eps=1e-6, step=2e-3):
    """(inside, outside, name) (3,) joint poses at each of the 8 range bounds of the raw numbers."""
    (p0, p1), (a0, a1), (b0, b1), (s0, s1) = r["ranges"]
    mid2, mid3 = np.radians(-10.0), np.radians(60.0)
    out = []
    for k, (bound, sign) in enumerate(((p0, -1), (p1, 1))):
        out.append((np.array([bound - sign * eps, mid2, mid3]), np.array([bound + sign * step, mid2, mid3]), f"q1 {k}"))
    for k, (bound, sign) in enumerate(((a0, -1), (a1, 1))):
        q2 = bound - sign * eps
        q3 = np.clip(mid3, max(b0, s0 - q2) + eps, min(b1, s1 - q2) - eps)
        out.append((np.array([0.0, q2, q3]), np.array([0.0, bound + sign * step, q3]), f"q2 {k}"))
    for k, (bound, sign) in enumerate(((b0, -1), (b1, 1))):
        q3 = bound - sign * eps
        q2 = np.clip(mid2, max(a0, s0 - q3) + eps, min(a1, s1 - q3) - eps)
        out.append((np.array([0.0, q2, q3]), np.array([0.0, q2, bound + sign * step]), f"q3 {k}"))
    for k, (bound, sign) in enumerate(((s0, -1), (s1, 1))):
        s = bound - sign * eps
        lo3, hi3 = max(b0, s - a1), min(b1, s - a0)
        q3 = 0.5 * (lo3 + hi3)
        q2 = s - q3
        out.append((np.array([0.0, q2, q3]), np.array([0.0, q2 + sign * (step + eps), q3]), f"q23 {k}"))
    return out


def _probe(path, r, payload=5.0):
    """What each consumer does with the robot at ``path``, compared with the raw numbers ``r``."""
    from torso_planner.control import experiments
    from torso_planner.workspace import cache as models
    from torso_planner.verify.check import check_table
    from torso_planner.tasks.lift import LiftTask
    from torso_planner.verify.table import TrajectoryTable
    from torso_planner.verify.verify import verify
    task = LiftTask(torso=str(path), payload_kg=payload, margins="none", robust=False)
    torso = task.torso_model()
    out = {}
    # workspace (through the lift task's load cases and the planner's cache)
    _, load_l = task.load_cases()
    ws = models.workspace(torso, load_l, torso.tau_limits_nm, task.margins_obj())
    gx, gz = np.meshgrid(np.linspace(-0.62, 0.62, 63), np.linspace(-0.62, 0.62, 63))
    pts = np.column_stack([gx.ravel(), gz.ravel()])
    out["workspace.valid"] = ws.valid(pts)
    assert (out["workspace.valid"] == _oracle_valid(r, pts, payload)).mean() > 0.995     # boundary cells may differ
    q = np.radians([[10.0, 40.0], [-30.0, 80.0], [45.0, 20.0], [-20.0, 60.0]])
    out["workspace.torques"] = ws.torques(torso.fk(q))
    assert np.allclose(out["workspace.torques"], _static_tau(r, q, payload), atol=1e-9)
    # Pinocchio dynamics
    dyn = models.dynamics(torso, payload)
    q3 = np.column_stack([np.zeros(len(q)), q])
    out["dynamics.gravity"] = dyn.gravity(q3)[:, 1:]
    assert np.allclose(out["dynamics.gravity"], _static_tau(r, q, payload), atol=1e-9)
    x = r["l2"] * np.sin(q[:, 0]) + r["l3"] * np.sin(q.sum(1))
    out["dynamics.m11"] = dyn.mass_matrix(q3)[:, 0, 0]
    assert np.allclose(out["dynamics.m11"], r["izz"] + (r["m_ub"] + payload) * x ** 2, atol=1e-9)
    # verify: a pose just inside every range (a 2-sample rest), and a constant-speed motion at 0.97 / 1.03 x each limit
    for inside, outside, what in _bound_poses(r):
        z = np.zeros((2, 3))
        rep_in = verify(np.array([0.0, 0.1]), np.vstack([inside, inside]), z, z, torso, dyn, ((-1e6, 1e6), (-1e6, 1e6)))
        rep_out = verify(np.array([0.0, 0.1]), np.vstack([outside, outside]), z, z, torso, dyn,
                         ((-1e6, 1e6), (-1e6, 1e6)))
        assert rep_in.ok and not rep_out.ok, (what, rep_in.violations[:1])
    t = np.linspace(0.0, 0.01, 11)
    mid = np.array([0.0, np.radians(-10.0), np.radians(60.0)])
    for j in range(3):
        for f, want_ok in ((0.97, True), (1.03, False)):
            qd = np.zeros((11, 3))
            qd[:, j] = f * r["speeds"][j]
            qs = mid + qd * t[:, None]
            rep = verify(t, qs, qd, np.zeros((11, 3)), torso, dyn, ((-1e6, 1e6), (-1e6, 1e6)))
            assert rep.ok is want_ok, (j, f, rep.violations[:1])
    # torso check: a static file at a pose inside the ranges, its torque column from the closed form
    pose = np.radians([[-10.0, 62.0]])
    qf = np.repeat(np.column_stack([np.zeros(1), pose, -pose.sum(1)]), 101, axis=0)
    tab = TrajectoryTable(t_s=np.linspace(0, 1, 101), phase=np.full(101, "hold", dtype=object),
                          payload_kg=np.full(101, payload), tcp=np.repeat(torso.fk(pose), 101, axis=0), q=qf,
                          dq=np.zeros((101, 4)), ddq=np.zeros((101, 4)),
                          tau=np.repeat(_static_tau(r, pose, payload), 101, axis=0))
    res = check_table(tab, torso, tau_limits_nm=((-1e6, 1e6), (-1e6, 1e6)))
    assert res.ok, res.violations[:2]
    # the control experiments
    _, load_c, dyn_c, ctl = experiments._setup(0.1, 0.3, None, torso=str(path))
    assert ctl.field.workspace.tau_limits_nm == r["tau"] and _math.isclose(load_c.force_n, r["m_ub"] * G)
    assert np.allclose(dyn_c.gravity(q3)[:, 1:], _static_tau(r, q, 0.0), atol=1e-9)
    out["control.tau_limits"] = ctl.field.workspace.tau_limits_nm
    # the grasp's reach disc and the lift's standing pose
    rr = r["reach"]
    c, rad = task.reach_model.disc(0.5)
    assert np.allclose(c, [0.5 - rr["shoulder_forward_m"], rr["grasp_height_m"] - rr["hip_height_m"] - rr["shoulder_up_m"]])
    assert _math.isclose(rad, _math.sqrt(rr["arm_reach_m"] ** 2 - rr["hand_lateral_m"] ** 2))
    assert task.stand_pose_deg == r["stand"]
    out["reach"] = (tuple(c), rad)
    out["stand"] = task.stand_pose_deg
    return out


@_pytest.mark.parametrize("key,value", EDITS, ids=[f"{k}={v}" for k, v in EDITS])
def test_each_number_of_the_robot_file_reaches_every_consumer(tmp_path, key, value):
    src = _shipped_path("justin").read_text(encoding="utf-8")
    text = edit_file_copy(src, key, value)
    path = tmp_path / "robot.toml"
    path.write_text(text, encoding="utf-8")
    base, edited = _raw(src), _raw(text)
    _probe(path, edited)                       # every consumer agrees with the edited file's numbers ...
    with _pytest.raises(AssertionError):       # ... and the same probe with the original numbers fails on it
        _probe(path, base)


def test_the_lift_retimes_and_stands_with_the_robot_files_numbers(tmp_path):
    """The lift's retiming (TOPP-RA's speed limits), its verification and its standing pose come from the file."""
    from torso_planner.tasks.lift import LiftTask, solve_lift
    src = _shipped_path("justin").read_text(encoding="utf-8")
    text = edit_file_copy(edit_file_copy(src, "speed_limits_deg_s", "[100.0, 25.0, 30.0]"), "q_deg", "[-5.0, 30.0]")
    path = tmp_path / "slow.toml"
    path.write_text(text, encoding="utf-8")
    fast, slow = (solve_lift(LiftTask(torso=t, payload_kg=5.0)) for t in ("justin", str(path)))
    assert fast.ok and slow.ok
    peak = lambda r: np.degrees(np.abs(r.table.dq[:, 1:3]).max(axis=0))            # noqa: E731
    assert (peak(fast) > 90.0).all()                                  # justin's 100 deg/s bind ...
    assert peak(slow)[0] <= 25.0 + 1e-6 and peak(slow)[1] <= 30.0 + 1e-6    # ... the file's 25, 30 deg/s bind instead
    assert peak(slow)[0] > 0.9 * 25.0 or peak(slow)[1] > 0.9 * 30.0
    stand = slow.task.torso_model().fk(np.radians([-5.0, 30.0]))
    assert np.allclose(slow.table.tcp[0], stand, atol=1e-9) and np.allclose(slow.table.tcp[-1], stand, atol=1e-9)
    assert slow.check().ok
