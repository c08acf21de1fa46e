"""AgentNode logic fed with events, no middleware: lockstep gating, subgoal handling, reports."""

from __future__ import annotations

import math

import pytest

from protocol import keys
from protocol.link import LinkImpairment
from protocol.messages import (
    Heartbeat,
    RobotReport,
    RobotState,
    SonarScan,
    Subgoal,
    Tick,
    TickDone,
    VelocityCommand,
)
from robot_agent.direct import DirectPlanner
from robot_agent.node import AgentConfig, AgentNode, RobotLimits

CELL = "c"
LIMITS = RobotLimits(id="amr1", goal=(3.0, 7.0), max_speed_mps=0.3, max_turn_rate_radps=math.radians(100),
                     max_accel_mps2=0.5, radius_m=0.25)


def node(workcell_id: str = "workcell", downlink: LinkImpairment | None = None, mode: str = "lockstep") -> AgentNode:
    cfg = AgentConfig(cell=CELL, robot=LIMITS, downlink=downlink or LinkImpairment(), workcell_id=workcell_id,
                      bounds=(0.0, 0.0, 10.0, 10.0), mode=mode)
    return AgentNode(cfg, DirectPlanner())


def frame(n: AgentNode, k: int, workcell: bool = True, x: float = 3.0, y: float = 0.1, theta: float = math.pi / 2):
    t = k * 0.1
    out = []
    out += n.on_message(keys.robot_key(CELL, "amr1", "state"),
                        RobotState(sender="world", t_sim=t, robot_id="amr1", tick=k, x=x, y=y, theta=theta, v=0.3,
                                   omega=0.0), 0.0)
    out += n.on_message(keys.robot_key(CELL, "amr1", "sonar"),
                        SonarScan(sender="world", t_sim=t, robot_id="amr1", tick=k, ranges=(5.0,) * 16), 0.0)
    out += n.on_message(keys.sim_key(CELL, "tick"),
                        Tick(sender="world", t_sim=t, tick=k, dt_s=0.1, robots=("amr1",), workcell=workcell), 0.0)
    return out


def first(outputs, cls):
    return next(m for _, m in outputs if isinstance(m, cls))


def done(n: AgentNode, k: int, subgoals: dict | None = None):
    msg = TickDone(sender="workcell", t_sim=k * 0.1, tick=k, subgoals=subgoals or {})
    return n.on_message(keys.sim_key(CELL, "tick_done"), msg, 0.0)


def subgoal(n: AgentNode, t: float, x: float = 1.0, y: float = 1.0, valid_until: float = 1.0, sender: str = "workcell",
            speed: float = 0.1):
    return n.on_message(keys.robot_key(CELL, "amr1", "subgoal"),
                        Subgoal(sender=sender, t_sim=t, tick=round(t / 0.1), robot_id="amr1", x=x, y=y,
                                advised_speed=speed, valid_until=valid_until), 0.0)


def test_acts_on_tick_with_command_and_report() -> None:
    n = node()
    out = frame(n, 0)
    assert sorted(type(m).__name__ for _, m in out) == ["RobotReport", "VelocityCommand"]
    cmd = first(out, VelocityCommand)
    assert cmd.tick == 0 and cmd.v == pytest.approx(0.3) and cmd.subgoal is None
    report = first(out, RobotReport)
    assert report.goal == (3.0, 7.0) and report.mode == "goal"
    assert (keys.robot_key(CELL, "amr1", "report"), report) in out


def test_lockstep_waits_for_workcell_tick_done() -> None:
    n = node()
    frame(n, 0)
    assert frame(n, 1) == []  # TickDone 0 not yet seen
    out = done(n, 0)
    assert sorted(type(m).__name__ for _, m in out) == ["RobotReport", "VelocityCommand"]
    assert frame(n, 2, workcell=False) != []  # no workcell in the run: no wait


def test_waits_for_the_subgoals_tick_done_announces() -> None:
    """TickDone k says how many subgoals were sent for k; the agent waits for them (any order)."""
    n = node()
    frame(n, 0)
    frame(n, 1)
    assert done(n, 0, subgoals={"amr1": 1}) == []  # the subgoal is still on its way
    out = subgoal(n, t=0.0, x=1.0, y=0.1)
    assert first(out, VelocityCommand).subgoal == (1.0, 0.1)


def test_subgoal_steers_and_caps_speed() -> None:
    n = node()
    frame(n, 0)
    subgoal(n, t=0.0, x=1.0, y=0.1, valid_until=0.25)
    frame(n, 1)
    cmd = first(done(n, 0), VelocityCommand)
    assert cmd.subgoal == (1.0, 0.1)
    assert cmd.v == pytest.approx(0.1)  # advised speed caps
    assert cmd.omega > 0  # subgoal to the left of a robot heading +y
    assert n.counters.subgoals_applied_ticks == 1


def test_stale_subgoal_dropped() -> None:
    n = node()
    frame(n, 0)
    subgoal(n, t=0.0, valid_until=0.05)
    frame(n, 1)
    cmd = first(done(n, 0), VelocityCommand)
    assert cmd.subgoal is None  # valid_until 0.05 < t = 0.1: stale, dropped
    assert n.counters.subgoals_stale == 1
    assert cmd.v == pytest.approx(0.3)


