"""WorkcellNode logic fed with events, no middleware."""

from __future__ import annotations

import math

import pytest

from protocol import keys
from protocol.link import LinkImpairment
from protocol.messages import ObstacleTracks, RobotReport, Subgoal, Tick, TickDone
from workcell_server.config import load_workcell_config
from workcell_server.node import WorkcellNode, WorkcellNodeConfig
from workcell_server.spacetime import SpacetimeConfig
from workcell_server.strategy import StrategyPlanner

CELL = "c"


def report(k: int, y: float, rid: str = "amr1") -> RobotReport:
    return RobotReport(sender=f"agent.{rid}", t_sim=k * 0.1, robot_id=rid, tick=k, x=3.0, y=y, theta=math.pi / 2,
                       v=0.3, omega=0.0, goal=(3.0, 7.0), max_speed=0.3, max_turn_rate=math.radians(100),
                       max_accel=0.5, radius=0.25)


def track(k: int, y: float) -> ObstacleTracks:
    return ObstacleTracks(sender="world", t_sim=k * 0.1, tick=k, ids=("obs1",), x=(3.0,), y=(y,), vx=(0.0,),
                          vy=(-0.2,), radius=(0.25,))


def tick(k: int, robots=("amr1",)) -> Tick:
    return Tick(sender="world", t_sim=k * 0.1, tick=k, dt_s=0.1, robots=robots, obstacles=("obs1",))


def feed(n: WorkcellNode, k: int, robot_y: float, obs_y: float, robots=("amr1",)):
    out = n.on_message(keys.sim_key(CELL, "tracks"), track(k, obs_y), 0.0)
    out += n.on_message(keys.sim_key(CELL, "tick"), tick(k, robots), 0.0)
    for rid in robots:
        out += n.on_message(keys.robot_key(CELL, rid, "report"), report(k, robot_y, rid), 0.0)
    return out


def make(planner: bool, uplink: LinkImpairment | None = None) -> WorkcellNode:
    cfg = WorkcellNodeConfig(cell=CELL, uplink=uplink or LinkImpairment())
    return WorkcellNode(cfg, StrategyPlanner(load_workcell_config()) if planner else None)


def test_monitor_computes_collision_index_and_sends_tick_done_only() -> None:
    n = make(planner=False)
    out = feed(n, 0, robot_y=1.0, obs_y=5.0)
    assert [type(m) for _, m in out] == [TickDone]
    # head-on: |p| = 4 m, closing at 0.5 m/s -> C = 8 s
    assert n.min_index["obs1"].c_s == 8.0


def test_waits_for_every_robot_report_in_lockstep() -> None:
    n = make(planner=False)
    n.on_message(keys.sim_key(CELL, "tracks"), track(0, 5.0), 0.0)
    assert n.on_message(keys.sim_key(CELL, "tick"), tick(0, ("amr1", "amr2")), 0.0) == []
    assert n.on_message(keys.robot_key(CELL, "amr1", "report"), report(0, 1.0), 0.0) == []
    out = n.on_message(keys.robot_key(CELL, "amr2", "report"), report(0, 1.0, "amr2"), 0.0)
    assert [type(m) for _, m in out] == [TickDone]


def test_coordination_sends_subgoal_before_tick_done_when_close() -> None:
    n = make(planner=True)
    out = feed(n, 0, robot_y=3.0, obs_y=4.5)  # C = 1.5 / 0.5 = 3 s, under the default threshold
    kinds = [type(m) for _, m in out]
    assert kinds[-1] is TickDone and Subgoal in kinds
    sg = next(m for _, m in out if isinstance(m, Subgoal))
    assert sg.target_id == "obs1" and sg.valid_until > 0.0 and sg.indices["obs1"] > 0
    assert n.stats()["subgoals_sent"] == {"amr1": 1}


