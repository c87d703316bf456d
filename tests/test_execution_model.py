"""The MuJoCo model of the torso (torso_planner.execute.mjcf, torso_planner.execute.plant) against Pinocchio (torso_planner.model.dynamics)."""
import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from torso_planner.execute.mismatch import Friction
from torso_planner.execute.mjcf import build_mjcf
from torso_planner.execute.plant import TorsoPlant
from torso_planner.model.dynamics import TorsoDynamics


def _random_states(rng, n):
    q = np.column_stack([rng.uniform(-2.0, 3.0, n), rng.uniform(-1.5, 1.5, n), rng.uniform(0.1, 2.3, n)])
    return q, rng.normal(0.0, 1.5, (n, 3)), rng.normal(0.0, 20.0, (n, 3))



# ------------------------------------------------------------------ the model
@pytest.mark.parametrize("payload_kg", [0.0, 10.0, 25.0])
@pytest.mark.parametrize("torso_name", ["justin", "unequal", "heavy"])
def test_mjcf_gravity_and_inverse_dynamics_match_pinocchio(payload_kg, torso_name, justin, unequal_torso):
    torso = {"justin": justin, "unequal": unequal_torso, "heavy": replace(justin, upper_body_mass_kg=60.0)}[torso_name]
    plant = TorsoPlant(build_mjcf(torso, payload_kg=payload_kg))
    dyn = TorsoDynamics(torso, payload_kg)
    q, qd, qdd = _random_states(np.random.default_rng(7), 60)
    # the link bodies' 1e-6 kg (MuJoCo needs a mass on a body with a joint) is all that differs
    assert np.abs(plant.gravity(q) - dyn.gravity(q)).max() < 1e-4
    assert np.abs(plant.inverse_dynamics(q, qd, qdd) - dyn.inverse_dynamics(q, qd, qdd)).max() < 1e-4


def test_attaching_the_payload_by_body_mass_equals_building_with_it(justin):
    plant = TorsoPlant(build_mjcf(justin))
    plant.set_payload(12.5)
    q, qd, qdd = _random_states(np.random.default_rng(3), 20)
    assert np.abs(plant.inverse_dynamics(q, qd, qdd) - TorsoDynamics(justin, 12.5).inverse_dynamics(q, qd, qdd)).max() < 1e-4


def test_forward_dynamics_with_the_tendon_constraint_reproduces_pinocchio(justin):
    """The actuators apply Pinocchio's torques; the constrained MuJoCo model gives back the accelerations."""
    plant = TorsoPlant(build_mjcf(justin, payload_kg=10.0))
    dyn = TorsoDynamics(justin, 10.0)
    q, qd, qdd = _random_states(np.random.default_rng(11), 80)
    tau = dyn.inverse_dynamics(q, qd, 0.1 * qdd)
    inside = (np.abs(tau) < 229.0).all(axis=1)
    assert inside.sum() > 20
    for i in np.flatnonzero(inside):
        plant.reset(q[i], qd[i])
        plant.data.ctrl[:] = tau[i]
        mujoco.mj_forward(plant.model, plant.data)
        acc = plant.data.qacc
        assert np.abs(acc[:3] - 0.1 * qdd[i]).max() < 1e-4
        assert abs(acc[1] + acc[2] + acc[3]) < 1e-4       # the chest does not rotate


def test_mjcf_structure(justin):
    m = TorsoPlant(build_mjcf(justin, friction=Friction((1.0, 2.0, 3.0), 0.5), tau1_limit_nm=150.0)).model
    assert m.opt.timestep == 5e-4 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.ntendon == 1 and m.neq == 1 and m.eq_type[0] == mujoco.mjtEq.mjEQ_TENDON
    assert sorted(m.wrap_objid[:3].tolist()) == [1, 2, 3] and np.allclose(m.wrap_prm[:3], 1.0)
    assert m.nu == 3 and m.actuator_ctrllimited.all()
    assert np.allclose(m.actuator_ctrlrange, [[-150, 150], [-230, 230], [-230, 230]])
    assert np.allclose(m.dof_damping, [1.0, 2.0, 3.0, 0.0]) and np.allclose(m.dof_frictionloss, [0.5, 0.5, 0.5, 0.0])
    chest = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "chest")
    assert math.isclose(m.body_mass[chest], justin.upper_body_mass_kg) and np.allclose(m.body_inertia[chest], 1.5)
    asym = justin.with_tau_limits(((-200.0, 210.0), (-190.0, 180.0)))
    assert np.allclose(TorsoPlant(build_mjcf(asym)).ctrl_range, [[-210, 210], [-200, 210], [-190, 180]])
