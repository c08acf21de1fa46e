"""A flood of 1,000 undecodable messages/s onto the agent's and the world's keys, in real time:
every one counted, no tick and no command late."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

from protocol import keys
from protocol.codec import decode
from tests.support import wait_for

RATE_HZ = 1000.0  # flood messages per second, all keys together
FLOOD_N = 4000  # messages in all (4 s), bounded


def _flood(hub, targets: list[str], sent: dict[str, int]) -> None:
    """FLOOD_N payloads at RATE_HZ, round robin over ``targets``: 0xc1 (never valid msgpack) + noise."""
    rng = np.random.default_rng(0)
    t0 = time.monotonic()
    for i in range(FLOOD_N):
        wait = t0 + i / RATE_HZ - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        key = targets[i % len(targets)]
        hub.put(key, b"\xc1" + rng.integers(0, 256, int(rng.integers(0, 120)), dtype=np.uint8).tobytes())
        sent[key] = sent.get(key, 0) + 1


@pytest.mark.serial  # no tick or command late: nothing else may run beside it
@pytest.mark.timeout(120)
def test_a_flood_of_1000_bad_messages_per_second_makes_no_tick_late(procs, hub, tmp_path) -> None:
    ticks = hub.queue(keys.sim_key("cell1", "tick"))
    common = ["--connect", hub.endpoint, "--mode", "realtime", "--out", str(tmp_path)]
    # at the speed of the shop floor (one tick per 100 ms, ~28 s of wall time): at twice it (50 ms
    # a tick) one run in four or five on a 2-core machine had one command of its 276 late
    world = procs.start("-m", "world_sim", "table1", *common)
    agent = procs.start("-m", "robot_agent", "table1", *common)
    workcell = procs.start("-m", "workcell_server", "--cell-file", "table1", *common)
    wait_for(ticks, lambda item: decode(item[1]).tick >= 10, timeout=60)
    agent_keys = [keys.robot_key("cell1", "amr1", "state"), keys.robot_key("cell1", "amr1", "sonar"),
                  keys.robot_key("cell1", "amr1", "subgoal")]
    world_keys = [keys.robot_key("cell1", "amr1", "cmd"), keys.sim_key("cell1", "tick_done")]
    sent: dict[str, int] = {}
    flooder = threading.Thread(target=_flood, args=(hub, agent_keys + world_keys, sent))
    t0 = time.monotonic()
    flooder.start()
    flooder.join(timeout=30)
    took = time.monotonic() - t0
    world.communicate(timeout=90)
    for p in (agent, workcell):
        p.communicate(timeout=20)
    assert world.returncode == 0 and took < 6.0  # the run went on to the goal; the flood ran at ~1,000/s
    w = json.loads((tmp_path / "world.json").read_text())
    a = json.loads((tmp_path / "agent-amr1.json").read_text())
    assert w["bad_messages"] == sum(sent[k] for k in world_keys)  # every one counted, none lost
    # the agent hears TickDone too (to know when the workcell is done with a tick)
    assert a["bad_messages"] == sum(sent[k] for k in agent_keys) + sent[keys.sim_key("cell1", "tick_done")]
    assert w["late_ticks"] == 0 and w["late_commands"] == 0, w  # nothing was late for it
