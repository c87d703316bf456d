"""``report.html`` of ``torso bench``: success vs payload with Wilson intervals, the planners compared,
a sample of runs (failed first) re-solved with their views; drawn in a headless browser (slow tier)."""
from __future__ import annotations

import json
import re

import pytest

from torso_planner.cli.main import main
from torso_planner.sweep.report_html import planner_rows, sample_runs
from torso_planner.sweep.stats import wilson_interval

from test_view import _browser, _wait


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "small"
    assert main(["bench", "small", "--jobs", "1", "--no-progress", "--no-logs", "--out", str(out)]) == 0
    return out


def _records(out):
    return [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines() if line.strip()]


def test_the_report_holds_the_curves_the_planner_table_and_the_sampled_runs(bench):
    html = (bench / "report.html").read_text()
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=\"https?:", html)      # self-contained
    records = _records(bench)
    rows = planner_rows(records)
    for name, n, rate, *_ in rows:
        rs = [r for r in records if r["planner"] == name]
        k = sum(r["success"] for r in rs)
        lo, hi = wilson_interval(k, len(rs))
        assert n == str(len(rs)) and rate == f"{k / len(rs):.3f} [{lo:.3f}, {hi:.3f}]"
        assert f"<td>{name}</td><td>{n}</td><td>{rate}</td>" in html
    failed = [r for r in records if not r["success"]]
    linked = re.findall(r'href="runs/([0-9a-f]{16})/view.html"', html)
    assert linked and all((bench / "runs" / rid / "view.html").is_file() for rid in linked)
    sampled = re.findall(r"<tr><td>([0-9a-f]{16})</td>", html)
    status = {r["run_id"]: r["success"] for r in records}
    flags = [status[rid] for rid in sampled]
    assert flags == sorted(flags) and (not failed or not flags[0])                 # the failed ones first
    for rid in sampled:
        side = json.loads((bench / "runs" / rid / "trajectory.json").read_text())
        rec = next(r for r in records if r["run_id"] == rid)
        assert side["summary"]["status"] == rec["status"]                         # re-solved: the same outcome
    assert main(["check", str(bench / "runs" / linked[0] / "trajectory.csv")]) == 0


def test_the_sample_puts_failures_first():
    class R:
        def __init__(self, i):
            self.run_id = i
    runs = [R(str(i)) for i in range(5)]
    recs = [{"run_id": str(i), "success": i % 2 == 0} for i in range(5)]
    assert [r.run_id for r, _ in sample_runs(runs, recs, 4)] == ["1", "3", "0", "2"]
    recs = [{"run_id": str(i), "success": i == 4} for i in range(5)]          # few successes: more failures
    assert [r.run_id for r, _ in sample_runs(runs, recs, 4)] == ["0", "1", "2", "4"]
    recs = [{"run_id": str(i), "success": i != 0} for i in range(5)]
    assert [r.run_id for r, _ in sample_runs(runs, recs, 3)] == ["0", "1", "2"]


@pytest.mark.slow
def test_the_report_draws_in_a_headless_browser(bench):
    drv = _browser()
    try:
        drv.get((bench / "report.html").as_uri())
        _wait(drv, "document.querySelector('#curves .main-svg') !== null")
        n = drv.execute_script("return document.querySelectorAll('#curves .scatterlayer .trace').length;")
        assert n == len({(r["planner"], r["margins"], r["tau_limit_nm"]) for r in _records(bench)})
        severe = [e for e in drv.get_log("browser") if e["level"] == "SEVERE"]
        assert not severe, severe
    finally:
        drv.quit()
