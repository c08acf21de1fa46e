"""Assemble a run's summary.json from what each process wrote on exit.

world.json (world_sim: outcome, per-robot metrics), agent-<id>.json (downlink and subgoal counters)
and workcell.json (uplink, collision indices, interventions) are merged into one flat-ish record.

    summary = build_summary(out_dir, scenario, result, mode="lockstep")
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from cell.scenario import Scenario
from protocol.link import LinkStats


def _load(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _link_total(parts: list[dict[str, Any]]) -> dict[str, Any]:
    total = LinkStats()
    for p in parts:
        n = p.get("delivered", 0)
        mean = p.get("mean_delay_s") or 0.0
        total = total.merge(LinkStats(p.get("sent", 0), p.get("dropped", 0), n, mean * n, p.get("max_delay_s") or 0.0))
    d = total.as_dict()
    return {k: d[k] for k in ("sent", "dropped", "delivered", "mean_delay_s", "max_delay_s")}


def build_summary(out: Path, scenario: Scenario, processes: list[dict[str, Any]], wall_time_s: float,
                  failure: str | None, options: dict[str, Any]) -> dict[str, Any]:
    world = _load(out / "world.json") or {}
    ws = world.get("world", {})
    robots: dict[str, dict[str, Any]] = ws.get("robots", {})
    agents = {r.id: _load(out / f"agent-{r.id}.json") or {} for r in scenario.robots}
    workcell = _load(out / "workcell.json")
    per = list(robots.values())
    reached = [r.get("time_to_goal_s") for r in per]
    collisions = [dict(c, robot_id=rid) for rid, r in robots.items() for c in r.get("collisions", [])]
    clearances = [r["min_clearance_m"] for r in per if r.get("min_clearance_m") is not None]
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "scenario_source": scenario.source,
        "seed": world.get("seed", options.get("seed")),
        "mode": options.get("mode"),
        "planner": options.get("planner"),
        "workcell": options.get("workcell"),
        "outcome": ws.get("outcome", "failed") if failure is None else "failed",
        "failure": failure,
        "sim_time_s": ws.get("sim_time_s"),
        "time_to_goal_s": max(reached) if per and all(t is not None for t in reached) else None,
        "lower_bound_s": max((r.get("lower_bound_s") or 0.0) for r in per) if per else None,
        "path_length_m": sum(r.get("path_length_m", 0.0) for r in per) if per else None,
        "min_clearance_m": min(clearances) if clearances else None,
        "collisions": collisions,
        "interventions": sum(int(a.get("subgoals_applied", 0)) for a in agents.values() if a),
        "intervention_ticks": sum(r.get("interventions", 0) for r in per),
        "ticks": world.get("ticks", ws.get("ticks")),
        "late_commands": world.get("late_commands"),
        "wall_time_s": round(wall_time_s, 3),
        "sim_wall_time_s": world.get("wall_time_s"),
        "link": {
            "latency_ms": options.get("latency_ms"), "jitter_ms": options.get("jitter_ms"),
            "loss": options.get("loss"),
            "uplink": _link_total([(workcell or {}).get("uplink", {})]) if workcell else None,
            "downlink": _link_total([a.get("downlink", {}) for a in agents.values() if a]),
        },
        "subgoals": {rid: {k: a.get(k) for k in ("subgoals_received", "subgoals_applied", "subgoals_applied_ticks", "subgoals_stale",
                                                  "subgoals_invalid", "subgoals_unknown_sender")}
                     for rid, a in agents.items() if a},
        "bad_messages": sum(int(x.get("bad_messages", 0)) for x in [world, workcell or {}, *agents.values()]),
        "processes": processes,
        "robots": robots,
    }
    if summary["time_to_goal_s"] is not None and summary["lower_bound_s"]:
        summary["time_ratio"] = summary["time_to_goal_s"] / summary["lower_bound_s"]
    else:
        summary["time_ratio"] = None
    if workcell is not None:
        summary["min_collision_index"] = workcell.get("min_collision_index")
        summary["data_age_s"] = workcell.get("data_age_s")
        summary["intervention_episodes"] = workcell.get("intervention_episodes")
        summary["subgoals_sent"] = workcell.get("subgoals_sent")
        summary["subgoals_by_obstacle"] = workcell.get("subgoals_by_obstacle")
    return summary


def format_summary(s: dict[str, Any]) -> str:
    """A few lines for a person."""
    def num(v: Any, unit: str = "", fmt: str = ".2f") -> str:
        return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:{fmt}}{unit}"

    lines = [
        f"{s['scenario']}: {s['outcome'].upper()}  (planner {s.get('planner')}, "
        f"{'with' if s.get('workcell') else 'no'} workcell, {s['mode']}, seed {s['seed']})",
        f"  time to goal {num(s['time_to_goal_s'], ' s', '.1f')} (lower bound {num(s['lower_bound_s'], ' s', '.1f')}, "
        f"ratio {num(s.get('time_ratio'), '', '.3f')}), sim time {num(s['sim_time_s'], ' s', '.1f')}, "
        f"{s['ticks']} ticks in {num(s['wall_time_s'], ' s', '.1f')} wall",
        f"  path {num(s['path_length_m'], ' m')}, min clearance {num(s['min_clearance_m'], ' m', '.3f')}, "
        f"collisions {len(s['collisions'])}, interventions {s['interventions']} subgoals applied "
        f"({s['intervention_ticks']} ticks)",
    ]
    for c in s["collisions"]:
        lines.append(f"  collision: {c.get('robot_id')} with {c.get('other_id')} at t={c.get('t'):.1f} s "
                     f"({c.get('x'):.2f}, {c.get('y'):.2f})")
    for ep in s.get("intervention_episodes") or []:
        causes = ", ".join(f"{k} ({v})" for k, v in (ep.get("obstacles") or {}).items())
        lines.append(f"  intervention: t={ep['t_s']:.1f}-{ep.get('t_end_s', ep['t_s']):.1f} s {ep['robot_id']}: "
                     f"{ep.get('subgoals', 1)} subgoals, caused by {causes or ep.get('obstacle_id')}")
    link = s["link"]
    for d in ("uplink", "downlink"):
        st = link.get(d)
        if st and st.get("sent"):
            lines.append(f"  {d}: sent {st['sent']}, dropped {st['dropped']}, delivered {st['delivered']}, "
                         f"mean delay {num((st.get('mean_delay_s') or 0) * 1e3, ' ms', '.0f')}")
    if s.get("failure"):
        lines.append(f"  FAILURE: {s['failure']}")
    return "\n".join(lines)
