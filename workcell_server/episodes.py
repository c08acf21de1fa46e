"""Intervention episodes: subgoals sent to one robot, grouped while they keep coming.

Per robot, a subgoal less than (or exactly) EPISODE_GAP_S after the robot's previous one extends
its open episode; a longer gap starts a new episode. The workcell node groups the subgoals it sends
and deploy.replay groups the Subgoal messages of a recording with the same grouper, so both count
episodes the same way. Times are sim time [s].

    grouper = EpisodeGrouper()
    episode = grouper.add(t_s=3.2, robot_id="amr1", target_id="obs1", c_s=2.5)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

EPISODE_GAP_S = 1.0  # [s] subgoals closer than this in time belong to one intervention episode


@dataclass(frozen=True)
class Episode:
    """One intervention episode of one robot."""

    t_s: float  # [s] first subgoal
    t_end_s: float  # [s] latest subgoal
    robot_id: str
    obstacle_id: str | None  # target of the first subgoal
    c_s: float | None  # [s] C of that target at the first subgoal (None: not finite or unknown)
    obstacles: tuple[tuple[str, int], ...]  # (target id, subgoals against it), first seen first
    subgoals: int  # subgoals in the episode

    def as_dict(self, with_c: bool = True) -> dict[str, Any]:
        """The JSON form of workcell.json / summary.json (``with_c=False``: without ``c_s``)."""
        out: dict[str, Any] = {"t_s": self.t_s, "t_end_s": self.t_end_s, "robot_id": self.robot_id,
                               "obstacle_id": self.obstacle_id, "c_s": self.c_s,
                               "obstacles": dict(self.obstacles), "subgoals": self.subgoals}
        if not with_c:
            del out["c_s"]
        return out


def _count(obstacles: tuple[tuple[str, int], ...], target_id: str | None) -> tuple[tuple[str, int], ...]:
    """``obstacles`` with one more subgoal against ``target_id`` (unchanged when None or empty)."""
    if not target_id:
        return obstacles
    counts = dict(obstacles)
    counts[target_id] = counts.get(target_id, 0) + 1
    return tuple(counts.items())


class EpisodeGrouper:
    """Groups subgoals, added in time order, into episodes (see the module docstring)."""

    def __init__(self, gap_s: float = EPISODE_GAP_S) -> None:
        self.gap_s = gap_s
        self._episodes: list[Episode] = []
        self._open: dict[str, int] = {}  # robot id -> index of its open episode

    @property
    def episodes(self) -> list[Episode]:
        """Every episode so far, in order of their first subgoal."""
        return list(self._episodes)

    def add(self, t_s: float, robot_id: str, target_id: str | None, c_s: float | None = None) -> Episode:
        """Count one subgoal sent at ``t_s`` [s]; returns its episode (``subgoals == 1``: new).

        ``c_s`` [s] is the target's collision index, kept when the subgoal opens an episode.
        """
        i = self._open.get(robot_id)
        if i is None or t_s - self._episodes[i].t_end_s > self.gap_s:
            c = None if c_s is None or not math.isfinite(c_s) else float(c_s)
            ep = Episode(t_s=t_s, t_end_s=t_s, robot_id=robot_id, obstacle_id=target_id, c_s=c,
                         obstacles=_count((), target_id), subgoals=1)
            self._open[robot_id] = len(self._episodes)
            self._episodes.append(ep)
            return ep
        ep = self._episodes[i]
        ep = replace(ep, t_end_s=t_s, subgoals=ep.subgoals + 1, obstacles=_count(ep.obstacles, target_id))
        self._episodes[i] = ep
        return ep
