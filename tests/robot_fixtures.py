"""A second, made-up torso (l2 != l3, asymmetric ranges and limits) and helpers to edit robot files."""
from __future__ import annotations

import tomllib
from pathlib import Path

from torso_planner.model.robot_file import dumps_robot, torso_from_dict
from torso_planner.model.shipped import shipped_path

MADE_UP_TOML = """\
# A made-up coupled torso for the tests: nothing about it is Justin's.
schema = 1
name = "made-up"
description = "test torso: l2 != l3, asymmetric ranges and limits"

[geometry]
l2_m = 0.34
l3_m = 0.26

[joints]
q1_range_deg = [-100.0, 150.0]
q2_range_deg = [-70.0, 95.0]
q3_range_deg = [2.0, 140.0]
q23_range_deg = [-5.0, 150.0]
speed_limits_deg_s = [80.0, 110.0, 95.0]

[coupling]
passive_joint = "q4"
q4_coefficients = [-1.0, -1.0]

[actuators]
tau2_limits_nm = [-215.0, 250.0]
tau3_limits_nm = [-190.0, 240.0]

[mass]
upper_body_weight_n = 400.0
upper_body_izz_kgm2 = 1.2

[reach]
hip_height_m = 0.84
shoulder_forward_m = 0.07
shoulder_up_m = 0.21
arm_reach_m = 0.8
hand_lateral_m = 0.12
grasp_height_m = 0.25

[stand]
q_deg = [-5.0, 25.0]
"""


def made_up_table() -> dict:
    return tomllib.loads(MADE_UP_TOML)


def write_made_up(tmp_path: Path, name: str = "made_up.toml") -> Path:
    p = Path(tmp_path) / name
    p.write_text(MADE_UP_TOML, encoding="utf-8")
    return p


def justin_table() -> dict:
    return tomllib.loads(shipped_path("justin").read_text(encoding="utf-8"))


def edited(table: dict, key: str, value) -> dict:
    """A deep copy of a robot-file table with ``key`` ("table.key" or "key") set to ``value``."""
    import copy
    d = copy.deepcopy(table)
    *tables, last = key.split(".")
    cur = d
    for t in tables:
        cur = cur[t]
    cur[last] = value
    return d


def write_table(path: Path, table: dict) -> Path:
    """Write a table as a robot file (via the project's writer, after checking it parses)."""
    path.write_text(dumps_robot(torso_from_dict(table)), encoding="utf-8")
    return path


def edit_file_copy(src_text: str, key: str, value_toml: str) -> str:
    """The text of a robot file with the one line ``key = ...`` replaced by ``key = value_toml``."""
    import re
    out, n = re.subn(rf"^{re.escape(key)} = .*$", f"{key} = {value_toml}", src_text, flags=re.M)
    assert n == 1, f"{key}: {n} lines"
    return out
