"""Sweeps that execute every planned lift in MuJoCo (spec key ``execute``, ``torso bench --execute``).

Real planning (OMPL + TOPP-RA) and real execution (MuJoCo) on 1-2 run specs; the records carry
planned-ok and executed-ok and the metrics that decide it; old records without the execution
fields still read, plot and resume; bad execution keys are one error line naming the flag.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from torso_planner.sweep.engine import SweepSpec, load_spec
from torso_planner.sweep.run_spec import ExecutionDraw, run_id_of
from torso_planner.sweep.outputs import executed_by_payload
from torso_planner.sweep.plots import execution_table, has_execution, plot_all, plot_planned_vs_executed
from torso_planner.sweep.records import EXEC_FIELDS, FIELDS
from torso_planner.sweep.store import SweepStore
from torso_planner.sweep.worker import execute_run
from torso_planner.errors import InvalidInputError
from torso_planner.cli.main import main

TINY_EXEC = ('[sweep]\nname = "tinyx"\npayloads_kg = [10.0]\nplanners = ["RRTConnect"]\npositions = "grid"\n'
             'distances_m = [0.5]\nazimuths_deg = [0.0]\nexecute = true\n')


def _spec(**kw) -> SweepSpec:
    base = dict(name="x", payloads_kg=[10.0], planners=["RRTConnect"], positions="grid", distances_m=[0.5],
                azimuths_deg=[0.0], execute=True)
    base.update(kw)
    return SweepSpec(**base)


# ---------------------------------------------------------------- spec and draws
def test_execution_draws_are_seeded_shared_by_planners_and_cover_both_sides():
    spec = load_spec("small", execute=True, payloads_kg=[10.0, 20.0], draws=40)
    runs = spec.runs()
    assert all(r.execution is not None for r in runs)
    by_key: dict = {}
    for r in runs:
        by_key.setdefault((r.task["payload_kg"], r.draw), set()).add(r.execution["payload_error"])
    assert all(len(v) == 1 for v in by_key.values())             # common random numbers across planners
    errs = np.array([next(iter(v)) for v in by_key.values()])
    assert errs.min() >= -0.2 and errs.max() <= 0.2
    assert (np.abs(errs) <= 0.1).sum() >= 20 and (np.abs(errs) > 0.1).sum() >= 20   # inside and outside
    assert len(set(errs)) > 60                                   # differs between payloads and draws
    for r in runs:
        d = r.execution_draw()
        assert d.payload_actual_kg == pytest.approx(r.task["payload_kg"] * (1 + d.payload_error))
        assert d.inside == (abs(d.payload_error) <= 0.1) and d.delay_s == 0.002 and d.seed == r.task["seed"]
    assert [r.execution for r in load_spec("small", execute=True, payloads_kg=[10.0, 20.0], draws=40).runs()] \
        == [r.execution for r in runs]                            # stable
    other = load_spec("small", execute=True, payloads_kg=[10.0, 20.0], draws=40, seed=3).runs()
    assert [r.execution["payload_error"] for r in other] != [r.execution["payload_error"] for r in runs]


def test_execute_has_its_own_run_ids_and_leaves_the_old_ids_and_hash_alone():
    plain = load_spec("small")
    # without execution, a run's id is the hash of its task alone and the spec hash is the value of the
    # code before the execution keys existed (computed with that code): stored records still resume
    assert plain.spec_hash() == "1f9a5f6c97a0a486"
    assert all(r.run_id == run_id_of(r.task) for r in plain.runs())
    assert all(r.execution is None and "execution" not in r.to_dict() for r in plain.runs())
    ex = load_spec("small", execute=True)
    assert not {r.run_id for r in ex.runs()} & {r.run_id for r in plain.runs()}
    assert all(r.run_id == run_id_of({"task": r.task, "execution": r.execution}) for r in ex.runs())
    assert ex.spec_hash() != plain.spec_hash()
    assert load_spec("small", execute=True, execute_delay_ms=0.0).runs()[0].run_id != ex.runs()[0].run_id
    assert load_spec("small", execute_delay_ms=0.0).spec_hash() == plain.spec_hash()   # unused without execute


def test_a_zero_payload_is_always_inside_its_tolerance():
    d = ExecutionDraw(payload_error=0.19, payload_planned_kg=0.0, payload_actual_kg=0.0, payload_tolerance=0.1,
                      delay_s=0.0, noise_q_rad=0.0, noise_dq_rad_s=0.0, seed=0)
    assert d.inside
    assert not ExecutionDraw(**dict(d.to_dict(), payload_planned_kg=5.0, payload_actual_kg=5.95)).inside


@pytest.mark.parametrize("kw, key", [
    (dict(execute=1), "execute"), (dict(execute_payload_error=[0.3, -0.3]), "execute_payload_error"),
    (dict(execute_payload_error=[-2.0, 0.1]), "execute_payload_error"),
    (dict(execute_payload_error=[0.0, math.nan]), "execute_payload_error"),
    (dict(execute_delay_ms=-1.0), "execute_delay_ms"), (dict(execute_delay_ms=101.0), "execute_delay_ms"),
    (dict(execute_noise_q_rad=math.nan), "execute_noise_q_rad"), (dict(execute_noise_dq_rad_s=-1e-3),
                                                                   "execute_noise_dq_rad_s"),
    (dict(execute_noise_q_rad=1.0), "execute_noise_q_rad"),
])
def test_bad_execution_keys_name_the_key(kw, key):
    with pytest.raises(InvalidInputError, match=key):
        _spec(**kw)


@pytest.mark.parametrize("argv, flag", [
    (["--execute-payload-error", "0.3", "-0.3"], "--execute-payload-error"),
    (["--execute-payload-error", "-3", "0"], "--execute-payload-error"),
    (["--execute-delay-ms", "nan"], "--execute-delay-ms"),
    (["--execute-noise-rad", "-1"], "--execute-noise-rad"),
    (["--execute-noise-rad-s", "inf"], "--execute-noise-rad-s"),
])
def test_bad_execution_flags_are_one_error_line(tmp_path, capsys, argv, flag):
    spec = tmp_path / "tinyx.toml"
    spec.write_text(TINY_EXEC)
    assert main(["bench", str(spec), "--execute", "--dry-run", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("torso bench: error: ") and flag in err[0], err


# ---------------------------------------------------------------- real runs
@pytest.fixture(scope="module")
def planned_and_executed():
    """The robust 10 kg lift at 0.5 m, executed with +5 % (inside) and +40 % (outside the 10 % tolerance;
    +20 % still executes within tolerance here, thanks to the 5 N m controller headroom)."""
    inside = execute_run(_spec(execute_payload_error=[0.05, 0.05]).runs()[0])
    outside = execute_run(_spec(execute_payload_error=[0.4, 0.4]).runs()[0])
    return inside, outside


def test_records_carry_planned_and_executed_outcomes(planned_and_executed):
    inside, outside = planned_and_executed
    for rec in (inside, outside):
        assert set(rec) == set(FIELDS) and rec["success"] is True and rec["status"] == "ok"
        assert rec["execute_s"] > 0 and rec["wall_s"] >= rec["execute_s"]
    assert inside["payload_actual_kg"] == pytest.approx(10.5) and inside["payload_error_inside"] is True
    assert inside["executed_ok"] is True and inside["exec_status"] == "ok" and inside["exec_reason"] == ""
    assert inside["exec_max_tcp_error_m"] <= 0.005 and inside["exec_saturation_s"] == 0.0
    assert inside["exec_peak_command_ratio"] < 1.0 and inside["exec_table1_excursion_rad"] == 0.0
    # 14 kg on a lift robust for 9-11 kg: the motors saturate, and the record says why
    assert outside["payload_actual_kg"] == pytest.approx(14.0) and outside["payload_error_inside"] is False
    assert outside["executed_ok"] is False and outside["exec_status"] == "saturated"
    assert outside["exec_saturation_s"] > 0 and outside["exec_peak_command_ratio"] > 1.0
    assert "saturated" in outside["exec_reason"]


def test_a_failed_plan_is_recorded_as_not_executed():
    rec = execute_run(_spec(payloads_kg=[60.0]).runs()[0])
    assert rec["success"] is False and rec["executed_ok"] is False and rec["exec_status"] == "not_planned"
    assert math.isnan(rec["exec_max_tcp_error_m"]) and math.isnan(rec["execute_s"])


def test_cli_execute_sweep_writes_the_figure_and_resumes(tmp_path, capsys):
    spec = tmp_path / "tinyx.toml"
    spec.write_text(TINY_EXEC.replace("execute = true\n", ""))
    out = tmp_path / "out"
    argv = ["bench", str(spec), "--out", str(out), "--jobs", "1", "--no-progress", "--no-logs", "--execute",
            "--execute-payload-error", "-0.05", "-0.05"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "executed within tolerance / planned" in text and "10: 1/1 | 0/0" in text
    assert (out / "figures" / "success_planned_vs_executed.png").stat().st_size > 10_000
    summary = json.loads((out / "summary.json").read_text())
    assert summary["executed_by_payload"] == {"10": {"inside": [1, 1], "outside": [0, 0]}}
    rec = json.loads((out / "runs.jsonl").read_text().splitlines()[0])
    assert rec["executed_ok"] is True and rec["payload_actual_kg"] == pytest.approx(9.5)
    assert main(argv) == 0                                      # resumed: nothing runs again
    assert "this session ran 0 (1 resumed)" in capsys.readouterr().out


# ---------------------------------------------------------------- old records, tables, figures
def _old_line(run_id: str, payload: float, success: bool) -> str:
    """A record as written before the execution fields existed (none of EXEC_FIELDS, no execute_s)."""
    keys = [k for k in FIELDS if k not in EXEC_FIELDS and k != "execute_s"]
    rec = dict.fromkeys(keys, None)
    rec.update(run_id=run_id, index=0, draw=0, repetition=0, payload_kg=payload, planner="RRTConnect",
               margins="default", tau_limit_nm=230.0, success=success, status="ok" if success else "no_path",
               reason="", failed_phase="", n_validity_checks=3, n_direct_phases=0, worker="")
    return json.dumps(rec)


def test_old_records_without_execution_fields_read_plot_and_resume(tmp_path):
    spec = load_spec("small", payloads_kg=[0.0], planners=["RRTConnect"], draws=1)
    run = spec.runs()[0]
    (tmp_path / "runs.jsonl").write_text(_old_line(run.run_id, 0.0, True) + "\n")
    store = SweepStore(tmp_path)
    assert store.done_ids() == {run.run_id} and store.n_skipped_lines == 0
    rec = store.records([run])[0]
    assert not has_execution(rec) and math.isnan(rec["executed_ok"]) and math.isnan(rec["execute_s"])
    store.write_csv([run])
    files = plot_all(store.records([run]), tmp_path / "figures")
    assert "success_planned_vs_executed" not in files and files["success_vs_payload"].is_file()
    assert executed_by_payload(store.records([run])) == {}


def _rec(payload, planner, success, executed_ok, inside):
    return {"payload_kg": payload, "planner": planner, "margins": "default", "tau_limit_nm": 230.0,
            "success": success, "executed_ok": executed_ok, "payload_error_inside": inside}


def test_execution_table_counts_and_never_puts_executed_above_planned(tmp_path):
    recs = [_rec(10.0, "A", True, True, True), _rec(10.0, "A", True, False, False), _rec(10.0, "A", False, False, True),
            _rec(10.0, "A", True, True, True), _rec(20.0, "A", False, False, False),
            _rec(10.0, "B", True, False, True), {**_rec(10.0, "B", True, True, True), "executed_ok": math.nan}]
    t = execution_table(recs)
    a = t[("A", "default", 230.0)]
    assert a["planned"][1].tolist() == [3, 0] and a["planned"][2].tolist() == [4, 1]
    assert a["executed"][1].tolist() == [2, 0] and a["executed"][2].tolist() == [4, 1]
    assert [v.tolist() for v in a["executed | planned, inside tolerance"][1:]] == [[2], [2]]
    assert [v.tolist() for v in a["executed | planned, outside tolerance"][1:]] == [[0], [1]]
    b = t[("B", "default", 230.0)]                       # the record without an execution is left out
    assert b["planned"][2].tolist() == [1] and b["executed"][1].tolist() == [0]
    for s in t.values():
        assert np.all(s["executed"][1] <= s["planned"][1])
    assert executed_by_payload(recs)["10"] == {"inside": (2, 3), "outside": (0, 1)}   # of the planned lifts, A and B
    assert plot_planned_vs_executed(recs, tmp_path / "f.png").stat().st_size > 10_000
    with pytest.raises(InvalidInputError, match="--execute"):
        plot_planned_vs_executed([{**r, "executed_ok": math.nan} for r in recs], tmp_path / "g.png")
