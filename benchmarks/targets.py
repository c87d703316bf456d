"""Every performance target of the project, in one place: figure, limit, unit, comparison, baseline, source.

A ``Target`` names the figure it judges by the benchmark that measures it (``benchmark``: the
stem of the JSON file the benchmark writes, e.g. ``planner`` -> ``planner.json``) and the dotted
key of the figure in that file (``key``; ``{name}`` fields are filled from the file's top-level
values, e.g. ``{jobs}``). The figure passes when ``figure <comparison> limit``; a missing figure
(NaN) has no verdict, an infinite one fails. ``baseline`` is the figure of the same run the
target's figure is compared against in the reports (None: an absolute target). ``cpu_key`` is the
same figure in CPU time (``time.process_time``), where one is measured: reported next to the wall
figure, less sensitive to a shared machine.

Who uses them: ``bench_planner`` (its ``targets`` section and report), ``bench_throughput``
(its PASS/MISS line), ``summary`` (the table of headline figures) and the other benchmarks' verdict
lines (e.g. ``bench_startup``: the command line's start-up in fresh processes).
"""
from __future__ import annotations

import math
import operator
from dataclasses import dataclass

COMPARISONS = {"<=": operator.le, ">=": operator.ge, "<": operator.lt, ">": operator.gt}
"""The comparisons a target may use: ``figure <comparison> limit`` passes."""
PROJECT_GOAL = "project goal"


@dataclass(frozen=True)
class Baseline:
    """A figure of the same benchmark run that a target's figure is compared against.

    Attributes:
        key: dotted key in the benchmark's JSON (same rules as ``Target.key``).
        name: what it is, for reports (e.g. "800 gridpoints").
    """

    key: str
    name: str


@dataclass(frozen=True)
class Target:
    """One performance target (see the module docstring).

    Attributes:
        name: identifier (unique), e.g. ``"end_to_end_median"``.
        benchmark: the benchmark whose JSON holds the figure (``feasibility``, ``planner``,
            ``throughput``, ``execution``, ``capability``, ``scene_plan``, ``startup``, ``sweep``: the
            ``summary.json`` of a sweep).
        key: dotted key of the figure in that JSON.
        limit: the bound, in ``unit``.
        unit: unit of figure and limit ("ms", "ns/point", "x", "%", "plans/s", "s").
        comparison: one of ``COMPARISONS`` (``"<="``: at most ``limit``).
        description: what the figure is, for reports.
        source: where the target comes from.
        baseline: the figure it is compared against in the same run, or None.
        cpu_key: dotted key of the same figure in CPU time, or None.
    """

    name: str
    benchmark: str
    key: str
    limit: float
    unit: str
    comparison: str
    description: str
    source: str = PROJECT_GOAL
    baseline: Baseline | None = None
    cpu_key: str | None = None

    def __post_init__(self):
        if self.comparison not in COMPARISONS:
            raise ValueError(f"target {self.name}: comparison must be one of {', '.join(COMPARISONS)}, "
                             f"got {self.comparison!r}")
        if not math.isfinite(self.limit):
            raise ValueError(f"target {self.name}: limit must be finite, got {self.limit}")

    @property
    def higher_is_better(self) -> bool:
        return self.comparison in (">=", ">")

    def passes(self, value) -> bool | None:
        """Whether ``value`` (in ``unit``) meets the target: None for a missing figure (None, NaN), False if infinite."""
        if value is None or value != value:
            return None
        value = float(value)
        if not math.isfinite(value):
            return False
        return bool(COMPARISONS[self.comparison](value, self.limit))

    def value(self, result: dict) -> float:
        """The target's figure in ``result`` (the benchmark's JSON as a dict); NaN if it is missing."""
        return lookup(result, self.key)

    def cpu_value(self, result: dict) -> float:
        """The figure in CPU time; NaN if the target has none or it is missing."""
        return math.nan if self.cpu_key is None else lookup(result, self.cpu_key)

    def baseline_value(self, result: dict) -> float:
        """The baseline figure; NaN if the target has none or it is missing."""
        return math.nan if self.baseline is None else lookup(result, self.baseline.key)

    def verdict(self, result: dict) -> dict:
        """``{value, limit, unit, description, pass, cpu_value, cpu_pass}`` of this target on ``result``.

        ``pass`` is False for a missing figure; ``cpu_pass`` is None without a CPU figure.
        """
        value, cpu = self.value(result), self.cpu_value(result)
        return {"value": value, "limit": self.limit, "unit": self.unit, "description": self.description,
                "pass": self.passes(value) is True, "cpu_value": cpu,
                "cpu_pass": self.passes(cpu) if math.isfinite(cpu) else None}

    def statement(self) -> str:
        """The target as text, e.g. ``"<= 50 ms"``."""
        return f"{self.comparison} {self.limit:g} {self.unit}"


