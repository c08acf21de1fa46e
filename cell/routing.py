"""Routes for a disc robot through the cell layout: a visibility graph over inflated obstacles.

The obstacles (wall polylines, machine polygons) are inflated by ``radius + margin`` with mitre
joins (limit :data:`MITRE_LIMIT`) and square wall ends: few vertices, and the inflation contains
the round one, so a route outside it keeps at least ``radius + margin`` from everything (more at
corners). Nodes are the convex corners of the inflated outline pushed :data:`NODE_OFFSET_M` out
into free space; two nodes are joined when the segment is tangent to the outline at both ends and
does not touch the inflation. A* with the Euclidean heuristic finds the shortest route.

End points inside the inflation (a station 0.4 m from a machine face when ``radius + margin`` is
0.55 m): the end point is joined by a straight connector to the nearest point of free space; the
connector may not touch a wall or machine. It keeps the clearance the end point has, growing
away from the nearest obstacle. If no route exists with the margin, margin 0 is tried (a narrow
aisle) before :class:`NoRouteError`. No smoothing is done after the search: the margin alone
keeps the route off corners. Points are ``(N, 2)`` float64 rows [m].

Example:
    layout = Layout.from_scenario(scenario)
    route = plan_route(layout, robot.start, robot.goal, robot.radius_m)  # route.waypoints (N, 2)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import nearest_points

from cell.geometry import segments_points_distances
from cell.scenario import Scenario

if TYPE_CHECKING:  # networkx is imported where a graph is built: most processes never need it
    import networkx as nx

__all__ = [
    "DEFAULT_MARGIN_M",
    "Layout",
    "NoRouteError",
    "PlannedRoute",
    "VisibilityGraph",
    "plan_route",
    "route_lengths",
    "shortest_route_length",
]

DEFAULT_MARGIN_M = 0.2  # [m] clearance beyond the robot radius the route keeps where it can
MITRE_LIMIT = 2.0  # mitre length / inflation distance before a sharp corner is bevelled
NODE_OFFSET_M = 1e-3  # [m] nodes sit this far outside the inflation
CONVEX_EPS = 1e-12  # [m^2] cross product below which a ring vertex is not a convex corner
START, GOAL = -1, -2  # graph node ids of the end points


class NoRouteError(ValueError):
    """No collision-free route between two points; the message names both."""


@dataclass(frozen=True)
class PlannedRoute:
    """A route: ``waypoints`` ``(N, 2)`` [m], start first and goal last."""

    waypoints: np.ndarray  # (N, 2) [m]
    length_m: float  # [m]
    margin_m: float  # [m] the margin the route keeps (the requested one, or 0 after fallback)


@dataclass(frozen=True)
class VisibilityGraph:
    """The visibility graph of one inflation distance, shared by every query on a layout."""

    region: BaseGeometry  # inflated obstacles (prepared)
    boundary: BaseGeometry  # its outline
    nodes: np.ndarray  # (K, 2) [m] convex corners just outside the region
    graph: nx.Graph  # nodes 0..K-1, edge weight = length [m]


@dataclass(frozen=True)
class Layout:
    """The static obstacles of a cell: wall polylines and machine polygons [m]."""

    walls: tuple[LineString, ...]
    machines: tuple[Polygon, ...]
    _graphs: dict[float, VisibilityGraph] = field(default_factory=dict, init=False, compare=False,
                                                  repr=False)  # clearance [m] -> graph

    @classmethod
    def from_geometry(cls, walls: Sequence[Sequence[Sequence[float]]] = (),
                      machines: Sequence[Sequence[Sequence[float]]] = ()) -> Layout:
        """A layout from wall polylines and machine outlines (vertices not repeated) [m]."""
        return cls(tuple(LineString(w) for w in walls), tuple(Polygon(m) for m in machines))

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> Layout:
        """The walls and machine blocks of ``scenario``."""
        return cls.from_geometry(scenario.walls, [m.polygon for m in scenario.machines])

    @cached_property
    def obstacles(self) -> BaseGeometry:
        """Every wall and machine as one geometry."""
        return shapely.union_all([*self.walls, *self.machines])

    @cached_property
    def _edges(self) -> tuple[np.ndarray, np.ndarray]:
        """Every wall and machine edge as ``(S, 4)`` segments and their bounding boxes ``(S, 4)``."""
        lines = [shapely.get_coordinates(w) for w in self.walls]
        lines += [shapely.get_coordinates(m.exterior) for m in self.machines]  # closed rings
        seg = np.concatenate([np.hstack((c[:-1], c[1:])) for c in lines]) if lines else np.zeros((0, 4))
        box = np.stack([np.minimum(seg[:, 0], seg[:, 2]), np.minimum(seg[:, 1], seg[:, 3]),
                        np.maximum(seg[:, 0], seg[:, 2]), np.maximum(seg[:, 1], seg[:, 3])], axis=1)
        return seg, box

    @cached_property
    def _rings(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each machine's ring as ``(E, 4)`` edges with its bounding box ``(4,)``."""
        out = []
        for m in self.machines:
            c = shapely.get_coordinates(m.exterior)
            out.append((np.hstack((c[:-1], c[1:])), np.array(m.bounds)))
        return out

    def clearance(self, x: np.ndarray, y: np.ndarray, cap_m: float) -> np.ndarray:
        """Distance [m] from points ``x, y`` (any one shape) to the nearest wall or machine, 0
        inside a machine, as ``shapely.distance(self.obstacles, points)`` gives it where it is
        below ``cap_m``, and ``cap_m`` elsewhere (so only the edges within ``cap_m`` of the
        points are looked at). Pure numpy: a planner asks this for thousands of points a tick."""
        x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        px, py = x.ravel(), y.ravel()
        out = np.full(px.shape, float(cap_m))
        if not px.size:
            return out.reshape(x.shape)
        lo_x, hi_x, lo_y, hi_y = px.min(), px.max(), py.min(), py.max()
        seg, box = self._edges
        near = ((box[:, 0] <= hi_x + cap_m) & (box[:, 2] >= lo_x - cap_m)
                & (box[:, 1] <= hi_y + cap_m) & (box[:, 3] >= lo_y - cap_m))
        if near.any():
            np.minimum(out, segments_points_distances(seg[near], px, py).min(axis=0), out=out)
        for edges, (bx0, by0, bx1, by1) in self._rings:  # inside a machine: 0 (even-odd crossings)
            if bx0 > hi_x or bx1 < lo_x or by0 > hi_y or by1 < lo_y:
                continue
            x0, y0, x1, y1 = edges[:, 0:1], edges[:, 1:2], edges[:, 2:3], edges[:, 3:4]  # (E, 1)
            straddle = (y0 > py) != (y1 > py)  # (E, P)
            with np.errstate(divide="ignore", invalid="ignore"):
                cross_x = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
            inside = (straddle & (px < cross_x)).sum(axis=0) % 2 == 1
            out[inside] = 0.0
        return out.reshape(x.shape)

    def visibility(self, clearance_m: float) -> VisibilityGraph:
        """The visibility graph for a disc of radius ``clearance_m`` (built once, then cached)."""
        key = round(float(clearance_m), 12)
        if key not in self._graphs:
            self._graphs[key] = _build_visibility(self, key)
        return self._graphs[key]


