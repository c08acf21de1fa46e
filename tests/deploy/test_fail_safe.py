"""Fail safe: a workcell that dies leaves the robots on their onboard planners and a new one
rejoins; a `kill -9` of each process, in lockstep and in real time, ends as documented with the
trajectory kept; a frozen agent is stopped by the world, and one frozen as a vehicle comes
head-on causes no collision."""

from __future__ import annotations

import json
import math
import signal
import time

import pytest

from cell.scenario import load_scenario
from deploy.children import RunSpec, child_plan
from protocol import keys
from protocol.cli import EXIT_FAILED
from protocol.codec import decode
from protocol.local import LocalBus
from protocol.messages import Subgoal
from robot_agent import main as agent_main
from tests.support import wait_for
from workcell_server import main as workcell_main
from world_sim import main as world_main
from world_sim.recorder import read_trajectory


def test_in_process_the_run_goes_on_without_the_workcell_and_a_new_one_rejoins() -> None:
    scenario = load_scenario("table1")
    plan = child_plan(RunSpec(scenario_arg="table1"), scenario, None, None)
    world, agent, wc = plan
    bus = LocalBus("cell1")
    wh = bus.join(world_main.build_node(world.args(), scenario))
    ah = bus.join(agent_main.build_node(agent.args(), scenario))
    ch = bus.join(workcell_main.build_node(wc.args(), scenario))
    w = wh.node
    bus.run(until=lambda: w.world.tick >= 30)
    bus.leave(ch)  # the workcell process dies at t = 3 s
    bus.run(until=lambda: w.world.tick >= 60)
    assert not w.done and w.workcell_degraded == [{"t_start_s": 3.0, "t_end_s": None, "why": "went away"}]
    applied = ah.node.counters.subgoals_applied
    again = bus.join(workcell_main.build_node(wc.args(), scenario))  # restarted at t = 6 s
    bus.run(until=lambda: False)
    assert w.done and w.failure is None and w.world.summary()["outcome"] == "reached"
    assert w.workcell_degraded[0]["t_end_s"] == 6.0
    assert again.node.ticks > 100 and ah.node.counters.subgoals_applied > applied  # it advises again


def test_an_agent_frozen_5_s_in_real_time_is_stopped_by_the_world_and_drives_on_after(procs, hub, tmp_path) -> None:
    ticks = hub.queue(keys.sim_key("cell1", "tick"))
    common = ["--connect", hub.endpoint, "--mode", "realtime", "--out", str(tmp_path)]
    world = procs.start("-m", "world_sim", "corridor_door", "--no-workcell", "--speed", "3", *common)  # nothing moves
    agent = procs.start("-m", "robot_agent", "corridor_door", *common)
    wait_for(ticks, lambda item: decode(item[1]).tick >= 20, timeout=60)
    agent.send_signal(signal.SIGSTOP)
    time.sleep(5.0)  # the fault: the onboard computer hangs for 5 s
    agent.send_signal(signal.SIGCONT)
    world.communicate(timeout=120)
    assert world.returncode == 0  # reached: the fault cost time, nothing else
    stats = json.loads((tmp_path / "world.json").read_text())
    assert stats["failure"] is None and stats["command_timeouts"] >= 1
    rows = [ln.split(",") for ln in (tmp_path / "trajectory.csv").read_text().splitlines()[1:]]
    robot = [(float(r[1]), float(r[7])) for r in rows if r[2] == "robot"]
    # stopped within the 0.3 s timeout (+ a tick) for most of the 5 s, and moving again after
    k = next(i for i, (t, v) in enumerate(robot) if t > 2.0 and v == 0.0)  # the world stopped it
    end = next(i for i in range(k, len(robot)) if robot[i][1] > 0.0)  # the agent is back
    assert robot[end][0] - robot[k][0] >= 12.0  # held still for most of the 5 s (15 s of sim time at --speed 3)
    assert any(v > 0.1 for _, v in robot[end:])  # and it drives on to the goal


