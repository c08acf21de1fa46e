"""The Gantt chart of transport jobs: phases from hand-made job dicts (None = not reached), the PNG."""

from __future__ import annotations

from pathlib import Path

from PIL import Image

from deploy.gantt import Segment, draw_gantt, job_segments, last_known_time


def job(jid: str, robot: str | None, times: tuple[float | None, ...], late: bool = False,
        release: float = 0.0, deadline: float = 60.0) -> dict:
    """A job with ``times`` = (t_start, t_load_start, t_loaded, t_unload_start, t_delivered) [s]."""
    keys = ("t_start_s", "t_load_start_s", "t_loaded_s", "t_unload_start_s", "t_delivered_s")
    return {"id": jid, "from_station": "setup", "to_station": "m3_port", "release_s": release,
            "deadline_s": deadline, "robot_id": robot, **dict(zip(keys, times, strict=True)), "late": late}


JOBS = [
    job("j1", "amr1", (0.0, 12.0, 17.0, 35.0, 40.0)),
    job("j2", "amr1", (41.0, 50.0, 55.0, 70.0, 75.0), late=True, release=30.0, deadline=72.0),
    job("j3", "amr2", (5.0, 20.0, 25.0, None, None), deadline=90.0),  # driving loaded when the run ended
    job("j4", None, (None,) * 5, release=50.0, deadline=120.0),  # never assigned
    job("j5", "amr2", (None,) * 5, release=80.0, deadline=130.0),  # assigned, not started
]


def test_phases_of_a_job() -> None:
    assert job_segments(JOBS[0], 80.0) == [Segment("drive empty", 0.0, 12.0), Segment("loading", 12.0, 17.0),
                                           Segment("drive loaded", 17.0, 35.0), Segment("unloading", 35.0, 40.0)]
    # the open phase runs to the end of the chart, nothing after it
    assert job_segments(JOBS[2], 80.0)[-1] == Segment("drive loaded", 25.0, 80.0, open=True)
    assert len(job_segments(JOBS[2], 80.0)) == 3
    assert job_segments(JOBS[3], 80.0) == [] and job_segments(JOBS[4], 80.0) == []
    assert last_known_time(JOBS) == 75.0 and last_known_time([]) == 0.0  # j2 delivered last
    assert last_known_time(JOBS, ("deadline_s",)) == 130.0


def test_the_chart_is_written(tmp_path: Path) -> None:
    path = draw_gantt(JOBS, ["amr1", "amr2", "amr3"], tmp_path / "gantt.png", title="shop_floor jobs")
    with Image.open(path) as im:
        assert im.format == "PNG"
        w, h = im.size
        assert 800 < w < 2000 and 250 < h < 1000
        assert len(im.convert("RGB").getcolors(1 << 20)) > 50  # bars, text, legend: not a blank figure
    empty = draw_gantt([], [], tmp_path / "empty.png")  # no jobs, no robots: still a figure
    assert empty.is_file()
