"""Virtual subgoal geometry and config loading errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from workcell_server.config import WorkcellConfigError, load_workcell_config
from workcell_server.subgoal import virtual_subgoal


def test_straight_subgoal_is_lookahead_beyond_next_position() -> None:
    sg = virtual_subgoal(np.array([[0.0, 0.0]]), np.array([[0.0, 0.03]]),
                         np.array([math.pi / 2]), np.array([[0.0, 7.0]]), lookahead_m=1.0)
    assert np.allclose(sg, [[0.0, 1.03]])


def test_chord_and_heading_directions_differ_on_an_arc() -> None:
    p0, p1, th1 = np.zeros((1, 2)), np.array([[0.1, 0.1]]), np.array([math.pi / 2])
    goal = np.array([[10.0, 10.0]])
    chord = virtual_subgoal(p0, p1, th1, goal, 1.0, along_heading=False)
    tangent = virtual_subgoal(p0, p1, th1, goal, 1.0)
    s = math.sqrt(0.5)
    assert np.allclose(chord, [[0.1 + s, 0.1 + s]])
    assert np.allclose(tangent, [[0.1, 1.1]])


def test_subgoal_never_beyond_goal_distance() -> None:
    sg = virtual_subgoal(np.zeros((1, 2)), np.array([[0.0, 0.03]]), np.array([math.pi / 2]),
                         np.array([[0.0, 0.5]]), lookahead_m=1.5)
    assert np.allclose(sg, [[0.0, 0.5]])  # 0.47 m left to the goal, not 1.5 m


def test_stopped_robot_uses_next_heading() -> None:
    sg = virtual_subgoal(np.zeros((1, 2)), np.zeros((1, 2)), np.array([math.pi]),
                         np.array([[5.0, 5.0]]), lookahead_m=1.0, along_heading=False)
    assert np.allclose(sg, [[-1.0, 0.0]])


def test_shipped_config_loads() -> None:
    cfg = load_workcell_config()
    assert cfg.c_threshold_s < cfg.c_cap_s and cfg.turn_grid_size % 2 == 1


def test_bad_field_names_file_and_field(tmp_path: Path) -> None:
    bad = tmp_path / "wc.yaml"
    bad.write_text("c_threshold_s: -1\nhorizon: 2\n")
    with pytest.raises(WorkcellConfigError, match=r"wc\.yaml.*c_threshold_s"):
        load_workcell_config(bad)
    bad.write_text("turn_grid_size: 20\n")
    with pytest.raises(WorkcellConfigError, match="turn_grid_size must be odd"):
        load_workcell_config(bad)
    bad.write_text("subgoal_turn_lead_s: 0\n")
    with pytest.raises(WorkcellConfigError, match="subgoal_turn_lead_s"):
        load_workcell_config(bad)
    bad.write_text("c_threshhold_s: 5\n")
    with pytest.raises(WorkcellConfigError, match="c_threshhold_s"):
        load_workcell_config(bad)
