"""One source of truth for the upper body: the Torso's mass drives the workspace, the lift and Pinocchio."""
from dataclasses import replace

import numpy as np

from feasibility import Load, Torso, Workspace
from feasibility.dynamics import TorsoDynamics
from feasibility.torso import GRAVITY_M_S2


def test_a_heavier_upper_body_moves_the_workspace_torques_and_pinocchio_alike():
    torso = replace(Torso.justin(), upper_body_mass_kg=60.0)
    load = Load.carried(torso, 5.0)
    assert np.isclose(load.force_n, 65.0 * GRAVITY_M_S2) and np.isclose(load.mass_kg, 65.0)
    q = np.radians([[10.0, 40.0], [-30.0, 80.0], [45.0, 10.0]])
    tcp = torso.fk(q)
    tau_ws = Workspace(torso, load).torques(tcp)
    tau_pin = TorsoDynamics(torso, payload_kg=5.0).gravity(np.column_stack([np.zeros(3), q]))[:, 1:]
    assert np.allclose(tau_ws, tau_pin, atol=1e-9)
    # the default preset still gives the paper's 470 N
    assert np.isclose(Load.carried(Torso.justin()).force_n, 470.0)


def test_the_lift_uses_the_torsos_upper_body():
    from planner.lift import LiftTask, solve_lift
    from planner import models
    seen = []
    orig = models.workspace

    def spy(torso, load, tau, margins):
        seen.append((torso.upper_body_mass_kg, load.mass_kg))
        return orig(torso, load, tau, margins)
    models.workspace = spy
    try:
        solve_lift(LiftTask(payload_kg=3.0))
    finally:
        models.workspace = orig
    ub = Torso.justin().upper_body_mass_kg
    hi = LiftTask(payload_kg=3.0).robustness().payload_hi_kg          # the grasp holds for the interval's top
    assert hi > 3.0 and [m for _, m in seen] == [ub, ub + hi]
