"""Builders of planner views shared by the workcell planner tests (radius 0.25 m)."""

from __future__ import annotations

import math

from workcell_server.views import MoverView, RobotView


def robot(
    rid: str = "r1",
    x: float = 0.0,
    y: float = 0.0,
    theta: float = math.pi / 2,
    v: float = 0.3,
    omega: float = 0.0,
    goal: tuple[float, float] = (0.0, 7.0),
    t_s: float = 0.0,
    vmax: float = 0.3,
    wmax: float = math.radians(100.0),
    amax: float | None = 0.5,
) -> RobotView:
    return RobotView(id=rid, t_s=t_s, x=x, y=y, theta=theta, v=v, omega=omega, goal=goal, max_speed_mps=vmax,
                     max_turn_rate_radps=wmax, max_accel_mps2=amax, radius_m=0.25)


def mover(mid: str, x: float, y: float, vx: float, vy: float, t_s: float = 0.0) -> MoverView:
    return MoverView(id=mid, t_s=t_s, x=x, y=y, vx=vx, vy=vy, radius_m=0.25)
