"""Reproducible benchmarks of the project; run ``python -m benchmarks NAME``.

Each benchmark module has ``run(...) -> dict`` (the figures) and ``main(argv) -> int`` (the CLI:
prints a table, writes JSON and Markdown to ``--out``, default ``out/bench/``).

Layout (one concept per module):

* CLI: ``__main__`` (``python -m benchmarks NAME``), ``torso_planner.cli.bench`` (``torso bench``), ``sweep_cli``.
* Benchmarks: ``bench_feasibility``, ``bench_planner`` (composes ``measurements/``: ``lifts``,
  ``ompl_plans``, ``validity``, ``segments``, ``toppra_grid``, ``lift_profile``), ``bench_throughput``,
  ``summary`` (the headline table).
* Shared by them: ``targets`` (every performance target), ``bench_tasks`` (the planner benchmark's
  seeded tasks), ``planner_report`` (its Markdown), ``stats``, ``clock``, ``provenance``.
* Sweeps: ``sweep`` (the spec -> runs), ``sweep_limits`` (bounds), ``sweep_records`` (a run's
  record), ``sweep_worker`` (the worker protocol), ``sweep_run`` (the one store loop),
  ``sweep_local`` / ``sweep_dask`` (executors), ``sweep_progress``, ``sweep_store`` (``runs.jsonl``,
  ``runs.csv``), ``sweep_lock`` (one writer per output directory), ``sweep_outputs`` (the output
  directory's files), ``ompl_log`` (OMPL benchmark logs -> SQLite), ``sweep_plots`` (figures).
"""
