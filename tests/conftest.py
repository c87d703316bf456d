"""Shared fixtures of the feasibility tests: torsos, seeded random points and load cases.

Everything random is seeded; helpers are fixtures returning plain functions so the test modules
need no import path tricks.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso

RATE_LIMITED_LIFT = dict(payload_kg=10.0, object_distance_m=0.5, torque_rate_limit_nm_s=2000.0)
"""The lift of ``rate_limited_lift`` (``LiftTask`` fields): 10 kg at 0.5 m, torque rate <= 2000 N m/s."""


@pytest.fixture
def justin() -> Torso:
    return Torso.justin()


@pytest.fixture
def unequal_torso() -> Torso:
    """A torso with l2 != l3 (longer lower link) and Justin's joint ranges."""
    return replace(Torso.justin(), name="unequal", l2_m=0.35, l3_m=0.25)


def _disc_points(rng: np.random.Generator, n: int, radius_m: float) -> np.ndarray:
    """(n, 2) points uniform in the disc |p| <= radius_m [m]."""
    r = radius_m * np.sqrt(rng.random(n))
    t = rng.uniform(-math.pi, math.pi, n)
    return np.column_stack([r * np.sin(t), r * np.cos(t)])


@pytest.fixture
def disc_points():
    """``disc_points(rng, n, radius_m)`` -> (n, 2) uniform points in a disc [m]."""
    return _disc_points


def _random_limits(rng: np.random.Generator) -> tuple[tuple[float, float], tuple[float, float]]:
    """Random asymmetric torque limits [N m]; now and then both of one sign (0 not allowed)."""
    out = []
    for _ in range(2):
        kind = rng.random()
        if kind < 0.8:
            lo, hi = -rng.uniform(10.0, 400.0), rng.uniform(10.0, 400.0)
        elif kind < 0.9:
            lo, hi = np.sort(rng.uniform(5.0, 400.0, 2))
        else:
            lo, hi = np.sort(-rng.uniform(5.0, 400.0, 2))
        out.append((float(lo), float(hi)))
    return tuple(out)


def _random_case(rng: np.random.Generator) -> tuple[Load, tuple]:
    """A random load (0-2000 N, alpha 0-360 deg) with random asymmetric torque limits."""
    load = Load(force_n=float(rng.uniform(0.0, 2000.0)), alpha_deg=float(rng.uniform(0.0, 360.0)))
    return load, _random_limits(rng)


@pytest.fixture
def random_case():
    """``random_case(rng)`` -> (Load, tau_limits_nm)."""
    return _random_case


def _random_margins(rng: np.random.Generator, clearance_m: float = 0.0) -> Margins:
    return Margins(accel_margin_m_s2=float(rng.uniform(0.0, 3.0)),
                   force_margin_n=float(rng.uniform(0.0, 60.0)),
                   tau_margin_nm=float(rng.uniform(0.0, 20.0)),
                   clearance_margin_m=clearance_m,
                   q3_min_deg=float(rng.uniform(0.0, 25.0)))


@pytest.fixture
def random_margins():
    """``random_margins(rng, clearance_m=0.0)`` -> Margins with random non-zero entries."""
    return _random_margins


@pytest.fixture(scope="session")
def rate_limited_lift():
    """The ``LiftResult`` of ``RATE_LIMITED_LIFT`` (solved once per test session; treat as read-only)."""
    from torso_planner.tasks.lift import LiftTask, solve_lift

    res = solve_lift(LiftTask(**RATE_LIMITED_LIFT))
    assert res.ok, res.reason
    return res


@pytest.fixture
def phase_models():
    """``phase_models(result, phase)`` -> the dynamics models of the phase's payload interval ends (a
    phase without payload: the bare torso), as the lift's verification uses them."""
    from torso_planner.model.dynamics import TorsoDynamics

    def models(res, ph):
        ends = res.task.robustness().payload_ends_kg if ph.payload_kg > 0 else (0.0,)
        torso = res.task.torso_model()
        return tuple(TorsoDynamics(torso, payload_kg=m) for m in ends)
    return models


SLOW_TESTS = (
    # (file::test) -- end-to-end tests of the slow tier, each several seconds on one core of the 2-core
    # machine (pytest --durations): sweeps through subprocesses and Dask, benchmarks, the golden
    # files, the long closed-loop experiments. `python3 dev.py test` skips them, `--slow` runs them,
    # CI runs both tiers.
    "test_golden.py::test_golden_outputs_are_reproduced_byte_for_byte",
    "test_sweep_scenes.py::test_rerun_resumes_and_kill_restart_redoes_nothing",
    "test_sweep_scenes.py::test_tiny_scene_sweep_end_to_end",
    "test_sweep_scenes.py::test_bad_spec_files_give_one_error_line_via_torso_bench",
    "test_bench_objective.py::test_lift_mode_reports_the_lift_tasks_own_durations",
    "test_check_roundtrip.py::test_every_verified_lift_passes_torso_check_after_a_round_trip_through_files",
    "test_sweep.py::test_killed_sweep_resumes_to_the_same_table",
    "test_sweep.py::test_small_sweep_end_to_end",
    "test_sweep.py::test_dask_local_cluster_matches_local_pool",
    "test_sweep.py::test_run_timeout_and_crash_are_recorded",
    "test_control.py::test_higher_damping_dissipates_more_in_experiment_2",
    "test_grasp_exact.py::test_thin_valid_regions_are_found_and_the_pose_is_valid_by_the_truth",
    "test_sweep_objectives.py::test_tiny_sweep_with_objectives_records_csv_logs_and_report",
    "test_sweep_hostile.py::test_dask_sweep_prints_no_log_noise_or_warnings",
    "test_sweep_hostile.py::test_dask_jobs_out_of_range_is_refused_at_once",
    "test_collision_bench.py::test_quick_run_cross_checks_the_three_backends",
    "test_sweep_execute.py::test_cli_execute_sweep_writes_the_figure_and_resumes",
    "test_sweep_scenes.py::test_an_edited_scene_file_in_the_output_is_refused",
    "test_control.py::test_closed_loop_without_external_force_comes_to_rest_inside",
    "test_control.py::test_bounded_push_crosses_a_kinematic_boundary_by_at_most_3cm",
    "test_capability.py::test_cli_writes_a_csv_and_figures_that_read_back",
    "test_cli_fuzz.py::test_task_files",
    "test_sweep_scenes.py::test_scene_files_replay_the_runs",
    "test_sweep.py::test_ompl_logs_convert_with_ompl_script",
    "test_view.py::test_the_page_draws_in_a_headless_browser_and_the_slider_drives_it",
    "test_view.py::test_a_pick_and_place_page_jumps_to_the_smallest_torque_margin",
)


def pytest_collection_modifyitems(config, items):
    """Mark the tests of ``SLOW_TESTS`` (and their parametrizations) ``slow``."""
    slow = set(SLOW_TESTS)
    for item in items:
        key = f"{item.path.name}::{item.originalname}"
        if key in slow:
            item.add_marker(pytest.mark.slow)
