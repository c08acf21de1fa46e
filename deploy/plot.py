"""The location map of a run, in the spirit of the paper's Fig. 5: walls, the robot's path with
time marks every 2 s, the obstacles' paths, start and goal, where subgoals were applied and which
obstacle caused each intervention, and the collision point if any.

    draw_map(load_scenario("table1"), read_trajectory("runs/t1/trajectory.csv"), "runs/t1/map.png")
    # read_trajectory: world_sim.recorder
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


def _f(text: str) -> float:
    return float(text) if text not in ("", None) else math.nan


def draw_map(scenario: Scenario, rows: Sequence[dict[str, Any]], out: str | Path,
             collisions: Sequence[dict[str, Any]] = (), episodes: Sequence[dict[str, Any]] = (),
             title: str | None = None) -> Path:
    """Draw the map to ``out`` (PNG) and return its path."""
    tracks: dict[tuple[str, str], list[tuple[float, float, float]]] = defaultdict(list)
    subgoal_pts: dict[str, list[tuple[float, float, float, float]]] = defaultdict(list)
    for r in rows:
        t, x, y = _f(r["t"]), _f(r["x"]), _f(r["y"])
        tracks[(r["kind"], r["id"])].append((t, x, y))
        if r["kind"] == "robot" and r.get("subgoal_x") not in ("", None):
            subgoal_pts[r["id"]].append((t, x, y, _f(r["subgoal_x"])))
    fig, ax = plt.subplots(figsize=(7.5, 7.5), dpi=110)
    for wall in scenario.walls:
        xs, ys = zip(*wall, strict=True)
        ax.plot(xs, ys, color="0.2", lw=2.5, solid_capstyle="round")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    obstacles = [o.id for o in scenario.obstacles]
    for i, oid in enumerate(obstacles):
        pts = tracks.get(("obstacle", oid), [])
        if not pts:
            continue
        c = colors[(i + 1) % len(colors)]
        xs, ys = [p[1] for p in pts], [p[2] for p in pts]
        ax.plot(xs, ys, ls="--", color=c, lw=1.2, label=f"{oid} path")
        radius = next(o.radius_m for o in scenario.obstacles if o.id == oid)
        ax.add_patch(plt.Circle((xs[0], ys[0]), radius, fill=False, color=c, lw=1.2))
        ax.add_patch(plt.Circle((xs[-1], ys[-1]), radius, color=c, alpha=0.35))
        ax.annotate(oid, (xs[0], ys[0]), textcoords="offset points", xytext=(6, 6), fontsize=8, color=c)
        _time_marks(ax, pts, c)
    for i, robot in enumerate(scenario.robots):
        pts = tracks.get(("robot", robot.id), [])
        if not pts:
            continue
        xs, ys = [p[1] for p in pts], [p[2] for p in pts]
        rc = ROBOT_COLORS[i % len(ROBOT_COLORS)]
        ax.plot(xs, ys, color=rc, lw=1.8, label=f"{robot.id} path")
        _time_marks(ax, pts, rc, label_every=2)
        ax.plot(*robot.start, marker="s", color="tab:green", ms=9, ls="", label="start")
        ax.plot(*robot.goal, marker="*", color="tab:red", ms=14, ls="", label="goal")
        ax.add_patch(plt.Circle((xs[-1], ys[-1]), robot.radius_m, fill=False, color=rc, lw=1.0))
        if len(scenario.robots) > 1:
            ax.annotate(robot.id, robot.start, textcoords="offset points", xytext=(-8, 8), fontsize=8, color=rc)
        sg = subgoal_pts.get(robot.id, [])
        if sg:
            ax.plot([p[1] for p in sg], [p[2] for p in sg], ls="", marker="o", ms=4, mfc="none",
                    color="tab:orange", label="subgoal applied")
    for n, ep in enumerate(episodes):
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
    ax.legend(uniq.values(), uniq.keys(), loc="best", fontsize=8, framealpha=0.85)
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or f"{scenario.name}: location map (marks every {TIME_MARK_S:.0f} s)")
    out = Path(out)
    fig.tight_layout()
    fig.savefig(out)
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
