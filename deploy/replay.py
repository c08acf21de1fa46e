"""Redraw a run's location map from its MCAP recording alone.

The trajectory is rebuilt from the messages: ``RobotState`` (robot poses per tick),
``ObstacleTracks`` (obstacle positions per tick) and ``VelocityCommand`` (the subgoal the agent
applied with its command for tick k, which shows on the pose of tick k + 1, as in
trajectory.csv); intervention episodes from ``Subgoal`` messages (grouped like the workcell
does); collisions from the first ``RobotState`` with status ``collision``.
The scenario comes from the recording's attachment.

    python -m deploy replay runs/t1/bus.mcap --out runs/t1-replay   # map.png, trajectory.csv
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from deploy.plot import draw_map
from deploy.record import Recording, read_recording
from protocol.messages import ObstacleTracks, RobotState, Subgoal, VelocityCommand
from workcell_server.episodes import EpisodeGrouper
from world_sim.recorder import write_trajectory_csv


def trajectory_from_recording(rec: Recording) -> list[dict[str, Any]]:
    """Rows like trajectory.csv's (tick, t, kind, id, x, y, theta, v, subgoal_x/_y, status)."""
    applied: dict[tuple[str, int], tuple[float, float]] = {}
    for _, m in rec.messages:
        if isinstance(m, VelocityCommand) and m.subgoal is not None:
            applied[(m.robot_id, m.tick + 1)] = m.subgoal
    rows: dict[tuple[int, str, str], dict[str, Any]] = {}
    for _, m in rec.messages:
        if isinstance(m, RobotState):
            sg = applied.get((m.robot_id, m.tick))
            rows[(m.tick, "robot", m.robot_id)] = {
                "tick": m.tick, "t": m.t_sim, "kind": "robot", "id": m.robot_id, "x": m.x, "y": m.y,
                "theta": m.theta, "v": m.v, "subgoal_x": "" if sg is None else sg[0],
                "subgoal_y": "" if sg is None else sg[1], "status": m.status}
        elif isinstance(m, ObstacleTracks):
            for oid, x, y, vx, vy in zip(m.ids, m.x, m.y, m.vx, m.vy, strict=True):
                rows[(m.tick, "obstacle", oid)] = {
                    "tick": m.tick, "t": m.t_sim, "kind": "obstacle", "id": oid, "x": x, "y": y,
                    "theta": math.atan2(vy, vx), "v": math.hypot(vx, vy), "subgoal_x": "",
                    "subgoal_y": "", "status": ""}
    order = {"robot": 0, "obstacle": 1}
    return [rows[k] for k in sorted(rows, key=lambda k: (k[0], order[k[1]]))]


def episodes_from_recording(rec: Recording) -> list[dict[str, Any]]:
    """Intervention episodes grouped by the workcell's EpisodeGrouper (start, end, subgoals per
    obstacle), in the JSON form of workcell.json without ``c_s``."""
    subgoals = sorted((m for _, m in rec.messages if isinstance(m, Subgoal)), key=lambda m: (m.t_sim, m.seq))
    grouper = EpisodeGrouper()
    for sg in subgoals:
        grouper.add(sg.t_sim, sg.robot_id, sg.target_id)
    return [ep.as_dict(with_c=False) for ep in grouper.episodes]


def collisions_from_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The first collision pose of each robot, with the nearest obstacle at that tick."""
    out, seen = [], set()
    for r in rows:
        if r["kind"] != "robot" or r["status"] != "collision" or r["id"] in seen:
            continue
        seen.add(r["id"])
        others = [o for o in rows if o["tick"] == r["tick"] and o["id"] != r["id"]]
        near = min(others, key=lambda o: math.dist((o["x"], o["y"]), (r["x"], r["y"])), default=None)
        out.append({"t": r["t"], "robot_id": r["id"], "other_id": near["id"] if near else None,
                    "x": r["x"], "y": r["y"]})
    return out


def replay(path: str | Path, out: str | Path) -> Path:
    """Write map.png and trajectory.csv for the recording at ``path`` into ``out``; returns the map."""
    rec = read_recording(path)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = trajectory_from_recording(rec)
    write_trajectory_csv(rows, out / "trajectory.csv")  # the run's columns; what a recording lacks is empty
    return draw_map(rec.scenario, rows, out / "map.png", collisions=collisions_from_rows(rows),
                    episodes=episodes_from_recording(rec),
                    title=f"{rec.scenario.name}: location map replayed from {Path(path).name}")