def _inflate(layout: Layout, clearance_m: float) -> BaseGeometry:
    shapes = np.array([*layout.walls, *layout.machines], dtype=object)
    if len(shapes) == 0:
        return Polygon()
    grown = shapely.buffer(shapes, clearance_m, cap_style="square", join_style="mitre",
                           mitre_limit=MITRE_LIMIT)
    return shapely.union_all(grown)


def _convex_corners(outline: BaseGeometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Convex corners ``(K, 2)`` of an outline's rings with their ring neighbours before/after."""
    polygons = shapely.get_parts(shapely.orient_polygons(outline))  # exteriors CCW, holes CW
    found = []
    for ring in shapely.get_rings(polygons):
        c = shapely.get_coordinates(ring)[:-1]
        before, after = np.roll(c, 1, axis=0), np.roll(c, -1, axis=0)
        turn = _cross(c - before, after - c)
        keep = turn > CONVEX_EPS  # obstacle on the left: a left turn is a convex corner
        found.append((c[keep], before[keep], after[keep]))
    if not found:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2))
    return tuple(np.vstack(part) for part in zip(*found, strict=True))  # type: ignore[return-value]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _clear(region: BaseGeometry, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(M,)`` True where the segment a[k] -> b[k] does not touch ``region``."""
    if len(a) == 0:
        return np.zeros(0, dtype=bool)
    return ~shapely.intersects(region, shapely.linestrings(np.stack((a, b), axis=1)))


