"""The load at the TCP (paper eq. 4): magnitude, direction and the mass behind it."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from torso_planner.validate import finite_scalar
from torso_planner.errors import InvalidInputError
from torso_planner.model.torso import GRAVITY_M_S2, Torso

UPPER_BODY_FORCE_N = Torso.preset("justin").upper_body_mass_kg * GRAVITY_M_S2
"""Justin's weight of chest, arms and head at the TCP [N] (470 N, paper Sec. III-A; read from the
shipped justin.toml). Another robot's is ``Load.carried(torso)``."""
MAX_FORCE_N = 1e6
"""Largest load magnitude accepted [N] (about 100 t; far beyond any torso, and every torque stays finite)."""


@dataclass(frozen=True)
class Load:
    """A static load case F = force_n * (cos alpha, -sin alpha) at the TCP (eq. 4).

    Attributes:
        force_n: F_load >= 0 [N].
        alpha_deg: direction about the y axis [deg]; 90 deg is straight down (gravity).
        mass_kg: mass that moves with the TCP for this load case [kg]; it scales the
            acceleration margin. ``None`` means ``force_n / g`` (a pure weight).
        payload_kg: the part of the mass that is a carried payload [kg] (for reporting).
    """

    force_n: float
    alpha_deg: float = 90.0
    mass_kg: float | None = None
    payload_kg: float = 0.0

    def __post_init__(self):
        f = finite_scalar(self.force_n, "force_n")
        if f < 0.0:
            raise InvalidInputError("force_n", f"must be >= 0 (use alpha_deg for the direction), got {f:g} N")
        if f > MAX_FORCE_N:
            raise InvalidInputError("force_n", f"must be at most {MAX_FORCE_N:g} N, got {f:g} N")
        object.__setattr__(self, "force_n", f)
        object.__setattr__(self, "alpha_deg", finite_scalar(self.alpha_deg, "alpha_deg"))
        if self.mass_kg is None:
            object.__setattr__(self, "mass_kg", f / GRAVITY_M_S2)
        else:
            object.__setattr__(self, "mass_kg", finite_scalar(self.mass_kg, "mass_kg", nonnegative=True))
        object.__setattr__(self, "payload_kg", finite_scalar(self.payload_kg, "payload_kg", nonnegative=True))

    @classmethod
    def upper_body(cls, torso=None) -> "Load":
        """The upper body alone, straight down: ``torso``'s (None: Justin's 470 N, Sec. III-A)."""
        return cls.carried(Torso.preset("justin") if torso is None else torso)

    @classmethod
    def lift(cls, payload_kg: float, upper_body_force_n: float | None = None) -> "Load":
        """Upper body (None: Justin's 470 N) plus a payload of ``payload_kg`` [kg], straight down
        (e.g. 10 kg -> 568 N). For another robot use ``Load.carried(torso, payload_kg)``."""
        m = finite_scalar(payload_kg, "payload_kg", nonnegative=True)
        ub = finite_scalar(UPPER_BODY_FORCE_N if upper_body_force_n is None else upper_body_force_n,
                           "upper_body_force_n", nonnegative=True)
        return cls(force_n=ub + m * GRAVITY_M_S2, alpha_deg=90.0,
                   mass_kg=ub / GRAVITY_M_S2 + m, payload_kg=m)

    @classmethod
    def carried(cls, torso, payload_kg: float = 0.0) -> "Load":
        """What ``torso`` carries at the TCP: its own upper body (``torso.upper_body_mass_kg``) plus
        ``payload_kg`` [kg], straight down. The one rule for the load case of a lift phase:
        approach = ``carried(torso)``, grasp and lift = ``carried(torso, payload_kg)``."""
        ub = finite_scalar(torso.upper_body_mass_kg, "upper_body_mass_kg", nonnegative=True)
        return cls.lift(payload_kg, upper_body_force_n=ub * GRAVITY_M_S2)

    @property
    def alpha_rad(self) -> float:
        return math.radians(self.alpha_deg)

    @property
    def force_vector(self) -> np.ndarray:
        """F = (F_x, F_z) [N], shape (2,) (eq. 4)."""
        a = self.alpha_rad
        return np.array([self.force_n * math.cos(a), -self.force_n * math.sin(a)])

    def describe(self) -> str:
        txt = f"F = {self.force_n:.0f} N at alpha = {self.alpha_deg:g} deg"
        return txt + (f" (payload {self.payload_kg:g} kg)" if self.payload_kg else "")
