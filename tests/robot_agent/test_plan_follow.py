"""Time-stamped plans: looked up by the robot's clock, catching up and holding back, a late packet
changes nothing, the plan outlives a lost link until it expires, bad plans are refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from cell.plan_follow import CATCH_UP_PER_S, TURN_FIRST_RAD, follow_plan, track_plan, turn_first
from protocol import keys
from protocol.messages import Subgoal, VelocityCommand
from robot_agent.direct import DirectOutput, DirectPlanner
from robot_agent.node import AgentNode
from tests.robot_agent.test_node import CELL, done, frame, node

STRAIGHT = tuple((0.0, 0.2 * k) for k in range(11))  # 1 m/s along +y for 2 s, points 0.2 s apart
SPEEDS = (1.0,) * 11


def test_on_schedule_the_cap_is_the_plan_speed_and_the_target_is_a_lookahead_on() -> None:
    (tx, ty), cap = follow_plan(10.0, 0.2, STRAIGHT, SPEEDS, t=10.5, x=0.0, y=0.5, max_speed_mps=2.0)
    assert cap == pytest.approx(1.0)
    assert (tx, ty) == pytest.approx((0.0, 1.3))  # 0.8 s later at 1 m/s


def test_behind_catches_up_ahead_holds_back_never_above_top_speed() -> None:
    _, behind = follow_plan(10.0, 0.2, STRAIGHT, SPEEDS, t=10.5, x=0.0, y=0.3, max_speed_mps=2.0)
    _, ahead = follow_plan(10.0, 0.2, STRAIGHT, SPEEDS, t=10.5, x=0.0, y=0.7, max_speed_mps=2.0)
    assert behind == pytest.approx(1.0 + CATCH_UP_PER_S * 0.2) and ahead == pytest.approx(1.0 - CATCH_UP_PER_S * 0.2)
    _, capped = follow_plan(10.0, 0.2, STRAIGHT, SPEEDS, t=10.5, x=0.0, y=0.0, max_speed_mps=1.1)
    assert capped == 1.1


def test_a_plan_that_waits_stops_the_robot_where_it_says() -> None:
    wait = ((1.0, 1.0),) * 6
    (tx, ty), cap = follow_plan(0.0, 0.2, wait, (0.0,) * 6, t=0.4, x=1.0, y=1.0, max_speed_mps=0.5)
    assert cap == 0.0 and (tx, ty) == (1.0, 1.0)


def test_a_plan_that_comes_back_past_its_start_is_driven_out_first() -> None:
    # 0.5 m/s up 1 m, back down past the start, then on along +x: 0.1 s in, the robot beside the
    # start is nearer the way on than the way out, but the plan wants it on the way out
    out = [(0.0, 0.1 * k) for k in range(11)]
    back = [(0.0, 1.0 - 0.1 * k) for k in range(1, 11)]
    on = [(0.1 * k, 0.0) for k in range(1, 11)]
    xy = out + back + on
    (tx, ty), cap = follow_plan(0.0, 0.2, xy, (0.5,) * len(xy), t=0.1, x=0.03, y=0.0, max_speed_mps=0.5)
    assert (tx, ty) == pytest.approx((0.0, 0.45)) and cap == pytest.approx(0.5)  # up, at the plan's speed
    # searched over the whole plan it would steer along +x, and stop: the plan's point is 2 m behind
    (tx, ty), cap = follow_plan(0.0, 0.2, xy, (0.5,) * len(xy), t=0.1, x=0.03, y=0.0, max_speed_mps=0.5,
                                window_m=math.inf, window_s=math.inf)
    assert ty == pytest.approx(0.0) and tx > 0.3 and cap == 0.0


def test_a_plan_that_waits_and_comes_back_out_beside_its_way_in_is_driven_in_first() -> None:
    # in to a wall at (0.4, 0) from (1.0, 0.3) in 1.2 s, a wait of 3 s, and back out along y = 0:
    # 2 s in, the robot short of the wall (0.65, 0.02) is beside the way out, which passes within
    # 1 m of the plan's point; placed on it, the robot was ahead of the plan and stopped there
    # (fms 134, link seed 134: where a cart passing clipped it)
    way_in = [(1.0 - 0.1 * k, 0.3 - 0.05 * k) for k in range(7)]
    wait = [(0.4, 0.0)] * 15
    way_out = [(0.4 + 0.1 * k, 0.0) for k in range(1, 7)]
    xy = way_in + wait + way_out
    v = [0.56] * 6 + [0.0] * 15 + [0.5] * 6
    v.append(0.0)
    _, cap = follow_plan(0.0, 0.2, xy, v, t=2.0, x=0.65, y=0.02, max_speed_mps=0.5)
    assert cap > 0.05  # behind the plan, on the way in: it drives on to the wall
    _, stuck = follow_plan(0.0, 0.2, xy, v, t=2.0, x=0.65, y=0.02, max_speed_mps=0.5, window_s=math.inf)
    assert stuck == 0.0  # placed on the way out, by length alone


def test_a_robot_facing_away_from_the_plan_turns_before_it_drives() -> None:
    # the point steered at is straight up +y; facing it, 60 degrees off, across, away
    assert turn_first((0.0, 1.0), 0.0, 0.0, math.pi / 2) == (1.0, None)
    factor, turn = turn_first((0.0, 1.0), 0.0, 0.0, math.pi / 2 - math.radians(60))
    assert factor == pytest.approx(2.0 - 2.0 * math.radians(60) / TURN_FIRST_RAD) and turn == pytest.approx(math.radians(60))
    assert turn_first((0.0, 1.0), 0.0, 0.0, 0.0) == (0.0, pytest.approx(math.pi / 2))  # turn left, do not drive
    factor, turn = turn_first((0.0, 1.0), 0.0, 0.0, -math.pi / 2 + 0.1)
    assert factor == 0.0 and turn == pytest.approx(math.pi - 0.1)  # the short way round: to the left


def test_a_tracked_robot_drives_the_plan_within_its_speed_acceleration_and_turn_rate() -> None:
    # 0.4 m/s along +x for 3 s from rest, facing along it: it falls behind at first (0.5 m/s^2),
    # catches up, and keeps to the line (overrunning the plan's end a little, it turns back round
    # there); every tick within the top speed
    xy = [(0.08 * k, 0.0) for k in range(16)]
    v = (0.4,) * 15 + (0.0,)
    at = track_plan(0.0, 0.2, xy, v, 0.0, 0.0, 0.0, 0.0, 0.5, math.radians(100), 0.5, 0.1, 40)
    assert at.shape == (40, 2) and np.abs(at[:, 1]).max() < 0.05
    assert at[1, 0] < 0.08 and at[-1, 0] == pytest.approx(1.2, abs=0.1)  # behind at 0.2 s, at the end at 4 s
    step = np.hypot(*np.diff(np.vstack(([0.0, 0.0], at)), axis=0).T)
    assert step.max() <= 0.5 * 0.1 + 1e-9
    # every second tick only: the same positions
    assert np.array_equal(track_plan(0.0, 0.2, xy, v, 0.0, 0.0, 0.0, 0.0, 0.5, math.radians(100), 0.5, 0.1, 40, 2),
                          at[1::2])


def test_a_tracked_robot_facing_across_the_plan_turns_before_it_follows() -> None:
    # the plan goes up +y at 0.4 m/s; the robot faces +x: it turns (at most 100 deg/s) before it
    # drives, so it is late and slow to leave the start, where the plan's points are not
    xy = [(0.0, 0.08 * k) for k in range(16)]
    v = (0.4,) * 15 + (0.0,)
    at = track_plan(0.0, 0.2, xy, v, 0.0, 0.0, 0.0, 0.0, 0.5, math.radians(100), 0.5, 0.1, 40)
    assert np.hypot(*at[4]) < 0.05  # 0.5 s in: still about where it stood (the plan: 0.2 m up)
    assert abs(at[-1, 0]) < 0.05 and at[-1, 1] == pytest.approx(1.2, abs=0.1)  # on the plan's line by its end
    heading = np.arctan2(*np.diff(at, axis=0).T[::-1])
    moving = np.hypot(*np.diff(at, axis=0).T) > 1e-6
    assert np.abs(np.diff(heading[moving])).max() <= math.radians(100) * 0.1 + 1e-6  # within the turn rate


class Straight(DirectPlanner):
    """A planner that never turns (as the sonar avoidance may not, beside a wall)."""

    def step(self, *args, **kwargs) -> DirectOutput:
        out = super().step(*args, **kwargs)
        return DirectOutput(v_mps=out.v_mps, omega_radps=0.0)


def test_a_robot_facing_away_from_its_plan_turns_in_place_towards_it() -> None:
    n = AgentNode(node().config, Straight())
    n.on_message(keys.robot_key(CELL, "amr1", "subgoal"), plan_subgoal(0.0, valid_until=1.5), 0.0)
    done(n, 0, {"amr1": 1})
    # at the plan's start, facing down and to the left (the plan goes up and to the right)
    out = frame(n, 0, x=3.0, y=0.1, theta=math.radians(-135))
    cmd = next(m for _, m in out if isinstance(m, VelocityCommand))
    assert cmd.v == 0.0 and abs(cmd.omega) == pytest.approx(n.config.robot.max_turn_rate_radps)


def test_a_late_plan_is_read_at_the_robots_time_not_at_its_arrival() -> None:
    # stamped 0.5 s ago: the robot where the plan wanted it 0.5 s in is on schedule
    (_, ty), cap = follow_plan(10.0, 0.2, STRAIGHT, SPEEDS, t=10.5, x=0.0, y=0.5, max_speed_mps=2.0)
    (_, ty0), _ = follow_plan(10.5, 0.2, STRAIGHT, SPEEDS, t=10.5, x=0.0, y=0.5, max_speed_mps=2.0)
    assert ty == pytest.approx(1.3) and cap == pytest.approx(1.0)
    assert ty0 == pytest.approx(0.9)  # had it been fresh the look-ahead would be 0.8 m from the plan's start


def plan_subgoal(t: float, valid_until: float, **kw) -> Subgoal:
    xy = tuple((3.0 + 0.1 * k, 0.1 + 0.1 * k) for k in range(31))  # up and to the right
    return Subgoal(sender="workcell", t_sim=t, tick=round(t / 0.1), robot_id="amr1", x=3.8, y=0.9,
                   advised_speed=0.3, valid_until=valid_until, plan_t0=t, plan_dt=0.2, plan_xy=xy,
                   plan_v=(0.7,) * 31, **kw)


def test_agent_follows_a_held_plan_through_a_lost_link_until_it_expires() -> None:
    n = node()
    n.on_message(keys.robot_key(CELL, "amr1", "subgoal"), plan_subgoal(0.0, valid_until=1.5), 0.0)
    done(n, 0, {"amr1": 1})
    for k in range(0, 20):  # the link goes silent after one plan
        out = frame(n, k, x=3.0, y=0.1, theta=math.pi / 2)
        cmd = next(m for _, m in out if isinstance(m, VelocityCommand))
        if k * 0.1 <= 1.5:
            assert cmd.subgoal is not None and cmd.subgoal[0] > 3.0  # steering along the plan, right of +y
            assert cmd.omega < 0.0
        else:
            assert cmd.subgoal is None  # expired: back to its own target
        done(n, k + 1)
    assert n.counters.subgoals_received == 1 and n.counters.subgoals_stale == 1


def test_incomplete_or_far_off_plans_are_refused() -> None:
    with pytest.raises(ValidationError, match="plan_v per point"):
        Subgoal(sender="workcell", robot_id="amr1", x=0, y=0, advised_speed=0, valid_until=1, plan_t0=0, plan_dt=0.2,
                plan_xy=((0, 0), (1, 1)), plan_v=(1.0,))
    with pytest.raises(ValidationError, match="plan_t0 and plan_dt"):
        Subgoal(sender="workcell", robot_id="amr1", x=0, y=0, advised_speed=0, valid_until=1,
                plan_xy=((0, 0), (1, 1)), plan_v=(1.0, 1.0))
    n = node()
    far = plan_subgoal(0.0, 1.0).model_copy(update={"plan_xy": ((3.0, 0.1), (300.0, 0.1))})
    late_start = plan_subgoal(0.0, 1.0).model_copy(update={"plan_t0": 50.0})
    for msg in (far, late_start):
        n.on_message(keys.robot_key(CELL, "amr1", "subgoal"), msg, 0.0)
    done(n, 0, {"amr1": 2})
    frame(n, 0)
    assert n.counters.subgoals_invalid == 2 and n.counters.subgoals_applied == 0
