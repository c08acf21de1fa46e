"""World stepping: collisions, goals, timeouts, determinism and the Table I straight run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cell.scenario import load_scenario, scenario_from_dict, scenario_to_yaml_dict
from world_sim.recorder import write_trajectory_csv
from world_sim.world import CONTACT_TOL_M, Command, World


def _scenario(**changes):
    d = scenario_to_yaml_dict(load_scenario("table1"))
    d.update(changes)
    return scenario_from_dict(d)


def _robot(rid: str, start, heading: float, goal, **kw) -> dict:
    row = {"id": rid, "start": start, "heading": heading, "goal": goal, "max_speed": 0.5,
           "max_turn_rate": 100, "radius": 0.25}  # fmt: skip
    row.update(kw)
    return row


def _run(world: World, commands: dict, max_ticks: int = 2000) -> None:
    for _ in range(max_ticks):
        if world.done:
            return
        world.step(commands)


def test_collision_with_wall() -> None:
    s = _scenario(robots=[_robot("a", [0, 0], 0, [5, 0])], obstacles=[], walls=[[[2, -1], [2, 1]]])
    w = World(s)
    _run(w, {"a": Command(0.5, 0.0)})
    ev = w.events[-1]
    assert (ev.kind, ev.other_id) == ("collision", "wall")
    assert ev.t == pytest.approx(3.5)  # rim reaches x = 2 when the centre is at 1.75
    assert w.robot_states()["a"].v == 0.0
    w.step({"a": Command(0.5, 0.0)})  # ignored after the collision
    assert w.robot_states()["a"].x == pytest.approx(1.75)


def test_collision_with_obstacle() -> None:
    obs = [{"id": "o", "start": [4, 0], "heading": 180, "speed": 0.5, "radius": 0.25}]
    s = _scenario(robots=[_robot("a", [0, 0], 0, [9, 0])], obstacles=obs, walls=[])
    w = World(s)
    _run(w, {"a": Command(0.5, 0.0)})
    ev = w.events[0]
    assert (ev.kind, ev.other_id, ev.t) == ("collision", "o", pytest.approx(3.5))
    assert w.summary()["outcome"] == "collision"


def test_collision_robot_vs_robot_flags_both() -> None:
    robots = [_robot("a", [0, 0], 0, [9, 0]), _robot("b", [3, 0], 180, [-5, 0])]
    w = World(_scenario(robots=robots, obstacles=[], walls=[]))
    _run(w, {"a": Command(0.5, 0.0), "b": Command(0.5, 0.0)})
    kinds = {(e.robot_id, e.other_id, e.kind) for e in w.events}
    assert kinds == {("a", "b", "collision"), ("b", "a", "collision")}
    assert w.events[0].t == pytest.approx(2.5)
    assert w.clearance("a") <= CONTACT_TOL_M


def test_reached_and_timeout() -> None:
    robots = [_robot("a", [0, 0], 0, [1, 0]), _robot("b", [0, 5], 90, [0, 20])]
    w = World(_scenario(robots=robots, obstacles=[], walls=[], duration=4.0))
    _run(w, {"a": Command(0.5, 0.0), "b": Command(0.0, 0.0)})
    summ = w.summary()
    assert summ["robots"]["a"]["outcome"] == "reached"
    # within goal_tolerance 0.15 m after 0.85 m at 0.5 m/s
    assert summ["robots"]["a"]["time_to_goal_s"] == pytest.approx(1.7)
    assert summ["robots"]["b"]["outcome"] == "timeout"
    assert summ["outcome"] == "timeout" and summ["ticks"] == 40
    assert w.t == 40 * 0.1


def test_clearance_and_missing_command_reuse() -> None:
    s = _scenario(robots=[_robot("a", [0, 0], 0, [9, 0])], obstacles=[], walls=[[[0, 2], [9, 2]]])
    w = World(s)
    assert w.clearance("a") == pytest.approx(1.75)
    w.step({"a": Command(0.5, 0.0, subgoal=(1.0, 1.0))})
    w.step({})  # reuses the last command, subgoal included
    w.step({"a": Command(0.5, 0.0)})
    assert w.robot_states()["a"].x == pytest.approx(0.15)
    summ = w.summary()["robots"]["a"]
    assert (summ["interventions"], summ["subgoal_episodes"]) == (2, 1)
    assert summ["path_length_m"] == pytest.approx(0.15)


def _straight(world: World) -> None:
    while not world.done:
        world.step({"amr1": Command(0.3, 0.0)})


def test_same_seed_identical_rows_and_csv(tmp_path) -> None:
    s = load_scenario("table1")
    runs = []
    for k in range(2):
        w = World(s, seed=5)
        for _ in range(30):
            w.step({"amr1": Command(0.3, 0.1, subgoal=(3.0, 7.0))})
        runs.append((w.trajectory_rows(), w.sonar("amr1")))
        write_trajectory_csv(w.trajectory_rows(), tmp_path / f"run{k}.csv")
    assert runs[0][0] == runs[1][0]
    assert np.array_equal(runs[0][1], runs[1][1])
    assert (tmp_path / "run0.csv").read_bytes() == (tmp_path / "run1.csv").read_bytes()
    header = (tmp_path / "run0.csv").read_text().splitlines()[0]
    assert header.startswith("tick,t,kind,id,x,y,theta")
    assert len(runs[0][0]) == 31 * 5  # (initial + 30 ticks) x (1 robot + 4 obstacles)


def test_different_seed_different_sonar() -> None:
    s = load_scenario("table1")
    assert not np.array_equal(World(s, seed=1).sonar("amr1"), World(s, seed=2).sonar("amr1"))


def test_table1_straight_run_hits_obs1() -> None:
    w = World(load_scenario("table1"))
    _straight(w)
    ev = w.events[0]
    assert (ev.kind, ev.other_id) == ("collision", "obs1")
    # Ramp 0.05 m/s per tick (max_accel 0.5) loses 0.075 m against an instant start, so
    # contact (centre distance 0.5 m) comes 0.15 s after the 8.8 s of a full-speed start.
    assert ev.t == pytest.approx(9.0)
    obs1 = next(o for o in w.obstacle_states() if o.id == "obs1")
    assert math.dist((ev.x, ev.y), (obs1.x, obs1.y)) == pytest.approx(0.5, abs=0.05)


def test_table1_straight_run_without_accel_limit_at_8_8s() -> None:
    d = scenario_to_yaml_dict(load_scenario("table1"))
    del d["robots"][0]["max_accel"]
    w = World(scenario_from_dict(d))
    _straight(w)
    assert (w.events[0].other_id, w.events[0].t) == ("obs1", pytest.approx(8.8))


def test_culling_a_large_wall_set_changes_nothing(monkeypatch) -> None:
    """Above CULL_ABOVE segments only the nearby ones are cast and measured: same rows as all."""
    import numpy as np

    import world_sim.world as world_mod
    from cell.scenario import load_scenario, scenario_from_dict, scenario_to_yaml_dict

    d = scenario_to_yaml_dict(load_scenario("table1"))
    rng = np.random.default_rng(3)
    pts = rng.uniform(-10.0, 16.0, (400, 2))
    pts = pts[np.hypot(pts[:, 0] - 3.0, pts[:, 1] - 0.1) > 1.0]  # none on the robot
    d["walls"] = [[[float(x), float(y)], [float(x + 0.2), float(y + 0.1)]] for x, y in pts]
    s = scenario_from_dict(d)

    def rows() -> list[dict]:
        w = World(s, seed=0)
        for k in range(60):
            w.step({"amr1": Command(0.3, 0.4 * np.sin(k / 7.0))})
        return w.trajectory_rows()

    assert len(s.wall_segments()) > world_mod.CULL_ABOVE  # the culled path is the one taken
    culled = rows()
    monkeypatch.setattr(world_mod, "CULL_ABOVE", 10**9)  # every segment, every tick
    assert rows() == culled
