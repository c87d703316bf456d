"""Every lift that `torso lift` verifies, written to disk and read back, is accepted by `torso check`.

A grid over payloads (0 up to what is still liftable), object distances, azimuths, margins and
export rates; the files go through the same export and check code as the CLI.
"""
import itertools

import pytest

from torso_planner.verify.check import check_file
from torso_planner.tasks.export import export_result
from torso_planner.tasks.lift import LiftTask, solve_lift

GRID = [
    # (payloads, distances, azimuths, margins, rates)
    ((0.0, 10.0, 20.0, 25.0), (0.3, 0.4, 0.5, 0.65, 0.75), (0.0,), ("default", "none"), (1000.0,)),
    ((5.0, 15.0), (0.35, 0.55), (90.0, -130.0, 195.0), ("default",), (1000.0,)),
    ((0.0, 12.5, 20.0), (0.4, 0.6), (0.0,), ("none",), (100.0, 250.0, 2000.0)),
]


def _cases():
    for pays, dists, azs, margins, rates in GRID:
        yield from itertools.product(pays, dists, azs, margins, rates)


def test_every_verified_lift_passes_torso_check_after_a_round_trip_through_files(tmp_path):
    accepted, rejected, planned = 0, [], 0
    for payload, dist, az, margins, rate in _cases():
        res = solve_lift(LiftTask(payload_kg=payload, object_distance_m=dist, object_azimuth_deg=az,
                                  margins=margins), export_rate_hz=rate)
        assert res.status.name != "VERIFY_FAILED", res.reason
        if not res.ok:
            continue
        planned += 1
        export_result(res, tmp_path, figures_too=False)
        c = check_file(tmp_path / "trajectory.csv")
        if c.ok:
            accepted += 1
        else:
            rejected.append((payload, dist, az, margins, rate, c.violations[0].message))
    assert not rejected, rejected[:5]
    # not vacuous: most of the grid is liftable, including 20 kg, and at every rate
    assert planned >= 40, planned


@pytest.mark.parametrize("rate", [100.0, 1000.0])
def test_the_file_check_equals_the_in_memory_check(tmp_path, rate):
    """Writing and reading back changes nothing the check can see (same verdict, same peaks)."""
    from torso_planner.verify.check import check_table
    res = solve_lift(LiftTask(payload_kg=20.0, object_distance_m=0.4, margins="none"), export_rate_hz=rate)
    assert res.ok
    export_result(res, tmp_path, figures_too=False)
    a = check_table(res.table, res.task.torso_model(), task_payload_kg=20.0,
                    **res.task.robustness().check_kwargs(20.0))
    b = check_file(tmp_path / "trajectory.csv")
    assert a.ok and b.ok
    assert abs(a.report.max_tau_ratio - b.report.max_tau_ratio) < 1e-6
