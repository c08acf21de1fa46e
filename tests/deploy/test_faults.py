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


def _start(procs, hub, out, mode: str = "lockstep") -> dict:
    """table1's three processes over the hub (real time at --speed 2), writing into ``out``."""
    common = ["--connect", hub.endpoint, "--mode", mode, "--out", str(out)]
    speed = ["--speed", "2"] if mode == "realtime" else []
    return {"world": procs.start("-m", "world_sim", "table1", *speed, *common),
            "agent": procs.start("-m", "robot_agent", "table1", *common),
            "workcell": procs.start("-m", "workcell_server", "--cell-file", "table1", *common)}


def _finish(p: dict, out, mode: str = "lockstep") -> tuple[dict[str, int], dict, bytes]:
    """Wait for the world, then the others; the exit codes, world.json and the trajectory."""
    p["world"].communicate(timeout=90 if mode == "lockstep" else 120)
    for name in ("agent", "workcell"):
        p[name].communicate(timeout=20)
    stats = json.loads((out / "world.json").read_text())
    return {k: v.returncode for k, v in p.items()}, stats, (out / "trajectory.csv").read_bytes()


def _run(procs, hub, out, freeze: str | None, mode: str = "lockstep") -> tuple[dict[str, int], dict, bytes]:
    """table1's three processes, with a 5 s SIGSTOP of ``freeze`` once the world has sent tick 30
    (lockstep) or 20 (real time); the exit codes, world.json and the trajectory."""
    ticks = hub.queue(keys.sim_key("cell1", "tick"))
    p = _start(procs, hub, out, mode)
    if freeze is not None:
        at = 30 if mode == "lockstep" else 20
        wait_for(ticks, lambda item: decode(item[1]).tick >= at, timeout=60)
        p[freeze].send_signal(signal.SIGSTOP)
        time.sleep(FREEZE_S)  # the fault itself lasts this long
        p[freeze].send_signal(signal.SIGCONT)
    return _finish(p, out, mode)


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


def test_a_frozen_workcell_is_left_out_and_rejoins(procs, hub, tmp_path) -> None:
    codes, stats, traj = _run(procs, hub, tmp_path / "frozen", "workcell")
    assert codes["world"] in (0, 3, 4) and stats["failure"] is None
    # one interval: the run ends before it wakes, or (a slow machine) it wakes, works off what it
    # missed without being waited for (next test) and rejoins; it is never left out twice
    (interval,) = stats["workcell_degraded"]
    # stopped once tick 30 (t = 3.0 s) is seen: a lockstep tick takes a few ms, so under load the
    # world may be a few ticks further when the stop lands
    assert interval["why"].startswith("silent for") and 2.9 <= interval["t_start_s"] <= 3.5, interval
    assert traj.count(b"\n") > 200  # the whole run is there


def test_a_thawed_workcell_works_off_what_it_missed_unwaited_and_rejoins_caught_up(procs, hub, tmp_path) -> None:
    """Frozen until the world has left it out and stepped 10 ticks without it; then the world is
    held while it thaws, so it wakes mid-run whatever the machine's speed. It answers the frames
    it missed without working them (ticks_left_out), is let back in once caught up, and advises
    again: one interval, ended."""
    ticks = hub.queue(keys.sim_key("cell1", "tick"))
    tracks = hub.queue(keys.sim_key("cell1", "tracks"))
    done = hub.queue(keys.sim_key("cell1", "tick_done"))
    out = tmp_path / "thawed"
    p = _start(procs, hub, out)
    wait_for(ticks, lambda item: decode(item[1]).tick >= 30, timeout=60)
    p["workcell"].send_signal(signal.SIGSTOP)
    _, left = wait_for(ticks, lambda item: not decode(item[1]).workcell, timeout=30)  # left out after 2 s
    k = decode(left).tick + 10
    # ... and 10 ticks on without it. The tracks are the last message of a frame (after its Tick):
    # held once tick k's Tick is seen, the world could stop before it sent the tracks the
    # workcell waits for, and the workcell could not work off tick k until the world went on
    wait_for(tracks, lambda item: decode(item[1]).tick >= k, timeout=30)
    p["world"].send_signal(signal.SIGSTOP)
    p["workcell"].send_signal(signal.SIGCONT)
    wait_for(done, lambda item: decode(item[1]).tick >= k, timeout=30)  # it has worked off the frames it missed
    p["world"].send_signal(signal.SIGCONT)
    codes, stats, _ = _finish(p, out)
    assert codes["world"] in (0, 3, 4)
    (interval,) = stats["workcell_degraded"]
    assert interval["why"].startswith("silent for") and interval["t_end_s"] is not None, interval
    wc = json.loads((out / "workcell.json").read_text())
    assert wc["ticks_left_out"] >= 10 and wc["ticks"] > 40, (wc["ticks"], wc["ticks_left_out"])  # back, advising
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
