"""The onboard collision monitor: contact geometry against brute force, the approach, stop and
closing-object rules on hand-made scans, the node's flag and counters, and summary.json."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cell.geometry import sensor_angles
from cell.scenario import scenario_from_dict
from deploy.children import RunSpec
from deploy.inprocess import run_spec
from deploy.summary import RunSummary, format_summary
from protocol import keys
from protocol.messages import RobotState, SonarScan, Tick, VelocityCommand
from robot_agent import main as agent_main
from robot_agent.collision_monitor import (
    CollisionMonitor,
    MonitorConfig,
    closing_speeds,
    contact_distances,
)
from robot_agent.direct import DirectPlanner
from robot_agent.node import AgentConfig, AgentNode, RobotLimits

RADIUS_M = 0.25
MAX_RANGE_M = 5.0
MIN_RANGE_M = 0.15
S = 16
CFG = MonitorConfig()
T = CFG.time_before_collision_s


def monitor(cfg: MonitorConfig = CFG) -> CollisionMonitor:
    return CollisionMonitor(cfg, sensor_angles(S), RADIUS_M, MAX_RANGE_M, max_decel_mps2=0.5, min_range_m=MIN_RANGE_M)


def scan(**readings: float) -> np.ndarray:
    """Max range everywhere but the sensors named ``s<i>``."""
    r = np.full(S, MAX_RANGE_M)
    for name, value in readings.items():
        r[int(name[1:])] = value
    return r


# -- geometry ---------------------------------------------------------------------------------
def sampled_contact(point: np.ndarray, radius: float, curvature: float, step: float = 1e-3,
                    length: float = 40.0) -> float:
    """Path length to first contact by walking the arc in small steps (inf: none within ``length``)."""
    s = np.arange(0.0, length, step)
    if abs(curvature) < 1e-12:
        cx, cy = s, np.zeros_like(s)
    else:
        cx, cy = np.sin(curvature * s) / curvature, (1.0 - np.cos(curvature * s)) / curvature
    hit = np.flatnonzero(np.hypot(cx - point[0], cy - point[1]) <= radius)
    return float(s[hit[0]]) if hit.size else math.inf


def test_contact_distance_known_values() -> None:
    straight = contact_distances(np.array([[1.0, 0.1], [1.0, 0.3], [-1.0, 0.0]]), 0.25, 0.0)
    assert np.allclose(straight[:1], [1.0 - math.sqrt(0.25**2 - 0.1**2)])
    assert np.isinf(straight[1:]).all()  # beside the swept band; behind
    # left turn of radius 1 m: the point (0, 2) is half a turn away, less the contact half-angle
    half = math.acos(1.0 - 0.25**2 / 2.0)
    assert np.allclose(contact_distances(np.array([[0.0, 2.0]]), 0.25, 1.0), [math.pi - half])
    assert np.allclose(contact_distances(np.array([[0.0, -2.0]]), 0.25, -1.0), [math.pi - half])  # mirrored


@settings(max_examples=150, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.2, 3.0), st.floats(-3.0, 3.0))
def test_contact_distance_matches_walking_the_arc(bearing: float, rim_gap: float, curvature: float) -> None:
    point = (RADIUS_M + rim_gap) * np.array([math.cos(bearing), math.sin(bearing)])
    length = 2.0 * math.pi / abs(curvature) if abs(curvature) > 0.05 else 40.0  # one turn
    want = sampled_contact(point, RADIUS_M, curvature, length=length)
    got = float(contact_distances(point[None, :], RADIUS_M, curvature)[0])
    if math.isinf(want):
        assert math.isinf(got) or got > length - 2e-3
    else:
        assert got == pytest.approx(want, abs=2e-3)


# -- the rules --------------------------------------------------------------------------------
def test_a_wall_ahead_at_0_3_m_stops_a_robot_at_0_5_mps() -> None:
    out = monitor().limit(scan(s0=0.3, s1=0.32, s15=0.32), 0.5, 0.0, speed_mps=0.5)
    assert (out.v_mps, out.action) == (0.0, "stop")
    assert out.time_to_contact_s == pytest.approx(0.3 / 0.5)


def test_the_same_wall_at_3_m_is_left_alone() -> None:
    out = monitor().limit(scan(s0=3.0, s1=3.1, s15=3.1), 0.5, 0.2, speed_mps=0.5)
    assert (out.v_mps, out.omega_radps, out.action) == (0.5, 0.2, "none")


def test_approach_slows_to_keep_contact_time_before_collision_away() -> None:
    # 0.5 m ahead at 0.5 m/s is 1 s away: slowed to 0.5 / T, too far to need a stop
    out = monitor().limit(scan(s0=0.5), 0.5, 0.0, speed_mps=0.3)
    assert out.action == "slow" and out.v_mps == pytest.approx(0.5 / T, abs=1e-3) and out.v_mps <= 0.5 / T


def test_a_reading_at_min_range_ahead_stops_even_a_creeping_robot() -> None:
    # the sonar reads min range for anything nearer: taken as touching, not as min range away
    out = monitor().limit(scan(s0=MIN_RANGE_M + 0.01), 0.05, 0.0, speed_mps=0.05)
    assert (out.v_mps, out.action, out.time_to_contact_s) == (0.0, "stop", 0.0)
    assert monitor().limit(scan(s0=0.3), 0.05, 0.0, speed_mps=0.05).action == "none"
    # beside the path it is off the swept band (sliding past a corner): driving on is allowed;
    # turning into it only on an arc so tight that it passes clear
    m, beside = monitor(), scan(s3=MIN_RANGE_M)
    assert m.limit(beside, 0.3, 0.0, speed_mps=0.3).action == "none"
    out = m.limit(beside, 0.3, 1.0, speed_mps=0.3)
    assert out.action == "slow" and out.v_mps < 0.1
    assert np.isinf(m.contacts(m.sense(beside), out.v_mps, 1.0)).all()


def test_a_reading_at_min_range_ahead_stops_a_tight_turn_into_it() -> None:
    # a wall 0.07 m ahead reads min range; a tight left turn at 0.15 m/s would, for a point placed
    # at min range, arc past it, and the robot crept into a machine turning like that (fms-102 at
    # 200 ms): ahead, a reading at min range may be at the rim
    wall_ahead = scan(s0=MIN_RANGE_M, s1=MIN_RANGE_M + 0.01, s15=MIN_RANGE_M + 0.01)
    out = monitor().limit(wall_ahead, 0.15, 1.7, speed_mps=0.15)
    assert (out.v_mps, out.action) == (0.0, "stop")
    old = monitor(MonitorConfig(blind_ahead_half_angle_rad=0.0)).limit(scan(s1=MIN_RANGE_M), 0.15, -1.7, 0.15)
    assert old.action == "none"  # placed at min range on the 22.5 deg beam, the arc passes it by
    assert monitor().limit(scan(s1=MIN_RANGE_M), 0.15, -1.7, 0.15).action == "stop"
    assert monitor().limit(wall_ahead, 0.0, 1.7, speed_mps=0.0).omega_radps == 1.7  # turning in place is free


def test_objects_behind_and_beside_are_left_alone() -> None:
    m = monitor()
    behind = scan(s8=0.16, s7=0.2, s9=0.2, s6=0.3, s10=0.3)
    closing = scan(s8=0.3, s7=0.4, s9=0.4)
    prev = closing + 0.3  # coming at 1 m/s from behind
    assert m.limit(behind, 0.5, 0.0, 0.5).action == "none"
    assert m.limit(closing, 0.5, 0.0, 0.5, prev_ranges_m=prev, dt_s=0.3).action == "none"
    assert m.limit(scan(s4=0.2, s12=0.2), 0.5, 0.0, 0.5).action == "none"  # a corridor beside the path


def test_a_closing_object_ahead_slows_the_robot_earlier_than_a_static_one() -> None:
    m, v, dt, u = monitor(), 0.3, 0.3, 0.4  # own speed 0.3 m/s, the object comes at 0.4 m/s

    def first_acting_range(closing_mps: float) -> float:
        for r in np.arange(3.0, 0.2, -0.01):
            prev = r + (v + closing_mps) * dt
            if m.limit(scan(s0=r), v, 0.0, v, prev_ranges_m=scan(s0=prev), dt_s=dt).action != "none":
                return float(r)
        return 0.0

    static, moving = first_acting_range(0.0), first_acting_range(u)
    assert static == pytest.approx(v * T, abs=0.011)  # contact time T away at own speed
    assert moving == pytest.approx((v + u) * T, abs=0.011)  # the closing speed adds to the robot's
    out = m.limit(scan(s0=0.7), v, 0.0, v, prev_ranges_m=scan(s0=0.7 + (v + u) * dt), dt_s=dt)
    assert out.action == "slow" and out.v_mps == pytest.approx(0.7 / T - u, abs=1e-3)


def test_brake_only_while_a_plan_is_followed_keeps_the_stop_rule_alone() -> None:
    m, v, dt, u = monitor(), 0.3, 0.3, 0.4
    closing = dict(prev_ranges_m=scan(s0=0.7 + (v + u) * dt), dt_s=dt)
    # the approach rule would slow for an object closing 0.7 m ahead; brake-only lets the plan drive
    assert m.limit(scan(s0=0.7), v, 0.0, v, **closing).action == "slow"
    assert m.limit(scan(s0=0.7), v, 0.0, v, **closing, brake_only=True).action == "none"
    # ... but a wall within the braking distance still stops it
    out = m.limit(scan(s0=0.3, s1=0.32, s15=0.32), 0.5, 0.0, speed_mps=0.5, brake_only=True)
    assert (out.v_mps, out.action) == (0.0, "stop")


def test_turning_in_place_is_always_allowed() -> None:
    m = monitor()
    boxed = np.full(S, 0.15)  # something at min range all around
    out = m.limit(boxed, 0.0, 1.2, 0.0)
    assert (out.v_mps, out.omega_radps, out.action) == (0.0, 1.2, "none")
    stopped = m.limit(scan(s0=0.2), 0.5, -0.8, 0.5)  # stopped, still turning away
    assert (stopped.v_mps, stopped.omega_radps, stopped.action) == (0.0, -0.8, "stop")


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.15, 5.0), min_size=S, max_size=S), st.floats(0.0, 0.6), st.floats(-2.0, 2.0),
       st.floats(0.0, 0.6))
def test_a_limited_command_keeps_contact_far_enough_or_stops(ranges, v, omega, speed) -> None:
    m = monitor()
    r = np.array(ranges)
    out = m.limit(r, v, omega, speed)
    assert 0.0 <= out.v_mps <= v and out.omega_radps == omega
    if out.v_mps > 0.0:
        assert m.time_to_contact(m.sense(r), out.v_mps, omega) >= T


def test_closing_speeds_ignore_own_motion_noise_jumps_and_max_range() -> None:
    cos_b = np.cos(sensor_angles(4))  # 0, 90, 180, 270 deg
    dt, own = 0.3, 0.4
    prev = np.array([2.0 + own * dt, 1.0, 2.0, 1.0])
    now = np.array([2.0, 1.0 - 0.01, 2.0 - own * dt - 0.6, MAX_RANGE_M])
    got = closing_speeds(now, prev, dt, own, cos_b, MAX_RANGE_M, CFG)
    # static ahead (own motion only), noise beside, the rear beam falling at 2.4 m/s while the robot
    # drives away from it (2.8 m/s beyond its motion: a jump to another target), nothing at max range
    assert np.allclose(got, [0.0, 0.0, 0.0, 0.0])
    now[2] = 2.0 + own * dt - 0.15  # behind, closing at 0.5 m/s beyond the robot driving away
    assert closing_speeds(now, prev, dt, own, cos_b, MAX_RANGE_M, CFG)[2] == pytest.approx(0.5)


# -- the node ---------------------------------------------------------------------------------
LIMITS = RobotLimits(id="amr1", goal=(3.0, 7.0), max_speed_mps=0.3, max_turn_rate_radps=math.radians(100),
                     max_accel_mps2=0.5, radius_m=0.25)


def drive(n: AgentNode, ranges: tuple[float, ...], k: int = 0) -> VelocityCommand:
    """One lockstep tick without a workcell: the robot heads for its goal straight ahead at 0.3 m/s."""
    t = k * 0.1
    out = n.on_message(keys.robot_key("c", "amr1", "state"),
                       RobotState(sender="world", t_sim=t, robot_id="amr1", tick=k, x=3.0, y=0.1 + 0.03 * k,
                                  theta=math.pi / 2, v=0.3, omega=0.0), 0.0)
    out += n.on_message(keys.robot_key("c", "amr1", "sonar"),
                        SonarScan(sender="world", t_sim=t, robot_id="amr1", tick=k, ranges=ranges), 0.0)
    out += n.on_message(keys.sim_key("c", "tick"),
                        Tick(sender="world", t_sim=t, tick=k, dt_s=0.1, robots=("amr1",), workcell=False), 0.0)
    return next(m for _, m in out if isinstance(m, VelocityCommand))


@pytest.mark.parametrize("on", [True, False])
def test_the_node_runs_the_monitor_after_the_planner_unless_it_is_off(on: bool) -> None:
    cfg = AgentConfig(cell="c", robot=LIMITS, collision_monitor=MonitorConfig() if on else None)
    n = AgentNode(cfg, DirectPlanner())  # full speed at the goal, sonar or not
    free, near, close = (5.0,) * 16, (0.3,) + (5.0,) * 15, (0.15,) + (5.0,) * 15
    cmds = [drive(n, r, k) for k, r in enumerate((free, near, close))]
    if on:
        assert [c.v for c in cmds] == [0.3, pytest.approx(0.3 / T, abs=1e-3), 0.0]
        assert (n.counters.monitor_slow_ticks, n.counters.monitor_stop_ticks) == (1, 1)
    else:
        assert [c.v for c in cmds] == [0.3, 0.3, 0.3]
        assert (n.counters.monitor_slow_ticks, n.counters.monitor_stop_ticks) == (0, 0)
    assert {c.omega for c in cmds} == {0.0}
    assert n.stats()["monitor_stop_ticks"] == n.counters.monitor_stop_ticks


def test_the_flags_turn_it_off_and_set_its_time() -> None:
    p = agent_main.build_parser()
    assert agent_main.monitor_config(p.parse_args(["table1"])) == MonitorConfig()
    assert agent_main.monitor_config(p.parse_args(["table1", "--no-collision-monitor"])) is None
    assert agent_main.monitor_config(p.parse_args(["table1", "--time-before-collision", "2"])) == MonitorConfig(
        time_before_collision_s=2.0)


# -- a run -------------------------------------------------------------------------------------
def wall_ahead() -> dict:
    """A short wall across the straight line to the goal (the direct planner drives into it)."""
    return {"version": 1, "name": "wall_ahead", "dt": 0.1, "duration": 15.0, "seed": 0, "goal_tolerance": 0.15,
            "robots": [{"id": "amr1", "start": [0.0, 0.0], "heading": 90.0, "goal": [0.0, 5.0], "max_speed": 0.5,
                        "max_turn_rate": 100, "max_accel": 0.5, "radius": 0.25}],
            "walls": [[[-1.0, 2.5], [1.0, 2.5]]]}


@pytest.mark.parametrize("on", [True, False])
def test_the_monitor_counters_land_in_summary_json(tmp_path, on: bool) -> None:
    spec = RunSpec(scenario_arg="wall_ahead", planner="direct", workcell=False, collision_monitor=on)
    run_spec(spec, scenario_from_dict(wall_ahead()), out=tmp_path)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["collision_monitor"] is on
    text = format_summary(RunSummary.read(tmp_path / "summary.json"))
    if on:  # held short of the wall, pushing against it until the time runs out
        assert s["outcome"] == "timeout" and s["collisions"] == []
        assert s["monitor_slow_ticks"] > 0 and s["monitor_stop_ticks"] > 50
        assert 0.0 < s["min_clearance_m"] < 0.2
        assert f"stopped it on {s['monitor_stop_ticks']}" in text
    else:
        assert s["outcome"] == "collision"
        assert (s["monitor_slow_ticks"], s["monitor_stop_ticks"]) == (0, 0)
        assert "collision monitor" not in text