def lookup(result: dict, key: str) -> float:
    """The number at dotted ``key`` in ``result`` (``{name}`` fields filled from its top level); NaN if absent.

    A key whose value is not a number (or a field that cannot be filled) is absent too.
    """
    try:
        key = key.format_map(result) if "{" in key else key
    except (KeyError, ValueError, IndexError):
        return math.nan
    d = result
    for k in key.split("."):
        if not isinstance(d, dict) or k not in d:
            return math.nan
        d = d[k]
    if isinstance(d, bool) or not isinstance(d, (int, float)):
        return math.nan
    return float(d)


TRUTH = "joint-space truth (IK + Table I + eq. 5)"


def _feasibility_targets() -> tuple[Target, ...]:
    out = []
    for case in ("static", "margins"):
        out.append(Target(f"valid_ns_{case}", "feasibility", f"cases.{case}.valid_ns_per_point", 20.0, "ns/point",
                          "<=", f"Workspace.valid, 1e6 points ({case})",
                          baseline=Baseline(f"cases.{case}.truth_ns_per_point", TRUTH)))
        out.append(Target(f"speedup_vs_truth_{case}", "feasibility", f"cases.{case}.speedup_vs_truth", 7.0, "x",
                          ">=", f"speed-up of Workspace.valid over the {TRUTH}, same points ({case}; the figure is "
                          "the ratio of their times)"))
        first = f"cases.{case}.small_batch_targets"     # first call on a fresh Workspace (bench_feasibility)
        out.append(Target(f"fixed_cost_us_{case}", "feasibility", f"{first}.fixed_cost_us", 5.0, "us", "<=",
                          f"Workspace.valid of one (2,) point, first call on a fresh Workspace ({case})"))
        out.append(Target(f"first_call_ns_from_1000_{case}", "feasibility", f"{first}.worst_ns_per_point_from_1000",
                          30.0, "ns/point", "<=", f"Workspace.valid per point, first call, worst batch size >= 1000 "
                          f"points ({case})"))
        out.append(Target(f"first_call_ns_1e6_{case}", "feasibility", f"{first}.ns_per_point_1e6", 10.0, "ns/point",
                          "<=", f"Workspace.valid per point, first call, 1e6 points ({case})"))
        out.append(Target(f"small_call_us_{case}", "feasibility", f"cases.{case}.small_calls.worst_us", 2.0, "us", "<=",
                          f"Workspace.valid per warm call, worst of a (2,) point and (1, 2), (10, 2) arrays ({case})",
                          baseline=Baseline(f"cases.{case}.small_calls.as_points_us",
                                            "input validation alone (validate.as_points), same inputs")))
    out.append(Target("valid_ns_1e6_static", "feasibility", "cases.static.valid_ns_per_point", 3.0, "ns/point", "<=",
                      "Workspace.valid, 1e6 points (static), warm, against the memory-bandwidth bound",
                      baseline=Baseline("bandwidth.copy_ns_per_point", "numpy copy of the same 16 MB")))
    return tuple(out)


