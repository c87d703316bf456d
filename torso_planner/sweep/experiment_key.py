"""The OMPL experiment a sweep record belongs to: payload x margins x torque limit (x scene x place target).

``torso_planner.sweep.ompl_log`` writes one benchmark log per ``ExperimentKey``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class ExperimentKey:
    """What one OMPL experiment groups: payload x margin setting x torque limit (x scene label x
    place target in a sweep with scenes; both "" otherwise, and the name is as before they existed)."""

    payload_kg: float
    margins: str
    tau_limit_nm: float
    scene: str = ""
    place: str = ""

    @property
    def name(self) -> str:
        base = f"lift_{self.payload_kg:g}kg_{self.margins}_{self.tau_limit_nm:g}Nm"
        if self.scene:
            base += f"_{self.scene}" + (f"_place-{self.place}" if self.place else "")
        return re.sub(r"\s+", "_", base)        # the name is the last token of its log line: no spaces


def _text_field(record: dict, key: str) -> str:
    v = record.get(key, "")
    return v if isinstance(v, str) else ""


def experiment_key(record: dict) -> ExperimentKey:
    return ExperimentKey(float(record["payload_kg"]), str(record["margins"]), float(record["tau_limit_nm"]),
                         _text_field(record, "scene"), _text_field(record, "place"))
