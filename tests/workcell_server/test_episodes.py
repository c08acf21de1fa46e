"""Intervention episodes: one grouping for the workcell node and the replay."""

from __future__ import annotations

import math

import pytest

from cell.scenario import load_scenario
from deploy.record import Recording
from deploy.replay import episodes_from_recording
from protocol.messages import Subgoal
from workcell_server.episodes import EPISODE_GAP_S, Episode, EpisodeGrouper


def test_a_gap_longer_than_the_limit_starts_a_new_episode() -> None:
    g = EpisodeGrouper()
    first = g.add(1.0, "amr1", "obs1", 2.5)
    assert first == Episode(t_s=1.0, t_end_s=1.0, robot_id="amr1", obstacle_id="obs1", c_s=2.5,
                            obstacles=(("obs1", 1),), subgoals=1)
    g.add(1.0 + EPISODE_GAP_S, "amr1", "obs2", 9.0)  # exactly the gap: same episode
    late = g.add(2.0 + EPISODE_GAP_S + 0.1, "amr1", "obs2", 3.0)  # longer: a new one
    assert late.subgoals == 1 and late.t_s == pytest.approx(3.1) and late.c_s == 3.0
    eps = g.episodes
    assert len(eps) == 2
    assert (eps[0].t_s, eps[0].t_end_s, eps[0].subgoals, eps[0].c_s) == (1.0, 2.0, 2, 2.5)
    assert eps[0].obstacles == (("obs1", 1), ("obs2", 1)) and eps[0].obstacle_id == "obs1"


def test_robots_are_grouped_apart_and_targets_may_be_missing() -> None:
    g = EpisodeGrouper()
    g.add(0.0, "amr1", None, math.inf)
    g.add(0.1, "amr2", "obs1", 4.0)
    g.add(0.2, "amr1", "obs1", 3.0)
    a, b = g.episodes
    assert (a.robot_id, a.subgoals, a.obstacles, a.c_s, a.obstacle_id) == ("amr1", 2, (("obs1", 1),), None, None)
    assert (b.robot_id, b.subgoals, b.obstacles) == ("amr2", 1, (("obs1", 1),))


def test_json_form_keeps_the_workcell_fields_in_order() -> None:
    g = EpisodeGrouper()
    g.add(1.0, "amr1", "obs1", 2.5)
    g.add(1.1, "amr1", "obs1", 2.4)
    (ep,) = g.episodes
    assert list(ep.as_dict()) == ["t_s", "t_end_s", "robot_id", "obstacle_id", "c_s", "obstacles", "subgoals"]
    assert ep.as_dict() == {"t_s": 1.0, "t_end_s": 1.1, "robot_id": "amr1", "obstacle_id": "obs1", "c_s": 2.5,
                            "obstacles": {"obs1": 2}, "subgoals": 2}
    assert "c_s" not in ep.as_dict(with_c=False)


def _subgoal(seq: int, t: float, rid: str, target: str | None) -> Subgoal:
    return Subgoal(sender="workcell", seq=seq, t_sim=t, robot_id=rid, x=0.0, y=0.0, advised_speed=0.2,
                   valid_until=t + 0.5, target_id=target, c_min=math.inf, indices={})


def test_replay_groups_recorded_subgoals_like_the_grouper() -> None:
    sent = [(3, 0.2, "amr1", "obs1"), (1, 0.0, "amr1", "obs1"), (2, 0.1, "amr2", "obs2"), (4, 1.5, "amr1", "obs2")]
    rec = Recording(load_scenario("head_on"), {}, [("k", _subgoal(*s)) for s in sent])
    g = EpisodeGrouper()
    for _, t, rid, target in sorted(sent, key=lambda s: (s[1], s[0])):
        g.add(t, rid, target)
    assert episodes_from_recording(rec) == [ep.as_dict(with_c=False) for ep in g.episodes]
    assert [(e["robot_id"], e["subgoals"]) for e in episodes_from_recording(rec)] == [
        ("amr1", 2), ("amr2", 1), ("amr1", 1)]
