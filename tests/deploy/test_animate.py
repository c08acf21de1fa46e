"""The run animation: tick subsampling, path checks, a GIF of hand-made rows, the --animate flag."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from cell.scenario import load_scenario, scenario_bounds
from deploy.animate import (
    animate_run,
    animation_path,
    check_animation_path,
    frame_ticks,
    frames_of,
    view_bounds,
)
from deploy.children import run_parser
from deploy.cli import main as deploy_main
from deploy.cli import results_line
from world_sim.recorder import TrajectoryRecorder, read_trajectory, write_trajectory_csv


def shop_floor_rows(n_ticks: int) -> list[dict]:
    """amr1 driving east along aisle AB with a subgoal for a while, every obstacle drifting east."""
    sc = load_scenario("shop_floor")
    rec = TrajectoryRecorder()
    for k in range(n_ticks):
        t = k * sc.dt_s
        sub = (3.0 + 0.1 * k, 5.5) if 5 <= k < 15 else None
        rec.robot(k, t, "amr1", (2.0 + 0.05 * k, 5.0, 0.1), 0.45, 0.0, (0.45, 0.0, sub), 1.0, "running")
        for j, o in enumerate(sc.obstacles):
            rec.obstacle(k, t, o.id, 3.0 + 3.0 * j + 0.03 * k, 1.0 + 2.0 * j, 0.3, 0.0)
    return rec.rows


def test_frame_ticks_bound_and_end_on_the_last_tick() -> None:
    assert frame_ticks(30, 0.1) == list(range(30))  # 10 fps at 1 x sim time: every 0.1 s tick
    assert frame_ticks(30, 0.1, speedup=2.0) == [*range(0, 30, 2), 29]
    assert frame_ticks(6000, 0.1) == [*range(0, 5980, 20), 5999]  # 600 s: 300 frames, 20 x sim time
    assert len(frame_ticks(6001, 0.1, max_frames=300)) <= 300
    assert frame_ticks(1, 0.1) == [0] and frame_ticks(0, 0.1) == []


def test_rows_group_per_tick_from_csv_strings(tmp_path: Path) -> None:
    write_trajectory_csv(shop_floor_rows(3), tmp_path / "trajectory.csv")
    frames = frames_of(read_trajectory(tmp_path / "trajectory.csv"))
    assert len(frames) == 3 and frames[2].t_s == pytest.approx(0.2)
    assert set(frames[0].robots) == {"amr1"} and len(frames[0].obstacles) == len(load_scenario("shop_floor").obstacles)
    assert frames[0].robots["amr1"].subgoal is None
    assert frames[0].robots["amr1"].theta == pytest.approx(0.1)


def test_the_view_holds_a_robot_that_leaves_the_scenario_box() -> None:
    sc = load_scenario("table1")
    x0, y0, x1, y1 = view_bounds(sc, frames_of([
        {"tick": 0, "t": 0.0, "kind": "robot", "id": "amr1", "x": -50.0, "y": 0.0, "theta": 0.0,
         "subgoal_x": 0.0, "subgoal_y": 60.0}]))
    assert x0 == -50.0 and y1 == 60.0
    assert view_bounds(sc, []) == pytest.approx(scenario_bounds(sc))


def test_check_animation_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert check_animation_path(tmp_path / "new" / "deeper" / "run.gif") == tmp_path / "new" / "deeper" / "run.gif"
    with pytest.raises(ValueError, match=r"unknown animation format '\.avi'"):
        check_animation_path(tmp_path / "run.avi")
    with pytest.raises(ValueError, match="no suffix"):
        check_animation_path(tmp_path / "run")
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="is not a folder"):
        check_animation_path(tmp_path / "file" / "run.gif")
    monkeypatch.setattr("deploy.animate.shutil.which", lambda _name: None)
    with pytest.raises(ValueError, match="needs ffmpeg"):
        check_animation_path(tmp_path / "run.mp4")


def test_a_gif_of_the_shop_floor(tmp_path: Path) -> None:
    rows = shop_floor_rows(24)
    path = animate_run(load_scenario("shop_floor"), rows, tmp_path / "sub" / "run.gif", max_frames=8)
    with Image.open(path) as im:
        assert im.format == "GIF"
        assert im.n_frames == len(frame_ticks(24, 0.1, max_frames=8)) == 8
        assert 300 < im.size[0] < 1000 and 200 < im.size[1] < 1000
        im.seek(3)  # tick 9: amr1 has its subgoal
        assert len(im.convert("RGB").getcolors(65536)) > 10
    with pytest.raises(ValueError, match="no rows"):
        animate_run(load_scenario("table1"), [], tmp_path / "empty.gif")


def test_animate_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = run_parser()
    assert p.parse_args(["table1"]).animate is None
    assert p.parse_args(["table1", "--animate"]).animate == ""
    assert p.parse_args(["table1", "--animate", "a.mp4"]).animate == "a.mp4"
    out = tmp_path / "run"
    assert animation_path(None, out) is None
    assert animation_path("", out) == out / "run.gif"
    assert animation_path("x/a.gif", out) == Path("x/a.gif")
    # a bad path is a usage error before anything runs
    assert deploy_main(["run", "table1", "--out", str(out), "--animate", str(tmp_path / "a.avi")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--animate" in err and ".avi" in err
    assert not out.exists()
    line = results_line(out, drew_map=True, animation=out / "run.gif")
    assert line.endswith("(summary.json, trajectory.csv, map.png, run.gif, logs/)")
    assert str(tmp_path / "a.mp4") in results_line(out, drew_map=False, animation=tmp_path / "a.mp4")


def test_importing_the_cli_does_not_load_matplotlib() -> None:
    code = "import sys, deploy.cli, deploy.animate; print('matplotlib' in sys.modules)"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=30, check=True)
    assert p.stdout.strip() == "False"


def test_an_mp4_is_piped_to_ffmpeg(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fake = tmp_path / "bin" / "ffmpeg"  # keeps the raw frames ffmpeg is given: its last argument
    fake.parent.mkdir()
    fake.write_text('#!/bin/sh\nfor a; do out=$a; done\ncat > "$out"\n')
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake.parent}:{os.environ['PATH']}")
    path = animate_run(load_scenario("shop_floor"), shop_floor_rows(4), tmp_path / "run.mp4", max_frames=3)
    frame = path.stat().st_size / 3  # three RGBA frames of one size, more than 100,000 pixels each
    assert frame == int(frame) and frame % 4 == 0 and frame / 4 > 100_000