def test_a_tick_it_was_left_out_of_is_answered_not_worked() -> None:
    # after a freeze it works off the frames it slept through: a frame that says the world does not
    # wait for it gets a bare TickDone (no advice, no search), so it catches up and is let back in
    n = make(planner=True)
    n.on_message(keys.sim_key(CELL, "tracks"), track(0, 4.5), 0.0)
    left_out = tick(0).model_copy(update={"workcell": False})
    out = n.on_message(keys.sim_key(CELL, "tick"), left_out, 0.0)
    out += n.on_message(keys.robot_key(CELL, "amr1", "report"), report(0, 3.0), 0.0)
    assert [type(m) for _, m in out] == [TickDone] and out[0][1].tick == 0 and out[0][1].subgoals == {}
    assert n.stats()["ticks_left_out"] == 1 and n.stats()["ticks"] == 0
    out = feed(n, 1, robot_y=3.0, obs_y=4.5)  # back in: the same scene is advised on
    assert Subgoal in [type(m) for _, m in out] and n.stats()["ticks"] == 1


def test_far_apart_sends_nothing() -> None:
    n = make(planner=True)
    out = feed(n, 0, robot_y=0.0, obs_y=100.0)
    assert [type(m) for _, m in out] == [TickDone]


def test_uplink_delay_ages_the_data_and_pushes_effect_time() -> None:
    n = make(planner=False, uplink=LinkImpairment(latency_ms=300))
    for k in range(10):
        feed(n, k, robot_y=1.0 + 0.03 * k, obs_y=5.0)
    stats = n.stats()
    assert stats["data_age_s"]["max"] >= 0.3 - 1e-9
    assert n.effect_time(1.0, 0.1) >= 1.3 - 1e-9
    assert stats["uplink"]["sent"] == 10 and stats["uplink"]["delivered"] <= 7


@pytest.mark.parametrize("plan_from", ["next_tick", "arrival"])
def test_a_plan_over_a_slow_uplink_starts_at_the_next_tick_and_is_valid_from_its_arrival(plan_from: str) -> None:
    # a report 0.3 s old: a plan from the next tick moves it on 0.4 s along its arc, one from the
    # expected arrival (0.3 s on) 0.6 s; the robot reads either at its own time, and both are
    # valid for as long after the arrival
    cfg = WorkcellNodeConfig(cell=CELL, uplink=LinkImpairment(latency_ms=300))
    st = SpacetimeConfig(plan_from=plan_from)
    n = WorkcellNode(cfg, StrategyPlanner(load_workcell_config(), spacetime=st))
    sent = []
    for k in range(12):  # head-on, 1 m/s apart per second: the robot is advised once it is heard
        out = feed(n, k, robot_y=1.0 + 0.03 * k, obs_y=3.6 - 0.02 * k)
        sent += [(k, m) for _, m in out if isinstance(m, Subgoal) and m.plan_xy]
    assert sent, "no plan was sent"
    k, sg = sent[0]
    t, t_arrival = k * 0.1, n.effect_time(k * 0.1, 0.1)
    assert t_arrival == pytest.approx(t + 0.3)  # the 0.3 s measured
    t0 = t + 0.1 if plan_from == "next_tick" else t_arrival
    assert sg.plan_t0 == pytest.approx(t0)
    assert sg.valid_until == pytest.approx(t_arrival + st.valid_s)
    heard = k - 3  # the newest report delivered: 0.3 s old
    assert sg.plan_xy[0][1] == pytest.approx(1.0 + 0.03 * heard + 0.3 * (t0 - 0.1 * heard))


def test_an_outage_never_stretches_the_effect_time_beyond_its_cap() -> None:
    from workcell_server.node import MAX_COMPENSATION_S

    n = make(planner=False, uplink=LinkImpairment(latency_ms=3000))
    for k in range(60):
        feed(n, k, robot_y=1.0 + 0.01 * k, obs_y=5.0)
    assert n.stats()["data_age_s"]["max"] >= 3.0 - 1e-9
    assert n.effect_time(6.0, 0.1) == pytest.approx(6.0 + MAX_COMPENSATION_S)


