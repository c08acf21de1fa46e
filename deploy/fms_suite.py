"""Generated shop floors: ``fms-N`` is N seeded scenes of a machining cell (schema version 2).

Scene ``i`` depends only on ``i`` (a numpy Generator seeded with ``[FMS_SEED, i]``). A scene is a
rectangular floor with an outer wall and a grid of machine blocks (2-3 rows x 2-4 columns, blocks
1.5-3.0 m x 1.0-2.0 m, sometimes one left out as an open bay) separated by aisles 1.6-2.5 m wide
that run wall to wall, so every aisle band is free of machines and the aisles form a connected grid.
Every machine has a load-port station 0.7 m in front of one of its long faces; a set-up station
stands in the left aisle. One robot drives from the set-up station (one corner) or a machine port
(two corners, between aisles) to another machine's port; the straight line between them cuts a
machine, so the route must turn. The nominal route along the aisle centre lines gives the robot's
arrival times, and 0-6 vehicles are timed to meet it: a patrolling AGV turning into its aisle, a
forklift crossing at an intersection, a cart overtaking from behind, a head-on vehicle, a person
stepping out past a machine corner (route not known). Vehicles drive on lanes inside the aisle
bands with ``radius + LANE_CLEAR_M`` to every machine and wall. ``fms-static-N`` is the same
scenes without vehicles.

    scene = fms_scenario(7)                       # file units (metres, degrees, seconds)
    scenarios = generate_fms_suite("fms-static-20")
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
from shapely.geometry import LineString, Polygon

from cell.geometry import time_from_rest_s
from cell.scenario import Scenario, scenario_from_dict

__all__ = ["FMS_RE", "FMS_SEED", "Layout", "fms_scenario", "fms_suite_size", "generate_fms_suite"]

FMS_SEED = 19911  # the suite's fixed root seed
FMS_RE = re.compile(r"^fms-(static-)?(\d+)$")
ROWS, COLS = (2, 3), (2, 4)  # inclusive ranges of machine rows and columns
BLOCK_W_M, BLOCK_D_M = (1.5, 3.0), (1.0, 2.0)  # [m] block extent along x, along y
AISLE_M = (1.6, 2.5)  # [m] aisle width
OPEN_BAY_P = 0.3  # probability that one block is left out
PORT_M = 0.7  # [m] load port in front of the machine face
SETUP_START_P = 0.65  # the robot starts at the set-up station (else at a machine port)
SPEEDS_MPS = (0.35, 0.5)  # [m/s] robot top speed
ACCEL_MPS2 = 0.5  # [m/s^2]
TURN_RATE_DEG = 100.0  # [deg/s]
ROBOT_RADIUS_M = 0.25
CORNER_S = 1.0  # [s] added to the robot's arrival time per corner
VEHICLES = (0, 6)  # inclusive range of vehicles
KINDS = ("agv_patrol", "forklift_cross", "cart_overtake", "head_on", "person_step_out")
LANE_CLEAR_M = 0.1  # [m] vehicle routes keep radius + this from machines and walls
START_CLEAR_M = 1.2  # [m] vehicles start this far (+ radius) from the robot's start
GOAL_CLEAR_M = 0.8  # [m] ... and from its goal; one-way routes also end that far from it
MEET_JITTER_S = 1.0  # [s] std of a vehicle's arrival at the meeting point vs the robot's
APPROACH_ROOM_M = 2.0  # [m] crossing vehicles come from a side with this much aisle, if there is one
TRIES = 50  # placement attempts per vehicle
LAYOUT_DRAWS = 20  # floors drawn for a scene until one has a trip round a corner (fms 419 needs a second)
DIGITS = 3  # rounding of generated lengths [m] and speeds [m/s]


def _r(x: float) -> float:
    return round(float(x), DIGITS)


def fms_suite_size(name: str) -> tuple[int, bool]:
    """(N, static) of ``fms-N`` / ``fms-static-N``; ValueError for anything else or N < 1."""
    m = FMS_RE.match(name)
    if m is None or int(m.group(2)) < 1:
        raise ValueError(f"suite {name!r}: expected fms-N or fms-static-N with N >= 1")
    return int(m.group(2)), m.group(1) is not None


# --------------------------------------------------------------------------- layout


@dataclass(frozen=True)
class Layout:
    """Aisle bands and machine blocks of one floor [m].

    Column ``c`` lies between vertical aisles ``c`` and ``c + 1``, row ``r`` between horizontal
    aisles ``r`` and ``r + 1``; aisle 0 runs along the left (bottom) wall.
    """

    x_aisles: tuple[tuple[float, float], ...]  # (lo, hi) [m] of each vertical aisle band
    y_aisles: tuple[tuple[float, float], ...]  # (lo, hi) [m] of each horizontal aisle band
    blocks: dict[tuple[int, int], tuple[float, float, float, float]]  # (row, col) -> x0, y0, x1, y1

    @property
    def size_m(self) -> tuple[float, float]:
        return self.x_aisles[-1][1], self.y_aisles[-1][1]

    def xc(self, m: int) -> float:
        """[m] centre line of vertical aisle ``m``."""
        return _r(sum(self.x_aisles[m]) / 2)

    def yc(self, k: int) -> float:
        """[m] centre line of horizontal aisle ``k``."""
        return _r(sum(self.y_aisles[k]) / 2)


def _bands(rng: np.random.Generator, n_blocks: int, block_m: tuple[float, float]) -> tuple[list, list]:
    """Alternating aisle and block bands along one axis from 0: (aisle bands, block bands)."""
    aisles, blocks, at = [], [], 0.0
    for i in range(2 * n_blocks + 1):
        width = round(rng.uniform(*(AISLE_M if i % 2 == 0 else block_m)), 2)
        (aisles if i % 2 == 0 else blocks).append((_r(at), _r(at + width)))
        at += width
    return aisles, blocks


def draw_layout(rng: np.random.Generator) -> Layout:
    """A grid of machine blocks with aisles between them and along the walls."""
    n_rows, n_cols = int(rng.integers(ROWS[0], ROWS[1] + 1)), int(rng.integers(COLS[0], COLS[1] + 1))
    x_aisles, cols = _bands(rng, n_cols, BLOCK_W_M)
    y_aisles, rows = _bands(rng, n_rows, BLOCK_D_M)
    blocks = {(r, c): (cols[c][0], rows[r][0], cols[c][1], rows[r][1]) for r in range(n_rows) for c in range(n_cols)}
    if rng.random() < OPEN_BAY_P:
        del blocks[sorted(blocks)[int(rng.integers(len(blocks)))]]
    return Layout(tuple(x_aisles), tuple(y_aisles), blocks)


@dataclass(frozen=True)
class Port:
    """A station on an aisle: ``aisle`` is the horizontal aisle it stands in (None: the set-up bay)."""

    id: str
    kind: str
    x: float  # [m]
    y: float  # [m]
    heading_deg: float  # [deg] docked heading
    aisle: int | None


def draw_ports(rng: np.random.Generator, layout: Layout) -> list[Port]:
    """The set-up station (left aisle, level with a row) and one port per machine."""
    rows = sorted({r for r, _ in layout.blocks})
    rs = rows[int(rng.integers(len(rows)))]
    y_setup = _r((layout.y_aisles[rs][1] + layout.y_aisles[rs + 1][0]) / 2)
    ports = [Port("setup", "setup", layout.xc(0), y_setup, 0.0, None)]
    for (r, c), (x0, y0, x1, y1) in sorted(layout.blocks.items()):
        north = bool(rng.random() < 0.5)
        y = _r(y1 + PORT_M if north else y0 - PORT_M)
        ports.append(Port(f"{_machine_id(r, c)}_port", "machine", _r((x0 + x1) / 2), y,
                          270.0 if north else 90.0, r + 1 if north else r))
    return ports


def _machine_id(r: int, c: int) -> str:
    return f"m{r + 1}{c + 1}"


# --------------------------------------------------------------------------- robot route


@dataclass(frozen=True)
class Route:
    """The robot's nominal route: ``points`` (P, 2) [m] along aisle centre lines, start to goal."""

    points: np.ndarray  # (P, 2) [m]
    v_max_mps: float  # [m/s]
    first_lane: int  # points[first_lane:-1] lie on aisle centre lines (the rest are docking stubs)

    def legs(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Axis-aligned segments of non-zero length, in driving order."""
        p = self.points
        return [(p[i], p[i + 1]) for i in range(len(p) - 1) if np.linalg.norm(p[i + 1] - p[i]) > 1e-9]

    def aisle_legs(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The legs along aisle centre lines (no docking stubs), in driving order."""
        p = self.points[self.first_lane:-1]
        return [(p[i], p[i + 1]) for i in range(len(p) - 1) if np.linalg.norm(p[i + 1] - p[i]) > 1e-9]

    def length_m(self) -> float:
        return float(np.sum(np.hypot(*np.diff(self.points, axis=0).T)))

    def arrival_s(self, q: np.ndarray) -> float:
        """[s] when the robot reaches point ``q`` on the route at top speed, corners included."""
        s, corners = 0.0, 0
        for a, b in self.legs():
            seg = float(np.linalg.norm(b - a))
            t = float(np.dot(q - a, (b - a) / seg))
            off = (b - a)[0] * (q - a)[1] - (b - a)[1] * (q - a)[0]  # [m^2] 2-D cross product
            if abs(off) / seg < 1e-6 and -1e-9 <= t <= seg + 1e-9:
                return time_from_rest_s(s + t, self.v_max_mps, ACCEL_MPS2) + CORNER_S * corners
            s, corners = s + seg, corners + 1
        raise ValueError(f"point {q.tolist()} is not on the route")


def nominal_route(layout: Layout, start: Port, goal: Port, v_max: float) -> Route:
    """Aisle centre lines from ``start`` to ``goal``: one corner from the set-up bay, two between aisles."""
    assert goal.aisle is not None
    yk = layout.yc(goal.aisle)
    if start.aisle is None:  # down or up the left aisle, along the goal's aisle
        pts, first = [(start.x, start.y), (start.x, yk), (goal.x, yk), (goal.x, goal.y)], 0
    else:  # along the start's aisle to the best cross aisle, through it, along the goal's aisle
        yj = layout.yc(start.aisle)
        m = min(range(len(layout.x_aisles)), key=lambda m: abs(layout.xc(m) - start.x) + abs(layout.xc(m) - goal.x))
        xm = layout.xc(m)
        pts, first = [(start.x, start.y), (start.x, yj), (xm, yj), (xm, yk), (goal.x, yk), (goal.x, goal.y)], 1
    return Route(np.array(pts, dtype=np.float64), v_max, first)


def _needs_a_turn(layout: Layout, start: Port, goal: Port) -> bool:
    """The straight line start -> goal, widened by the robot, cuts a machine block."""
    line = LineString([(start.x, start.y), (goal.x, goal.y)]).buffer(ROBOT_RADIUS_M)
    return any(line.intersects(_block_polygon(b)) for b in layout.blocks.values())


def _block_polygon(b: tuple[float, float, float, float]) -> Polygon:
    x0, y0, x1, y1 = b
    return Polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


def choose_trip(rng: np.random.Generator, ports: list[Port], layout: Layout) -> tuple[Port, Port] | None:
    """(start, goal): the set-up station or a port, to a port whose straight line cuts a machine;
    None if 100 draws find none (a floor of one machine column beside the set-up station)."""
    machines = [p for p in ports if p.kind == "machine"]
    for _ in range(100):
        start = ports[0] if rng.random() < SETUP_START_P else machines[int(rng.integers(len(machines)))]
        goals = [g for g in machines if g is not start and (start.aisle is None or g.aisle != start.aisle)
                 and _needs_a_turn(layout, start, g)]
        if goals:
            return start, goals[int(rng.integers(len(goals)))]
    return None


# --------------------------------------------------------------------------- vehicles


@dataclass(frozen=True)
class Crossing:
    """Where the robot's route passes an intersection: ``point`` [m], its heading ``u``, the band."""

    point: np.ndarray  # (2,) [m] on the route
    u: np.ndarray  # (2,) unit direction of the robot there
    perp_band: tuple[float, float]  # [m] the crossing aisle's band, across u


@dataclass
class Context:
    """What every vehicle placement needs: the floor, the robot's route and the starts so far."""

    layout: Layout
    route: Route
    goal: np.ndarray  # (2,) [m]
    placed: list[tuple[np.ndarray, float]]  # vehicle starts [m] and radii [m]


def _axis(u: np.ndarray) -> int:
    """0 for a leg along x, 1 along y."""
    return 0 if abs(u[0]) > abs(u[1]) else 1


def _band(layout: Layout, axis: int, value: float) -> tuple[float, float]:
    """The aisle band that holds coordinate ``value`` on ``axis`` (0: x, vertical aisles)."""
    bands = layout.x_aisles if axis == 0 else layout.y_aisles
    return next(b for b in bands if b[0] - 1e-9 <= value <= b[1] + 1e-9)


def _margin(radius_m: float) -> float:
    """[m] centre-to-wall distance a vehicle keeps (a hair more than radius + LANE_CLEAR_M for rounding)."""
    return radius_m + LANE_CLEAR_M + 2e-3


def _lateral(band: tuple[float, float], radius_m: float, frac: float) -> float:
    """[m] lane coordinate in ``band``: centre + frac (-1..1) x the widest offset that keeps clear."""
    half = (band[1] - band[0]) / 2
    return _r((band[0] + band[1]) / 2 + frac * max(half - _margin(radius_m), 0.0))


def _clamp(p: np.ndarray, layout: Layout, radius_m: float) -> np.ndarray:
    """``p`` moved inside the outer wall by the vehicle's margin."""
    lo, size = _margin(radius_m), np.array(layout.size_m)
    return np.clip(p, lo, size - lo)


def _approach(ctx: Context, target: np.ndarray, d: np.ndarray, speed: float, t_s: float, radius_m: float,
              min_speed: float) -> tuple[np.ndarray, float] | None:
    """Start and speed so a vehicle driving along ``d`` reaches ``target`` at ``t_s``, slowed to fit."""
    p0 = _clamp(target - d * speed * t_s, ctx.layout, radius_m)
    speed = min(speed, float(np.linalg.norm(target - p0)) / t_s)
    return (np.round(p0, DIGITS), speed) if speed >= min_speed else None


def _start_ok(ctx: Context, p0: np.ndarray, radius_m: float) -> bool:
    start = ctx.route.points[0]
    return (np.linalg.norm(p0 - start) >= START_CLEAR_M + radius_m
            and np.linalg.norm(p0 - ctx.goal) >= GOAL_CLEAR_M + radius_m
            and all(np.linalg.norm(p0 - q) >= radius_m + rq + 0.2 for q, rq in ctx.placed))


def crossings(layout: Layout, route: Route) -> list[Crossing]:
    """Intersections the route passes straight through (not its corners), in driving order."""
    out = []
    for a, b in route.aisle_legs():
        u = (b - a) / np.linalg.norm(b - a)
        ax = _axis(u)
        bands = layout.x_aisles if ax == 0 else layout.y_aisles
        inside = [bd for bd in bands if min(a[ax], b[ax]) + 0.3 < sum(bd) / 2 < max(a[ax], b[ax]) - 0.3]
        for bd in sorted(inside, key=lambda bd: u[ax] * sum(bd)):
            point = a.copy()
            point[ax] = _r(sum(bd) / 2)
            out.append(Crossing(point, u, bd))
    return out


def _meet_time(rng: np.random.Generator, ctx: Context, q: np.ndarray) -> float:
    return max(2.0, ctx.route.arrival_s(q) + rng.normal(0.0, MEET_JITTER_S))


def _row(vid: str, kind: str, points: list[np.ndarray], repeat: str, speed: float, radius: float,
         known: bool) -> dict[str, Any]:
    return {"id": vid, "kind": kind, "route_known": known, "waypoints": [[_r(p[0]), _r(p[1])] for p in points],
            "repeat": repeat, "speed": _r(speed), "radius": radius}


def _crossing_lane(rng: np.random.Generator, ctx: Context, c: Crossing, radius: float,
                   frac: float) -> tuple[np.ndarray, np.ndarray]:
    """(point on the crossing aisle's lane at the route, direction across the route).

    The vehicle comes from a side with at least APPROACH_ROOM_M of aisle before the route (the
    roomier side if neither has).
    """
    ax = _axis(c.u)
    k = c.point.copy()
    k[ax] = _lateral(c.perp_band, radius, frac)
    n = np.array([-c.u[1], c.u[0]])
    lo, hi = _margin(radius), ctx.layout.size_m[1 - ax] - _margin(radius)
    room = {1.0: k[1 - ax] - lo if n[1 - ax] > 0 else hi - k[1 - ax]}  # w = +n starts on the -n side
    room[-1.0] = hi - k[1 - ax] if n[1 - ax] > 0 else k[1 - ax] - lo
    sides = [s for s in (1.0, -1.0) if room[s] >= APPROACH_ROOM_M] or [max(room, key=room.get)]
    return k, n * sides[int(rng.integers(len(sides)))]


def forklift_cross(rng: np.random.Generator, ctx: Context, c: Crossing, vid: str) -> dict[str, Any] | None:
    """A forklift driving straight across the robot's aisle at ``c``, arriving when the robot does."""
    radius = _r(rng.uniform(0.4, 0.5))
    k, w = _crossing_lane(rng, ctx, c, radius, rng.uniform(-0.5, 0.5))
    fit = _approach(ctx, k, w, rng.uniform(0.3, 0.6), _meet_time(rng, ctx, c.point), radius, 0.2)
    if fit is None:
        return None
    end = _clamp(k + w * rng.uniform(2.0, 4.0), ctx.layout, radius)
    return _row(vid, "forklift", [fit[0], k, end], "once", fit[1], radius, True)


def person_step_out(rng: np.random.Generator, ctx: Context, c: Crossing, vid: str) -> dict[str, Any] | None:
    """A person walking down the crossing aisle close to the machine the robot is passing, then across."""
    radius = _r(rng.uniform(0.2, 0.3))
    upstream = -1.0 if c.u[_axis(c.u)] > 0 else 1.0  # the band edge on the robot's side
    k, w = _crossing_lane(rng, ctx, c, radius, upstream * rng.uniform(0.85, 1.0))
    fit = _approach(ctx, k, w, rng.uniform(0.5, 1.0), _meet_time(rng, ctx, c.point), radius, 0.3)
    if fit is None:
        return None
    aisle = _band(ctx.layout, 1 - _axis(w), c.point[1 - _axis(w)])  # the robot's aisle, across w
    end = _clamp(k + w * ((aisle[1] - aisle[0]) / 2 + radius + rng.uniform(0.3, 1.0)), ctx.layout, radius)
    return _row(vid, "person", [fit[0], k, end], "once", fit[1], radius, False)


def agv_patrol(rng: np.random.Generator, ctx: Context, c: Crossing, vid: str) -> dict[str, Any] | None:
    """An AGV patrolling down the crossing aisle and turning into the robot's aisle at ``c``."""
    radius = _r(rng.uniform(0.3, 0.4))
    k, w = _crossing_lane(rng, ctx, c, radius, rng.uniform(-0.5, 0.5))
    ax = _axis(c.u)
    k[1 - ax] = _lateral(_band(ctx.layout, 1 - ax, c.point[1 - ax]), radius, rng.uniform(-0.5, 0.5))
    fit = _approach(ctx, k, w, rng.uniform(0.25, 0.45), _meet_time(rng, ctx, c.point), radius, 0.15)
    if fit is None:
        return None
    end = _clamp(k + c.u * rng.choice((-1.0, 1.0)) * rng.uniform(2.0, 5.0), ctx.layout, radius)
    return _row(vid, "agv", [fit[0], k, end], "patrol", fit[1], radius, True)


def head_on(rng: np.random.Generator, ctx: Context, vid: str) -> dict[str, Any] | None:
    """A vehicle coming down the robot's longest aisle leg toward it, keeping to its right."""
    a, b = max(ctx.route.aisle_legs(), key=lambda leg: float(np.linalg.norm(leg[1] - leg[0])))
    u = (b - a) / np.linalg.norm(b - a)
    meet = a + rng.uniform(0.3, 0.85) * (b - a)
    radius = _r(rng.uniform(0.25, 0.4))
    ax = _axis(u)
    lane = meet.copy()
    right = u[ax] if ax == 0 else -u[ax]  # the side of its right hand (it drives along -u)
    lane[1 - ax] = _lateral(_band(ctx.layout, 1 - ax, a[1 - ax]), radius, rng.uniform(0.6, 1.0) * right)
    fit = _approach(ctx, lane, -u, rng.uniform(0.2, 0.45), _meet_time(rng, ctx, meet), radius, 0.15)
    if fit is None:
        return None
    end = _clamp(lane - u * rng.uniform(2.0, 5.0), ctx.layout, radius)
    kind = str(rng.choice(("agv", "cart", "other")))
    return _row(vid, kind, [fit[0], lane, end], str(rng.choice(("once", "patrol"))), fit[1], radius, True)


def cart_overtake(rng: np.random.Generator, ctx: Context, vid: str) -> dict[str, Any] | None:
    """A cart faster than the robot, starting behind it in its first aisle and passing it on one side."""
    legs = ctx.route.aisle_legs()
    (a, b), (_, c) = legs[0], legs[1]
    u, u2 = (b - a) / np.linalg.norm(b - a), (c - b) / np.linalg.norm(c - b)
    radius = _r(rng.uniform(0.25, 0.35))
    ax, ax2 = _axis(u), _axis(u2)
    lat1 = _lateral(_band(ctx.layout, 1 - ax, a[1 - ax]), radius, rng.uniform(0.4, 1.0) * rng.choice((-1.0, 1.0)))
    lat2 = _lateral(_band(ctx.layout, 1 - ax2, b[1 - ax2]), radius, rng.uniform(0.4, 1.0) * rng.choice((-1.0, 1.0)))
    begin, turn = a.copy(), b.copy()
    begin[1 - ax], turn[1 - ax], turn[1 - ax2] = lat1, lat1, lat2
    begin = np.round(_clamp(begin - u * (START_CLEAR_M + radius + rng.uniform(0.1, 2.0)), ctx.layout, radius), DIGITS)
    end = _clamp(turn + u2 * 100.0, ctx.layout, radius)  # on to the end of the aisle
    if np.linalg.norm(end - ctx.goal) < GOAL_CLEAR_M + radius:
        return None
    speed = min(0.8, ctx.route.v_max_mps * rng.uniform(1.25, 1.6))
    return _row(vid, "cart", [begin, turn, end], "once", speed, radius, True)


def _vehicle(rng: np.random.Generator, ctx: Context, kind: str, vid: str) -> dict[str, Any] | None:
    """One vehicle of ``kind``, or None when none fits after TRIES attempts."""
    cross = crossings(ctx.layout, ctx.route)
    if kind in ("forklift_cross", "person_step_out", "agv_patrol") and not cross:
        return None
    build = {"forklift_cross": forklift_cross, "person_step_out": person_step_out, "agv_patrol": agv_patrol}
    for _ in range(TRIES):
        if kind in build:
            row = build[kind](rng, ctx, cross[int(rng.integers(len(cross)))], vid)
        else:
            row = head_on(rng, ctx, vid) if kind == "head_on" else cart_overtake(rng, ctx, vid)
        if row is None:
            continue
        p0, end = np.array(row["waypoints"][0]), np.array(row["waypoints"][-1])
        if not _start_ok(ctx, p0, row["radius"]):
            continue
        if row["repeat"] == "once" and np.linalg.norm(end - ctx.goal) < GOAL_CLEAR_M + row["radius"]:
            continue
        ctx.placed.append((p0, row["radius"]))
        return row
    return None


# --------------------------------------------------------------------------- scenes


def _stations(ports: list[Port]) -> list[dict[str, Any]]:
    return [{"id": p.id, "kind": p.kind, "pose": [p.x, p.y, p.heading_deg]} for p in ports]


def _machines(layout: Layout) -> list[dict[str, Any]]:
    return [{"id": _machine_id(r, c), "polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]}
            for (r, c), (x0, y0, x1, y1) in sorted(layout.blocks.items())]


def _kinds(rng: np.random.Generator, n: int) -> list[str]:
    """``n`` vehicle kinds, each kind once before any repeats."""
    order = [str(k) for k in rng.permutation(KINDS)]
    return [*order, *(str(k) for k in rng.choice(KINDS, size=max(n - len(order), 0)))][:n]


def fms_scenario(index: int, static: bool = False, root_seed: int = FMS_SEED) -> dict[str, Any]:
    """Scene ``index`` of the fms suite in file units; ``static`` drops the vehicles (same draws)."""
    rng = np.random.default_rng([root_seed, index])
    for _ in range(LAYOUT_DRAWS):  # the next draws of the same generator: a scene that has a trip is unchanged
        layout = draw_layout(rng)
        ports = draw_ports(rng, layout)
        trip = choose_trip(rng, ports, layout)
        if trip is not None:
            break
    else:
        raise RuntimeError(f"fms scene {index}: no floor with a trip round a corner in {LAYOUT_DRAWS} draws")
    start, goal = trip
    v_max = _r(rng.uniform(*SPEEDS_MPS))
    route = nominal_route(layout, start, goal, v_max)
    ctx = Context(layout, route, np.array([goal.x, goal.y]), [])
    kinds = _kinds(rng, int(rng.integers(VEHICLES[0], VEHICLES[1] + 1)))
    placed = [(k, v) for j, k in enumerate(kinds) if (v := _vehicle(rng, ctx, k, f"v{j + 1}")) is not None]
    vehicles = [v for _, v in placed]
    first = route.legs()[0] if start.aisle is None else route.aisle_legs()[0]
    heading = math.degrees(math.atan2(*(first[1] - first[0])[::-1])) % 360.0
    width, height = layout.size_m
    what = "no vehicles" if static else f"{len(vehicles)} vehicle(s)" + "".join(f", {v['id']} {k}" for k, v in placed)
    return {
        "version": 2,
        "name": f"fms-{'static-' if static else ''}{index:04d}",
        "description": (f"Generated shop floor (fms seed {root_seed}, index {index}): {width:.1f} x {height:.1f} m, "
                        f"{len(layout.blocks)} machines; {start.id} -> {goal.id} ({route.length_m():.1f} m); {what}"),
        "dt": 0.1,
        "duration": float(math.ceil(3 * route.length_m() / v_max + 10)),
        "seed": index,
        "goal_tolerance": 0.15,
        "robots": [{"id": "amr1", "start": [start.x, start.y], "heading": round(heading, 2), "goal": goal.id,
                    "max_speed": v_max, "max_turn_rate": TURN_RATE_DEG, "max_accel": ACCEL_MPS2,
                    "radius": ROBOT_RADIUS_M}],
        "obstacles": [] if static else vehicles,
        "walls": [[[0.0, 0.0], [width, 0.0], [width, height], [0.0, height], [0.0, 0.0]]],
        "stations": _stations(ports),
        "machines": _machines(layout),
    }


def generate_fms_suite(name: str) -> list[Scenario]:
    """The validated scenes of ``fms-N`` or ``fms-static-N``."""
    n, static = fms_suite_size(name)
    return [scenario_from_dict(fms_scenario(i, static), source=f"{name}[{i}]") for i in range(n)]
