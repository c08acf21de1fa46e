"""Latency compensation: every report moved from its own time stamp to the time advice takes effect.

Robots follow the unicycle arc of their reported (v, omega) over their report age
(cell.geometry.arc_pose); movers keep their constant velocity. Both workcell planners (the paper's
search and the velocity-obstacle baseline) plan on this one prediction. Agents are stacked movers
first, then robots: arrays are (A,) with A = M + R, float64, SI units.

    pred = predict_agents(robot_views, mover_views, t_effect_s=12.3)
    robot_x_m = pred.x[pred.n_movers:]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cell.geometry import arc_pose
from workcell_server.views import MoverView, RobotView


@dataclass(frozen=True)
class Prediction:
    """All agents at t_effect_s, movers (rows 0..M-1) then robots (rows M..A-1), each (A,).

    A mover is a straight unicycle: heading atan2(vy, vx), speed |(vx, vy)|, omega 0.
    """

    ids: tuple[str, ...]  # agent ids, movers then robots
    n_movers: int  # M
    x: np.ndarray  # [m] position at t_effect_s
    y: np.ndarray  # [m]
    theta: np.ndarray  # [rad] heading CCW from +x
    v: np.ndarray  # [m/s] speed along the heading
    omega: np.ndarray  # [rad/s] turn rate
    vx: np.ndarray  # [m/s] velocity at t_effect_s
    vy: np.ndarray  # [m/s]
    radius_m: np.ndarray  # [m]
    age_s: np.ndarray  # [s] t_effect_s minus the agent's report stamp

    @property
    def robot_rows(self) -> np.ndarray:
        """(R,) agent rows of the robots, in input order."""
        return self.n_movers + np.arange(len(self.ids) - self.n_movers)


def _robots_at(robots: Sequence[RobotView], t_effect_s: float) -> tuple[np.ndarray, ...]:
    """(x, y, theta, v, omega, vx, vy, age), each (R,), of the robots moved along their arcs."""
    age = t_effect_s - np.array([r.t_s for r in robots], dtype=np.float64)
    v = np.array([r.v for r in robots], dtype=np.float64)
    w = np.array([r.omega for r in robots], dtype=np.float64)
    x, y, th = arc_pose(
        np.array([r.x for r in robots], dtype=np.float64),
        np.array([r.y for r in robots], dtype=np.float64),
        np.array([r.theta for r in robots], dtype=np.float64),
        v,
        w,
        age,
    )
    return x, y, th, v, w, v * np.cos(th), v * np.sin(th), age


def _movers_at(movers: Sequence[MoverView], t_effect_s: float) -> tuple[np.ndarray, ...]:
    """(x, y, vx, vy, age), each (M,), of the movers moved at constant velocity."""
    m_arr = np.array([[m.t_s, m.x, m.y, m.vx, m.vy] for m in movers], dtype=np.float64)
    m_arr = m_arr.reshape(len(movers), 5)
    age = t_effect_s - m_arr[:, 0]
    vx, vy = m_arr[:, 3], m_arr[:, 4]
    return m_arr[:, 1] + vx * age, m_arr[:, 2] + vy * age, vx, vy, age


def predict_agents(
    robots: Sequence[RobotView], movers: Sequence[MoverView], t_effect_s: float
) -> Prediction:
    """Move every robot and mover from its own stamp to ``t_effect_s`` [s].

    Raises:
        ValueError: if an id occurs twice across robots and movers.
    """
    ids = tuple([m.id for m in movers] + [r.id for r in robots])
    if len(set(ids)) != len(ids):
        raise ValueError("robot and mover ids must be unique across both sequences")
    r_x, r_y, r_th, r_v, r_w, r_vx, r_vy, r_age = _robots_at(robots, t_effect_s)
    m_x, m_y, m_vx, m_vy, m_age = _movers_at(movers, t_effect_s)
    return Prediction(
        ids=ids,
        n_movers=len(movers),
        x=np.concatenate([m_x, r_x]),
        y=np.concatenate([m_y, r_y]),
        theta=np.concatenate([np.arctan2(m_vy, m_vx), r_th]),
        v=np.concatenate([np.hypot(m_vx, m_vy), r_v]),
        omega=np.concatenate([np.zeros(len(movers)), r_w]),
        vx=np.concatenate([m_vx, r_vx]),
        vy=np.concatenate([m_vy, r_vy]),
        radius_m=np.array([m.radius_m for m in movers] + [r.radius_m for r in robots], dtype=np.float64),
        age_s=np.concatenate([m_age, r_age]),
    )
