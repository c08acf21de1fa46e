"""Unicycle integration and command clipping against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cell.geometry import unicycle_step, wrap_angle
from cell.scenario import RobotSpec
from world_sim.kinematics import clip_command


def _spec(max_accel: float | None = None) -> RobotSpec:
    return RobotSpec("r", (0.0, 0.0), 0.0, (1.0, 0.0), 0.3, math.radians(100), max_accel, 0.25)


def test_straight_line() -> None:
    pose = unicycle_step(np.array([1.0, 2.0, math.pi / 6]), 0.5, 0.0, 2.0)
    assert np.allclose(
        pose, [1.0 + math.cos(math.pi / 6), 2.0 + math.sin(math.pi / 6), math.pi / 6]
    )


def test_quarter_circle() -> None:
    # radius 2 m, quarter turn CCW from the origin facing +x ends at (2, 2) facing +y
    omega = 0.5  # [rad/s]
    dt = (math.pi / 2) / omega
    pose = unicycle_step(np.zeros(3), 2.0 * omega, omega, dt)
    assert np.allclose(pose, [2.0, 2.0, math.pi / 2], atol=1e-12)


def test_arc_in_many_steps_matches_one_step() -> None:
    pose = np.array([0.0, 0.0, 3.0])
    for _ in range(100):
        pose = unicycle_step(pose, 0.3, -0.7, 0.05)
    one = unicycle_step(np.array([0.0, 0.0, 3.0]), 0.3, -0.7, 5.0)
    assert np.allclose(pose, one, atol=1e-12)
    assert -math.pi < pose[2] <= math.pi


def test_wrap_angle() -> None:
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_clip_speed_and_turn_rate() -> None:
    assert clip_command(1.0, 10.0, 0.3, _spec(), 0.1) == (0.3, pytest.approx(math.radians(100)))
    assert clip_command(-0.2, -10.0, 0.0, _spec(), 0.1) == (0.0, pytest.approx(-math.radians(100)))
    assert clip_command(float("nan"), 0.1, 0.2, _spec(), 0.1) == (0.0, 0.0)
    assert clip_command(0.1, float("inf"), 0.2, _spec(), 0.1) == (0.0, 0.0)


def test_clip_acceleration() -> None:
    v, _ = clip_command(0.3, 0.0, 0.0, _spec(0.5), 0.1)
    assert v == pytest.approx(0.05)
    v, _ = clip_command(0.0, 0.0, 0.3, _spec(0.5), 0.1)
    assert v == pytest.approx(0.25)
    v, _ = clip_command(0.3, 0.0, 0.0, _spec(None), 0.1)
    assert v == 0.3
