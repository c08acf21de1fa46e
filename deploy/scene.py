"""Foxglove ``SceneUpdate`` messages of a run, for the 3D panel: the floor once, then one update
per world tick with the robots, the moving obstacles, each robot's route and its subgoal and plan.

Pure functions and one small accumulator (:class:`SceneBuilder`: bus messages in, SceneUpdate
dicts out), no I/O: the recorder (``deploy.record``) writes what they return on the channels
``/scene`` (per tick) and ``/scene/floor`` (once). Each tick's update holds the whole moving
scene, not a difference: Foxglove shows the last message of a topic after a seek. The dicts follow Foxglove's well-known schema ``foxglove.SceneUpdate`` (JSON schema
``deploy/foxglove.SceneUpdate.json``, copied from github.com/foxglove/schemas,
``schemas/jsonschema/SceneUpdate.json``, MIT); every field of each primitive is written, so a
viewer needs no defaults. Everything is in the frame ``floor`` (the scenario's x, y [m], z up);
entity ids (``robot/amr1``, ``obstacle/agv1``, ``route/amr1``, ``subgoal/amr1``) make each
update replace the previous one, and a subgoal that expired or a vehicle that left is deleted.

    floor = floor_update(scenario)                      # once, on /scene/floor
    builder = SceneBuilder(scenario)                    # then per tick, on /scene
    updates = [u for m in messages for u in builder.add(m)] + builder.flush()   # (t_s, SceneUpdate)
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from typing import Any

from cell.scenario import Scenario
from protocol.messages import Message, ObstacleTracks, RobotState, Route, Subgoal, Tick

__all__ = ["FLOOR_TOPIC", "FRAME_ID", "SCENE_SCHEMA_NAME", "SCENE_TOPIC", "SceneBuilder", "floor_update", "frame_update",
           "scene_schema", "stamp"]

SCENE_TOPIC = "/scene"  # one update per tick: everything that moves, the routes and subgoals
FLOOR_TOPIC = "/scene/floor"  # the static floor, once: a viewer that seeks shows the last message of
# each topic, so the floor on /scene would vanish after the first seek
SCENE_SCHEMA_NAME = "foxglove.SceneUpdate"
SCHEMA_FILE = "foxglove.SceneUpdate.json"
FRAME_ID = "floor"
LINE_STRIP, LINE_LOOP, LINE_LIST = 0, 1, 2  # foxglove.LineType
DELETE_MATCHING_ID = 0  # foxglove.SceneEntityDeletionType
NS_PER_S = 1_000_000_000
MACHINE_HEIGHT_M = 1.2  # [m] drawn height of a machine block
ROBOT_HEIGHT_M = 0.4  # [m]
LABEL_SIZE_M = 0.3  # [m] text height
STATUS_RGBA = {"running": (0.12, 0.47, 0.71, 0.9), "reached": (0.17, 0.63, 0.17, 0.9),
               "collision": (0.84, 0.15, 0.16, 0.95), "timeout": (0.5, 0.5, 0.5, 0.9)}
KIND_RGBA = {"agv": (1.0, 0.5, 0.05, 0.8), "forklift": (0.84, 0.15, 0.16, 0.8), "cart": (0.74, 0.74, 0.13, 0.8),
             "person": (0.58, 0.4, 0.74, 0.8), "other": (0.5, 0.5, 0.5, 0.8)}
KIND_HEIGHT_M = {"agv": 0.5, "forklift": 2.0, "cart": 1.0, "person": 1.75, "other": 1.0}  # [m]
STATION_RGBA = {"setup": (0.17, 0.63, 0.17, 1.0), "machine": (0.25, 0.25, 0.25, 1.0),
                "depot": (0.58, 0.4, 0.74, 1.0), "charger": (0.85, 0.65, 0.13, 1.0)}
WALL_RGBA = (0.2, 0.2, 0.2, 1.0)
MACHINE_RGBA = (0.6, 0.6, 0.6, 0.85)
ROUTE_RGBA = (0.12, 0.47, 0.71, 0.6)
SUBGOAL_RGBA = (1.0, 0.5, 0.05, 0.95)
DEFAULT_RADIUS_M = 0.25  # [m] a robot the scenario does not list


@cache
def scene_schema() -> dict[str, Any]:
    """The JSON schema of ``foxglove.SceneUpdate`` shipped with this package."""
    return json.loads(resources.files("deploy").joinpath(SCHEMA_FILE).read_text(encoding="utf-8"))


# --------------------------------------------------------------------------- primitives


def stamp(t_s: float) -> dict[str, int]:
    """A Foxglove time ``{sec, nsec}`` of ``t_s`` [s] (>= 0), to the nanosecond."""
    ns = max(0, round(t_s * NS_PER_S))
    return {"sec": ns // NS_PER_S, "nsec": ns % NS_PER_S}


def _rgba(c: Sequence[float]) -> dict[str, float]:
    return {"r": float(c[0]), "g": float(c[1]), "b": float(c[2]), "a": float(c[3])}


def _pose(x: float, y: float, z: float = 0.0, yaw_rad: float = 0.0) -> dict[str, Any]:
    return {"position": {"x": float(x), "y": float(y), "z": float(z)},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw_rad / 2), "w": math.cos(yaw_rad / 2)}}


def _vec(x: float, y: float, z: float) -> dict[str, float]:
    return {"x": float(x), "y": float(y), "z": float(z)}


def line(points: Sequence[Sequence[float]], rgba: Sequence[float], *, z: float = 0.02, thickness_m: float = 0.05,
         kind: int = LINE_STRIP) -> dict[str, Any]:
    """A ``foxglove.LinePrimitive`` through ``points`` [m] (x, y) at height ``z`` [m]."""
    return {"type": kind, "pose": _pose(0.0, 0.0), "thickness": thickness_m, "scale_invariant": False,
            "points": [_vec(p[0], p[1], z) for p in points], "color": _rgba(rgba), "colors": [], "indices": []}


def cylinder(x: float, y: float, radius_m: float, height_m: float, rgba: Sequence[float]) -> dict[str, Any]:
    """A ``foxglove.CylinderPrimitive`` standing on the floor at (x, y) [m]."""
    return {"pose": _pose(x, y, height_m / 2), "size": _vec(2 * radius_m, 2 * radius_m, height_m),
            "bottom_scale": 1.0, "top_scale": 1.0, "color": _rgba(rgba)}


def cube(x: float, y: float, size: Sequence[float], rgba: Sequence[float]) -> dict[str, Any]:
    """A ``foxglove.CubePrimitive`` standing on the floor, centred at (x, y) [m], size (dx, dy, dz) [m]."""
    return {"pose": _pose(x, y, size[2] / 2), "size": _vec(*size), "color": _rgba(rgba)}


def sphere(x: float, y: float, z: float, diameter_m: float, rgba: Sequence[float]) -> dict[str, Any]:
    """A ``foxglove.SpherePrimitive`` centred at (x, y, z) [m]."""
    return {"pose": _pose(x, y, z), "size": _vec(diameter_m, diameter_m, diameter_m), "color": _rgba(rgba)}


def text(x: float, y: float, z: float, label: str, rgba: Sequence[float] = (0.0, 0.0, 0.0, 1.0)) -> dict[str, Any]:
    """A ``foxglove.TextPrimitive`` facing the camera at (x, y, z) [m]."""
    return {"pose": _pose(x, y, z), "billboard": True, "font_size": LABEL_SIZE_M, "scale_invariant": False,
            "color": _rgba(rgba), "text": label}


def entity(entity_id: str, t_s: float, **primitives: list[dict[str, Any]]) -> dict[str, Any]:
    """A ``foxglove.SceneEntity`` in the floor frame that stays until replaced or deleted;
    ``primitives`` by the schema's list names (``cubes``, ``cylinders``, ``lines``, ``texts`` ...)."""
    out: dict[str, Any] = {"timestamp": stamp(t_s), "frame_id": FRAME_ID, "id": entity_id,
                           "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False, "metadata": []}
    for name in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"):
        out[name] = primitives.pop(name, [])
    if primitives:
        raise ValueError(f"entity {entity_id}: unknown primitive lists {sorted(primitives)}")
    return out


def deletion(entity_id: str, t_s: float) -> dict[str, Any]:
    """A ``foxglove.SceneEntityDeletion`` of the entity ``entity_id`` (those stamped before ``t_s``)."""
    return {"timestamp": stamp(t_s), "type": DELETE_MATCHING_ID, "id": entity_id}


# --------------------------------------------------------------------------- the floor and a frame


def _is_box(polygon: Sequence[Sequence[float]]) -> bool:
    """Whether ``polygon`` is an axis-aligned rectangle (a machine drawn as one cube)."""
    if len(polygon) != 4:
        return False
    xs, ys = {round(p[0], 9) for p in polygon}, {round(p[1], 9) for p in polygon}
    return len(xs) == 2 and len(ys) == 2


def floor_update(scenario: Scenario, t_s: float = 0.0) -> dict[str, Any]:
    """The static floor: walls (line strips), machines (an outline, and a block if rectangular),
    stations (a marker along the docking heading and the id) and each robot's goal."""
    entities = [entity("floor/walls", t_s, lines=[line(w, WALL_RGBA, z=0.0, thickness_m=0.1) for w in scenario.walls])]
    for m in scenario.machines:
        xs, ys = [p[0] for p in m.polygon], [p[1] for p in m.polygon]
        cx, cy = sum(xs) / len(xs), sum(ys) / len(ys)
        blocks = [cube(cx, cy, (max(xs) - min(xs), max(ys) - min(ys), MACHINE_HEIGHT_M), MACHINE_RGBA)] \
            if _is_box(m.polygon) else []
        entities.append(entity(f"floor/machine/{m.id}", t_s, cubes=blocks,
                               lines=[line(m.polygon, WALL_RGBA, z=0.0, thickness_m=0.05, kind=LINE_LOOP)],
                               texts=[text(cx, cy, MACHINE_HEIGHT_M + 0.3, m.id)]))
    for st in scenario.stations:
        c = STATION_RGBA.get(st.kind, STATION_RGBA["machine"])
        tip = (st.x + 0.3 * math.cos(st.heading_rad), st.y + 0.3 * math.sin(st.heading_rad))
        entities.append(entity(f"floor/station/{st.id}", t_s, cylinders=[cylinder(st.x, st.y, 0.12, 0.05, c)],
                               lines=[line([(st.x, st.y), tip], c, z=0.06, thickness_m=0.04)],
                               texts=[text(st.x, st.y, 0.35, st.id, c)]))
    for r in scenario.robots:
        entities.append(entity(f"floor/goal/{r.id}", t_s, spheres=[sphere(*r.goal, 0.1, 0.2, STATUS_RGBA["reached"])],
                               texts=[text(*r.goal, 0.45, f"goal {r.id}", STATUS_RGBA["reached"])]))
    return {"deletions": [], "entities": entities}


def robot_entity(state: RobotState, radius_m: float) -> dict[str, Any]:
    """A robot: a cylinder of its radius coloured by status, a heading line on top, its id."""
    c = STATUS_RGBA.get(state.status, STATUS_RGBA["running"])
    tip = (state.x + radius_m * math.cos(state.theta), state.y + radius_m * math.sin(state.theta))
    return entity(f"robot/{state.robot_id}", state.t_sim, cylinders=[cylinder(state.x, state.y, radius_m,
                                                                              ROBOT_HEIGHT_M, c)],
                  lines=[line([(state.x, state.y), tip], (1.0, 1.0, 1.0, 1.0), z=ROBOT_HEIGHT_M + 0.01,
                              thickness_m=0.04)],
                  texts=[text(state.x, state.y, ROBOT_HEIGHT_M + 0.3, state.robot_id, c)])


def obstacle_entities(tracks: ObstacleTracks, kinds: dict[str, str]) -> list[dict[str, Any]]:
    """Each tracked obstacle: a cylinder of its radius, as tall and coloured as its kind, and its id."""
    out = []
    for oid, x, y, r in zip(tracks.ids, tracks.x, tracks.y, tracks.radius, strict=True):
        kind = kinds.get(oid, "other")
        c, h = KIND_RGBA.get(kind, KIND_RGBA["other"]), KIND_HEIGHT_M.get(kind, KIND_HEIGHT_M["other"])
        out.append(entity(f"obstacle/{oid}", tracks.t_sim, cylinders=[cylinder(x, y, r, h, c)],
                          texts=[text(x, y, h + 0.3, oid, c)]))
    return out


def route_entity(route: Route, t_s: float) -> dict[str, Any]:
    """A robot's route: its waypoints as a line strip on the floor."""
    return entity(f"route/{route.robot_id}", t_s, lines=[line(route.waypoints, ROUTE_RGBA, z=0.01, thickness_m=0.06)])


def subgoal_entity(sg: Subgoal, t_s: float) -> dict[str, Any]:
    """A workcell subgoal: a sphere at (x, y) and, if it has one, its plan as a line strip."""
    plan = [line(sg.plan_xy, SUBGOAL_RGBA, z=0.03, thickness_m=0.04)] if len(sg.plan_xy) >= 2 else []
    return entity(f"subgoal/{sg.robot_id}", t_s, spheres=[sphere(sg.x, sg.y, 0.15, 0.25, SUBGOAL_RGBA)], lines=plan)


def frame_update(t_s: float, states: Sequence[RobotState], tracks: Sequence[ObstacleTracks],
                 routes: Sequence[Route], subgoals: Sequence[Subgoal], radii: dict[str, float],
                 kinds: dict[str, str], deleted: Sequence[str] = ()) -> dict[str, Any]:
    """One world tick as a SceneUpdate: robots, obstacles, routes and the subgoals in force at
    ``t_s`` [s]; ``deleted`` entity ids go in as deletions. ``radii``: robot id -> [m];
    ``kinds``: obstacle id -> kind."""
    entities = [robot_entity(s, radii.get(s.robot_id, DEFAULT_RADIUS_M)) for s in states]
    for part in tracks:
        entities += obstacle_entities(part, kinds)
    entities += [route_entity(r, t_s) for r in routes]
    entities += [subgoal_entity(sg, t_s) for sg in subgoals]
    return {"deletions": [deletion(i, t_s) for i in deleted], "entities": entities}


# --------------------------------------------------------------------------- the accumulator


@dataclass
class _Pending:
    """What arrived of one tick's world frame so far."""

    t_s: float
    tick: Tick | None = None
    states: dict[str, RobotState] = field(default_factory=dict)
    tracks: list[ObstacleTracks] = field(default_factory=list)

    def complete(self) -> bool:
        """The Tick is here, with the state of each robot and the track of each obstacle it names."""
        if self.tick is None:
            return False
        tracked = {i for part in self.tracks for i in part.ids}
        return set(self.tick.robots) <= set(self.states) and set(self.tick.obstacles) <= tracked


class SceneBuilder:
    """Bus messages in, one SceneUpdate per world tick out.

    A world frame is each robot's ``RobotState``, the ``Tick`` and the ``ObstacleTracks``; the
    update of tick k goes out as soon as all of them are here, or when a later tick completes
    (a frame with a lost message is drawn with what came), or at :meth:`flush`. ``Route`` and
    ``Subgoal`` messages update the latest route and subgoal of each robot; a subgoal is drawn
    until its ``valid_until`` and then deleted.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.radii = {r.id: r.radius_m for r in scenario.robots}
        self.kinds = {o.id: o.kind for o in scenario.obstacles}
        self._pending: dict[int, _Pending] = {}
        self._routes: dict[str, Route] = {}
        self._subgoals: dict[str, Subgoal] = {}
        self._shown: set[str] = set()  # entity ids of the obstacles and subgoals last drawn
        self._last_tick = -1

    def add(self, msg: Message) -> list[tuple[float, dict[str, Any]]]:
        """Take one bus message; returns the ``(t_s, SceneUpdate)`` of every tick it completes."""
        if isinstance(msg, Route):
            old = self._routes.get(msg.robot_id)
            if old is None or msg.version >= old.version:
                self._routes[msg.robot_id] = msg
            return []
        if isinstance(msg, Subgoal):
            old = self._subgoals.get(msg.robot_id)
            if old is None or msg.t_sim >= old.t_sim:
                self._subgoals[msg.robot_id] = msg
            return []
        if not isinstance(msg, RobotState | ObstacleTracks | Tick) or msg.tick <= self._last_tick:
            return []  # not a world frame, or a late part of a tick already drawn
        p = self._pending.setdefault(msg.tick, _Pending(msg.t_sim))
        if isinstance(msg, Tick):
            p.tick = msg
        elif isinstance(msg, RobotState):
            p.states[msg.robot_id] = msg
        else:
            p.tracks.append(msg)
        return self._emit(msg.tick) if p.complete() else []

    def flush(self) -> list[tuple[float, dict[str, Any]]]:
        """The updates of every tick still pending (the end of the run)."""
        return self._emit(max(self._pending)) if self._pending else []

    def _emit(self, upto: int) -> list[tuple[float, dict[str, Any]]]:
        out = []
        for k in sorted(k for k in self._pending if k <= upto):
            p = self._pending.pop(k)
            out.append((p.t_s, self._update(p)))
            self._last_tick = k
        return out

    def _update(self, p: _Pending) -> dict[str, Any]:
        live = [sg for sg in self._subgoals.values() if sg.valid_until >= p.t_s]
        states = [p.states[r] for r in sorted(p.states)]
        # a vehicle is gone when the Tick no longer lists it (not when a track message was lost)
        listed = p.tick.obstacles if p.tick is not None else [i[len("obstacle/"):] for i in self._shown
                                                              if i.startswith("obstacle/")]
        shown = {f"obstacle/{i}" for i in listed} | {f"subgoal/{sg.robot_id}" for sg in live}
        gone = sorted(self._shown - shown)
        self._shown = shown
        return frame_update(p.t_s, states, p.tracks, [self._routes[r] for r in sorted(self._routes)],
                            sorted(live, key=lambda sg: sg.robot_id), self.radii, self.kinds, deleted=gone)
