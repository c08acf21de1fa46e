"""The fms shop-floor suites, the shipped shop_floor scenario and the layout drawing."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon

from cell.scenario import Scenario, load_scenario, scenario_from_dict
from deploy.fms_suite import LANE_CLEAR_M, fms_scenario, fms_suite_size
from deploy.plot import draw_layout, draw_map
from deploy.suites import generate_suite, is_suite, write_suite

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

EPS_M = 1e-6


@pytest.fixture(scope="module")
def fms50() -> list[Scenario]:
    return generate_suite("fms-50")  # every scene validated through scenario_from_dict


def test_scene_depends_only_on_its_index() -> None:
    assert generate_suite("fms-4") == generate_suite("fms-9")[:4]
    assert fms_scenario(7) == fms_scenario(7) and fms_scenario(7) != fms_scenario(8)
    assert fms_scenario(7, root_seed=1) != fms_scenario(7)


def test_a_scene_whose_first_floor_has_no_trip_round_a_corner_draws_the_next() -> None:
    # fms 419: its first floor (3 machines, three ports) has no port whose line from the set-up
    # station or another port cuts a machine, and fms-420 and longer suites could not be made;
    # the scene now draws its next floor from the same generator (scenes with a trip are unchanged)
    s = scenario_from_dict(fms_scenario(419), "fms-0419")
    (robot,) = s.robots
    swept = LineString([robot.start, robot.goal]).buffer(robot.radius_m)
    assert any(swept.intersects(Polygon(m.polygon)) for m in s.machines)
    assert len(generate_suite("fms-421")) == 421


def test_suite_names() -> None:
    assert is_suite("fms-200") and is_suite("fms-static-200") and is_suite("random-3")
    assert not is_suite("fms-") and not is_suite("fms-static") and not is_suite("shop_floor")
    assert fms_suite_size("fms-12") == (12, False) and fms_suite_size("fms-static-3") == (3, True)
    with pytest.raises(ValueError, match="fms-N"):
        fms_suite_size("fms-static-0")


def test_static_suite_is_the_same_floor_without_vehicles(fms50: list[Scenario]) -> None:
    for moving, static in zip(fms50[:20], generate_suite("fms-static-20"), strict=True):
        assert static.name == moving.name.replace("fms-", "fms-static-")
        assert static.obstacles == ()
        assert (static.machines, static.stations, static.walls) == (moving.machines, moving.stations, moving.walls)
        assert static.robots == moving.robots and static.duration_s == moving.duration_s
    assert sum(len(s.obstacles) for s in fms50[:20]) > 20  # the moving suite does have vehicles


def _floor(s: Scenario) -> Polygon:
    (outer,) = s.walls
    return Polygon(outer[:-1])


def test_layout_goal_and_a_route_that_must_turn(fms50: list[Scenario]) -> None:
    for s in fms50:
        (robot,) = s.robots
        assert 3 <= len(s.machines) <= 12 and s.station("setup").kind == "setup"  # 2 x 2 less a bay .. 3 x 4
        assert robot.goal_station is not None and s.station(robot.goal_station).kind == "machine"
        blocks = [Polygon(m.polygon) for m in s.machines]
        swept = LineString([robot.start, robot.goal]).buffer(robot.radius_m)
        assert any(swept.intersects(b) for b in blocks), s.name  # driving straight would hit a machine
        for st in s.stations:  # every station stands on the floor, clear of machines by more than the robot
            assert _floor(s).contains(Point(st.x, st.y))
            assert min(Point(st.x, st.y).distance(b) for b in blocks) >= robot.radius_m + 0.3, (s.name, st.id)
        # aisles 1.6-2.5 m: the gap between two blocks of one row, or from a block to the wall
        for a in blocks:
            gaps = [a.distance(b) for b in blocks if b is not a] + [a.distance(_floor(s).exterior)]
            assert 1.6 - EPS_M <= min(gaps) <= 2.5 + EPS_M, s.name


def test_vehicles_start_clear_and_keep_to_the_aisles(fms50: list[Scenario]) -> None:
    kinds = set()
    for s in fms50:
        (robot,) = s.robots
        blocks = [Polygon(m.polygon) for m in s.machines]
        wall = _floor(s).exterior
        for o in s.obstacles:
            kinds.add((o.kind, o.route_known))
            start = Point(o.waypoints[0])
            assert start.distance(Point(robot.start)) >= 1.2 + o.radius_m - EPS_M, (s.name, o.id)
            assert start.distance(Point(robot.goal)) >= 0.8 + o.radius_m - EPS_M, (s.name, o.id)
            route = LineString(o.waypoints)
            need = o.radius_m + LANE_CLEAR_M
            assert min(route.distance(b) for b in blocks) >= need, (s.name, o.id)
            assert route.distance(wall) >= need and _floor(s).contains(route), (s.name, o.id)
            assert o.kind != "person" or not o.route_known
    assert {("agv", True), ("forklift", True), ("cart", True), ("person", False)} <= kinds


def test_written_files_are_named_by_suite(tmp_path) -> None:
    paths = write_suite("fms-static-2", tmp_path)
    assert [p.name for p in paths] == ["fms-static-0000.yaml", "fms-static-0001.yaml"]
    assert load_scenario(paths[1]) == scenario_from_dict(fms_scenario(1, static=True))


def test_shop_floor_scenario() -> None:
    s = load_scenario("shop_floor")
    assert s.version == 2 and len(s.machines) >= 6
    assert [st.kind for st in s.stations].count("setup") == 1
    (robot,) = s.robots
    assert robot.start == s.station("setup").position and s.station(robot.goal_station).kind == "machine"
    assert any(LineString([robot.start, robot.goal]).intersects(Polygon(m.polygon)) for m in s.machines)
    agvs = [o for o in s.obstacles if o.kind == "agv"]
    assert len(agvs) >= 2 and all(o.route_known and o.repeat in ("patrol", "loop") for o in agvs)
    assert any(o.kind == "forklift" for o in s.obstacles)
    assert any(o.kind == "person" and not o.route_known for o in s.obstacles)
    blocks = [Polygon(m.polygon) for m in s.machines]
    for o in s.obstacles:
        route = LineString(o.waypoints)
        assert min(route.distance(b) for b in blocks) >= o.radius_m + 0.1, o.id
        assert route.distance(_floor(s).exterior) >= o.radius_m + 0.1, o.id
        assert Point(o.waypoints[0]).distance(Point(robot.start)) >= 1.0, o.id


def test_draw_layout_adds_one_patch_per_machine() -> None:
    s = load_scenario("shop_floor")
    fig, ax = plt.subplots()
    patches = draw_layout(ax, s)
    assert len(patches) == len(s.machines) and all(p in ax.patches for p in patches)
    for p, m in zip(patches, s.machines, strict=True):
        assert np.allclose(p.get_xy()[: len(m.polygon)], m.polygon)
    plt.close(fig)


def test_draw_map_with_routes_and_machines_writes_a_png(tmp_path) -> None:
    s = load_scenario("shop_floor")
    routes = [{"robot_id": "amr1", "version": 1, "t_s": 0.0, "waypoints": [[1.0, 7.0], [2.4, 5.0], [16.3, 5.0]]},
              {"robot_id": "amr1", "version": 2, "t_s": 12.5, "waypoints": [[8.0, 5.0], [16.3, 4.6]]}]
    rows = [{"t": f"{t:.1f}", "kind": "robot", "id": "amr1", "x": f"{1 + 0.4 * t:.2f}", "y": "5.0"} for t in range(5)]
    for trajectory in ([], rows):
        out = draw_map(s, trajectory, tmp_path / f"map{len(trajectory)}.png", routes=routes)
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert draw_map(load_scenario("table1"), [], tmp_path / "t1.png").stat().st_size > 0  # old call unchanged
