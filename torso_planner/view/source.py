"""What a view of a trajectory file draws from: the table, its sidecar and everything resolved from them.

The robot is the sidecar's recorded robot, else the robot its task names, else ``justin``; the
scene is the recorded scene table (None: the floor only); the margins are the sidecar's
``margins`` table (the defaults without one); the torque limits, the torque-rate limit and the
phase loads are the sidecar's. A file without a sidecar (an executed trajectory, a file of
another tool) is drawn with the default robot, the default margins, no scene and the robot's limits.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from torso_planner.errors import TorsoError, TrajectoryFileError
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso
from torso_planner.verify.sidecar import Sidecar, read_sidecar
from torso_planner.verify.table import TrajectoryTable
from torso_planner.world.scene import Scene


@dataclass(frozen=True)
class ViewSource:
    """A trajectory file and what it was planned with.

    Attributes:
        path: the CSV.
        table: its rows (K samples, ``TrajectoryTable``).
        sidecar: its validated sidecar, or None.
        torso: the robot.
        scene: the scene (``torso_planner.world.Scene``), or None (the floor only).
        margins: the workspace margins the task was planned with.
        tau_limits_nm: ((tau2_lo, tau2_hi), (tau3_lo, tau3_hi)) [N m].
        torque_rate_limit_nm_s: bound on |d tau/dt| [N m/s], or None.
        notes: what was assumed (no sidecar, default margins, ...).
    """

    path: Path
    table: TrajectoryTable
    sidecar: Sidecar | None
    torso: Torso
    scene: Scene | None
    margins: Margins
    tau_limits_nm: tuple
    torque_rate_limit_nm_s: float | None
    notes: tuple[str, ...] = ()

    @property
    def status(self) -> str:
        return "no sidecar" if self.sidecar is None else self.sidecar.status

    @property
    def phase_names(self) -> tuple[str, ...]:
        """The phases in the order they occur in the file."""
        seen: dict[str, None] = {}
        for p in self.table.phase:
            seen.setdefault(str(p), None)
        return tuple(seen)


def read_table(path) -> TrajectoryTable:
    """The validated table of a trajectory CSV; a directory or missing file is a ``TrajectoryFileError``."""
    path = Path(path)
    if not path.is_file():
        raise TrajectoryFileError(path, "no such file" if not path.exists() else "not a file")
    table = TrajectoryTable.read_csv(path)
    if len(table) == 0:
        raise TrajectoryFileError(path, "the file has no samples")
    return table


def load_source(csv_path) -> ViewSource:
    """Read ``csv_path`` and its sidecar and resolve the robot, scene, margins and limits."""
    path = Path(csv_path)
    table = read_table(path)
    side = read_sidecar(path)
    notes = []
    if side is None:
        notes.append("no sidecar: default robot justin, default margins, no scene")
        torso = Torso.preset("justin")
        return ViewSource(path, table, None, torso, None, Margins(), torso.tau_limits_nm, None, tuple(notes))
    try:
        torso = side.robot if side.robot is not None else Torso.load(side.torso)
    except TorsoError as exc:
        raise TrajectoryFileError(side.path, f"task.torso: {exc}") from None
    scene = side.scene if side.scene is not None else (side.scene_ref if isinstance(side.scene_ref, Scene) else None)
    return ViewSource(path, table, side, torso, scene, _margins(side.path, notes), side.tau_limits_nm,
                      side.torque_rate_limit_nm_s, tuple(notes))


def _margins(sidecar_path: Path, notes: list) -> Margins:
    """The sidecar's ``margins`` table (already known to be readable JSON), else the defaults."""
    d = json.loads(sidecar_path.read_text(encoding="utf-8")).get("margins")
    if d is None:
        notes.append("the sidecar records no margins: the default margins are drawn")
        return Margins()
    try:
        return Margins.from_dict(d)
    except TorsoError as exc:
        raise TrajectoryFileError(sidecar_path, f"margins: {exc}") from None
