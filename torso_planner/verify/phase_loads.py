"""The payload each phase of a task carries, as ``torso check`` holds a file to it.

A task is an ordered list of phases. A motion phase carries one payload from its start to its end;
a load transfer (a dwell at rest where the weight moves between the hands and the world, or between
two loads) carries a payload that ramps monotonically from the previous phase's load to the next
one's. ``PhaseLoad`` records that for one phase; ``lift_phase_loads`` gives the loads of the lift
and pick-and-place phases (``approach`` and ``return`` empty-handed, ``grasp`` ramps up, ``release``
ramps down, every other phase the task's payload), and ``phase_loads_of_records`` reads the records
a general task's sidecar holds (``torso_planner.verify.sidecar``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from torso_planner.errors import InvalidInputError

UNLOADED_PHASES = ("approach", "return")
"""Lift phases without the payload."""
RAMP_UP_PHASES, RAMP_DOWN_PHASES = ("grasp",), ("release",)
"""Lift dwells where the payload ramps on (the grasp) and off (the release)."""


@dataclass(frozen=True)
class PhaseLoad:
    """The payload of one phase [kg]: ``from_kg`` at its start, ``to_kg`` at its end (equal for a
    motion; a load transfer ramps monotonically between them), and ``tolerance_kg``, the +- interval
    around the carried payload that the robust torque bounds hold for (applied where it is > 0)."""

    name: str
    from_kg: float
    to_kg: float
    tolerance_kg: float = 0.0

    @property
    def transfer(self) -> bool:
        """The payload may change within the phase (a dwell where the load moves over)."""
        return self.from_kg != self.to_kg

    @property
    def lo_kg(self) -> float:
        return min(self.from_kg, self.to_kg)

    @property
    def hi_kg(self) -> float:
        return max(self.from_kg, self.to_kg)

    @property
    def direction(self) -> int:
        """+1 when the payload ramps up, -1 down, 0 for a constant payload."""
        return int(np.sign(self.to_kg - self.from_kg))

    def as_dict(self) -> dict:
        return {"name": self.name, "payload_from_kg": self.from_kg, "payload_to_kg": self.to_kg,
                "payload_tolerance_kg": self.tolerance_kg}


def lift_phase_loads(phases, payload_kg: float, tolerance_kg: float = 0.0) -> tuple[PhaseLoad, ...]:
    """The ``PhaseLoad`` of each lift / pick-and-place phase name of ``phases`` for a task carrying ``payload_kg``."""
    m = float(payload_kg)
    out = []
    for name in phases:
        a, b = (0.0, 0.0) if name in UNLOADED_PHASES else (0.0, m) if name in RAMP_UP_PHASES else \
            (m, 0.0) if name in RAMP_DOWN_PHASES else (m, m)
        out.append(PhaseLoad(str(name), a, b, float(tolerance_kg)))
    return tuple(out)


def phase_loads_of_records(records, where: str = "phases") -> tuple[PhaseLoad, ...]:
    """``PhaseLoad`` s from their ``as_dict`` records (a general task's sidecar); InvalidInputError
    naming the record and key for anything else (names unique, payloads finite and >= 0)."""
    if not isinstance(records, list) or not records:
        raise InvalidInputError(where, f"expected a non-empty list of phase records, got {str(records)[:60]}")
    out, seen = [], set()
    for i, r in enumerate(records):
        if not isinstance(r, dict):
            raise InvalidInputError(f"{where}[{i}]", f"expected a phase record, got {str(r)[:60]}")
        name = r.get("name")
        if not isinstance(name, str) or not name or len(name) > 40 or name in seen:
            raise InvalidInputError(f"{where}[{i}].name", f"expected a unique phase name (1-40 characters), got {name!r}")
        seen.add(name)
        vals = []
        for key in ("payload_from_kg", "payload_to_kg", "payload_tolerance_kg"):
            v = r.get(key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or not 0.0 <= v <= 1000.0:
                raise InvalidInputError(f"{where}[{i}].{key}", f"expected a number in [0, 1000] kg, got {v!r}")
            vals.append(float(v))
        out.append(PhaseLoad(name, *vals))
    return tuple(out)


def row_expectation(phase_column: np.ndarray, loads) -> tuple[np.ndarray, ...]:
    """Per row of a table: (known (K,) bool: its phase is one of ``loads``, lo (K,), hi (K,) [kg]: the
    payload it may carry, direction (K,) int: the ramp's sign in a load transfer, tolerance (K,) [kg])."""
    by = {p.name: p for p in loads}
    k = len(phase_column)
    known = np.zeros(k, bool)
    lo, hi, tol = np.zeros(k), np.zeros(k), np.zeros(k)
    sign = np.zeros(k, int)
    for name, p in by.items():
        sel = phase_column == name
        known |= sel
        lo[sel], hi[sel], sign[sel], tol[sel] = p.lo_kg, p.hi_kg, p.direction, p.tolerance_kg
    return known, lo, hi, sign, tol