def test_an_agent_frozen_as_a_vehicle_comes_head_on_causes_no_collision(procs, hub, tmp_path) -> None:
    # real time at 2x: the 5 s freeze holds the robot still for 10 s of sim time, from t = 10 s,
    # through the time the centres would meet on the robot's line (t ~ 17 s); the workcell has
    # taken it aside by then and the vehicle passes the stopped robot
    ticks = hub.queue(keys.sim_key("cell1", "tick"))
    common = ["--connect", hub.endpoint, "--mode", "realtime", "--out", str(tmp_path)]
    world = procs.start("-m", "world_sim", "head_on", "--speed", "2", *common)
    agent = procs.start("-m", "robot_agent", "head_on", *common)
    procs.start("-m", "workcell_server", "--cell-file", "head_on", *common)
    wait_for(ticks, lambda item: decode(item[1]).tick >= 100, timeout=90)
    agent.send_signal(signal.SIGSTOP)
    time.sleep(5.0)
    agent.send_signal(signal.SIGCONT)
    world.communicate(timeout=120)
    assert world.returncode == 0  # reached, no collision
    stats = json.loads((tmp_path / "world.json").read_text())
    assert stats["failure"] is None and stats["command_timeouts"] >= 1 and stats["world"]["outcome"] == "reached"
    rows = read_trajectory(tmp_path / "trajectory.csv")
    robot = {r["tick"]: (float(r["x"]), float(r["y"])) for r in rows if r["kind"] == "robot"}
    other = {r["tick"]: (float(r["x"]), float(r["y"])) for r in rows if r["kind"] != "robot"}
    gap = min(math.dist(robot[k], other[k]) for k in robot.keys() & other.keys())
    assert gap > 0.25 + 0.3  # never touched


KILL_TICK = 20  # the kill -9 comes once the world has sent this tick
MODES = ["lockstep", "realtime"]


def _start_cell(procs, hub, mode: str, out) -> dict:
    """table1's three processes over the hub, every one writing into ``out`` (real time at --speed 4)."""
    common = ["--connect", hub.endpoint, "--mode", mode, "--out", str(out)]
    speed = ["--speed", "4"] if mode == "realtime" else []
    return {"world": procs.start("-m", "world_sim", "table1", *speed, *common),
            "agent": procs.start("-m", "robot_agent", "table1", *common),
            "workcell": procs.start("-m", "workcell_server", "--cell-file", "table1", *common)}


def _last_tick(out) -> int:
    lines = (out / "trajectory.csv").read_text().splitlines()
    assert lines[0].startswith("tick,t,kind,id") and len(lines) > KILL_TICK * 5  # robot + 4 obstacles per tick
    return int(lines[-1].split(",")[0])


@pytest.mark.parametrize("mode", MODES)
def test_kill_9_of_the_workcell_does_not_end_the_run(procs, hub, tmp_path, mode) -> None:
    subgoals = hub.queue(keys.robot_key("cell1", "amr1", "subgoal"))
    p = _start_cell(procs, hub, mode, tmp_path)
    wait_for(subgoals, lambda item: isinstance(decode(item[1]), Subgoal), timeout=60)  # advising now
    p["workcell"].send_signal(signal.SIGKILL)
    p["world"].communicate(timeout=90)
    assert p["world"].returncode in (0, 3, 4)  # an outcome, not a failure: the robot on its onboard planner
    stats = json.loads((tmp_path / "world.json").read_text())
    assert stats["failure"] is None and stats["workcell_degraded"][0]["why"] == "went away"
    assert _last_tick(tmp_path) == stats["ticks"]  # the whole run is there


@pytest.mark.parametrize("mode", MODES)
def test_kill_9_of_the_world_keeps_the_trajectory_and_the_others_exit_within_2_s(procs, hub, tmp_path, mode) -> None:
    ticks = hub.queue(keys.sim_key("cell1", "tick"))
    p = _start_cell(procs, hub, mode, tmp_path)
    wait_for(ticks, lambda item: decode(item[1]).tick >= KILL_TICK, timeout=60)
    p["world"].send_signal(signal.SIGKILL)
    t0 = time.monotonic()
    for name in ("agent", "workcell"):
        p[name].communicate(timeout=10)
        assert p[name].returncode == 0
    assert time.monotonic() - t0 < 2.0
    assert _last_tick(tmp_path) >= KILL_TICK - 1  # every tick up to the kill (rows are line-buffered)
    for name in ("agent-amr1.json", "workcell.json"):  # what happened, in the files the survivors leave
        stats = json.loads((tmp_path / name).read_text())
        assert stats["world_gone"] is True and stats["last_tick"] >= KILL_TICK, name