def _tangent(p: np.ndarray, before: np.ndarray, after: np.ndarray, q: np.ndarray) -> np.ndarray:
    """True where the line p -> q leaves both ring neighbours of p on one side (a tangent)."""
    d = q - p
    return _cross(d, before - p) * _cross(d, after - p) >= 0.0


def _build_visibility(layout: Layout, clearance_m: float) -> VisibilityGraph:
    region = _inflate(layout, clearance_m)
    shapely.prepare(region)
    outline = shapely.buffer(region, NODE_OFFSET_M, join_style="mitre", mitre_limit=MITRE_LIMIT)
    nodes, before, after = _convex_corners(outline)
    i, j = np.triu_indices(len(nodes), k=1)
    useful = (_tangent(nodes[i], before[i], after[i], nodes[j])
              & _tangent(nodes[j], before[j], after[j], nodes[i]))
    i, j = i[useful], j[useful]
    ok = _clear(region, nodes[i], nodes[j])
    i, j = i[ok], j[ok]
    import networkx as nx

    graph = nx.Graph()
    graph.add_nodes_from(range(len(nodes)))
    graph.add_weighted_edges_from(zip(i.tolist(), j.tolist(), np.hypot(*(nodes[j] - nodes[i]).T).tolist(),
                                      strict=True))
    return VisibilityGraph(region, region.boundary, nodes, graph)


def _entry(layout: Layout, vis: VisibilityGraph, p: np.ndarray) -> np.ndarray | None:
    """``p`` if it is in free space, else the nearest free point a clear connector reaches."""
    if not vis.region.intersects(Point(p)):
        return p
    if vis.boundary.is_empty:
        return None
    q = np.asarray(nearest_points(vis.boundary, Point(p))[0].coords[0])
    away = q - p
    n = float(np.hypot(*away))
    if n <= 0.0:
        return None
    q = q + away / n * NODE_OFFSET_M
    if vis.region.intersects(Point(q)) or layout.obstacles.intersects(LineString([p, q])):
        return None
    return q


def _search(layout: Layout, start: np.ndarray, goal: np.ndarray, clearance_m: float) -> np.ndarray | None:
    """Waypoints ``(N, 2)`` of the shortest route keeping ``clearance_m``, or None."""
    vis = layout.visibility(clearance_m)
    a, b = _entry(layout, vis, start), _entry(layout, vis, goal)
    if a is None or b is None:
        return None
    if _clear(vis.region, a[None], b[None])[0]:
        middle = [a, b]
    else:
        middle = _graph_path(vis, a, b)
        if middle is None:
            return None
    pts = np.vstack([start, *middle, goal])
    keep = np.concatenate(([True], np.hypot(*np.diff(pts, axis=0).T) > 0.0))
    return pts[keep]


def _graph_path(vis: VisibilityGraph, a: np.ndarray, b: np.ndarray) -> list[np.ndarray] | None:
    import networkx as nx

    graph = vis.graph.copy()
    coords = {k: vis.nodes[k] for k in range(len(vis.nodes))} | {START: a, GOAL: b}
    for end, p in ((START, a), (GOAL, b)):
        near = np.broadcast_to(p, vis.nodes.shape)
        seen = np.flatnonzero(_clear(vis.region, near, vis.nodes))
        dist = np.hypot(*(vis.nodes[seen] - p).T)
        graph.add_weighted_edges_from((end, int(k), float(d)) for k, d in zip(seen, dist, strict=True))
    try:
        ids = nx.astar_path(graph, START, GOAL, weight="weight",
                            heuristic=lambda u, v: float(np.hypot(*(coords[u] - coords[v]))))
    except (nx.NetworkXNoPath, nx.NodeNotFound):
        return None
    return [coords[k] for k in ids]


def _fmt(p: np.ndarray) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f})"


