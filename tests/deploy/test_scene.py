"""Foxglove SceneUpdates: the floor and per-tick frames from hand-made messages, checked against
the shipped foxglove.SceneUpdate JSON schema (and a strict copy: every field written, none unknown)."""

from __future__ import annotations

import copy
import json
from typing import Any

import jsonschema
import pytest

from cell.scenario import load_scenario
from deploy.scene import SCENE_SCHEMA_NAME, SceneBuilder, floor_update, scene_schema, stamp
from protocol.messages import ObstacleTracks, RobotState, Route, Subgoal, Tick


def strict(schema: Any) -> Any:
    """``schema`` with every object's properties required and no others allowed."""
    out = copy.deepcopy(schema)
    stack = [out]
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            if node.get("type") == "object" and "properties" in node:
                node["required"] = sorted(node["properties"])
                node["additionalProperties"] = False
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)
    return out


VALIDATOR = jsonschema.Draft202012Validator(scene_schema())
STRICT = jsonschema.Draft202012Validator(strict(scene_schema()))


def check(update: dict[str, Any]) -> dict[str, Any]:
    """``update`` if it is a valid, complete SceneUpdate with unique entity ids; it is JSON as written."""
    update = json.loads(json.dumps(update, allow_nan=False))
    VALIDATOR.validate(update)
    STRICT.validate(update)
    ids = [e["id"] for e in update["entities"]]
    assert len(ids) == len(set(ids))
    return update


def by_id(update: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {e["id"]: e for e in update["entities"]}


def state(tick: int, x: float, status: str = "running") -> RobotState:
    return RobotState(sender="world", t_sim=tick * 0.1, robot_id="amr1", tick=tick, x=x, y=5.0, theta=0.0,
                      v=0.4, omega=0.0, status=status)


def tracks(tick: int, ids: tuple[str, ...] = ("agv1", "agv2")) -> ObstacleTracks:
    n = len(ids)
    return ObstacleTracks(sender="world", t_sim=tick * 0.1, tick=tick, ids=ids, x=(3.0,) * n, y=(1.0,) * n,
                          vx=(0.3,) * n, vy=(0.0,) * n, radius=(0.35,) * n)


def tick(k: int, obstacles: tuple[str, ...] = ("agv1", "agv2")) -> Tick:
    return Tick(sender="world", t_sim=k * 0.1, tick=k, dt_s=0.1, robots=("amr1",), obstacles=obstacles)


def test_the_schema_is_foxgloves() -> None:
    schema = scene_schema()
    assert schema["title"] == SCENE_SCHEMA_NAME
    entity = schema["properties"]["entities"]["items"]["properties"]
    assert {"cubes", "cylinders", "lines", "texts", "spheres"} <= set(entity)
    assert stamp(1.5) == {"sec": 1, "nsec": 500_000_000} and stamp(0.0) == {"sec": 0, "nsec": 0}
    with pytest.raises(jsonschema.ValidationError):  # the check can fail
        STRICT.validate({"entities": [{"id": "x"}], "deletions": []})


def test_the_floor() -> None:
    sc = load_scenario("shop_floor")
    floor = check(floor_update(sc))
    ents = by_id(floor)
    assert len(ents["floor/walls"]["lines"]) == len(sc.walls)
    machines = [e for i, e in ents.items() if i.startswith("floor/machine/")]
    assert len(machines) == len(sc.machines) and all(len(m["cubes"]) == 1 for m in machines)  # all rectangles
    m1 = ents["floor/machine/m1"]["cubes"][0]  # 4.8-7.8 x 2.1-3.9
    assert m1["pose"]["position"]["x"] == pytest.approx(6.3) and m1["size"]["x"] == pytest.approx(3.0)
    assert ents["floor/machine/m1"]["lines"][0]["type"] == 1  # LINE_LOOP
    assert {e["texts"][0]["text"] for i, e in ents.items() if i.startswith("floor/station/")} == \
        {s.id for s in sc.stations}
    assert all(e["frame_id"] == "floor" for e in floor["entities"])
    check(floor_update(load_scenario("table1")))  # walls only


def test_one_update_per_tick_once_the_frame_is_complete() -> None:
    b = SceneBuilder(load_scenario("shop_floor"))
    assert b.add(state(0, 2.0)) == [] and b.add(tick(0)) == []
    [(t0, u0)] = b.add(tracks(0))
    u0 = check(u0)
    assert t0 == 0.0 and set(by_id(u0)) == {"robot/amr1", "obstacle/agv1", "obstacle/agv2"}
    robot = by_id(u0)["robot/amr1"]["cylinders"][0]
    assert robot["size"]["x"] == pytest.approx(0.5)  # shop_floor's amr1: radius 0.25 m
    assert by_id(u0)["obstacle/agv1"]["cylinders"][0]["size"]["x"] == pytest.approx(0.7)
    assert by_id(u0)["robot/amr1"]["texts"][0]["text"] == "amr1"

    b.add(Route(sender="workcell", t_sim=0.1, robot_id="amr1", version=1, valid_from=0.0, goal=(16.3, 4.6),
                waypoints=((2.0, 5.0), (16.3, 5.0), (16.3, 4.6))))
    b.add(Subgoal(sender="workcell", t_sim=0.1, robot_id="amr1", x=3.0, y=5.5, advised_speed=0.3,
                  valid_until=0.25, plan_t0=0.1, plan_dt=0.1, plan_xy=((2.1, 5.0), (2.5, 5.2), (3.0, 5.5)),
                  plan_v=(0.3, 0.3, 0.3)))
    for m in (state(1, 2.04), tick(1)):
        assert b.add(m) == []
    [(t1, u1)] = b.add(tracks(1))
    ents = by_id(check(u1))
    assert t1 == pytest.approx(0.1)
    assert [p["x"] for p in ents["route/amr1"]["lines"][0]["points"]] == [2.0, 16.3, 16.3]
    sg = ents["subgoal/amr1"]
    assert sg["spheres"][0]["pose"]["position"]["x"] == 3.0 and len(sg["lines"][0]["points"]) == 3
    assert u1["deletions"] == []

    # tick 2 loses its tracks; tick 3 is complete without agv2 and after the subgoal expired
    assert b.add(state(2, 2.08)) == [] and b.add(tick(2)) == []
    out = b.add(state(3, 2.12)) + b.add(tick(3, ("agv1",))) + b.add(tracks(3, ("agv1",)))
    assert [round(t, 3) for t, _ in out] == [0.2, 0.3]  # the incomplete tick goes out first
    u2, u3 = (check(u) for _, u in out)
    assert "obstacle/agv1" not in by_id(u2) and "robot/amr1" in by_id(u2)  # drawn with what came
    assert u2["deletions"] == []  # a lost track message deletes nothing
    assert sorted(d["id"] for d in u3["deletions"]) == ["obstacle/agv2", "subgoal/amr1"]
    assert "subgoal/amr1" not in by_id(u3) and "route/amr1" in by_id(u3)
    assert b.add(tracks(2)) == []  # a late part of a tick already drawn
    assert b.add(state(4, 2.16, "reached")) == []
    [(t4, u4)] = b.flush()  # the end of the run
    assert t4 == pytest.approx(0.4) and by_id(check(u4))["robot/amr1"]["cylinders"][0]["color"]["g"] > 0.5
    assert b.flush() == []
