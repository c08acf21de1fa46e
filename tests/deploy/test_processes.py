"""Each process on its own: started by hand (three terminals), bad bytes on the bus, signals."""

from __future__ import annotations

import json
import signal
import time

import pytest

from deploy.harness import free_port
from protocol import keys
from protocol.codec import decode, encode
from protocol.messages import Heartbeat, RobotState, SonarScan, Tick, VelocityCommand
from tests.support import wait_for

pytestmark = pytest.mark.timeout(90)


def test_three_terminals_by_hand(procs, tmp_path) -> None:
    """As a user would type them: each an interpreter of its own (fork=False)."""
    ep = f"tcp/127.0.0.1:{free_port()}"
    world = procs.start("-m", "world_sim", "table1", "--listen", ep, "--out", str(tmp_path), fork=False)
    for line in world.stdout:  # the router is listening once it says it is waiting
        if "waiting for" in line:
            break
    agent = procs.start("-m", "robot_agent", "table1", "--planner", "direct", "--connect", ep, "--out", str(tmp_path),
                        fork=False)
    cell = procs.start("-m", "workcell_server", "--cell-file", "table1", "--connect", ep, "--out", str(tmp_path),
                       fork=False)
    world.communicate(timeout=60)
    assert world.returncode == 0  # table1 reached with the workcell's help
    for p in (agent, cell):  # both end by themselves on the final tick
        p.communicate(timeout=10)
        assert p.returncode == 0
    assert json.loads((tmp_path / "world.json").read_text())["world"]["outcome"] == "reached"
    assert (tmp_path / "workcell.json").exists() and (tmp_path / "agent-amr1.json").exists()


def test_agent_survives_garbage_on_the_bus(procs, hub, tmp_path) -> None:
    alive = hub.alive_queue(keys.alive_pattern("cell1"))
    cmds = hub.queue(keys.robot_key("cell1", "amr1", "cmd"))
    agent = procs.start("-m", "robot_agent", "table1", "--planner", "direct", "--connect", hub.endpoint,
                        "--out", str(tmp_path), "-v")
    wait_for(alive, lambda e: e == (keys.alive_key("cell1", "agent", "amr1"), True))
    state_key = keys.robot_key("cell1", "amr1", "state")
    garbage = [b"", b"\xc1\xc1", b"\x93\x01\x02", encode(Tick(sender="w", tick=0, dt_s=0.1))[:5], b"x" * 70_000]
    for g in garbage:
        hub.put(state_key, g)
    hub.put(state_key, encode(RobotState(sender="world", robot_id="amr1", tick=0, x=3.0, y=0.1,
                                                 theta=1.57, v=0.0, omega=0.0)))
    hub.put(keys.robot_key("cell1", "amr1", "sonar"),
                    encode(SonarScan(sender="world", robot_id="amr1", tick=0, ranges=(5.0,) * 16)))
    hub.put(keys.sim_key("cell1", "tick"),
                    encode(Tick(sender="world", tick=0, dt_s=0.1, robots=("amr1",), workcell=False)))
    try:
        _, payload = wait_for(cmds, lambda e: True)
    except AssertionError:
        agent.kill()
        raise AssertionError(f"no command; agent log:\n{agent.communicate()[0]}") from None
    cmd = decode(payload)
    assert isinstance(cmd, VelocityCommand) and cmd.tick == 0  # still serving after the garbage
    agent.send_signal(signal.SIGTERM)
    out, _ = agent.communicate(timeout=5)
    assert agent.returncode == 0
    stats = json.loads((tmp_path / "agent-amr1.json").read_text())
    assert stats["bad_messages"] == len(garbage)
    assert "dropped bad message" in out


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
@pytest.mark.parametrize("which", ["world_sim", "robot_agent", "workcell_server"])
def test_signals_end_each_process_within_2_s(procs, hub, which, sig) -> None:
    alive = hub.alive_queue(keys.alive_pattern("cell1"))
    argv = {"world_sim": ["table1"], "robot_agent": ["table1", "--planner", "direct"],
            "workcell_server": ["--cell-file", "table1"]}[which]
    role = {"world_sim": "world", "robot_agent": "agent", "workcell_server": "workcell"}[which]
    beats = hub.queue(f"fms/cell1/heartbeat/{role}/*")
    p = procs.start("-m", which, *argv, "--connect", hub.endpoint)
    wait_for(alive, lambda e: e[1] and f"/alive/{role}/" in e[0])
    _, payload = wait_for(beats, lambda e: True)
    assert isinstance(decode(payload), Heartbeat)
    t0 = time.monotonic()
    p.send_signal(sig)
    p.communicate(timeout=5)
    assert time.monotonic() - t0 < 2.0
    assert p.returncode in (0, 5)  # world_sim reports an unfinished run as 5


def test_unreachable_router_is_a_clear_error(procs) -> None:
    p = procs.start("-m", "robot_agent", "table1", "--connect", f"tcp/127.0.0.1:{free_port()}")
    out, _ = p.communicate(timeout=30)
    assert p.returncode != 0 and "Zenoh" in out


def test_zenoh_config_file(procs, hub, tmp_path) -> None:
    conf = tmp_path / "agent.json5"
    conf.write_text(f'{{ mode: "client", connect: {{ endpoints: ["{hub.endpoint}"] }}, scouting: {{ multicast: {{ enabled: false }} }} }}')
    alive = hub.alive_queue(keys.alive_pattern("cell1"))
    p = procs.start("-m", "robot_agent", "table1", "--planner", "direct", "--zenoh-config", str(conf))
    wait_for(alive, lambda e: e == (keys.alive_key("cell1", "agent", "amr1"), True))
    p.send_signal(signal.SIGTERM)
    p.communicate(timeout=5)
    bad = tmp_path / "bad.json5"
    bad.write_text("{ mode: ")
    p = procs.start("-m", "robot_agent", "table1", "--zenoh-config", str(bad))
    out, _ = p.communicate(timeout=10)
    assert p.returncode == 2 and "bad.json5" in out
    p = procs.start("-m", "robot_agent", "table1", "--zenoh-config", str(tmp_path / "missing.json5"))
    out, _ = p.communicate(timeout=10)
    assert p.returncode == 2 and "no such file" in out
