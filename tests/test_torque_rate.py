"""Torque-rate limited lifts: continuous torques under the bound, rest to rest with zero
acceleration, the same path, still robust; and torso check enforces the bound from the sidecar."""
import json

import numpy as np
import pytest

from torso_planner.model.torso import Torso
from torso_planner.model.dynamics import TorsoDynamics
from torso_planner.cli.main import main
from torso_planner.tasks.lift import LiftTask, solve_lift
from torso_planner.retime.smooth import SmoothedTrajectory

TORSO = Torso.justin()
RATE = 2000.0


@pytest.fixture(scope="module")
def lifts():
    return (solve_lift(LiftTask(payload_kg=10.0, object_distance_m=0.5, torque_rate_limit_nm_s=None)),
            solve_lift(LiftTask(payload_kg=10.0, object_distance_m=0.5, torque_rate_limit_nm_s=RATE)))


def test_rate_bound_holds_for_every_payload_end_on_a_dense_grid(lifts):
    plain, limited = lifts
    assert limited.ok, limited.reason
    rob = limited.task.robustness()
    for ph in limited.phases:
        if ph.trajectory is None:
            continue
        assert isinstance(ph.trajectory, SmoothedTrajectory)
        t, q, qd, qdd = ph.trajectory.sample_uniform(5000.0)            # denser than the check's 1 kHz
        for m in (rob.payload_ends_kg if ph.payload_kg > 0 else (0.0,)):
            tau = TorsoDynamics(TORSO, payload_kg=m).inverse_dynamics(q, qd, qdd)[:, 1:]
            rate = np.abs(np.diff(tau, axis=0)) / np.diff(t)[:, None]
            assert rate.max() <= RATE * 1.001, (ph.name, m, rate.max())
        assert np.abs(qd[[0, -1]]).max() < 1e-9 and np.abs(qdd[[0, -1]]).max() < 1e-6   # rest, zero acceleration


def test_the_plain_lift_steps_its_torque(lifts):
    plain, _ = lifts
    ph = next(p for p in plain.phases if p.name == "lift")
    t, q, qd, qdd = ph.trajectory.sample_uniform(1000.0)
    tau = TorsoDynamics(TORSO, payload_kg=10.0).inverse_dynamics(q, qd, qdd)[:, 1:]
    assert (np.abs(np.diff(tau, axis=0)) / np.diff(t)[:, None]).max() > 20 * RATE


def test_the_path_is_the_same_and_the_cost_is_reported(lifts):
    """Only the time law changes: the same spline q(s), followed forward (s never decreases)."""
    plain, limited = lifts
    s = np.linspace(0.0, 1.0, 2001)
    for a, b in zip(plain.phases, limited.phases):
        if a.trajectory is None:
            continue
        assert np.allclose(a.trajectory.path(s), b.trajectory.path(s), atol=1e-12)
        tb = np.linspace(0.0, b.duration_s, 4001)
        sb, sdb, _ = b.trajectory._params(tb)
        assert (np.diff(sb) >= -1e-15).all() and (sdb >= 0).all() and sb[0] == 0.0 and abs(sb[-1] - 1.0) < 1e-12
        q = b.trajectory.sample(tb)[0]
        assert np.allclose(q, b.trajectory.path(sb), atol=1e-12)
    assert plain.duration_s < limited.duration_s < 1.15 * plain.duration_s


def test_check_enforces_the_sidecar_rate(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["lift", "--torque-rate-limit-nm-s", str(RATE), "--no-figures", "--out", str(out)]) == 0
    assert json.loads((out / "trajectory.json").read_text())["task"]["torque_rate_limit_nm_s"] == RATE
    capsys.readouterr()
    assert main(["check", str(out / "trajectory.csv")]) == 0
    assert "torque-rate limit: 2000 N m/s (sidecar" in capsys.readouterr().out
    assert main(["check", str(out / "trajectory.csv"), "--torque-rate-limit-nm-s", "1000"]) == 1
    assert "torque_rate" in capsys.readouterr().out


@pytest.mark.parametrize("value", ["0", "-5", "nan", "1e9"])
def test_bad_rate_is_bad_input(tmp_path, capsys, value):
    assert main(["lift", "--torque-rate-limit-nm-s", value, "--no-figures", "--out", str(tmp_path / "x")]) == 2
    assert "torque_rate_limit_nm_s" in capsys.readouterr().err


def test_a_rate_limited_phase_reports_all_its_retiming_time():
    """retime_s of a rate-limited phase counts every try of its loop, not only the last TOPP-RA run."""
    from torso_planner.tasks.lift import LiftTask, solve_lift
    res = solve_lift(LiftTask())
    for p in (p for p in res.phases if p.name in ("approach", "lift")):
        rt = p.retime_timings
        assert "rate_limited_total_s" in rt
        assert p.retime_s >= rt["total_s"] > 0.0
        assert abs(p.retime_s + p.verify.elapsed_s - rt["rate_limited_total_s"]) < 1e-9
    assert abs(res.timings["retime_s"] - sum(p.retime_s for p in res.phases)) < 1e-12


def test_the_averaged_law_is_the_difference_of_the_base_states_at_tau_and_tau_minus_the_window(lifts):
    """``SmoothedTrajectory._params`` (both base states in one evaluation) gives, bit for bit, the
    formulas of its docstring from ``_base_state`` at tau and at tau - T taken separately: inside,
    before the start and after the end, for arrays and scalars."""
    ph = next(p for p in lifts[1].phases if isinstance(p.trajectory, SmoothedTrajectory))
    tr = ph.trajectory
    w = float(tr.window_s)
    tau = np.concatenate([np.random.default_rng(4).uniform(-0.5, tr.duration_s + 0.5, 3000),
                          [0.0, w, tr.base.duration_s, tr.duration_s]])
    s1, v1, u1, p1 = tr._base_state(tau)
    s0, v0, u0, p0 = tr._base_state(tau - w)
    want = (np.clip((p1 - p0) / w, tr.base.grid_s[0], tr.base.grid_s[-1]), np.maximum((s1 - s0) / w, 0.0),
            (v1 - v0) / w, (u1 - u0) / w)
    got = tr._params(tau, jerk=True)
    assert all(np.array_equal(g, e) for g, e in zip(got, want))
    one = tr._params(np.float64(tau[7]))
    assert all(np.ndim(v) == 0 and v == e[7] for v, e in zip(one, want))
    grid = tr._params(tau[:12].reshape(3, 4))                       # any shape: elementwise
    assert all(g.shape == (3, 4) and np.array_equal(g.ravel(), e[:12]) for g, e in zip(grid, want))
