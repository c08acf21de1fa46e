"""Faults in lockstep: a 5 s SIGSTOP of each process changes nothing but the wall time (the world
waits for a frozen agent, the agents wait for a frozen world) or leaves the frozen workcell out
until it answers again; no hang, the trajectory kept."""

from __future__ import annotations

import json
import signal
import time

import pytest

from protocol import keys
from protocol.codec import decode
from tests.support import first_difference, wait_for

FREEZE_S = 5.0  # [s] the fault: how long the process is stopped


def _run(procs, hub, out, freeze: str | None, mode: str = "lockstep",
         freeze_s: float = FREEZE_S) -> tuple[dict[str, int], dict, bytes]:
    """table1's three processes (real time at --speed 2), with a ``freeze_s`` SIGSTOP of ``freeze``
    once the world has sent tick 30 (lockstep) or 20 (real time); the exit codes, world.json and
    the trajectory."""
    ticks = hub.queue(keys.sim_key("cell1", "tick"))
    common = ["--connect", hub.endpoint, "--mode", mode, "--out", str(out)]
    speed = ["--speed", "2"] if mode == "realtime" else []
    p = {"world": procs.start("-m", "world_sim", "table1", *speed, *common),
         "agent": procs.start("-m", "robot_agent", "table1", *common),
         "workcell": procs.start("-m", "workcell_server", "--cell-file", "table1", *common)}
    if freeze is not None:
        at = 30 if mode == "lockstep" else 20
        wait_for(ticks, lambda item: decode(item[1]).tick >= at, timeout=60)
        p[freeze].send_signal(signal.SIGSTOP)
        time.sleep(freeze_s)  # the fault itself lasts this long
        p[freeze].send_signal(signal.SIGCONT)
    p["world"].communicate(timeout=90 if mode == "lockstep" else 120)
    for name in ("agent", "workcell"):
        p[name].communicate(timeout=20)
    stats = json.loads((out / "world.json").read_text())
    return {k: v.returncode for k, v in p.items()}, stats, (out / "trajectory.csv").read_bytes()


@pytest.mark.parametrize("frozen", ["agent", "world"])
def test_a_frozen_agent_or_world_changes_nothing_in_lockstep(procs, hub, tmp_path, frozen) -> None:
    codes, _, base = _run(procs, hub, tmp_path / "clean", None)
    codes_f, stats, traj = _run(procs, hub, tmp_path / "frozen", frozen)
    assert codes["world"] == codes_f["world"] == 0 and stats["failure"] is None
    if frozen == "world":  # it knows it was stopped, and counted that time as nobody's silence
        assert stats["stopped_s"] >= FREEZE_S - 1.0 and stats["workcell_degraded"] == []
    # lockstep: the same trajectory, byte for byte, however long the pause
    diff = first_difference(traj, base)
    assert diff is None, diff


@pytest.mark.parametrize("freeze_s", [FREEZE_S, 2.3])
def test_a_frozen_workcell_is_left_out_and_rejoins_once_caught_up(procs, hub, tmp_path, freeze_s) -> None:
    """Left out after 2 s of silence. 5 s: the run is over before it wakes, unless the machine is
    slow; 2.3 s: it wakes mid-run, answers the frames it slept through without working them, and
    is let back in once caught up. Either way one interval: a workcell still working off its
    backlog is not waited for, so it is never left out a second time."""
    codes, stats, traj = _run(procs, hub, tmp_path / "frozen", "workcell", freeze_s=freeze_s)
    assert codes["world"] in (0, 3, 4) and stats["failure"] is None
    (interval,) = stats["workcell_degraded"]
    # stopped once tick 30 (t = 3.0 s) is seen: a lockstep tick takes a few ms, so under load the
    # world may be a few ticks further when the stop lands
    assert interval["why"].startswith("silent for") and 2.9 <= interval["t_start_s"] <= 3.5, interval
    assert traj.count(b"\n") > 200  # the whole run is there
    wc = json.loads((tmp_path / "frozen" / "workcell.json").read_text())
    if freeze_s < FREEZE_S:  # back before the end: it skipped what it missed and advised again
        assert interval["t_end_s"] is not None and wc["ticks_left_out"] > 0, (interval, wc["ticks_left_out"])
        assert wc["ticks"] + wc["ticks_left_out"] <= stats["ticks"]


@pytest.mark.parametrize("frozen", ["world", "workcell"])
def test_a_5_s_freeze_in_real_time_ends_in_an_outcome_not_a_hang(procs, hub, tmp_path, frozen) -> None:
    codes, stats, traj = _run(procs, hub, tmp_path, frozen, mode="realtime")
    assert stats["failure"] is None and codes["world"] in (0, 3, 4)  # an outcome, no failure
    assert codes["agent"] == codes["workcell"] == 0  # the others end cleanly with the world
    assert int(traj.splitlines()[-1].split(b",")[0]) == stats["ticks"]  # the whole run is there
    if frozen == "workcell":  # left out while frozen, the robot on its own planner, then back
        (interval,) = stats["workcell_degraded"]
        assert interval["why"].startswith("silent for") and interval["t_end_s"] is not None
