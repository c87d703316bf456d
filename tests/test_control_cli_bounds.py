"""``torso control``: the bounded ``--duration`` (CLI and library) and the progress on stderr."""
from __future__ import annotations

import math

import pytest

from torso_planner.control import experiments
from torso_planner.cli import control as cli_control
from torso_planner.control.simulator import MAX_STEPS, simulate
from torso_planner.errors import InvalidInputError
from torso_planner.cli.main import main


@pytest.mark.parametrize("value, shown", [("1e9", "1e+09"), ("0", "0"), ("-1", "-1"), ("nan", "nan"),
                                          ("inf", "inf"), ("-inf", "-inf"), ("600.5", "600.5")])
@pytest.mark.parametrize("experiment", ["exp1", "exp2"])
def test_cli_rejects_a_duration_outside_the_bound(tmp_path, capsys, experiment, value, shown):
    out = tmp_path / "out"
    code = main(["control", experiment, "--out", str(out), f"--duration={value}"])
    err = capsys.readouterr().err
    assert code == 2
    assert err == f"torso control: error: --duration must be in (0, 600] s, got {shown}\n"
    assert not out.exists()                                   # rejected before anything runs or is written


def test_cli_message_for_the_reported_case(tmp_path, capsys):
    assert main(["control", "exp2", "--out", str(tmp_path), "--duration", "1e9"]) == 2
    assert "torso control: error: --duration must be in (0, 600] s, got 1e+09" in capsys.readouterr().err


def test_cli_and_library_share_the_bound():
    assert cli_control.MAX_DURATION_S == experiments.MAX_DURATION_S == 600.0


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, 600.000001, 1e9, "long", None])
def test_library_functions_reject_a_duration_outside_the_bound(tmp_path, bad):
    for call in (lambda: experiments.write_exp1(tmp_path / "e1", duration_s=bad),
                 lambda: experiments.write_exp2(tmp_path / "e2", duration_s=bad),
                 lambda: experiments.run_exp1(duration_s=bad),
                 lambda: experiments.run_exp2(0.3, duration_s=bad)):
        with pytest.raises(InvalidInputError) as info:
            call()
        assert info.value.argument == "duration_s"
    assert not (tmp_path / "e1").exists() and not (tmp_path / "e2").exists()


def test_library_message_names_the_bound():
    with pytest.raises(InvalidInputError, match=r"duration_s: must be in \(0, 600\] s, got 1e\+09"):
        experiments.check_duration(1e9)
    assert experiments.check_duration(600) == 600.0


def test_simulate_bounds_the_number_of_steps():
    """Checked before the plant or the controller is touched (and before any allocation)."""
    with pytest.raises(InvalidInputError, match="steps"):
        simulate(None, None, [0.0, 0.0, 1.0], (MAX_STEPS + 10) * 1e-3, dt_s=1e-3)
    with pytest.raises(InvalidInputError, match="progress"):
        simulate(None, None, [0.0, 0.0, 1.0], 1.0, progress="yes")


def test_simulate_reports_progress_about_every_tenth():
    seen = []
    res, _ = experiments.run_exp2(0.3, duration_s=0.2, progress=lambda t, d: seen.append((t, d)))
    assert 9 <= len(seen) <= 11
    ts = [t for t, _ in seen]
    assert ts == sorted(ts) and ts[-1] == pytest.approx(0.2) and all(d == 0.2 for _, d in seen)
    assert res.t_s[-1] == pytest.approx(0.2)


def test_cli_prints_progress_on_stderr_and_the_summary_on_stdout(tmp_path, capsys):
    assert main(["control", "exp2", "--out", str(tmp_path), "--duration", "0.2"]) == 0
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert 3 <= len(lines) <= 15, lines
    assert all(line.startswith("torso control exp2: ") for line in lines)
    assert "run 1/3 xi=0" in cap.err and "run 3/3 xi=0.6" in lines[-1] and "100%" in lines[-1]
    assert "simulated" not in cap.out and "wrote figures" in cap.out
    assert (tmp_path / "exp2_metrics.json").is_file()


def test_write_exp_progress_is_a_run_progress(tmp_path):
    seen = []
    experiments.write_exp2(tmp_path, duration_s=0.1, xis=(0.0, 0.6), progress=seen.append)
    assert all(isinstance(p, experiments.RunProgress) for p in seen)
    assert [p.index for p in seen] == sorted(p.index for p in seen) and {p.total for p in seen} == {2}
    fr = [p.fraction for p in seen]
    assert fr == sorted(fr) and fr[-1] == pytest.approx(1.0)
    with pytest.raises(InvalidInputError, match="progress"):
        experiments.write_exp2(tmp_path, duration_s=0.1, progress=3)


def test_a_callers_nan_is_an_input_error_not_a_stopped_run():
    import numpy as np
    import pytest

    from torso_planner.control.experiments import _setup
    from torso_planner.control.simulator import simulate
    from torso_planner.errors import InvalidInputError
    _, _, dyn, ctl = _setup(0.1, 0.3, None)
    q0 = np.radians([0.0, -10.0, 20.0])
    with pytest.raises(InvalidInputError, match="external_force"):
        simulate(dyn, ctl, q0, 0.05, external_force=lambda t, p, v: np.array([np.nan, 0.0]))
    with pytest.raises(InvalidInputError, match="extra_torque"):
        simulate(dyn, ctl, q0, 0.05, extra_torque=lambda t: np.zeros(2))


def test_the_metrics_record_the_controller_that_ran():
    from torso_planner.control.experiments import run_exp2
    _, m = run_exp2(0.6, duration_s=0.05, dt_s=2e-3)
    s = m["setup"]
    assert s["xi"] == 0.6 and s["d_start_m"] == 0.14 and s["dt_s"] == 2e-3 and s["f_max_n"] == 50.0
