"""The trajectory of a run: one row per tick per robot and per moving obstacle, and its CSV file.

:data:`TRAJECTORY_COLUMNS` is the one definition of trajectory.csv's columns (the world writes
them, the map and the replay read and write them). Floats are written as ``%.6f``, so the same
rows always give a byte-identical file; a missing value is an empty cell.

    rec = TrajectoryRecorder(); rec.robot(0, 0.0, "amr1", pose, 0.3, 0.0, None, 0.5, "running")
    write_trajectory_csv(rec.rows, "runs/t1/trajectory.csv")
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, TextIO

import numpy as np

__all__ = ["TRAJECTORY_COLUMNS", "TrajectoryRecorder", "read_trajectory", "write_trajectory_csv"]

TRAJECTORY_COLUMNS = (
    "tick", "t", "kind", "id", "x", "y", "theta", "v", "omega", "cmd_v", "cmd_omega",
    "subgoal_x", "subgoal_y", "clearance", "status",
)  # fmt: skip


class TrajectoryRecorder:
    """Collects trajectory rows as the world steps; with :meth:`stream_to`, also writes each row
    to a CSV file as it comes, line-buffered, so a killed process leaves the trajectory so far."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []
        self._writer: Any = None

    def stream_to(self, fh: TextIO) -> None:
        """Write the header and the rows so far to ``fh``, then every new row."""
        self._writer = csv.writer(fh, lineterminator="\n")
        self._writer.writerow(TRAJECTORY_COLUMNS)
        for row in self.rows:
            self._write(row)

    def _write(self, row: dict[str, Any]) -> None:
        self._writer.writerow([_fmt(row.get(c, "")) for c in TRAJECTORY_COLUMNS])

    def _add(self, row: dict[str, Any]) -> None:
        self.rows.append(row)
        if self._writer is not None:
            self._write(row)

    def robot(self, tick: int, t: float, robot_id: str, pose: Sequence[float], v: float, omega: float,
              command: tuple[float, float, tuple[float, float] | None] | None, clearance: float,
              status: str) -> None:
        """A robot at ``tick``: pose [m, m, rad], speed and turn rate applied, the command of the
        tick that led here ``(v, omega, subgoal)`` (None at tick 0 or once stopped)."""
        cmd_v, cmd_w, sub = command if command is not None else ("", "", None)
        self._add({
            "tick": tick, "t": t, "kind": "robot", "id": robot_id, "x": pose[0], "y": pose[1], "theta": pose[2],
            "v": v, "omega": omega, "cmd_v": cmd_v, "cmd_omega": cmd_w,
            "subgoal_x": "" if sub is None else sub[0], "subgoal_y": "" if sub is None else sub[1],
            "clearance": clearance, "status": status,
        })  # fmt: skip

    def obstacle(self, tick: int, t: float, obstacle_id: str, x: float, y: float, vx: float, vy: float) -> None:
        """A moving obstacle at ``tick``: position [m] and velocity [m/s]."""
        self._add({
            "tick": tick, "t": t, "kind": "obstacle", "id": obstacle_id, "x": x, "y": y,
            "theta": math.atan2(vy, vx), "v": math.hypot(vx, vy), "omega": 0.0,
            "cmd_v": "", "cmd_omega": "", "subgoal_x": "", "subgoal_y": "", "clearance": "", "status": "",
        })  # fmt: skip


def _fmt(value: object) -> str:
    if isinstance(value, bool) or value is None:
        return "" if value is None else str(value)
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return "%.6f" % float(value)  # noqa: UP031 - fixed format is the point
    return str(value)


def write_trajectory_csv(rows: Iterable[Mapping[str, Any]], path: str | os.PathLike) -> None:
    """Write trajectory rows with :data:`TRAJECTORY_COLUMNS` (missing columns empty)."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(TRAJECTORY_COLUMNS)
        for row in rows:
            writer.writerow([_fmt(row.get(c, "")) for c in TRAJECTORY_COLUMNS])


def read_trajectory(path: str | os.PathLike) -> list[dict[str, str]]:
    """Rows of a trajectory.csv as dicts of strings."""
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))