def plan_route(layout: Layout, start: Sequence[float], goal: Sequence[float], radius_m: float,
               margin_m: float = DEFAULT_MARGIN_M) -> PlannedRoute:
    """The shortest route for a disc robot that keeps ``radius_m + margin_m`` where it can.

    Args:
        layout: Walls and machines.
        start: Start point ``(x, y)`` [m].
        goal: Goal point ``(x, y)`` [m].
        radius_m: Robot radius [m].
        margin_m: Extra clearance [m]; if no route keeps it, half of it is tried, then none
            (a gap beside a parked vehicle that fits the robot with half the margin is a better
            way than a narrower one that fits it with none).

    Returns:
        The route, its length and the margin it keeps.

    Raises:
        NoRouteError: No route even with margin 0 (the message names start and goal).
    """
    s, g = np.asarray(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    margins = tuple(dict.fromkeys((float(margin_m), 0.5 * float(margin_m), 0.0)))
    for margin in margins:
        pts = _search(layout, s, g, radius_m + margin)
        if pts is not None:
            return PlannedRoute(pts, float(np.hypot(*np.diff(pts, axis=0).T).sum()), margin)
    raise NoRouteError(f"no route from {_fmt(s)} to {_fmt(g)} for a robot of radius {radius_m} m "
                       f"(tried margins {', '.join(f'{m:g} m' for m in margins)})")


def shortest_route_length(layout: Layout, start: Sequence[float], goal: Sequence[float],
                          radius_m: float) -> float:
    """Length [m] of the shortest route with margin 0: a run takes at least this / top speed.

    Raises:
        NoRouteError: No route at all.
    """
    return plan_route(layout, start, goal, radius_m, margin_m=0.0).length_m


def route_lengths(scenario: Scenario) -> list[float | None]:
    """Shortest collision-free route [m] (margin 0) of each robot of ``scenario`` through its
    layout, None where there is none; the straight line on a floor without walls. Over the top
    speed it is the run's lower bound."""
    if not scenario.walls and not scenario.machines:
        return [math.dist(r.start, r.goal) for r in scenario.robots]
    layout = Layout.from_scenario(scenario)
    out: list[float | None] = []
    for r in scenario.robots:
        try:
            out.append(shortest_route_length(layout, r.start, r.goal, r.radius_m))
        except NoRouteError:
            out.append(None)
    return out


def job_cycle_times(scenario: Scenario) -> dict[str, list[float | None]]:
    """Per robot, each job's cycle with the floor to itself [s]: the shortest route from its
    ``from`` to its ``to`` station and back (margin 0) at top speed, plus load and unload; None
    where there is no route. ``robots x 3600 / mean cycle`` bounds the fleet's throughput."""
    layout = Layout.from_scenario(scenario) if scenario.walls or scenario.machines else None
    where = {st.id: st.position for st in scenario.stations}
    memo: dict[tuple[str, str, float], float | None] = {}

    def length(a: str, b: str, radius: float) -> float | None:
        if (a, b, radius) not in memo:
            try:
                memo[(a, b, radius)] = (math.dist(where[a], where[b]) if layout is None
                                        else shortest_route_length(layout, where[a], where[b], radius))
            except NoRouteError:
                memo[(a, b, radius)] = None
        return memo[(a, b, radius)]

    out: dict[str, list[float | None]] = {}
    for r in scenario.robots:
        cycles: list[float | None] = []
        for j in scenario.jobs:
            there, back = length(j.from_station, j.to_station, r.radius_m), length(j.to_station, j.from_station,
                                                                                   r.radius_m)
            cycles.append(None if there is None or back is None
                          else (there + back) / r.max_speed_mps + j.load_s + j.unload_s)
        out[r.id] = cycles
    return out


def free_reach(layout: Layout, start: Sequence[float], end: Sequence[float], clearance_m: float,
               steps: int = 16) -> tuple[float, float] | None:
    """The farthest point of the segment start -> end that a disc of radius ``clearance_m`` can
    reach from ``start`` in a straight line without touching a wall or machine (``end`` itself
    when the whole segment is free; None when not even the first step is).

    Example: an avoidance subgoal that would take the robot into a machine is pulled back to
    where the straight way to it still has room.
    """
    a, b = np.asarray(start, dtype=np.float64), np.asarray(end, dtype=np.float64)
    if not layout.walls and not layout.machines:
        return float(b[0]), float(b[1])
    region = layout.visibility(clearance_m).region
    u = np.linspace(0.0, 1.0, steps + 1)[1:]
    pts = a[None, :] + u[:, None] * (b - a)[None, :]
    hits = shapely.intersects(region, shapely.linestrings(np.stack([np.repeat(a[None, :], steps, 0), pts], 1)))
    if not hits.any():
        return float(b[0]), float(b[1])
    first = int(np.argmax(hits))
    return None if first == 0 else (float(pts[first - 1, 0]), float(pts[first - 1, 1]))
