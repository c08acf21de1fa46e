"""The location map of a run, in the spirit of the paper's Fig. 5: walls, machine blocks and
stations, the robot's path with time marks every 2 s, the obstacles' paths (their scenario routes
when there is no trajectory), start and goal, the workcell's planned route and re-plans, where
subgoals were applied and which obstacle caused each intervention, and the collision point if any.

    draw_map(load_scenario("table1"), read_trajectory("runs/t1/trajectory.csv"), "runs/t1/map.png")
    draw_map(load_scenario("shop_floor"), [], "layout.png")  # the layout alone
    # (read_trajectory is world_sim.recorder.read_trajectory)
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from cell.scenario import Scenario  # noqa: E402

TIME_MARK_S = 2.0  # [s] spacing of the time marks on the paths
ROBOT_COLORS = ("k", "tab:blue", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")
STATION_COLORS = {"setup": "tab:green", "machine": "0.25", "depot": "tab:purple", "charger": "goldenrod"}
MACHINE_FACE, MACHINE_EDGE = "0.78", "0.35"


def _f(text: str) -> float:
    return float(text) if text not in ("", None) else math.nan


def draw_walls(ax: Any, scenario: Scenario) -> None:
    """The scenario's wall polylines on ``ax``, dark and thick."""
    for wall in scenario.walls:
        xs, ys = zip(*wall, strict=True)
        ax.plot(xs, ys, color="0.2", lw=2.5, solid_capstyle="round")


def draw_layout(ax: Any, scenario: Scenario) -> list[Any]:
    """Machine blocks (filled grey, with their id) and stations (a triangle along the docked
    heading, with its id) on ``ax``; returns the machine patches, one per machine in order."""
    patches = []
    for m in scenario.machines:
        patch = ax.add_patch(plt.Polygon(m.polygon, closed=True, facecolor=MACHINE_FACE,
                                         edgecolor=MACHINE_EDGE, lw=1.0, zorder=1))
        patches.append(patch)
        cx, cy = (sum(p[i] for p in m.polygon) / len(m.polygon) for i in (0, 1))
        ax.annotate(m.id, (cx, cy), ha="center", va="center", fontsize=7, color="0.2", zorder=2)
    for st in scenario.stations:
        c = STATION_COLORS.get(st.kind, "0.25")
        # marker (3, 0, a): a triangle pointing up (+y) turned by a [deg] CCW
        ax.plot(st.x, st.y, marker=(3, 0, math.degrees(st.heading_rad) - 90.0), ms=7, color=c, ls="",
                label=f"{st.kind} station", zorder=3)
        ax.annotate(st.id, (st.x, st.y), textcoords="offset points", xytext=(4, -9), fontsize=6, color=c)
    return patches


def draw_routes(ax: Any, scenario: Scenario, routes: Sequence[dict[str, Any]]) -> None:
    """The workcell's planned routes: version 1 dashed in the robot's colour, re-plans dotted and
    thinner with a label ``re-plan t=..``. Each route is ``{"robot_id", "version", "t_s", "waypoints"}``."""
    colors = {r.id: ROBOT_COLORS[i % len(ROBOT_COLORS)] for i, r in enumerate(scenario.robots)}
    for route in sorted(routes, key=lambda r: (r["robot_id"], r["version"])):
        pts = route["waypoints"]
        if len(pts) < 2:
            continue
        c = colors.get(route["robot_id"], "0.4")
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        if route["version"] <= 1:
            ax.plot(xs, ys, ls="--", color=c, lw=1.4, alpha=0.8, label=f"{route['robot_id']} planned route")
        else:
            ax.plot(xs, ys, ls=":", color=c, lw=0.9, alpha=0.8, label=f"{route['robot_id']} re-plan")
            ax.annotate(f"re-plan t={route['t_s']:.1f}s", (xs[0], ys[0]), textcoords="offset points",
                        xytext=(5, 5), fontsize=6, color=c)


def _scenario_route(ax: Any, o: Any, color: str) -> None:
    """An obstacle without a trajectory: its start and, if it has one, its waypoint route."""
    if o.waypoints is not None:
        xs, ys = zip(*o.waypoints, strict=True)
        ax.plot(xs, ys, ls=":", color=color, lw=1.2, label=f"{o.id} route ({o.kind})")
        ax.annotate("", xy=o.waypoints[1], xytext=o.waypoints[0],
                    arrowprops={"arrowstyle": "->", "color": color, "lw": 1.0})
    start = o.waypoints[0] if o.waypoints is not None else o.start
    ax.add_patch(plt.Circle(start, o.radius_m, fill=False, color=color, lw=1.2))
    ax.annotate(o.id, start, textcoords="offset points", xytext=(6, 6), fontsize=8, color=color)


