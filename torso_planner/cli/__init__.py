"""The ``torso`` command line: one package, one entry point (``torso_planner.cli.main:main``), one error policy.

Each sub-command module defines ``register(subparsers)``, which adds its parser and sets ``func``
(a callable taking the parsed args and returning the exit code). Errors: ``main`` turns every
``torso_planner.errors.TorsoError`` (bad input, unreadable files) and ``OSError`` into one line on
stderr and exit code 2; a sub-command returns 0 for success and 1 for an expected failure
(infeasible task, invalid trajectory, execution out of tolerance).

    workspace   feasibility: draw a load case's workspace (paper Fig. 3/4)
    lift, demo  planner: plan, retime and verify a lift from the floor
    check       planner: re-verify a trajectory file
    capability  planner: the largest liftable payload over object distances
    execute     execution: run a trajectory in MuJoCo
    control     control: the paper's boundary-repulsion experiments
    bench       benchmarks: sweeps
"""
