"""The safety layer of ``torso execute --repulsion``: the paper's repulsion field on top of the tracking
controller acts only near the workspace boundary and never pushes a command beyond a torque limit."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from torso_planner.control.repulsion import RepulsionField
from torso_planner.control.potential import CubicPotential
from torso_planner.execute import Repulsion, execute
from torso_planner.execute.files import SAFETY_COLUMNS, read_executed_csv
from torso_planner.execute.safety import SafetyLayer, bounded
from torso_planner.model.load import Load
from torso_planner.model.torso import Torso
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.errors import InvalidInputError
from torso_planner.cli.main import main
from torso_planner.tasks.lift import LiftTask, solve_lift

LIMITS = np.array([[-230.0, 230.0], [-230.0, 230.0], [-230.0, 230.0]])


@pytest.fixture(scope="module")
def robust():
    res = solve_lift(LiftTask(payload_kg=10.0, object_distance_m=0.5))
    assert res.ok
    return res


@pytest.fixture(scope="module")
def nominal():
    res = solve_lift(LiftTask(payload_kg=10.0, object_distance_m=0.5, robust=False))
    assert res.ok
    return res


def test_bounded_never_moves_a_command_beyond_a_limit():
    rng = np.random.default_rng(0)
    lo, hi = LIMITS[:, 0], LIMITS[:, 1]
    for _ in range(2000):
        track = rng.uniform(-400.0, 400.0, 3)
        raw = rng.uniform(-150.0, 150.0, 3) * (rng.random(3) < 0.8)
        out = track + bounded(track, raw, lo, hi)
        assert np.all(out >= np.minimum(lo, track) - 1e-9) and np.all(out <= np.maximum(hi, track) + 1e-9)
        inside = (track >= lo) & (track <= hi)
        assert np.all((out[inside] >= lo[inside]) & (out[inside] <= hi[inside]))
        free = inside & (track + raw >= lo) & (track + raw <= hi)
        assert np.allclose(out[free], track[free] + raw[free])               # unchanged where it fits
        assert np.all(out[track > hi] <= track[track > hi])                   # never deeper into saturation
        assert np.all(out[track < lo] >= track[track < lo])


def _near_q3_zero(torso: Torso, q3_rad: float) -> np.ndarray:
    return np.array([0.0, math.radians(40.0), q3_rad])


def test_the_field_is_zero_away_from_the_boundary_and_pushes_away_near_it(robust):
    torso = Torso.justin()
    rep = Repulsion()                                   # 50 N from 5 mm
    layer = SafetyLayer(torso, [0.0], rep, LIMITS)
    dyn = TorsoDynamics(torso, 0.0)
    stand = np.asarray(robust.table.q[0, :3], dtype=float)                  # the standing pose
    mass = dyn.mass_matrix(stand)
    tau, d = layer.torque(0.0, stand, np.zeros(3), mass, np.zeros(3))
    assert d > rep.d_start_m and not tau.any()         # the standing pose: 9 mm from q3 = 0, field off
    field = RepulsionField(torso, Load.carried(torso, 0.0), CubicPotential(rep.f_max_n, rep.d_start_m))
    for q3_deg in (0.3, 0.15, 0.05):                    # a few mm from the stretched pose q3 = 0
        q = _near_q3_zero(torso, math.radians(q3_deg))
        r = field.evaluate(q[1:])
        assert 0.0 < r.d_min_m < rep.d_start_m
        tau, d = layer.torque(0.0, q, np.zeros(3), dyn.mass_matrix(q), np.zeros(3))
        assert d == pytest.approx(r.d_min_m) and tau[0] == 0.0
        # the torque does positive work on a motion that moves the TCP along the repulsion direction,
        # and that motion increases the distance to the boundary
        dq = np.linalg.solve(torso.jacobian(q[1:]), r.direction)
        assert float(tau[1:] @ dq) > 0.0
        assert field.evaluate(q[1:] + 1e-4 * dq).d_min_m > r.d_min_m
    # damping: moving towards the boundary is opposed more than standing still
    q = _near_q3_zero(torso, math.radians(0.15))
    r = field.evaluate(q[1:])
    towards = np.zeros(3)
    towards[1:] = -np.linalg.solve(torso.jacobian(q[1:]), r.direction) * 0.05
    t0, _ = layer.torque(0.0, q, np.zeros(3), dyn.mass_matrix(q), np.zeros(3))
    t1, _ = layer.torque(0.0, q, towards, dyn.mass_matrix(q), np.zeros(3))
    dq = np.linalg.solve(torso.jacobian(q[1:]), r.direction)
    assert float(t1[1:] @ dq) > float(t0[1:] @ dq)


def test_a_lift_tracked_within_tolerance_is_untouched(robust):
    torso = Torso.justin()
    kw = dict(payload_actual_kg=10.5, delay_s=0.002)
    plain = execute(robust.table, torso, **kw)
    safe = execute(robust.table, torso, repulsion=Repulsion(), **kw)
    assert safe.ok and plain.ok
    assert not safe.tau_safety.any() and np.array_equal(safe.tau_cmd, plain.tau_cmd)
    assert np.array_equal(safe.q, plain.q)
    assert np.nanmin(safe.boundary_distance_m) > Repulsion().d_start_m
    assert safe.summary()["repulsion"]["active_ticks"] == 0 and plain.summary()["repulsion"] is None


@pytest.mark.parametrize("plan, actual_kg", [("robust", 10.0), ("nominal", 11.0)])
def test_near_the_boundary_it_acts_only_there_and_within_the_limits(robust, nominal, plan, actual_kg):
    """A 20 mm field acts at the standing pose (9 mm from q3 = 0); the nominal lift with 11 kg saturates."""
    res = robust if plan == "robust" else nominal
    rep = Repulsion(d_start_m=0.02)
    ex = execute(res.table, Torso.justin(), payload_actual_kg=actual_kg, delay_s=0.002, repulsion=rep)
    act = np.abs(ex.tau_safety).max(axis=1) > 0
    assert act.any() and not act.all()
    assert np.all(ex.boundary_distance_m[act] < rep.d_start_m)               # only near the boundary
    assert not ex.tau_safety[ex.boundary_distance_m >= rep.d_start_m].any()
    assert not ex.tau_safety[:, 0].any()
    base = ex.tau_cmd - ex.tau_safety                                          # the tracking command
    lo, hi = np.array(ex.ctrl_range)[:, 0], np.array(ex.ctrl_range)[:, 1]
    assert np.all(ex.tau_cmd >= np.minimum(lo, base) - 1e-9) and np.all(ex.tau_cmd <= np.maximum(hi, base) + 1e-9)
    if plan == "nominal":
        assert ex.metrics.saturation_time_any_s > 0                           # the layer cannot add torque there
        over = base > hi
        assert over.any() and np.all(ex.tau_cmd[over] <= base[over] + 1e-9)
    else:
        assert ex.ok


@pytest.mark.parametrize("kw, arg", [(dict(f_max_n=0.0), "repulsion_force_n"), (dict(f_max_n=math.nan), "repulsion_force_n"),
                                     (dict(d_start_m=-0.001), "repulsion_start_m"), (dict(d_start_m=0.5), "repulsion_start_m"),
                                     (dict(damping_ratio=11.0), "repulsion_damping_ratio")])
def test_bad_repulsion_parameters_name_the_argument(kw, arg):
    with pytest.raises(InvalidInputError, match=arg):
        Repulsion(**kw)


def test_cli_repulsion_reports_and_bad_values_exit_2(robust, tmp_path, capsys):
    src = robust.table.take(slice(0, 600)).write_csv(tmp_path / "t.csv")
    out = tmp_path / "ex"
    assert main(["execute", str(src), "--out", str(out), "--repulsion", "--repulsion-start-mm", "20"]) == 0
    text = capsys.readouterr().out
    assert "safety layer (repulsion 50 N from 20 mm, damping 0.3): acted for" in text
    doc = json.loads((out / "execution.json").read_text())
    assert doc["repulsion"]["d_start_m"] == 0.02 and doc["repulsion"]["active_ticks"] > 0
    ex = read_executed_csv(out / "executed.csv").extra
    added = np.abs(np.column_stack([ex[c] for c in SAFETY_COLUMNS[:3]])).max(axis=1) > 0
    assert added.sum() == doc["repulsion"]["active_ticks"]
    assert np.all(ex["boundary_distance_m"][added] < 0.02) and np.all(ex["boundary_distance_m"][~added] >= 0.02)
    assert main(["execute", str(src), "--out", str(out)]) == 0                   # without: no safety columns
    capsys.readouterr()
    assert not set(SAFETY_COLUMNS) & set(read_executed_csv(out / "executed.csv").extra)
    for argv, flag in ((["--repulsion-start-mm", "nan"], "--repulsion-start-mm"),
                       (["--repulsion-force-n", "-5"], "--repulsion-force-n"),
                       (["--repulsion-damping", "inf"], "--repulsion-damping")):
        assert main(["execute", str(src), "--out", str(out), "--repulsion", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("torso execute: error: ") and flag in err[0], err
