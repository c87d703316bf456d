"""What the executed robot does differently from the planned model: the mismatch knobs, all seeded.

* ``payload_actual_kg``: the mass really attached at the grasp (default: the trajectory file's);
* ``Friction``: joint viscous [N m s/rad] and Coulomb [N m] friction on q1..q3 of the plant;
* ``SensorNoise``: zero-mean Gaussian noise on the measured q [rad] and dq [rad/s] (standard
  deviations), drawn from ``numpy.random.default_rng(seed)``, independent per joint and tick;
* ``delay_s``: a transport delay between measurement and applied torque (rounded to the physics step).

Every value is validated here (NaN, negative, out-of-range values raise ``InvalidInputError``
naming the argument), so the simulation and the CLI share one set of bounds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from torso_planner.validate import bounded_scalar, expect_type
from torso_planner.errors import InvalidInputError

MAX_VISCOUS_NMS_RAD = 1e4
"""Largest viscous friction coefficient accepted [N m s/rad]."""
MAX_COULOMB_NM = 1e3
"""Largest Coulomb friction torque accepted [N m]."""
MAX_NOISE_RAD = 0.5
"""Largest position-noise standard deviation accepted [rad]."""
MAX_NOISE_RAD_S = 50.0
"""Largest velocity-noise standard deviation accepted [rad/s]."""
MAX_DELAY_S = 0.1
"""Largest control delay accepted [s]."""
MAX_SEED = 2 ** 63 - 1
MAX_PAYLOAD_KG = 1000.0
"""Largest payload accepted [kg], attached or in a trajectory file: the planner's bound
(``torso_planner.verify.check_basis.MAX_PAYLOAD_KG``, which imports the whole checker; a test keeps the two
equal)."""


def _per_joint(value, argument: str, hi: float, unit: str) -> tuple[float, float, float]:
    """A scalar (all three joints) or three values (q1, q2, q3), each finite, >= 0 and <= hi."""
    if isinstance(value, (tuple, list)):
        if len(value) != 3:
            raise InvalidInputError(argument, f"expected one value or three (q1, q2, q3), got {len(value)}")
        return tuple(bounded_scalar(v, f"{argument}[{k}]", hi, unit) for k, v in enumerate(value))
    v = bounded_scalar(value, argument, hi, unit)
    return (v, v, v)


@dataclass(frozen=True)
class Friction:
    """Joint friction of the plant on q1, q2, q3 (q4, the passive tendon joint, is frictionless).

    Attributes:
        viscous_nms_rad: (3,) viscous coefficients [N m s/rad] (a scalar is broadcast).
        coulomb_nm: (3,) Coulomb (dry) friction torques [N m] (MuJoCo ``frictionloss``).
    """

    viscous_nms_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    coulomb_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, "viscous_nms_rad",
                           _per_joint(self.viscous_nms_rad, "friction_viscous_nms_rad", MAX_VISCOUS_NMS_RAD, "N m s/rad"))
        object.__setattr__(self, "coulomb_nm", _per_joint(self.coulomb_nm, "friction_coulomb_nm", MAX_COULOMB_NM, "N m"))


@dataclass(frozen=True)
class SensorNoise:
    """Gaussian measurement noise (standard deviations), the same for q1..q3.

    Attributes:
        q_rad: on the measured joint angles [rad].
        dq_rad_s: on the measured joint speeds [rad/s].
    """

    q_rad: float = 0.0
    dq_rad_s: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "q_rad", bounded_scalar(self.q_rad, "noise_q_rad", MAX_NOISE_RAD, "rad"))
        object.__setattr__(self, "dq_rad_s", bounded_scalar(self.dq_rad_s, "noise_dq_rad_s", MAX_NOISE_RAD_S, "rad/s"))


@dataclass(frozen=True)
class Mismatch:
    """All mismatch knobs of one execution.

    Attributes:
        payload_actual_kg: mass attached at the grasp [kg] (None: the trajectory's payload).
        friction: joint friction of the plant.
        noise: sensor noise.
        delay_s: measurement-to-torque delay [s], in [0, 0.1].
        seed: seed of the noise generator (an int >= 0).
    """

    payload_actual_kg: float | None = None
    friction: Friction = field(default_factory=Friction)
    noise: SensorNoise = field(default_factory=SensorNoise)
    delay_s: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if self.payload_actual_kg is not None:
            object.__setattr__(self, "payload_actual_kg",
                               bounded_scalar(self.payload_actual_kg, "payload_actual_kg", MAX_PAYLOAD_KG, "kg"))
        expect_type(self.friction, Friction, "friction")
        expect_type(self.noise, SensorNoise, "noise")
        object.__setattr__(self, "delay_s", bounded_scalar(self.delay_s, "delay_s", MAX_DELAY_S, "s"))
        s = self.seed
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= MAX_SEED:
            raise InvalidInputError("seed", f"expected an integer in [0, 2^63 - 1], got {s!r}")

    def delay_steps(self, timestep_s: float) -> int:
        """The delay in whole physics steps (rounded to the nearest)."""
        return int(math.floor(self.delay_s / timestep_s + 0.5))

    def to_dict(self) -> dict:
        return {"payload_actual_kg": self.payload_actual_kg,
                "friction_viscous_nms_rad": list(self.friction.viscous_nms_rad),
                "friction_coulomb_nm": list(self.friction.coulomb_nm),
                "noise_q_rad": self.noise.q_rad, "noise_dq_rad_s": self.noise.dq_rad_s,
                "delay_s": self.delay_s, "seed": self.seed}


__all__ = ["Friction", "SensorNoise", "Mismatch", "MAX_DELAY_S", "MAX_PAYLOAD_KG"]