def draw_map(scenario: Scenario, rows: Sequence[dict[str, Any]], out: str | Path,
             collisions: Sequence[dict[str, Any]] = (), episodes: Sequence[dict[str, Any]] = (),
             title: str | None = None, routes: Sequence[dict[str, Any]] = ()) -> Path:
    """Draw the map to ``out`` (PNG) and return its path.

    Args:
        scenario: The run's scenario (walls, machines, stations, robots, obstacles).
        rows: Trajectory rows (``t, kind, id, x, y``, optional ``subgoal_x``); empty draws the layout.
        out: PNG path.
        collisions: ``{"x", "y"}`` points to mark.
        episodes: Workcell guidance episodes (``robot_id, t_s, t_end_s, obstacles``).
        title: Figure title (default: the scenario name).
        routes: Planned routes and re-plans, see :func:`draw_routes`.
    """
    tracks: dict[tuple[str, str], list[tuple[float, float, float]]] = defaultdict(list)
    subgoal_pts: dict[str, list[tuple[float, float, float, float]]] = defaultdict(list)
    for r in rows:
        t, x, y = _f(r["t"]), _f(r["x"]), _f(r["y"])
        tracks[(r["kind"], r["id"])].append((t, x, y))
        if r["kind"] == "robot" and r.get("subgoal_x") not in ("", None):
            subgoal_pts[r["id"]].append((t, x, y, _f(r["subgoal_x"])))
    shop = bool(scenario.machines or scenario.stations)  # a busy layout: the legend goes outside
    # a production run drives for many minutes: thin paths only (no time marks, routes or guidance)
    long_run = scenario.has_jobs
    fig, ax = plt.subplots(figsize=(10.5, 7.0) if shop else (7.5, 7.5), dpi=110)
    draw_walls(ax, scenario)
    draw_layout(ax, scenario)
    if not long_run:
        draw_routes(ax, scenario, routes)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    obstacles = [o.id for o in scenario.obstacles]
    for i, oid in enumerate(obstacles):
        pts = tracks.get(("obstacle", oid), [])
        c = colors[(i + 1) % len(colors)]
        if not pts:
            _scenario_route(ax, scenario.obstacles[i], c)
            continue
        xs, ys = [p[1] for p in pts], [p[2] for p in pts]
        ax.plot(xs, ys, ls="--", color=c, lw=1.2, label=f"{oid} path")
        radius = next(o.radius_m for o in scenario.obstacles if o.id == oid)
        ax.add_patch(plt.Circle((xs[0], ys[0]), radius, fill=False, color=c, lw=1.2))
        ax.add_patch(plt.Circle((xs[-1], ys[-1]), radius, color=c, alpha=0.35))
        ax.annotate(oid, (xs[0], ys[0]), textcoords="offset points", xytext=(6, 6), fontsize=8, color=c)
        if not long_run:
            _time_marks(ax, pts, c)
    for i, robot in enumerate(scenario.robots):
        pts = tracks.get(("robot", robot.id), [])
        rc = ROBOT_COLORS[i % len(ROBOT_COLORS)]
        ax.plot(*robot.start, marker="s", color="tab:green", ms=9, ls="", label="start")
        ax.plot(*robot.goal, marker="*", color="tab:red", ms=14, ls="", label="goal")
        if not pts:
            ax.add_patch(plt.Circle(robot.start, robot.radius_m, fill=False, color=rc, lw=1.0))
            continue
        xs, ys = [p[1] for p in pts], [p[2] for p in pts]
        ax.plot(xs, ys, color=rc, lw=0.7 if long_run else 1.8, alpha=0.6 if long_run else 1.0, label=f"{robot.id} path")
        if not long_run:
            _time_marks(ax, pts, rc, label_every=2)
        ax.add_patch(plt.Circle((xs[-1], ys[-1]), robot.radius_m, fill=False, color=rc, lw=1.0))
        if len(scenario.robots) > 1:
            ax.annotate(robot.id, robot.start, textcoords="offset points", xytext=(-8, 8), fontsize=8, color=rc)
        sg = subgoal_pts.get(robot.id, [])
        if sg and not long_run:
            ax.plot([p[1] for p in sg], [p[2] for p in sg], ls="", marker="o", ms=4, mfc="none",
                    color="tab:orange", label="subgoal applied")
    for n, ep in enumerate(() if long_run else episodes):
        pts = tracks.get(("robot", ep.get("robot_id", "")), [])
        at = min(pts, key=lambda p: abs(p[0] - ep["t_s"]), default=None)
        if at is None:
            continue
        span = [p for p in pts if ep["t_s"] - 1e-9 <= p[0] <= ep.get("t_end_s", ep["t_s"]) + 1e-9]
        ax.plot([p[1] for p in span], [p[2] for p in span], color="tab:orange", lw=5, alpha=0.35,
                solid_capstyle="round", label="workcell guidance")
        causes = ep.get("obstacles") or {ep.get("obstacle_id") or "?": 1}
        label = ", ".join(sorted(causes, key=lambda k: -causes[k]))
        ax.annotate(f"{n + 1}: t={ep['t_s']:.1f}-{ep.get('t_end_s', ep['t_s']):.1f}s avoid {label}", (at[1], at[2]),
                    textcoords="offset points", xytext=(14, -14 - 11 * (n % 3)), fontsize=8, color="tab:orange",
                    arrowprops={"arrowstyle": "-", "color": "tab:orange", "lw": 0.8})
    for col in collisions:
        ax.plot(col["x"], col["y"], marker="X", color="red", ms=14, ls="", label="collision")
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles, strict=True))
    if shop:
        ax.legend(uniq.values(), uniq.keys(), loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    else:
        ax.legend(uniq.values(), uniq.keys(), loc="best", fontsize=8, framealpha=0.85)
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or (f"{scenario.name}: the robots' paths over {max((p[0] for v in tracks.values() for p in v), default=0):.0f} s"
                           if long_run else f"{scenario.name}: location map (marks every {TIME_MARK_S:.0f} s)"))
    out = Path(out)
    fig.tight_layout()
    fig.savefig(out, bbox_inches="tight" if shop else None)  # keep the outside legend
    plt.close(fig)
    return out


def _time_marks(ax: Any, pts: list[tuple[float, float, float]], color: str, label_every: int = 0) -> None:
    next_mark, n = 0.0, 0
    for t, x, y in pts:
        if t + 1e-9 >= next_mark:
            ax.plot(x, y, marker="o", ms=3, color=color)
            if label_every and n % label_every == 0 and n > 0:
                ax.annotate(f"{t:.0f}s", (x, y), textcoords="offset points", xytext=(-22, 2), fontsize=7, color=color)
            n += 1
            next_mark += TIME_MARK_S