def test_unknown_sender_and_far_outside_subgoals_dropped() -> None:
    n = node()
    frame(n, 0)
    subgoal(n, t=0.0, sender="intruder")
    subgoal(n, t=0.0, x=1e6, y=0.0)
    frame(n, 1)
    cmd = first(done(n, 0), VelocityCommand)
    assert cmd.subgoal is None
    assert n.counters.subgoals_unknown_sender == 1
    assert n.counters.subgoals_invalid == 1
    assert cmd.v == pytest.approx(0.3)  # goes on toward its target at full speed


def test_downlink_delay_applies_in_sim_time() -> None:
    n = node(downlink=LinkImpairment(latency_ms=250))
    frame(n, 0)
    subgoal(n, t=0.0, valid_until=5.0)  # delivered at the first tick >= 0.25 s: tick 3
    applied = []
    for k in range(1, 5):
        frame(n, k)
        applied.append(first(done(n, k - 1), VelocityCommand).subgoal)
    assert applied == [None, None, (1.0, 1.0), (1.0, 1.0)]
    assert n.downlink.stats.delivered == 1
    assert n.downlink.stats.mean_delay_s == pytest.approx(0.3)


def test_final_tick_ends_the_node() -> None:
    n = node()
    n.on_message(keys.sim_key(CELL, "tick"), Tick(sender="world", tick=5, t_sim=0.5, dt_s=0.1, final=True), 0.0)
    assert n.done


def test_realtime_watchdog_commands_zero() -> None:
    cfg = AgentConfig(cell=CELL, robot=LIMITS, mode="realtime")
    n = AgentNode(cfg, DirectPlanner())
    n.start(0.0)
    frame(n, 0)
    n._last_state_wall = 0.0
    assert n.on_timer(0.3) == []
    out = n.on_timer(0.6)
    assert len(out) == 1 and first(out, VelocityCommand).v == 0.0
    assert n.on_timer(0.9) == []  # once, not every wake-up


def test_a_scan_of_the_wrong_length_is_refused_and_counted() -> None:
    cfg = AgentConfig(cell=CELL, robot=LIMITS, sonar_count=16)
    n = AgentNode(cfg, DirectPlanner())
    out = n.on_message(keys.robot_key(CELL, "amr1", "sonar"),
                       SonarScan(sender="world", robot_id="amr1", tick=0, ranges=(1.0, 2.0, 3.0)), 0.0)
    assert out == [] and n.counters.scans_refused == 1
    assert frame(n, 0, workcell=False) != []  # a good scan still works


def test_a_subgoal_is_never_held_longer_than_the_cap() -> None:
    n = node()
    subgoal(n, 0.0, valid_until=60.0)  # claims a minute
    for k in range(0, 31):  # held up to 3.0 s after it was sent
        out = frame(n, k, workcell=False)
        assert first(out, VelocityCommand).subgoal is not None
    out = frame(n, 31, workcell=False)  # 3.1 s: dropped, whatever it said
    assert first(out, VelocityCommand).subgoal is None and n.counters.subgoals_stale == 1


def test_advice_from_the_future_and_lockstep_tick_jumps_are_refused() -> None:
    n = node()
    frame(n, 0, workcell=False)
    subgoal(n, 50.0, valid_until=60.0)  # stamped 50 s ahead of the world
    assert n.counters.refused == 1 and n.downlink.stats.sent == 0
    jump = n.on_message(keys.sim_key(CELL, "tick"), Tick(sender="world", t_sim=100.0, tick=1000, dt_s=0.1,
                                                          robots=("amr1",), workcell=False), 0.0)
    assert jump == [] and n.counters.refused == 2
    assert frame(n, 1, workcell=False) != []  # the real next tick is served


def test_a_realtime_tick_far_ahead_of_the_agents_clock_is_refused() -> None:
    n = node(mode="realtime")
    frame(n, 0, workcell=False)
    far = Tick(sender="world", t_sim=100_000.0, tick=1_000_000, dt_s=0.1, robots=("amr1",), workcell=False,
               mode="realtime")
    assert n.on_message(keys.sim_key(CELL, "tick"), far, 0.0) == []
    assert n.counters.refused == 1
    assert frame(n, 1, workcell=False) != []  # not locked out: the world's next tick is served


def test_a_silent_workcell_is_noticed_once_and_its_return_too() -> None:
    n = node()
    beat = Heartbeat(sender="workcell", role="workcell")
    n.on_message(keys.WORKCELL.heartbeat_key(CELL), beat, 10.0)
    n.on_timer(12.0)
    assert n.counters.link_silences == 0
    n.on_timer(13.5)  # 3.5 s without a heartbeat
    n.on_timer(20.0)
    assert n.counters.link_silences == 1  # counted once per silence
    n.on_message(keys.WORKCELL.heartbeat_key(CELL), beat, 21.0)
    n.on_timer(30.0)
    assert n.counters.link_silences == 2
