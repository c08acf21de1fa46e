"""Dispatching jobs: EDF order, the finish-time auction, legs one at a time, station bindings,
parking, a job given back; and the deadlock guard's yield."""

from __future__ import annotations

import math

import pytest

from cell.scenario import load_scenario, scenario_from_dict, scenario_to_yaml_dict
from workcell_server.deadlock import DeadlockGuard
from workcell_server.dispatch import Dispatcher, FleetRobot


def _floor(jobs: list[dict]):
    d = scenario_to_yaml_dict(load_scenario("shop_floor_fleet"))
    d["robots"] = d["robots"][:2]
    d.pop("jobs", None)
    d["jobs"] = jobs
    return scenario_from_dict(d)


def _job(jid: str, src: str, dst: str, release: float, deadline: float) -> dict:
    return {"id": jid, "from": src, "to": dst, "release": release, "deadline": deadline, "load_s": 5, "unload_s": 5}


def _robot(rid: str, x: float, y: float, t: float = 0.0, **kw) -> FleetRobot:
    fields = {"task_id": 0, "task_state": "none", "cargo": None, "last_delivered": None, "max_speed_mps": 0.5,
              "radius_m": 0.25}
    fields.update(kw)
    return FleetRobot(id=rid, t_s=t, x=x, y=y, **fields)


def test_earliest_deadline_first_to_the_lowest_finish_bid() -> None:
    s = _floor([_job("late", "setup_a", "m4_port", 0, 400), _job("soon", "setup_b", "m1_port", 0, 100),
                _job("future", "setup_a", "m2_port", 50, 150)])
    fleet = Dispatcher(s)
    near, far = _robot("amr1", 20.0, 8.0), _robot("amr2", 2.0, 8.0)  # amr2 next to the set-up ports
    orders = {o.robot_id: o for o in fleet.update(0.0, [near, far])}
    # 'soon' goes first (deadline 100) and to amr2 (it finishes first); 'late' to the other; 'future' not released
    assert (orders["amr2"].job_id, orders["amr2"].kind, orders["amr2"].station) == ("soon", "pickup", "setup_b")
    assert (orders["amr1"].job_id, orders["amr1"].station) == ("late", "setup_a")
    assert [a["job"] for a in fleet.stats.assignments] == ["soon", "late"] and fleet.job_state("future") == "queued"
    # not held yet: sent again; held: not sent
    again = fleet.update(0.1, [near, _robot("amr2", 2.0, 8.0, t=0.1, task_id=orders["amr2"].task_id,
                                            task_state="driving")])
    assert [o.robot_id for o in again] == ["amr1"] and fleet.stats.resends == 1


def test_the_next_leg_only_once_the_load_is_on_board_then_parking() -> None:
    s = _floor([_job("j1", "setup_a", "m1_port", 0, 100)])
    fleet = Dispatcher(s)
    (pick,) = fleet.update(0.0, [_robot("amr1", 0.8, 12.2), _robot("amr2", 2.2, 12.2, task_id=0)])
    rid = pick.robot_id
    holding = dict(task_id=pick.task_id, task_state="docking")
    assert fleet.update(5.0, [_robot(rid, 1.0, 9.0, t=5.0, **holding)]) == []  # docked, still loading
    (drop,) = fleet.update(10.0, [_robot(rid, 1.0, 9.0, t=10.0, **{**holding, "task_state": "done"}, cargo="j1")])
    assert (drop.kind, drop.job_id, drop.station, drop.task_id) == ("dropoff", "j1", "m1_port", pick.task_id + 1)
    assert (drop.x, drop.y) == (7.5, 6.5)
    done = _robot(rid, 7.5, 6.5, t=40.0, task_id=drop.task_id, task_state="done", last_delivered="j1")
    (park,) = fleet.update(40.0, [done])
    assert fleet.job_state("j1") == "delivered" and park.kind == "park" and (park.x, park.y) == (0.8, 12.2)


def test_a_station_is_bound_to_one_job_at_a_time() -> None:
    s = _floor([_job("a", "setup_a", "m1_port", 0, 100), _job("b", "setup_a", "m2_port", 0, 110)])
    fleet = Dispatcher(s)
    orders = fleet.update(0.0, [_robot("amr1", 0.8, 12.2), _robot("amr2", 2.2, 12.2)])
    assert [o.job_id for o in orders] == ["a"] and fleet.job_state("b") == "queued"  # setup_a is a's
    rid = orders[0].robot_id
    other = "amr2" if rid == "amr1" else "amr1"
    loaded = _robot(rid, 1.5, 9.0, t=9.0, task_id=orders[0].task_id, task_state="done", cargo="a")
    assert [o.job_id for o in fleet.update(9.0, [loaded, _robot(other, 2.2, 12.2, t=9.0)])] == ["a"]  # dropoff only
    away = _robot(rid, 4.0, 8.0, t=12.0, task_id=orders[0].task_id + 1, task_state="driving", cargo="a")
    (b,) = fleet.update(12.0, [away, _robot(other, 2.2, 12.2, t=12.0)])  # 3 m off the port: setup_a is free
    assert (b.robot_id, b.job_id) == (other, "b")


