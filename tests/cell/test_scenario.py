"""Scenario loading, round trip and one-line error messages."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
import yaml

import cell.scenario
from cell.scenario import (
    ScenarioError,
    list_scenarios,
    load_scenario,
    scenario_from_dict,
    scenario_to_yaml_dict,
    with_fleet,
)

SHIPPED = {
    "table1", "u_trap", "corridor_door", "zigzag", "cluttered_room",
    "crossing", "head_on", "crossing_both_sides", "patrol_corridor", "shop_floor", "shop_floor_fleet",
}  # fmt: skip


def test_all_shipped_scenarios_listed_and_load() -> None:
    assert set(list_scenarios()) >= SHIPPED
    for name in list_scenarios():
        s = load_scenario(name)
        assert s.name == name
        assert s.robots


def test_table1_converted_to_si() -> None:
    s = load_scenario("table1")
    r = s.robots[0]
    assert r.start == (3.0, 0.1) and r.goal == (3.0, 7.0)
    assert r.heading_rad == pytest.approx(math.pi / 2)
    assert r.max_turn_rate_radps == pytest.approx(math.radians(100))
    headings = [math.degrees(o.heading_rad) for o in s.obstacles]
    assert headings == pytest.approx([270, 220, 340, 200])
    assert s.wall_segments().shape == (0, 4)


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_round_trip(name: str) -> None:
    s = load_scenario(name)
    again = scenario_from_dict(yaml.safe_load(yaml.safe_dump(scenario_to_yaml_dict(s))))
    assert again == s


def test_wall_segments_from_polylines() -> None:
    s = load_scenario("corridor_door")
    seg = s.wall_segments()
    assert seg.shape == (6, 4)
    assert seg[0].tolist() == [0, 0, 12, 0]


def _base() -> dict:
    return scenario_to_yaml_dict(load_scenario("table1"))


def _error(data: dict, tmp_path) -> str:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def test_max_speed_zero(tmp_path) -> None:
    d = _base()
    d["robots"][0]["max_speed"] = 0
    msg = _error(d, tmp_path)
    assert msg.endswith("bad.yaml: robots[0].max_speed: must be > 0")


def test_missing_robots(tmp_path) -> None:
    d = _base()
    del d["robots"]
    assert ": robots: " in _error(d, tmp_path)


def test_unknown_field(tmp_path) -> None:
    d = _base()
    d["obstacles"][2]["colour"] = "red"
    assert "obstacles[2].colour: unknown field" in _error(d, tmp_path)


def test_both_start_and_waypoints(tmp_path) -> None:
    d = _base()
    d["obstacles"][1]["waypoints"] = [[0, 0], [1, 1]]
    msg = _error(d, tmp_path)
    assert ": obstacles[1]: " in msg and "not both" in msg


def test_unknown_version(tmp_path) -> None:
    d = _base()
    d["version"] = 3
    assert ": version: must be one of 1, 2, got 3" in _error(d, tmp_path)


def test_duplicate_id_and_ranges(tmp_path) -> None:
    d = _base()
    d["obstacles"][3]["id"] = "amr1"
    assert "obstacles[3].id: duplicate id 'amr1'" in _error(d, tmp_path)
    d = _base()
    d["sonar"]["max_range"] = 0.1
    assert "sonar.max_range: must be > min_range" in _error(d, tmp_path)
    d = _base()
    d["walls"] = [[[0, 0]]]
    assert "walls[0]: needs at least 2 items" in _error(d, tmp_path)


def test_non_finite_number() -> None:
    d = copy.deepcopy(_base())
    d["dt"] = float("nan")
    with pytest.raises(ScenarioError, match=r"^x\.yaml: dt: must be a finite number"):
        scenario_from_dict(d, source="x.yaml")


def test_bad_yaml(tmp_path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("version: 1\nrobots: [\n  - id: a\n")
    with pytest.raises(ScenarioError, match=r"broken\.yaml: line \d+: YAML syntax error"):
        load_scenario(path)


def test_missing_file_and_unknown_name(tmp_path) -> None:
    with pytest.raises(ScenarioError, match="file not found"):
        load_scenario(tmp_path / "nope.yaml")
    with pytest.raises(ScenarioError, match="unknown scenario name; shipped: .*table1"):
        load_scenario("no_such_scenario")


def _v2() -> dict:
    d = _base()
    d["version"] = 2
    d["stations"] = [{"id": "S0", "kind": "setup", "pose": [1.0, 0.5, 90.0]},
                     {"id": "M1", "kind": "machine", "pose": [4.0, 6.0, 0.0]}]
    d["machines"] = [{"id": "M1", "polygon": [[4.5, 5.0], [6.0, 5.0], [6.0, 7.0], [4.5, 7.0]]}]
    d["robots"][0]["goal"] = "M1"
    d["obstacles"][0].update(kind="person")
    return d


def test_version_2_stations_machines_and_station_goal() -> None:
    s = scenario_from_dict(_v2(), "v2.yaml")
    assert s.robots[0].goal == (4.0, 6.0) and s.robots[0].goal_station == "M1"
    assert s.station("S0").kind == "setup" and s.station("S0").heading_rad == pytest.approx(math.pi / 2)
    segs = s.wall_segments()
    assert segs.shape[0] == len(scenario_from_dict(_base()).wall_segments()) + 4  # the machine, closed
    assert [4.5, 7.0, 4.5, 5.0] in segs.tolist()
    assert scenario_from_dict(scenario_to_yaml_dict(s), "v2.yaml") == s


def test_vehicle_kind_and_route_known_defaults() -> None:
    d = _v2()
    d["obstacles"] = [
        {"id": "agv", "waypoints": [[0, 0], [5, 0]], "repeat": "patrol", "speed": 0.4, "radius": 0.4, "kind": "agv"},
        {"id": "p", "waypoints": [[0, 1], [5, 1]], "speed": 0.8, "radius": 0.3, "kind": "person"},
        {"id": "cv", "start": [0, 2], "heading": 0, "speed": 0.5, "radius": 0.3},
        {"id": "told", "waypoints": [[0, 3], [5, 3]], "speed": 0.5, "radius": 0.3, "route_known": False},
        {"id": "straight", "start": [0, 4], "heading": 0, "speed": 0.5, "radius": 0.3, "route_known": True},
    ]
    s = scenario_from_dict(d)
    assert [(o.kind, o.route_known) for o in s.obstacles] == [
        ("agv", True), ("person", False), ("other", False), ("other", False), ("other", True)]
    d1 = {k: v for k, v in _base().items() if k not in ("stations", "machines", "jobs", "schedule")}
    d1["version"] = 1  # version 1: waypoint vehicles known, constant velocity not
    for o in d1["obstacles"]:
        for name in ("route_known", "kind"):
            o.pop(name, None)
    v1 = scenario_from_dict(d1)
    assert all(o.route_known == (o.waypoints is not None) for o in v1.obstacles)


@pytest.mark.parametrize(("mutate", "message"), [
    (lambda d: d["robots"][0].update(goal="M9"), "robots[0].goal: no station 'M9' (stations: M1, S0)"),
    (lambda d: d["machines"][0].update(polygon=[[0, 0], [2, 2], [2, 0], [0, 2]]), "machines[0].polygon: must be a simple"),
    (lambda d: d["stations"].append({"id": "S0", "kind": "depot", "pose": [0, 0, 0]}), "stations[2].id: duplicate id 'S0'"),
    (lambda d: d["stations"][0].update(kind="warehouse"), "stations[0].kind:"),
    (lambda d: d["obstacles"][0].update(kind="robot"), "obstacles[0].kind:"),
    (lambda d: d["machines"].append({"id": "M2", "polygon": [[1.0, -2.0], [5.0, -2.0], [5.0, 2.0], [1.0, 2.0]]}),
     "robots[0].start: robot amr1 starts inside machine M2"),
])
def test_version_2_errors_name_the_field(tmp_path, mutate, message) -> None:
    d = _v2()
    mutate(d)
    assert message in _error(d, tmp_path)


def test_version_1_refuses_version_2_fields(tmp_path) -> None:
    d = _v2()
    d["version"] = 1
    assert "stations: needs version: 2" in _error(d, tmp_path)
    d.pop("stations"), d.pop("machines")
    assert "robots[0].goal: a station goal needs version: 2" in _error(d, tmp_path)


@pytest.mark.parametrize(("mutate", "message"), [
    (lambda d: d["robots"][0].update(id="amr/1"), "robots[0].id: must match"),
    (lambda d: d["obstacles"][0].update(id="**"), "obstacles[0].id: must match"),
    (lambda d: d.update(dt=1e-9, duration=1e9), "duration: must be <= 86400"),
    (lambda d: d.update(dt=1e-5, duration=1000), "duration: duration / dt = 1e+08 ticks"),
    (lambda d: d.update(seed=-1), "seed: must be >= 0"),
    (lambda d: d["robots"][0].update(start=[3.0, 5.1]), "robots[0].start: robot amr1 starts touching vehicle obs1"),
    (lambda d: d.update(walls=[[[2.9, 0.0], [3.1, 0.3]]]), "robots[0].start: robot amr1 starts touching a wall"),
    (lambda d: d["robots"].append({**d["robots"][0], "id": "amr2", "start": [3.3, 0.1]}),
     "robots[1].start: robot amr2 starts touching robot amr1"),
])
def test_unsafe_names_unbounded_runs_and_bad_starts_are_refused(tmp_path, mutate, message) -> None:
    d = _base()
    mutate(d)
    assert message in _error(d, tmp_path)


def test_a_binary_file_is_a_clear_error(tmp_path) -> None:
    bad = tmp_path / "bin.yaml"
    bad.write_bytes(b"\x00\x01\xff\xfe")
    with pytest.raises(ScenarioError, match=r"bin\.yaml: not a UTF-8 text file"):
        load_scenario(bad)


def _jobs() -> dict:
    d = _v2()
    d["stations"].append({"id": "M2", "kind": "machine", "pose": [2.0, 6.0, 0.0]})
    d["robots"][0].pop("goal")
    d["jobs"] = [{"id": "j2", "from": "S0", "to": "M2", "release": 5, "deadline": 50, "load_s": 2, "unload_s": 3},
                 {"id": "j1", "from": "S0", "to": "M1", "deadline": 40}]
    return d


def test_jobs_need_no_goal_and_come_in_release_order() -> None:
    s = scenario_from_dict(_jobs())
    assert s.has_jobs and s.robots[0].goal == s.robots[0].start  # it parks where it starts
    assert [(j.id, j.release_s, j.load_s, j.unload_s) for j in s.jobs] == [("j1", 0.0, 0.0, 0.0), ("j2", 5.0, 2.0, 3.0)]
    assert scenario_from_dict(scenario_to_yaml_dict(s)) == s


def test_a_schedule_is_drawn_the_same_every_time() -> None:
    d = _jobs()
    d.pop("jobs")
    d["schedule"] = {"rate_per_h": 120, "seed": 3, "from": "S0", "to": ["M1", "M2"], "deadline_s": 100, "count": 12,
                     "load_s": 4}
    a, b = scenario_from_dict(d), scenario_from_dict(copy.deepcopy(d))
    assert a.jobs == b.jobs and len(a.jobs) == 12 and a.jobs[0].id == "job01"
    releases = [j.release_s for j in a.jobs]
    assert releases == sorted(releases) and releases[0] > 0
    assert 3600 / 120 * 0.4 < releases[-1] / 12 < 3600 / 120 * 2  # about one every 30 s
    assert {j.to_station for j in a.jobs} == {"M1", "M2"} and all(j.deadline_s == pytest.approx(j.release_s + 100)
                                                                 for j in a.jobs)
    d["schedule"]["seed"] = 4
    assert scenario_from_dict(d).jobs != a.jobs


@pytest.mark.parametrize(("mutate", "message"), [
    (lambda d: d["jobs"][0].update(to="M9"), "jobs[0].to: no station 'M9'"),
    (lambda d: d["jobs"][0].update({"from": "M2"}), "jobs[0].to: must differ from 'from'"),
    (lambda d: d["jobs"][0].update(deadline=5), "jobs[0].deadline: must be after its release"),
    (lambda d: d["jobs"][1].update(id="j2"), "jobs[1].id: duplicate id 'j2'"),
    (lambda d: d["jobs"][0].update(load_s=-1), "jobs[0].load_s:"),
    (lambda d: d.update(schedule={"rate_per_h": 1, "from": "S0", "to": ["M1"], "deadline_s": 9, "count": 1}),
     "schedule: give either jobs or a schedule"),
    (lambda d: (d.pop("jobs"), d.update(schedule={"rate_per_h": 1, "from": "S0", "to": ["S0"], "deadline_s": 9,
                                                   "count": 1})), "schedule.to: must name a station other than"),
    (lambda d: d.pop("jobs"), "robots[0].goal: required (only a scenario with jobs"),
])
def test_job_errors_name_the_field(tmp_path, mutate, message) -> None:
    d = _jobs()
    mutate(d)
    assert message in _error(d, tmp_path)


def test_a_fleet_of_n_takes_the_first_robots_or_adds_more_at_free_depots() -> None:
    s = load_scenario(Path(cell.scenario.__file__).resolve().parent / "scenarios" / "shop_floor_fleet.yaml")
    assert [r.id for r in with_fleet(s, 2).robots] == ["amr1", "amr2"]
    six = with_fleet(s, 6)
    assert [r.id for r in six.robots] == ["amr1", "amr2", "amr3", "amr4", "amr5", "amr6"]
    assert six.robots[4].start == s.station("park5").position == six.robots[4].goal  # it parks where it starts
    assert six.robots[5].max_speed_mps == s.robots[0].max_speed_mps
    with pytest.raises(ScenarioError, match="9 robots do not fit: 4 robots and 4 free depot stations"):
        with_fleet(s, 9)


def test_a_json_scenario_is_the_same_scenario_and_its_errors_are_one_line(tmp_path) -> None:
    import json

    d = scenario_to_yaml_dict(load_scenario("shop_floor"))
    path = tmp_path / "sf.json"
    path.write_text(json.dumps(d))
    s = load_scenario(path)
    assert s.walls == load_scenario("shop_floor").walls and s.machines == load_scenario("shop_floor").machines
    assert s.wall_segments().tolist() == load_scenario("shop_floor").wall_segments().tolist()
    for text, needle in (('{"name": "x",\n "dt": }', "sf.json: line 2: JSON syntax error"),
                         ('{"name": "x", "dt": NaN}', "NaN is not a number JSON has")):
        path.write_text(text)
        with pytest.raises(ScenarioError, match=needle) as info:
            load_scenario(path)
        assert "\n" not in str(info.value)


def test_wall_segments_of_polylines_of_every_length_and_closed_machines() -> None:
    d = _v2()
    d["walls"] = [[[0, 0], [1, 0], [1, 1]], [[5, 5], [6, 5]], [[8, 8], [9, 8], [9, 9], [8, 9], [8, 8]]]
    segs = scenario_from_dict(d).wall_segments().tolist()
    assert segs == [[0, 0, 1, 0], [1, 0, 1, 1], [5, 5, 6, 5], [8, 8, 9, 8], [9, 8, 9, 9], [9, 9, 8, 9], [8, 9, 8, 8],
                    [4.5, 5, 6, 5], [6, 5, 6, 7], [6, 7, 4.5, 7], [4.5, 7, 4.5, 5]]
