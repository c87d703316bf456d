"""The execution benchmark's cases and verdicts (the benchmark itself runs outside the test suite)."""
from __future__ import annotations

from benchmarks.bench_execution import (DRAWS, OUTSIDE, SCENE_CASES, SCENE_TASKS, TOLERANCE, cases, claims,
                                        scene_claims)


def test_cases_cover_both_ends_draws_inside_and_outside():
    for i in range(4):
        cs = dict(cases(i, DRAWS))
        assert cs["lower end"] == -TOLERANCE and cs["upper end"] == TOLERANCE
        draws = [e for k, e in cs.items() if k.startswith("draw")]
        assert len(draws) == DRAWS and all(-TOLERANCE <= e <= TOLERANCE for e in draws)
        assert sorted(e for k, e in cs.items() if k.startswith("outside")) == sorted(OUTSIDE)
        assert all(abs(e) > TOLERANCE for e in OUTSIDE)
    assert cases(0, DRAWS) == cases(0, DRAWS) and cases(0, DRAWS) != cases(1, DRAWS)     # seeded per lift


def _r(kind, ok, err=0.1, verdict=None):
    return {"kind": kind, "ok": ok, "payload_error": err, "verdict": verdict or ("PASS" if ok else "FAIL")}


def test_claims_fail_on_one_failed_inside_row_and_on_a_nominal_lift_that_copes():
    good = [_r("inside", True), _r("inside", True), _r("outside", False, 0.2), _r("nominal", False, 0.1),
            _r("nominal", True, 0.0)]
    c = claims(good)
    assert c["inside_verdict"] == "PASS" and c["nominal_claim"] == "CONFIRMED" and c["outside_not_within"] == 1
    assert claims(good + [_r("inside", False)])["inside_verdict"] == "FAIL"
    assert claims(good + [_r("nominal", True, 0.1)])["nominal_claim"] == "NOT CONFIRMED"
    assert claims([_r("nominal", False)])["inside_verdict"] == "FAIL"          # no inside rows is no pass


def test_scene_rows_cover_the_ends_and_outside_and_fail_on_a_contact_inside():
    assert {e for _, e in SCENE_CASES} == {-TOLERANCE, TOLERANCE, *OUTSIDE}
    assert [s for s, _ in SCENE_TASKS] == ["in-bin", "under-table", "place-table", "place-shelf"]
    good = [dict(kind="scene-inside", verdict="PASS", ok=True, contact_steps=0),
            dict(kind="scene-outside", verdict="OUTSIDE TOLERANCE: ...", ok=False, contact_steps=3)]
    c = scene_claims(good)
    assert c["scene_inside_verdict"] == "PASS" and c["scene_outside_contact"] == 1 and c["scene_outside_not_within"] == 1
    bad = good + [dict(kind="scene-inside", verdict="FAIL", ok=False, contact_steps=1)]
    assert scene_claims(bad)["scene_inside_verdict"] == "FAIL"
    assert scene_claims(good[1:])["scene_inside_verdict"] == "FAIL"          # no inside rows is no pass