TARGETS: tuple[Target, ...] = _feasibility_targets() + (
    Target("plan_lift_median", "planner", "plan.lift_phase_plan_ms.median", 1.0, "ms", "<=",
           "2-D plan median (lift phases, direct shortcut)"),
    Target("plan_ompl_median", "planner", "plan.ompl_total_ms.median", 1.0, "ms", "<=",
           "2-D plan median (OMPL RRTConnect, allow_direct=False)", cpu_key="ompl.ompl_cpu_ms.median"),
    Target("plan_ompl_solve_median", "planner", "plan.ompl_setup_solve_ms.median", 1.0, "ms", "<=",
           "2-D plan median, OMPL setup + solve only (no re-checks, simplify, metrics)"),
    Target("retime_200", "planner", "toppra.by_gridpoints.200.median_ms", 5.0, "ms", "<=",
           "retime at 200 gridpoints (reference phase)",
           baseline=Baseline("toppra.by_gridpoints.800.median_ms", "800 gridpoints"),
           cpu_key="toppra.by_gridpoints.200.cpu_median_ms"),
    Target("retime_phase_median", "planner", "lift.retime_phase_ms.median", 10.0, "ms", "<=",
           "retime per phase median (lift tasks at the defaults, 200 gridpoints: robust and torque-rate limited, "
           "every try of the rate-limited loop; its final dense verification counts as verify)"),
    Target("end_to_end_median", "planner", "lift.total_ms.median", 50.0, "ms", "<=",
           "end to end median (solve_lift)", cpu_key="lift.cpu_ms.median"),
    Target("interactive_lift_median", "planner", "lift.total_ms.median", 12.0, "ms", "<=",
           "interactive speed: the default solve_lift (robust, torque-rate limited) in the empty world, median, the "
           "same dense verification as every lift", cpu_key="lift.cpu_ms.median"),
    Target("interactive_retime_phase_median", "planner", "lift.retime_phase_ms.median", 3.0, "ms", "<=",
           "interactive speed: the rate-limited retime per phase, median (as retime_phase_median)"),
    Target("duration_vs_fine_median", "planner", "toppra.duration_diff_pct.median", 1.0, "%", "<=",
           "duration at 200 vs 800 gridpoints, median"),
    Target("duration_vs_fine_max", "planner", "toppra.duration_diff_pct.max", 1.0, "%", "<=",
           "duration at 200 vs 800 gridpoints, max"),
    Target("sweep_plans_per_s", "throughput", "executor_{jobs}_workers.plans_per_s", 40.0, "plans/s", ">=",
           "sweep throughput on all cores (every run counted, worker start-up included)",
           baseline=Baseline("executor_1_worker.plans_per_s", "1 worker")),
    Target("execution_wall_4s", "execution", "wall_time.median_s", 2.0, "s", "<=",
           "wall time of executing a 4 s lift at 1 kHz control in MuJoCo (median)"),
    Target("capability_map_wall", "capability", "map_wall_s.jobs_2", 10.0, "s", "<=",
           "wall time of the certified capability map, 1 mm over 0-1.1 m, three settings, 2 worker processes",
           baseline=Baseline("bisection_estimate_s", "bisection on the payload with the certified grasp test")),
    Target("robust_rate_cost", "robust", "cost_pct_median.robust_rate", 15.0, "%", "<=",
           "duration of robust + torque-rate limited lifts against the nominal time-optimal ones (median)"),
    Target("robust_rate_retime", "robust", "retime_ms.robust_rate.median", 10.0, "ms", "<=",
           "retime time per phase with the torque-rate limit (median; every attempt, the averaging and the final "
           "dense verification incl. the between-samples bounds)",
           baseline=Baseline("retime_ms.nominal.median", "nominal retime (TOPP-RA alone), same lifts"),
           cpu_key="retime_cpu_ms.robust_rate.median"),
    Target("rate_optimal_gap_max", "rate_optimal", "gap_pct_max.optimal", 2.0, "%", "<=",
           "torque-rate limited phases (default method) against the third-order time optimum under the same "
           "constraints (IPOPT reference), largest gap over the default lifts and two scene lifts",
           baseline=Baseline("gap_pct_max.smooth", "the smoothed method")),
    Target("rate_optimal_retime", "rate_optimal", "retime_ms.optimal.median", 10.0, "ms", "<=",
           "retime time per phase of the default (near-optimal) rate-limited method, median over the phases of "
           "each phase's median over repeated solves (every TOPP-RA run, the linear programs, the final dense "
           "verification)",
           baseline=Baseline("retime_ms.smooth.median", "the smoothed method, same phases")),
    Target("rate_optimal_retime_loop", "rate_optimal", "retime_ms_before_verify.optimal.median", 10.0, "ms", "<=",
           "the same without the final dense verification (counted as verify, as in the planner benchmark's "
           "'retime per phase', the measure of the 8.7 ms the smoothed method took when this target was set)",
           baseline=Baseline("retime_ms_before_verify.smooth.median", "the smoothed method, same phases")),
    Target("collision_callback_us", "collision", "single.kernel_callback_us", 10.0, "us", "<=",
           "single-state collision check in an OMPL validity callback, 5 obstacles (in-bin scene, payload held)"),
    Target("scene_lift_median", "scene_lift", "wall_ms.scene.median", 60.0, "ms", "<=",
           "lift from the floor in a scene end to end (solve_lift in the in-bin scene: grasp, certified scene "
           "planning of every phase, retiming, dense verification incl. the collision re-check), median",
           baseline=Baseline("wall_ms.baseline.median", "the same lift in the empty world"),
           cpu_key="cpu_ms.scene.median"),
    Target("interactive_pick_place_median", "commits", "tasks.place-table pick and place.this.median_ms", 40.0, "ms",
           "<=", "interactive speed: the place-table pick and place (solve_lift with its place target), median in "
           "this tree (python -m benchmarks commits)",
           baseline=Baseline("tasks.place-table pick and place.base.median_ms", "the same task on the base commit")),
    Target("interactive_scene_lift_median", "scene_lift", "wall_ms.scene.median", 20.0, "ms", "<=",
           "interactive speed: the scene lift end to end (as scene_lift_median), median",
           baseline=Baseline("wall_ms.baseline.median", "the same lift in the empty world"),
           cpu_key="cpu_ms.scene.median"),
    *(Target(f"interactive_scene_plan_{fam.replace('-', '_')}_{stat}", "scene_plan",
             f"families.{fam}.max_over_planners.wall_ms.{stat}", limit, "ms", "<=",
             f"interactive speed: plan time per motion phase, {stat} (scene family {fam}; as scene_plan_"
             f"{fam.replace('-', '_')}_{stat}), the worst of RRTConnect, KPIECE1 and BKPIECE1",
             cpu_key=f"families.{fam}.max_over_planners.cpu_ms.{stat}")
      for fam in ("in-bin", "under-table") for stat, limit in (("median", 2.0), ("p95", 5.0))),
    *(Target(f"scene_plan_{fam.replace('-', '_')}_{stat}", "scene_plan",
             f"families.{fam}.max_over_planners.wall_ms.{stat}", limit, "ms", "<=",
             f"plan time per motion phase, {stat} (scene family {fam}, lifts at the scenes sweep's parameters, "
             "payloads 0/5/10 kg, allow_direct=False: certified OMPL plan, simplification, smoothing and spline "
             "certificate), the worst of RRTConnect, KPIECE1 and BKPIECE1",
             cpu_key=f"families.{fam}.max_over_planners.cpu_ms.{stat}")
      for fam in ("in-bin", "under-table") for stat, limit in (("median", 10.0), ("p95", 50.0))),
    *(Target(f"startup_{name}", "startup", f"commands.{name}.median_s", limit, "s", "<=",
             f"wall time of `{command}` in a fresh process on this 2-core machine (median; Python start-up, imports, "
             f"{what})", baseline=Baseline("commands.baseline.median_s", 'python -c "import torso_planner"'),
             cpu_key=f"commands.{name}.cpu_median_s")
      for name, limit, command, what in (
          ("help", 0.1, "torso --help", "the parser"),
          ("check", 0.2, "torso check FILE", "the dense re-verification of an empty-world lift with its sidecar"),
          ("lift_no_figures", 0.3, "torso lift --object-distance-m 0.5 --payload-kg 10 --out DIR --no-figures",
           "the lift's planning, retiming, verification and CSV/JSON"),
          ("lift_figures", 0.5, "torso lift --object-distance-m 0.5 --payload-kg 10 --out DIR",
           "the lift with its three figures and view.html"))),
    Target("capability_default_map_wall", "capability", "cli.default.map_s", 5.0, "s", "<=",
           "torso capability with its default flags (every usable CPU): the certified map, 1 mm over 0-1.1 m, three "
           "settings", baseline=Baseline("cli.jobs_1.map_s", "the same command with --jobs 1")),
    Target("capability_default_total_wall", "capability", "cli.default.total_s", 10.0, "s", "<=",
           "torso capability with its default flags: the map and its planned confirmations (every 50 mm)",
           baseline=Baseline("cli.jobs_1.total_s", "the same command with --jobs 1")),
    Target("sweep_speedup_vs_serial", "throughput", "default_sweep_full.speedup_all_cores_vs_serial", 1.8, "x", ">=",
           "the default sweep (torso bench default, 3400 runs; python -m benchmarks throughput --full) on all cores "
           "against the serial in-process loop of solve_lift in the same run (worker start-up, records and the "
           "fsynced store included)"),
    Target("default_sweep_wall_all_cores", "throughput", "default_sweep_full.executor_{jobs}_workers.wall_s", 40.0, "s",
           "<=", "wall time of the default sweep's 3400 runs on all cores (run_local into a fresh store, worker "
           "start-up included; no tables, logs or figures): python -m benchmarks throughput --full",
           baseline=Baseline("default_sweep_full.serial_in_process.wall_s", "serial in-process loop")),
    Target("default_sweep_wall", "sweep", "session_wall_s", 300.0, "s", "<",
           "wall time of the full default sweep (torso bench default, from scratch); not checked by a benchmark: "
           "read it from that sweep's summary.json"),
)
"""Every target, grouped by benchmark."""

