"""A Gantt chart of a run's transport jobs: one row per robot, and for each job it took the drive
to the pickup (empty), loading, the drive to the drop-off (loaded) and unloading, in four colours,
labelled with the job's id. A late job has a red edge; each job's deadline is a small red tick on
its robot's row. A phase that started and did not finish is drawn hatched to the last time the
chart knows of (the latest phase time of any job); jobs never assigned (or assigned and never started) are listed below the chart.

Jobs are plain dicts as in summary.json: ``id, from_station, to_station, release_s, deadline_s,
robot_id, t_start_s, t_load_start_s, t_loaded_s, t_unload_start_s, t_delivered_s, late`` (times
[s] of sim time, None when not reached). matplotlib is imported only when drawing.

    draw_gantt(summary["jobs"], ["amr1", "amr2"], "runs/f/gantt.png", title="shop_floor, seed 0")
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["PHASES", "Segment", "draw_gantt", "job_segments", "last_known_time"]

# (name, start key, end key, colour): the order a job goes through them
PHASES = (
    ("drive empty", "t_start_s", "t_load_start_s", "#9ecae1"),
    ("loading", "t_load_start_s", "t_loaded_s", "#fdae6b"),
    ("drive loaded", "t_loaded_s", "t_unload_start_s", "#3182bd"),
    ("unloading", "t_unload_start_s", "t_delivered_s", "#e6550d"),
)
PHASE_KEYS = tuple(dict.fromkeys(k for _, a, b, _ in PHASES for k in (a, b)))
BAR_HEIGHT = 0.56  # [row units]
LATE_EDGE = "red"


@dataclass(frozen=True)
class Segment:
    """One phase of one job on the chart: [t0_s, t1_s] of sim time, ``open`` if it has not ended."""

    phase: str
    t0_s: float
    t1_s: float
    open: bool = False


def _time(job: Mapping[str, Any], key: str) -> float | None:
    value = job.get(key)
    return None if value is None or not math.isfinite(float(value)) else float(value)


def last_known_time(jobs: Sequence[Mapping[str, Any]], keys: Sequence[str] = PHASE_KEYS) -> float:
    """[s] the latest of the times ``keys`` of any job (default: the phases, i.e. the last thing
    that happened), 0 if none."""
    times = [t for job in jobs for k in keys if (t := _time(job, k)) is not None]
    return max(times, default=0.0)


def job_segments(job: Mapping[str, Any], t_end_s: float) -> list[Segment]:
    """The phases of ``job`` that started, in order; the first one that started and did not end
    runs open to ``t_end_s`` [s], and nothing after it is drawn."""
    out = []
    for phase, start_key, end_key, _ in PHASES:
        t0, t1 = _time(job, start_key), _time(job, end_key)
        if t0 is None:
            break
        if t1 is None:
            out.append(Segment(phase, t0, max(t0, t_end_s), open=True))
            break
        out.append(Segment(phase, t0, t1))
    return out


def draw_gantt(jobs: Sequence[Mapping[str, Any]], robot_ids: Sequence[str], path: str | os.PathLike,
               title: str = "") -> Path:
    """Draw the jobs per robot to ``path`` (PNG) and return the path.

    Args:
        jobs: Job dicts (see the module docstring); extra keys are ignored.
        robot_ids: The rows, top to bottom; a robot a job names that is not here gets a row below.
        path: PNG file.
        title: Figure title (default: "transport jobs").
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    rows = list(dict.fromkeys([*robot_ids, *(j["robot_id"] for j in jobs if j.get("robot_id") is not None)]))
    t_end = last_known_time(jobs)  # where an unfinished phase ends
    t_axis = max(t_end, last_known_time(jobs, ("release_s", "deadline_s")), 1.0)
    colours = {name: c for name, _, _, c in PHASES}
    fig, ax = plt.subplots(figsize=(10.0, 1.6 + 0.7 * max(len(rows), 1)), dpi=110)
    waiting = []
    for job in jobs:
        segments = job_segments(job, t_end) if job.get("robot_id") in rows else []
        if not segments:
            waiting.append(job)
            continue
        y = rows.index(job["robot_id"])
        late = bool(job.get("late"))
        for s in segments:
            ax.barh(y, s.t1_s - s.t0_s, left=s.t0_s, height=BAR_HEIGHT, color=colours[s.phase],
                    edgecolor=LATE_EDGE if late else "0.3", lw=1.6 if late else 0.5,
                    hatch="//" if s.open else None, alpha=0.6 if s.open else 1.0)
        mid = (segments[0].t0_s + segments[-1].t1_s) / 2
        ax.text(mid, y, str(job["id"]), ha="center", va="center", fontsize=7,
                color=LATE_EDGE if late else "black", fontweight="bold" if late else "normal")
        deadline = _time(job, "deadline_s")
        if deadline is not None:
            ax.plot([deadline, deadline], [y - BAR_HEIGHT / 2 - 0.12, y - BAR_HEIGHT / 2], color=LATE_EDGE, lw=1.4)
            ax.text(deadline, y - BAR_HEIGHT / 2 - 0.13, str(job["id"]), ha="center", va="bottom", fontsize=6,
                    color=LATE_EDGE)
    ax.set_yticks(range(len(rows)), rows)
    ax.set_ylim(len(rows) - 0.4, -0.6)  # first robot on top
    ax.set_xlim(0.0, t_axis * 1.02)
    ax.set_xlabel("sim time [s]")
    ax.grid(True, axis="x", alpha=0.3)
    handles = [Patch(facecolor=c, edgecolor="0.3", label=name) for name, _, _, c in PHASES]
    handles += [Patch(facecolor="white", edgecolor="0.3", hatch="//", label="not finished"),
                Patch(facecolor="white", edgecolor=LATE_EDGE, lw=1.6, label="late"),
                plt.Line2D([], [], color=LATE_EDGE, lw=1.4, label="deadline")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    ax.set_title(title or "transport jobs")
    if waiting:
        fig.text(0.01, 0.01, _waiting_note(waiting), fontsize=7, va="bottom", ha="left", wrap=True)
    fig.tight_layout(rect=(0.0, 0.08 if waiting else 0.0, 1.0, 1.0))
    out = Path(path)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def _waiting_note(jobs: Sequence[Mapping[str, Any]]) -> str:
    """One line per kind: the jobs never assigned and those assigned that never started."""
    def item(j: Mapping[str, Any]) -> str:
        deadline = _time(j, "deadline_s")
        due = f", due {deadline:.0f} s" if deadline is not None else ""
        return f"{j['id']} ({j.get('from_station', '?')}->{j.get('to_station', '?')}{due})"

    never = [item(j) for j in jobs if j.get("robot_id") is None]
    idle = [f"{item(j)} on {j['robot_id']}" for j in jobs if j.get("robot_id") is not None]
    lines = [f"never assigned: {', '.join(never)}"] if never else []
    lines += [f"assigned, not started: {', '.join(idle)}"] if idle else []
    return "\n".join(lines)
