"""Execute planned lifts in a physics engine: the MuJoCo model of the torso and its mismatch knobs.

* ``mjcf``: the MJCF generated from the same ``feasibility.Torso`` (tendon coupling as a fixed
  tendon + equality constraint, saturating ``motor`` actuators, implicitfast, 0.5 ms);
* ``plant``: the compiled MuJoCo model and state (the only ``mujoco`` user);
* ``mismatch``: payload, friction, noise, delay.
"""
from .mismatch import Friction, Mismatch, SensorNoise
from .mjcf import build_mjcf
from .plant import TorsoPlant

__all__ = ["build_mjcf", "TorsoPlant", "Friction", "SensorNoise", "Mismatch"]