@pytest.mark.parametrize("mode", MODES)
def test_kill_9_of_the_agent_ends_the_run_as_a_failure_naming_it(procs, hub, tmp_path, mode) -> None:
    ticks = hub.queue(keys.sim_key("cell1", "tick"))
    p = _start_cell(procs, hub, mode, tmp_path)
    wait_for(ticks, lambda item: decode(item[1]).tick >= KILL_TICK, timeout=60)
    p["agent"].send_signal(signal.SIGKILL)
    p["world"].communicate(timeout=20)
    t0 = time.monotonic()
    p["workcell"].communicate(timeout=10)
    assert time.monotonic() - t0 < 2.0 and p["workcell"].returncode == 0  # the workcell follows the world out
    assert p["world"].returncode == EXIT_FAILED  # the robot cannot go on without its onboard computer
    stats = json.loads((tmp_path / "world.json").read_text())
    assert stats["failure"].startswith("agent amr1 went away at t=")
    assert _last_tick(tmp_path) >= KILL_TICK  # every tick up to the kill


@pytest.mark.parametrize("mode", MODES)
def test_a_restarted_workcell_rejoins_and_advises_within_a_second_of_being_up(procs, hub, tmp_path, mode) -> None:
    """kill -9 of the workcell, the robot on its own for a while, then a new workcell_server: from
    its liveliness token to its first TickDone within a second; the world records both ends.
    (Lockstep table1 is over in about a second, sooner than a process starts: there the world is
    held with SIGSTOP while the new workcell starts, and the second counts from SIGCONT.)"""
    ticks = hub.queue(keys.sim_key("cell1", "tick"))
    alive = hub.alive_queue(keys.WORKCELL.alive_key("cell1"))
    p = _start_cell(procs, hub, mode, tmp_path)
    wait_for(alive, lambda item: item[1], timeout=60)  # the first workcell is up
    wait_for(ticks, lambda item: decode(item[1]).tick >= KILL_TICK, timeout=60)
    p["workcell"].send_signal(signal.SIGKILL)
    p["workcell"].wait(timeout=10)
    wait_for(alive, lambda item: not item[1], timeout=10)  # the world sees it go too
    done = hub.queue(keys.sim_key("cell1", "tick_done"))
    if mode == "lockstep":  # the robot on its own for some ticks (the world waited for the workcell until it went)
        wait_for(ticks, lambda item: decode(item[1]).tick >= KILL_TICK + 10, timeout=30)
        p["world"].send_signal(signal.SIGSTOP)
    second = procs.start("-m", "workcell_server", "--cell-file", "table1", "--connect", hub.endpoint, "--mode", mode,
                         "--out", str(tmp_path / "again"))
    wait_for(alive, lambda item: item[1], timeout=60)
    if mode == "lockstep":
        p["world"].send_signal(signal.SIGCONT)
    up = time.monotonic()
    wait_for(done, lambda item: True, timeout=5)
    assert time.monotonic() - up < 1.0  # advising again within a second of being up
    p["world"].communicate(timeout=90)
    assert p["world"].returncode in (0, 3, 4)
    stats = json.loads((tmp_path / "world.json").read_text())
    (gap,) = stats["workcell_degraded"]
    assert gap["why"] == "went away" and gap["t_end_s"] is not None and gap["t_end_s"] > gap["t_start_s"]
    second.communicate(timeout=20)  # it follows the world out, and writes its report as it goes
    assert second.returncode == 0
    again = json.loads((tmp_path / "again" / "workcell.json").read_text())
    assert again["ticks"] > 10
