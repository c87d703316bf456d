"""Load-dependent safety margins (docs/model.md §2).

A state is valid with margins when, for every load F' in the disc |F' - F| <= rho with
``rho = mass_kg * accel_margin_m_s2 + force_margin_n`` (mass of the load case, so it grows with
the payload), the torques -J^T F' stay inside ``[tau_min + tau_margin, tau_max - tau_margin]``;
its Cartesian clearance to every kinematic boundary (Table II arcs) is at least
``clearance_margin_m``; and q3 >= ``q3_min_deg`` (away from the stretched singularity q3 = 0).

Because -J^T F' is linear in F', the worst case over the disc is analytic: tau_i shifts by
``|J_i| * rho`` with |J_1| = |p| (column 1 of J is (z, -x)) and |J_2| = l3.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from torso_planner.validate import finite_scalar, numbers_table
from torso_planner.errors import InvalidInputError, UnknownNameError
from torso_planner.model.load import Load


@dataclass(frozen=True)
class Margins:
    """Safety margins; all zero (``Margins.none()``) gives exactly the paper's region.

    Defaults (documented choices of this project, docs/model.md §2; they cost payload: at +-230 N m
    and the default reach model, lifts with them succeed up to about 15 kg, while ``Margins.none()``
    keeps the paper's 20 kg possible):
        accel_margin_m_s2 = 0.2: TCP acceleration the planner keeps headroom for [m/s^2].
        force_margin_n = 5.0: bound on unmodelled external force at the TCP [N].
        tau_margin_nm = 5.0: torque headroom on every motor limit [N m], kept free for the feedback
            controller (docs/model.md §2).
        clearance_margin_m = 0.005: distance kept from the Table II arcs [m].
        q3_min_deg = 5.0: singularity margin, q3 >= 5 deg [deg].
    """

    accel_margin_m_s2: float = 0.2
    force_margin_n: float = 5.0
    tau_margin_nm: float = 5.0
    clearance_margin_m: float = 0.005
    q3_min_deg: float = 5.0

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, finite_scalar(getattr(self, f.name), f.name, nonnegative=True))
        if self.q3_min_deg >= 180.0:
            raise InvalidInputError("q3_min_deg", f"must be below 180 deg, got {self.q3_min_deg:g}")

    @classmethod
    def none(cls) -> "Margins":
        """All margins zero: the valid set is exactly the paper's kinematic x dynamic workspace."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0)

    @classmethod
    def default(cls) -> "Margins":
        return cls()

    @classmethod
    def named(cls, name: str) -> "Margins":
        """``"default"`` or ``"none"`` (used by the CLI and sweep files)."""
        table = {"default": cls.default, "none": cls.none}
        if name not in table:
            raise UnknownNameError("margins", name, table)
        return table[name]()

    @classmethod
    def from_dict(cls, d) -> "Margins":
        """Margins from a table of its fields (task files); unknown keys are refused by name."""
        return cls(**numbers_table(cls, d, "margins", lo=0.0))

    @property
    def q3_min_rad(self) -> float:
        return math.radians(self.q3_min_deg)

    def force_radius_n(self, load: Load) -> float:
        """Radius rho of the load disc for this load case [N] (grows with the load's mass)."""
        return load.mass_kg * self.accel_margin_m_s2 + self.force_margin_n

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}