def test_waits_for_every_track_of_the_tick_whatever_the_arrival_order() -> None:
    n = make(planner=False)
    assert n.on_message(keys.sim_key(CELL, "tick"), tick(0), 0.0) == []
    assert n.on_message(keys.robot_key(CELL, "amr1", "report"), report(0, 1.0), 0.0) == []  # track 0 missing
    out = n.on_message(keys.sim_key(CELL, "tracks"), track(0, 5.0), 0.0)
    assert [type(m) for _, m in out] == [TickDone]


def test_tick_done_counts_the_subgoals_sent() -> None:
    n = make(planner=True)
    out = feed(n, 0, robot_y=3.0, obs_y=4.5)
    assert out[-1][1].subgoals == {"amr1": 1}
    assert next(m for _, m in out if isinstance(m, Subgoal)).tick == 0


def test_subgoals_of_consecutive_ticks_form_one_logged_episode(caplog) -> None:
    n = make(planner=True)
    with caplog.at_level("INFO", logger="workcell_server.node"):
        for k in range(3):
            feed(n, k, robot_y=3.0, obs_y=4.5)
    (ep,) = n.stats()["intervention_episodes"]
    assert list(ep) == ["t_s", "t_end_s", "robot_id", "obstacle_id", "c_s", "obstacles", "subgoals"]
    assert (ep["t_s"], ep["t_end_s"], ep["robot_id"], ep["obstacle_id"]) == (0.0, 0.2, "amr1", "obs1")
    assert ep["subgoals"] == 3 and ep["obstacles"] == {"obs1": 3} and ep["c_s"] > 0.0
    assert [r.getMessage() for r in caplog.records if "guiding" in r.getMessage()] == [
        f"t=0.0 s: guiding amr1 around obs1 (C={ep['c_s']:.2f} s)"]


def test_a_track_under_a_robots_id_is_refused_and_counted() -> None:
    n = WorkcellNode(WorkcellNodeConfig(cell=CELL), planner=StrategyPlanner(load_workcell_config()))
    feed(n, 0, robot_y=1.0, obs_y=5.0)
    ghost = ObstacleTracks(sender="world", t_sim=0.1, tick=1, ids=("amr1", "obs1"), x=(3.0, 3.0), y=(1.2, 4.9),
                           vx=(0.0, 0.0), vy=(0.0, -0.2), radius=(0.25, 0.25))
    n.on_message(keys.sim_key(CELL, "tracks"), ghost, 0.0)
    out = n.on_message(keys.sim_key(CELL, "tick"), tick(1), 0.0)
    out += n.on_message(keys.robot_key(CELL, "amr1", "report"), report(1, 1.0), 0.0)
    assert n.refused == 1 and n.stats()["refused"] == 1
    assert any(isinstance(m, TickDone) and m.tick == 1 for _, m in out)  # obs1's track was taken, the run goes on


def test_tick_jumps_and_reports_or_tracks_from_the_future_are_refused_and_counted() -> None:
    n = make(planner=True)
    assert any(isinstance(m, TickDone) for _, m in feed(n, 0, robot_y=1.0, obs_y=5.0))
    jump = Tick(sender="world", t_sim=100.0, tick=1000, dt_s=0.1, robots=("amr1",), obstacles=("obs1",))
    assert n.on_message(keys.sim_key(CELL, "tick"), jump, 0.0) == []
    far = report(1000, 1.0)  # a report of tick 1000 would let tick 1 be worked on without amr1's report
    assert n.on_message(keys.robot_key(CELL, "amr1", "report"), far, 0.0) == []
    ghost = track(1000, 1.5)
    n.on_message(keys.sim_key(CELL, "tracks"), ghost, 0.0)
    assert n.refused == 3 and n.stats()["refused"] == 3
    assert n._raw_tick["amr1"] == 0 and n._tracks["obs1"].tick == 0
    out = feed(n, 1, robot_y=1.03, obs_y=4.98)  # the real next tick is served as before
    assert any(isinstance(m, TickDone) and m.tick == 1 for _, m in out)
