"""The repulsive potential of eq. (24): cubic in the distance, zero beyond ``d_start``.

    V(d) = -f_max / (3 d_start^2) (d - d_start)^3     for d <= d_start,   0 otherwise   [J]
    F(d) = -dV/dd = f_max / d_start^2 (d - d_start)^2                                    [N]
    K(d) = dF/d(-d) = d^2V/dd^2 = 2 f_max / d_start^2 (d_start - d)                      [N/m]

F is the magnitude of the force pushing away from the boundary (along the inward normal), K the
stiffness of the potential along that normal. With f_max = 50 N and d_start = 0.1 m:
F(0) = 50 N, K(0) = 1000 N/m (paper Sec. III-A).

Beyond the boundary (d < 0). Eq. (24) is written for every d <= d_start, so the cubic is kept for
d < 0: force and stiffness keep growing and push back (a penalty). Design choice, against
saturating at f_max for d <= 0: with saturation any push larger than f_max drives the TCP through
the boundary without bound; with the cubic a steady push F_push along the normal is held at the
static depth d* = d_start (1 - sqrt(F_push / f_max)) (inside for F_push < f_max, 1.8 cm outside
for 70 N at the paper's parameters). So that no evaluation can command an unbounded force, the
growth stops at d = -d_start: for d < -d_start the force is held at F(-d_start) = 4 f_max, the
stiffness is 0 and the energy continues linearly (V stays C^1). ``cap_factor`` documents that.

``JointLimitPotential`` is the same shape on a joint coordinate (torque in N m, stiffness in
N m/rad); the controller uses it as the paper's "additional singularity avoidance" on q3.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.validate import finite_scalar
from torso_planner.errors import InvalidInputError


CAP_FACTOR = 4.0
"""F(d) is held at F(-d_start) = CAP_FACTOR f_max for d < -d_start (see the module docstring)."""


def _cubic(d, peak: float, start: float):
    d = np.asarray(d, dtype=float)
    gap = np.minimum(d - start, 0.0)            # <= 0 inside the field, 0 beyond start
    deep = np.minimum(d + start, 0.0)           # < 0 only beyond -start (past the cap)
    gap = np.maximum(gap, -2.0 * start)         # the cubic stops at d = -start
    energy = -peak / (3.0 * start ** 2) * gap ** 3
    force = peak / start ** 2 * gap ** 2
    energy = energy - force * deep              # linear continuation beyond the cap (C^1)
    stiffness = np.where(deep < 0.0, 0.0, -2.0 * peak / start ** 2 * gap)
    return energy, force, stiffness


@dataclass(frozen=True)
class CubicPotential:
    """Eq. (24) on a Cartesian distance.

    Attributes:
        f_max_n: force at d = 0 [N], > 0.
        d_start_m: distance where the field starts [m], > 0.
    Methods take a distance () or (N,) [m] and return the same shape.
    """

    f_max_n: float = 50.0
    d_start_m: float = 0.1

    def __post_init__(self):
        object.__setattr__(self, "f_max_n", finite_scalar(self.f_max_n, "f_max_n", positive=True))
        object.__setattr__(self, "d_start_m", finite_scalar(self.d_start_m, "d_start_m", positive=True))

    def energy_j(self, d_m):
        """V(d) [J]."""
        return _cubic(d_m, self.f_max_n, self.d_start_m)[0]

    def force_n(self, d_m):
        """Repulsive force magnitude F(d) = -dV/dd [N] (>= 0)."""
        return _cubic(d_m, self.f_max_n, self.d_start_m)[1]

    def stiffness_n_m(self, d_m):
        """Stiffness K(d) = d^2 V / dd^2 [N/m] (>= 0)."""
        return _cubic(d_m, self.f_max_n, self.d_start_m)[2]

    @property
    def max_stiffness_n_m(self) -> float:
        """K(0) = 2 f_max / d_start [N/m] (the paper's "maximum stiffness", at the boundary)."""
        return 2.0 * self.f_max_n / self.d_start_m

    def force_stiffness(self, d_m: float) -> tuple[float, float]:
        """(F(d) [N], K(d) [N/m]) for one plain-float distance: the same values as ``force_n`` /
        ``stiffness_n_m`` without numpy (the 1 kHz loop calls it ~20 times per step)."""
        start, peak = self.d_start_m, self.f_max_n
        gap = min(max(d_m - start, -2.0 * start), 0.0)
        return peak / start ** 2 * gap * gap, (0.0 if d_m < -start else -2.0 * peak / start ** 2 * gap)

    @property
    def cap_force_n(self) -> float:
        """The largest force, F(-d_start) = 4 f_max [N]."""
        return CAP_FACTOR * self.f_max_n

    def static_depth_m(self, push_n):
        """d* with F(d*) = push_n: where a steady push along the normal is held [m] (negative: outside).

        ``push_n`` () or (N,) [N], 0 <= push_n <= cap_force_n.
        """
        push = np.asarray(push_n, dtype=float)
        return self.d_start_m * (1.0 - np.sqrt(push / self.f_max_n))


@dataclass(frozen=True)
class JointLimitPotential:
    """Eq. (24) on a joint-space distance ``q_index - lower_rad`` (singularity / joint-limit avoidance).

    Attributes:
        index: joint index in the reduced coordinates (q1, q2, q3): 2 is q3.
        lower_rad: the joint value the field repels from [rad] (0 for the stretched singularity).
        tau_max_nm: torque at the lower value [N m].
        start_rad: extent of the field [rad].
    """

    index: int = 2
    lower_rad: float = 0.0
    tau_max_nm: float = 30.0
    start_rad: float = float(np.radians(20.0))

    def __post_init__(self):
        if self.index not in (0, 1, 2):
            raise InvalidInputError("index", f"must be 0, 1 or 2 (q1, q2, q3), got {self.index!r}")
        finite_scalar(self.lower_rad, "lower_rad")
        object.__setattr__(self, "tau_max_nm", finite_scalar(self.tau_max_nm, "tau_max_nm", positive=True))
        object.__setattr__(self, "start_rad", finite_scalar(self.start_rad, "start_rad", positive=True))

    def evaluate(self, q_rad):
        """(energy [J], torque [N m] along +q_index, stiffness [N m/rad]) for joint value(s) ``q_rad``."""
        return _cubic(np.asarray(q_rad, dtype=float) - self.lower_rad, self.tau_max_nm, self.start_rad)
