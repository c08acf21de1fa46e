"""An animation of a run from its trajectory: the floor (walls, machines, stations), each robot as
a circle of its radius with a heading tick, its id, goal and the subgoal it applied, each moving
obstacle as a circle of its radius coloured by its kind, a short trail behind everything that
moves and the sim time in the title. A GIF (Pillow) or, with ffmpeg on PATH, an MP4.

Ticks are subsampled so the animation plays at ``speedup`` x sim time at ``fps`` frames per
second, and a long run is sped up further so it never has more than ``max_frames`` frames (a
600 s run renders in seconds, not minutes). matplotlib is imported only inside
:func:`animate_run`: the path checks run in the CLI before a run starts, without it.

    animate_run(load_scenario("table1"), read_trajectory("runs/t1/trajectory.csv"), "runs/t1/run.gif")
    check_animation_path("runs/t1/run.mp4")  # ValueError naming ffmpeg if it is missing
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cell.scenario import Scenario, scenario_bounds

__all__ = ["DEFAULT_ANIMATION", "animate_run", "animation_path", "check_animation_path", "frame_ticks", "frames_of",
           "view_bounds"]

DEFAULT_ANIMATION = "run.gif"  # written into the run's folder by a bare --animate
SUFFIXES = (".gif", ".mp4")
DEFAULT_FPS = 10  # [frames/s]
DEFAULT_SPEEDUP = 1.0  # sim seconds per animation second (before the frame bound)
DEFAULT_MAX_FRAMES = 300
TRAIL_S = 4.0  # [s] of sim time behind each moving thing
MARGIN_M = 0.6  # [m] around the scenario's bounds
DPI = 80
KIND_COLORS = {"agv": "tab:orange", "forklift": "tab:red", "cart": "tab:olive", "person": "tab:purple",
               "other": "tab:gray"}


@dataclass(frozen=True)
class Pose:
    """One thing at one tick: position [m], heading [rad], the subgoal applied [m] if any."""

    x: float
    y: float
    theta: float
    subgoal: tuple[float, float] | None = None


@dataclass(frozen=True)
class Frame:
    """One tick of the trajectory: sim time [s] and every robot's and obstacle's pose by id."""

    t_s: float
    robots: dict[str, Pose]
    obstacles: dict[str, Pose]


def _f(value: Any) -> float:
    return math.nan if value in ("", None) else float(value)


def frames_of(rows: Sequence[dict[str, Any]]) -> list[Frame]:
    """Trajectory rows (strings as read from trajectory.csv, or numbers) grouped per tick, in tick order."""
    ticks: dict[int, Frame] = {}
    for r in rows:
        k = int(float(r["tick"]))
        frame = ticks.setdefault(k, Frame(_f(r["t"]), {}, {}))
        sx, sy = _f(r.get("subgoal_x")), _f(r.get("subgoal_y"))
        sub = (sx, sy) if math.isfinite(sx) and math.isfinite(sy) else None
        pose = Pose(_f(r["x"]), _f(r["y"]), _f(r.get("theta")) if r.get("theta") not in ("", None) else 0.0, sub)
        (frame.robots if r["kind"] == "robot" else frame.obstacles)[r["id"]] = pose
    return [ticks[k] for k in sorted(ticks)]


def view_bounds(scenario: Scenario, frames: Sequence[Frame]) -> tuple[float, float, float, float]:
    """Bounding box [m] of the scenario and of everything the frames show (a robot may leave the
    scenario's box on a floor without walls), without the margin."""
    x0, y0, x1, y1 = scenario_bounds(scenario)
    for f in frames:
        for p in (*f.robots.values(), *f.obstacles.values()):
            for x, y in ((p.x, p.y), p.subgoal or (p.x, p.y)):
                if math.isfinite(x) and math.isfinite(y):
                    x0, y0, x1, y1 = min(x0, x), min(y0, y), max(x1, x), max(y1, y)
    return x0, y0, x1, y1


def frame_ticks(n_ticks: int, dt_s: float, *, fps: float = DEFAULT_FPS, speedup: float = DEFAULT_SPEEDUP,
                max_frames: int = DEFAULT_MAX_FRAMES) -> list[int]:
    """Indices of the ticks to draw: every ``speedup / (fps * dt_s)``-th, more sparsely if that
    gives more than ``max_frames``; the last tick always ends the animation.

    Args:
        n_ticks: Ticks in the trajectory.
        dt_s: [s] sim time per tick.
        fps: [frames/s] of the animation.
        speedup: Sim seconds shown per second of animation.
        max_frames: Upper bound of the frame count (>= 1).
    """
    if n_ticks <= 0:
        return []
    stride = max(1, round(speedup / (fps * dt_s)), math.ceil(n_ticks / max_frames))
    idx = list(range(0, n_ticks, stride))
    if idx[-1] != n_ticks - 1:
        if len(idx) < max_frames:
            idx.append(n_ticks - 1)
        else:
            idx[-1] = n_ticks - 1
    return idx


def check_animation_path(path: str | os.PathLike) -> Path:
    """``path`` if an animation can be written there, else ValueError with a one-line reason:
    an unknown suffix, .mp4 without ffmpeg on PATH, a folder in the way, a folder not writable."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(f"{path}: unknown animation format {suffix or '(no suffix)'!r}, expected .gif or .mp4")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise ValueError(f"{path}: an .mp4 needs ffmpeg, which is not on PATH (write a .gif instead)")
    if path.is_dir():
        raise ValueError(f"{path}: is a folder")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:  # the run may create the folders
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"{path}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{path}: folder {parent} is not writable")
    return path


def animation_path(arg: str | None, out: Path) -> Path | None:
    """What ``--animate`` asks for: None (flag absent), ``out/run.gif`` (flag alone, ``arg == ""``)
    or the path given."""
    if arg is None:
        return None
    return out / DEFAULT_ANIMATION if arg == "" else Path(arg)


def animate_run(scenario: Scenario, rows: Sequence[dict[str, Any]], path: str | os.PathLike, *,
                fps: float = DEFAULT_FPS, speedup: float = DEFAULT_SPEEDUP,
                max_frames: int = DEFAULT_MAX_FRAMES) -> Path:
    """Write the animation of a run to ``path`` (.gif, or .mp4 with ffmpeg) and return the path.

    Args:
        scenario: The run's scenario (floor, robot radii, obstacle kinds).
        rows: Trajectory rows (``tick, t, kind, id, x, y, theta``, optional ``subgoal_x/_y``),
            as ``world_sim.recorder.read_trajectory`` returns them.
        path: Output file; its suffix picks the format.
        fps: [frames/s] of the animation.
        speedup: Sim seconds per animation second, before the frame bound.
        max_frames: At most this many frames (a long run plays faster).

    Raises:
        ValueError: A bad path (see :func:`check_animation_path`) or no rows.
    """
    path = check_animation_path(path)
    frames = frames_of(rows)
    if not frames:
        raise ValueError(f"{path}: the trajectory has no rows to animate")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from deploy.plot import ROBOT_COLORS, draw_layout, draw_walls

    idx = frame_ticks(len(frames), scenario.dt_s, fps=fps, speedup=speedup, max_frames=max_frames)
    x0, y0, x1, y1 = view_bounds(scenario, frames)
    width, height = x1 - x0 + 2 * MARGIN_M, y1 - y0 + 2 * MARGIN_M
    scale = 8.0 / max(width, height)  # [in/m] the longer side is 8 in
    fig, ax = plt.subplots(figsize=(max(width * scale, 4.0), max(height * scale, 4.0) + 0.4), dpi=DPI)
    try:
        ax.set_xlim(x0 - MARGIN_M, x1 + MARGIN_M)
        ax.set_ylim(y0 - MARGIN_M, y1 + MARGIN_M)
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.25)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        draw_walls(ax, scenario)
        draw_layout(ax, scenario)
        for r in scenario.robots:
            ax.plot(*r.goal, marker="*", color="tab:red", ms=11, ls="", zorder=3)
        movers = _Movers(ax, plt, scenario, ROBOT_COLORS)
        ax.legend(handles=movers.legend_handles(plt), loc="upper right", fontsize=7, framealpha=0.8)
        title = fig.text(0.5, 0.985, "", ha="center", va="top", fontsize=10, animated=True)
        fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.95))
        stride_s = (idx[1] - idx[0]) * scenario.dt_s if len(idx) > 1 else scenario.dt_s
        trail_ticks = max(1, round(TRAIL_S / scenario.dt_s))
        fig.canvas.draw()  # everything that does not move, once (the movers are animated=True)
        background = fig.canvas.copy_from_bbox(fig.bbox)
        size = fig.canvas.get_width_height()
        path.parent.mkdir(parents=True, exist_ok=True)
        sink = _Mp4Sink(path, size, fps) if path.suffix.lower() == ".mp4" else _GifSink(path, size, fps)
        with sink:
            for i in idx:
                movers.update(frames, i, trail_ticks)
                title.set_text(f"{scenario.name}: t = {frames[i].t_s:6.1f} s  (x{stride_s * fps:.3g} sim time)")
                fig.canvas.restore_region(background)
                for artist in (*movers.artists(), title):
                    fig.draw_artist(artist)
                sink.add(bytes(fig.canvas.buffer_rgba()))
    finally:
        plt.close(fig)
    return path


class _GifSink:
    """Frames (RGBA bytes) into a looping GIF, all on the first frame's palette (one adaptive
    palette is much faster than one per frame, and the floor's colours do not change)."""

    def __init__(self, path: Path, size: tuple[int, int], fps: float) -> None:
        self.path, self.size, self.fps = path, size, fps
        self.frames: list[Any] = []

    def __enter__(self) -> _GifSink:
        return self

    def add(self, rgba: bytes) -> None:
        from PIL import Image

        im = Image.frombytes("RGBA", self.size, rgba).convert("RGB")
        if not self.frames:
            self.frames.append(im.quantize(colors=255, method=Image.Quantize.MEDIANCUT))
        else:
            self.frames.append(im.quantize(palette=self.frames[0], dither=Image.Dither.NONE))

    def __exit__(self, exc_type: Any, *_: Any) -> None:
        if exc_type is None and self.frames:
            self.frames[0].save(self.path, save_all=True, append_images=self.frames[1:], loop=0,
                                duration=round(1000.0 / self.fps), optimize=False)


class _Mp4Sink:
    """Frames (RGBA bytes) piped into ffmpeg, H.264 in yuv420p (plays everywhere)."""

    def __init__(self, path: Path, size: tuple[int, int], fps: float) -> None:
        w, h = size
        self.path = path
        self.cmd = [shutil.which("ffmpeg") or "ffmpeg", "-y", "-loglevel", "error", "-f", "rawvideo",
                    "-pix_fmt", "rgba", "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-",
                    "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-vcodec", "libx264", "-pix_fmt", "yuv420p",
                    str(path)]
        self.proc: Any = None

    def __enter__(self) -> _Mp4Sink:
        self.proc = subprocess.Popen(self.cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        return self

    def add(self, rgba: bytes) -> None:
        self.proc.stdin.write(rgba)

    def __exit__(self, *_: Any) -> None:
        _, err = self.proc.communicate()
        if self.proc.returncode != 0:
            raise ValueError(f"{self.path}: ffmpeg failed: {err.decode(errors='replace').strip()[:200]}")


class _Movers:
    """The artists of everything that moves, created once and moved every frame."""

    def __init__(self, ax: Any, plt: Any, scenario: Scenario, robot_colors: Sequence[str]) -> None:
        self.robots = {}
        for n, r in enumerate(scenario.robots):
            c = robot_colors[n % len(robot_colors)]
            self.robots[r.id] = {
                "r": r.radius_m, "body": ax.add_patch(plt.Circle((0, 0), r.radius_m, fill=False, color=c, lw=1.6,
                                                                 zorder=6, visible=False)),
                "head": ax.plot([], [], color=c, lw=1.6, zorder=6)[0],
                "trail": ax.plot([], [], color=c, lw=1.0, alpha=0.6, zorder=5)[0],
                "label": ax.text(0, 0, r.id, fontsize=7, color=c, zorder=7, visible=False),
                "subgoal": ax.plot([], [], ls="", marker="o", ms=6, mfc="none", mew=1.5, color="tab:orange",
                                   zorder=7)[0],
                "link": ax.plot([], [], ls=":", lw=0.9, color="tab:orange", zorder=5)[0]}
        self.obstacles = {}
        for o in scenario.obstacles:
            c = KIND_COLORS.get(o.kind, KIND_COLORS["other"])
            self.obstacles[o.id] = {
                "r": o.radius_m, "body": ax.add_patch(plt.Circle((0, 0), o.radius_m, color=c, alpha=0.55, zorder=4,
                                                                 visible=False)),
                "trail": ax.plot([], [], color=c, lw=0.8, alpha=0.5, zorder=3)[0],
                "label": ax.text(0, 0, o.id, fontsize=6, color=c, zorder=7, visible=False)}
        self.kinds = sorted({o.kind for o in scenario.obstacles})
        for a in self.artists():
            a.set_animated(True)  # drawn per frame over the cached floor, not with it

    def artists(self) -> list[Any]:
        """Every artist that moves, trails first (drawn under the bodies)."""
        parts = [*self.robots.values(), *self.obstacles.values()]
        order = ("trail", "link", "body", "head", "subgoal", "label")
        return [a[k] for k in order for a in parts if k in a]

    def legend_handles(self, plt: Any) -> list[Any]:
        handles = [plt.Line2D([], [], color=KIND_COLORS.get(k, KIND_COLORS["other"]), marker="o", ls="", alpha=0.7,
                              label=k) for k in self.kinds]
        if self.robots:
            handles.append(plt.Line2D([], [], color="tab:orange", marker="o", mfc="none", ls="", label="subgoal"))
        return handles

    def update(self, frames: Sequence[Frame], i: int, trail_ticks: int) -> None:
        """Move every artist to tick ``i``; a thing absent at that tick is hidden."""
        recent = frames[max(0, i - trail_ticks):i + 1]
        for rid, a in self.robots.items():
            pose = frames[i].robots.get(rid)
            self._place(a, pose, [f.robots[rid] for f in recent if rid in f.robots])
            if pose is None:
                continue
            hx, hy = pose.x + a["r"] * math.cos(pose.theta), pose.y + a["r"] * math.sin(pose.theta)
            a["head"].set_data([pose.x, hx], [pose.y, hy])
            sub = pose.subgoal
            a["subgoal"].set_data([sub[0]] if sub else [], [sub[1]] if sub else [])
            a["link"].set_data([pose.x, sub[0]] if sub else [], [pose.y, sub[1]] if sub else [])
        for oid, a in self.obstacles.items():
            self._place(a, frames[i].obstacles.get(oid), [f.obstacles[oid] for f in recent if oid in f.obstacles])

    @staticmethod
    def _place(a: dict[str, Any], pose: Pose | None, trail: list[Pose]) -> None:
        visible = pose is not None and math.isfinite(pose.x) and math.isfinite(pose.y)
        a["body"].set_visible(visible)
        a["label"].set_visible(visible)
        if "head" in a and not visible:
            for k in ("head", "subgoal", "link"):
                a[k].set_data([], [])
        if visible:
            a["body"].center = (pose.x, pose.y)
            a["label"].set_position((pose.x + a["r"] * 0.8, pose.y + a["r"] * 0.8))
        a["trail"].set_data([p.x for p in trail], [p.y for p in trail])