def test_a_robot_that_stops_gives_its_job_back_and_a_silent_one_gets_none() -> None:
    s = _floor([_job("j1", "setup_a", "m1_port", 0, 100)])
    fleet = Dispatcher(s)
    (o,) = fleet.update(0.0, [_robot("amr1", 0.8, 12.2), _robot("amr2", 2.2, 12.2, t=-10.0)])  # amr2 unheard 10 s
    assert o.robot_id == "amr1"
    (again,) = fleet.update(1.0, [_robot("amr1", 0.8, 11.8, t=1.0, task_id=o.task_id, task_state="driving",
                                         running=False), _robot("amr2", 2.2, 12.2, t=1.0)])
    assert fleet.stats.returned == 1 and (again.robot_id, again.job_id) == ("amr2", "j1")


def test_a_deadlocked_pair_has_the_robot_without_a_load_step_aside() -> None:
    guard = DeadlockGuard()
    a = dict(task_id=3, task_state="driving")
    out = []
    for k in range(70):  # nose to nose 1.0 m apart in an aisle, neither moving, for 7 s
        t = 0.1 * k
        out += guard.update(t, [_robot("amr1", 10.0, 8.0, t=t, cargo="j1", **a), _robot("amr2", 11.0, 8.0, t=t, **a)])
    (y,) = out
    assert (y.robot_id, y.other_id, y.deadlock, guard.deadlocks) == ("amr2", "amr1", True, 1)
    # amr2 faces -x: its right is +y; the step goes aside and back (away from amr1)
    assert y.x > 11.0 and y.y > 8.0 and math.hypot(y.x - 11.0, y.y - 8.0) == pytest.approx(1.2)


def test_an_idle_robot_in_the_way_makes_room_and_a_docked_one_does_not() -> None:
    guard = DeadlockGuard(clear=lambda a, b, r: None if b[1] > a[1] else b)  # no room to the robot's right (+y)
    out = []
    for k in range(70):
        t = 0.1 * k
        out += guard.update(t, [_robot("amr1", 10.0, 8.0, t=t, task_id=2, task_state="driving"),
                                _robot("amr2", 11.0, 8.0, t=t, task_id=1, task_state="done")])
    (y,) = out
    assert (y.robot_id, y.deadlock, guard.blockers) == ("amr2", False, 1) and y.y < 8.0  # to its left instead
    docked = DeadlockGuard()
    for k in range(70):
        t = 0.1 * k
        assert docked.update(t, [_robot("amr1", 10.0, 8.0, t=t, task_id=2, task_state="driving"),
                                 _robot("amr2", 11.0, 8.0, t=t, task_id=1, task_state="docking")]) == []


def test_a_robot_dithering_round_another_is_blocked_too() -> None:
    guard = DeadlockGuard()
    out = []
    for k in range(70):  # amr1 sways 0.6 m across its way to (20, 8), never nearer; amr2 parked in front
        t = 0.1 * k
        sway = 0.3 * math.sin(k / 5)
        out += guard.update(t, [_robot("amr1", 10.0, 8.0 + sway, t=t, task_id=2, task_state="driving", goal=(20.0, 8.0)),
                                _robot("amr2", 11.0, 8.0, t=t, task_id=1, task_state="done")])
    assert [(y.robot_id, y.deadlock) for y in out] == [("amr2", False)]


def test_a_robot_that_stops_with_a_load_frees_its_docks() -> None:
    s = _floor([_job("a", "setup_a", "m1_port", 0, 100), _job("b", "setup_a", "m1_port", 0, 110)])
    fleet = Dispatcher(s)
    (o,) = fleet.update(0.0, [_robot("amr1", 0.8, 12.2), _robot("amr2", 2.2, 12.2, t=-9.0)])
    crashed = _robot(o.robot_id, 1.0, 9.0, t=9.0, task_id=o.task_id, task_state="done", cargo="a", running=False)
    other = "amr2" if o.robot_id == "amr1" else "amr1"
    out = fleet.update(9.0, [crashed, _robot(other, 2.2 if other == "amr2" else 0.8, 12.2, t=9.0)])
    assert fleet.job_state("a") == "lost" and [(x.robot_id, x.job_id) for x in out] == [(other, "b")]
