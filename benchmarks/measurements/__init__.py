"""The planner benchmark's measurements, one module each (composed by ``benchmarks.bench_planner.run``).

* ``lifts``: ``solve_lift`` on the seeded tasks (per task and per phase: plan, retime, verify);
* ``ompl_plans``: OMPL RRTConnect (``allow_direct=False``) on the same phase problems;
* ``validity``: validity checks per second (OMPL ``si.isValid``, ``valid_xz`` loop, batch);
* ``segments``: motion-validator segments per second (pure Python, OMPL ``checkMotion``, batch);
* ``toppra_grid``: TOPP-RA retime time vs gridpoints, and durations vs a 4x finer grid;
* ``lift_profile``: cProfile of ``solve_lift`` on the reference task.

Each returns a JSON-ready dict (times in ms unless a key ends in ``_s``).
"""
