"""What a trajectory must tolerate, and the one rule that turns it into torque bounds.

A trajectory is *robust* for a task when, at every instant, for every payload m in the interval
[m_lo, m_hi] and every external force f at the TCP with |f| <= f_ext, the motor torques stay inside
the limits shrunk by the controller's headroom h:

    lo_i + h <= tau_i(q, qd, qdd; m) + (J^T f)_i <= hi_i - h,    i = 2, 3.

Exact and cheap (docs/model.md §5): the chest does not rotate in the sagittal plane, so tau_i is
affine in the payload mass for a given (q, qd, qdd) (inverse dynamics is linear in the inertial
parameters): the two ends of the interval are the worst cases, no sampling of masses. The
disturbance adds at most |J_i| f_ext (|J_2| = |p|, |J_3| = l3). So a robust trajectory keeps the
torques of the models at m_lo and m_hi inside [lo + d(q), hi - d(q)] with d_i(q) = h + |J_i(q)| f_ext.

The same numbers are the workspace margins (``torso_planner.Margins``): f_ext is
``force_margin_n`` and h is ``tau_margin_nm``, and the workspace of the lift load case is taken at
m_hi (the valid set shrinks as the payload grows). One meaning of "margin" from the grasp choice
to the retimer, ``verify`` and ``torso check``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.model.margins import Margins
from torso_planner.model.torque_shift import jacobian_norms_m, torque_shift_nm
from torso_planner.model.torso import Torso
from torso_planner.validate import number

from torso_planner.errors import InvalidInputError

DEFAULT_PAYLOAD_TOLERANCE = 0.10
"""Default payload tolerance: +-10 % of the nominal payload (real payloads are known to about this)."""
DEFAULT_TORQUE_RATE_NM_S = 2000.0
"""Default torque-rate bound of robust lifts [N m/s] (docs/model.md §4: real drives cannot step torque;
the full +-230 N m range in 0.23 s; with it a 2 ms control delay and sensor noise do not saturate the
motors of the MuJoCo model at the payload interval's ends)."""


def default_torque_rate_nm_s(robust: bool, tau_margin_nm: float) -> float | None:
    """The torque-rate bound [N m/s] a task asks for with "default": ``DEFAULT_TORQUE_RATE_NM_S`` for a
    robust task with a torque margin, else none. An averaged (rate-limited) law needs torque headroom
    to leave a pose whose static torque sits at the limit: with no torque margin (the paper's exact
    region) the default is none."""
    return DEFAULT_TORQUE_RATE_NM_S if robust and tau_margin_nm > 0 else None


@dataclass(frozen=True)
class Robustness:
    """The payload interval, disturbance bound and headroom a trajectory must tolerate.

    Attributes:
        payload_lo_kg, payload_hi_kg: the payload interval [kg] (equal: a known payload).
        force_margin_n: bound on an external force at the TCP [N].
        headroom_nm: torque kept free on every motor limit for the feedback controller [N m].
    """

    payload_lo_kg: float
    payload_hi_kg: float
    force_margin_n: float = 0.0
    headroom_nm: float = 0.0

    def __post_init__(self):
        lo = number(self.payload_lo_kg, "payload_lo_kg", lo=0.0, unit="kg")
        hi = number(self.payload_hi_kg, "payload_hi_kg", lo=0.0, unit="kg")
        if lo > hi:
            raise InvalidInputError("payload_lo_kg", f"{lo:g} kg is above payload_hi_kg = {hi:g} kg")
        object.__setattr__(self, "payload_lo_kg", lo)
        object.__setattr__(self, "payload_hi_kg", hi)
        object.__setattr__(self, "force_margin_n", number(self.force_margin_n, "force_margin_n", lo=0.0, unit="N"))
        object.__setattr__(self, "headroom_nm", number(self.headroom_nm, "headroom_nm", lo=0.0, unit="N m"))

    @classmethod
    def nominal(cls, payload_kg: float) -> "Robustness":
        """A known payload, no disturbance, no headroom (the time-optimal trajectory of the model)."""
        return cls(payload_kg, payload_kg)

    @classmethod
    def of(cls, payload_kg: float, tolerance_kg: float, margins: Margins) -> "Robustness":
        """payload +- tolerance (clipped at 0), with the margins' force and torque margins."""
        tol = number(tolerance_kg, "payload_tolerance_kg", lo=0.0, unit="kg")
        return cls(max(0.0, payload_kg - tol), payload_kg + tol, margins.force_margin_n, margins.tau_margin_nm)

    @property
    def payload_ends_kg(self) -> tuple[float, ...]:
        """The payloads whose models bound every payload of the interval (one if the interval is a point)."""
        if self.payload_lo_kg == self.payload_hi_kg:
            return (self.payload_lo_kg,)
        return (self.payload_lo_kg, self.payload_hi_kg)

    def shift_nm(self, torso: Torso, q23) -> np.ndarray:
        """d_i(q) = headroom + |J_i(q)| f_ext [N m] (``torso_planner.model.torque_shift``): (N, 2) joint
        angles (q2, q3) [rad] -> (N, 2) (tau2, tau3)."""
        return torque_shift_nm(jacobian_norms_m(torso, q23), self.force_margin_n, self.headroom_nm)

    def shift_fn(self, torso: Torso):
        """``shift_nm`` as a callable on (N, 3) joint positions (q1, q2, q3), for the retimer; None if zero."""
        if self.force_margin_n == 0.0 and self.headroom_nm == 0.0:
            return None
        return lambda q: self.shift_nm(torso, np.asarray(q)[:, 1:3])

    def check_kwargs(self, nominal_payload_kg: float) -> dict:
        """The keyword arguments of ``torso_planner.verify.check.check_table`` that check a file against this robustness."""
        return {"payload_tolerance_kg": max(self.payload_hi_kg - nominal_payload_kg, 0.0),
                "force_margin_n": self.force_margin_n, "headroom_nm": self.headroom_nm}

    def describe(self) -> str:
        pay = (f"{self.payload_lo_kg:g} kg" if self.payload_lo_kg == self.payload_hi_kg
               else f"{self.payload_lo_kg:g}-{self.payload_hi_kg:g} kg")
        return f"payload {pay}, |f_ext| <= {self.force_margin_n:g} N, headroom {self.headroom_nm:g} N m"

    def as_dict(self) -> dict:
        return {"payload_lo_kg": self.payload_lo_kg, "payload_hi_kg": self.payload_hi_kg,
                "force_margin_n": self.force_margin_n, "headroom_nm": self.headroom_nm}