_BY_NAME = {t.name: t for t in TARGETS}
if len(_BY_NAME) != len(TARGETS):   # pragma: no cover - a programming error, caught at import
    raise ValueError("duplicate target names")


def target(name: str) -> Target:
    """The target called ``name`` (KeyError naming the known ones otherwise)."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"no target {name!r}; known: {', '.join(_BY_NAME)}") from None


def targets_of(benchmark: str) -> tuple[Target, ...]:
    """The targets of one benchmark, in ``TARGETS`` order."""
    return tuple(t for t in TARGETS if t.benchmark == benchmark)


def verdicts(benchmark: str, result: dict) -> dict:
    """``{name: Target.verdict(result)}`` for every target of ``benchmark``."""
    return {t.name: t.verdict(result) for t in targets_of(benchmark)}


def verdict_lines(benchmark: str, result: dict) -> list[str]:
    """Markdown bullet lines of ``result["targets"]`` (``verdicts``' output): value, CPU value, limit,
    PASS / MISS and the description; one line saying so when ``benchmark`` has no target."""
    found = result.get("targets") or {}
    if not found:
        return [f"- no target registered for {benchmark!r} in benchmarks.targets"]
    def cpu(v):      # a target without a CPU figure says nothing of it
        return "" if math.isnan(v["cpu_value"]) else f" (CPU {v['cpu_value']:.1f})"

    return [f"- target {name}: {v['value']:.1f} {v['unit']}{cpu(v)}, limit {v['limit']:g}: "
            f"{'PASS' if v['pass'] else 'MISS'} ({v['description']})" for name, v in found.items()]
