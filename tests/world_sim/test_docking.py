"""Loads and unloads decided by the world: docked still at the right station, for long enough."""

from __future__ import annotations

import pytest

from cell.routing import job_cycle_times
from cell.scenario import load_scenario, scenario_from_dict, scenario_to_yaml_dict
from world_sim.docking import JobBook
from world_sim.world import Command, World

DT = 0.1


def _scenario(**job):
    d = scenario_to_yaml_dict(load_scenario("shop_floor"))
    d["robots"][0].pop("goal")
    d["obstacles"] = []
    d["jobs"] = [{"id": "j1", "from": "setup", "to": "m1_port", "release": 1.0, "deadline": 30, "load_s": 0.5,
                  "unload_s": 0.3, **job}]
    return scenario_from_dict(d)


def _dock(book: JobBook, t: float, x: float, y: float, v: float = 0.0, job: str | None = "j1", dock: bool = True):
    return book.step(round(t, 9), DT, "amr1", x, y, v, job, dock)


def test_a_job_is_loaded_after_its_release_and_unloaded_at_its_machine() -> None:
    book = JobBook(_scenario())
    setup, port = (1.0, 7.0), (6.3, 4.6)
    events = [_dock(book, DT * k, *setup) for k in range(1, 11)]  # docked before the release: nothing
    assert not any(events) and book.cargo("amr1") is None
    events = [e for k in range(11, 20) for e in _dock(book, DT * k, *setup)]
    assert events == [("loaded", "j1")] and book.cargo("amr1") == "j1"
    truth = book.jobs["j1"]
    assert truth.t_load_start_s == pytest.approx(1.0) and truth.t_loaded_s == pytest.approx(1.5)
    assert _dock(book, 2.0, *setup) == []  # the load is on board: docking at the pickup again unloads nothing
    events = [e for k in range(30, 40) for e in _dock(book, DT * k, *port)]
    assert events == [("delivered", "j1")] and book.all_delivered and book.last_delivered("amr1") == "j1"
    rec = book.summary(4.0, {"amr1": 12.0})["jobs"][0]
    assert rec["t_delivered_s"] == pytest.approx(3.2) and rec["late"] is False and rec["robot_id"] == "amr1"


def test_moving_off_the_dock_starts_the_load_again_and_wrong_docks_are_refused() -> None:
    book = JobBook(_scenario(release=0.0))
    for k in range(1, 4):
        _dock(book, DT * k, 1.0, 7.0)
    assert book.docked_s("amr1") == pytest.approx(0.3)
    _dock(book, 0.4, 1.0, 7.0, v=0.2)  # rolling: not docked
    assert book.docked_s("amr1") == 0.0
    _dock(book, 0.5, 1.0, 7.3)  # still, but 0.3 m off the station (tolerance 0.15 m)
    assert book.docked_s("amr1") == 0.0
    _dock(book, 0.6, 1.0, 7.0, job="nope")
    _dock(book, 0.7, 6.3, 4.6)  # at the machine with nothing on board: not a dock for j1's unload
    assert book.cargo("amr1") is None and book.docked_s("amr1") == 0.0
    assert book.robots["amr1"].dock_refused == 1


def test_a_late_job_is_counted_late_and_the_run_ends_when_all_are_delivered() -> None:
    s = _scenario(release=0.0, deadline=0.15, load_s=0.0, unload_s=0.0)  # delivered at 0.2 s
    world = World(s)
    world._pose[0, :2] = (1.0, 7.0)  # at the set-up port  # noqa: SLF001 - a test teleport
    world.step({"amr1": Command(0.0, 0.0, job="j1", dock=True)})
    assert world.jobs.cargo("amr1") == "j1" and not world.done
    world._pose[0, :2] = (6.3, 4.6)  # noqa: SLF001
    for _ in range(6):
        world.step({"amr1": Command(0.0, 0.0, job="j1", dock=True)})
    assert world.done and world.summary()["outcome"] == "reached"
    prod = world.summary()["production"]
    assert (prod["completed"], prod["late"], prod["total"]) == (1, 1, 1)
    assert prod["lateness_max_s"] > 0 and prod["robots"]["amr1"]["utilisation"] == 1.0
    (cycle,) = job_cycle_times(s)["amr1"]  # there and back at top speed (a teleport is faster)
    assert prod["throughput_bound_per_h"] == pytest.approx(3600 / cycle) and prod["throughput_per_h"] == 3600 / 0.2


def test_a_job_not_yet_loaded_can_pass_to_another_robot() -> None:
    d = scenario_to_yaml_dict(_scenario(release=0.0))
    d["robots"].append({**d["robots"][0], "id": "amr2", "start": [3.0, 12.0]})
    book = JobBook(scenario_from_dict(d))
    book.step(0.1, DT, "amr1", 5.0, 5.0, 0.3, "j1", False)  # amr1 starts on it, then stops for good
    assert book.step(0.2, DT, "amr2", 1.0, 7.0, 0.0, "j1", True) == []  # the workcell gave it to amr2
    events = [e for k in range(3, 9) for e in book.step(DT * k, DT, "amr2", 1.0, 7.0, 0.0, "j1", True)]
    assert events == [("loaded", "j1")] and book.jobs["j1"].robot_id == "amr2"
    assert book.robots["amr1"].jobs == [] and book.robots["amr2"].jobs == ["j1"]
    assert book.step(0.9, DT, "amr1", 6.3, 4.6, 0.0, "j1", True) == [] and book.robots["amr1"].dock_refused == 1


def test_the_run_ends_once_no_job_is_left_that_can_be_delivered() -> None:
    d = scenario_to_yaml_dict(_scenario(release=0.0, load_s=0.0))
    d["robots"].append({**d["robots"][0], "id": "amr2", "start": [3.0, 12.0]})
    world = World(scenario_from_dict(d))
    world._pose[0, :2] = (1.0, 7.0)  # amr1 at the set-up port  # noqa: SLF001 - a test teleport
    world.step({"amr1": Command(0.0, 0.0, job="j1", dock=True), "amr2": Command(0.0, 0.0)})
    assert world.jobs.cargo("amr1") == "j1" and not world.done
    world._status[0] = "collision"  # amr1 stops with the load on board  # noqa: SLF001
    world.step({"amr2": Command(0.0, 0.0)})
    assert world.done and world.summary()["outcome"] == "collision"  # not 1,500 s of waiting for it
