"""Scenario loading, round trip and one-line error messages."""

from __future__ import annotations

import copy
import math

import pytest
import yaml

from cell.scenario import (
    ScenarioError,
    list_scenarios,
    load_scenario,
    scenario_from_dict,
    scenario_to_yaml_dict,
)

SHIPPED = {
    "table1", "u_trap", "corridor_door", "zigzag", "cluttered_room",
    "crossing", "head_on", "crossing_both_sides", "patrol_corridor",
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


def test_version_2(tmp_path) -> None:
    d = _base()
    d["version"] = 2
    assert ": version: must be 1" in _error(d, tmp_path)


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
