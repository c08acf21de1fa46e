"""Fuzz the nodes: random payloads and valid-but-wrong messages on every key they listen to.

Each of the three nodes of table1 (world, agent, workcell) is hosted exactly as in a run
(:class:`protocol.runtime.NodeHost`, the world already ticking) and fed, on keys drawn from its
own patterns: random byte strings and bit-flipped valid encodings (which must all be counted as
bad messages, exactly), then messages that decode but are wrong (every message type, random
field values, wrong robots, ticks from the past and the future, scans of the wrong length).
No fuzzed Tick says ``final``: a forged final tick does end a node (only an authenticated bus
keeps strangers from sending one), and a node that has ended would hear nothing more.
Last come messages that are wrong in ways each node must catch whatever came before (a tick
from the far future or of another step, a command or TickDone for a tick not yet sent, a scan of
the wrong length, advice from a stranger or stamped in the far future, a report or track from
the far future, a track under a robot's id): each must raise that node's refusal counters by
exactly one. Nothing may raise, and the bad-message counter must equal the number of payloads
that do not decode. Seeded: the same counts and seed give the same run.

    python -m deploy.fuzz --payloads 100000 --messages 10000     # the long run (about a minute)
    report = fuzz_nodes(payloads=2000, messages=500, seed=0)     # the short one, in the tests
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from cell.scenario import Scenario, load_scenario
from deploy.children import RunSpec, child_plan
from protocol import keys
from protocol.cli import Parser
from protocol.codec import ProtocolError, decode, encode
from protocol.messages import (
    Heartbeat,
    Message,
    ObstacleTracks,
    RobotReport,
    RobotState,
    Route,
    SonarScan,
    Subgoal,
    Task,
    Tick,
    TickDone,
    VelocityCommand,
)
from protocol.runtime import NodeHost
from robot_agent import main as agent_main
from workcell_server import main as workcell_main
from world_sim import main as world_main

CELL = "cell1"
IDS = ("amr1", "amr2", "obs1", "workcell", "world", "agent.amr1", "x")


@dataclass(frozen=True)
class FuzzReport:
    """What one fuzz run fed and what the nodes counted."""

    payloads: int  # random or corrupted byte strings fed to each node
    undecodable: int  # of them, those the codec refuses
    messages: int  # valid-but-wrong messages fed to each node
    bad_counted: dict[str, int]  # node -> bad messages it counted
    refusals: dict[str, tuple[int, int]]  # node -> (known-wrong messages fed, of them refused and counted)
    errors: dict[str, str | None]  # node -> the exception it raised (None: none)
    still_serving: dict[str, bool]  # node -> not ended by what it was fed (so all of it was exercised)
    wall_s: float

    @property
    def ok(self) -> bool:
        return (all(e is None for e in self.errors.values()) and all(self.still_serving.values())
                and all(n == self.undecodable for n in self.bad_counted.values())
                and all(fed == counted for fed, counted in self.refusals.values()))


def _hosts(scenario_name: str, scenario: Scenario) -> dict[str, NodeHost]:
    children = child_plan(RunSpec(scenario_arg=scenario_name), scenario, None, None)
    world, agent, wc = children[0], children[1], children[-1]  # the world, the first robot's agent, the workcell
    nodes = {"world": world_main.build_node(world.args(), scenario),
             "agent": agent_main.build_node(agent.args(), scenario),
             "workcell": workcell_main.build_node(wc.args(), scenario)}
    hosts = {name: NodeHost(node, lambda key, payload: None, CELL, heartbeat_s=None) for name, node in nodes.items()}
    for h in hosts.values():
        h.start()
    for ident in (*(keys.agent_identity(r.id) for r in scenario.robots), keys.WORKCELL):  # the world is ticking
        hosts["world"].alive(ident.alive_key(CELL), True)
    return hosts


def _keys_for(host: NodeHost) -> list[str]:
    """Concrete keys matching the node's patterns (wildcards filled with known and unknown ids)."""
    out = []
    for p in host.node.patterns():
        out += [p.replace("*", i) for i in ("amr1", "amr2", "obs1")] if "*" in p else [p]
    return out


def _payloads(rng: np.random.Generator, n: int) -> list[bytes]:
    valid = encode(RobotState(sender="world", robot_id="amr1", tick=0, x=3.0, y=0.1, theta=1.57, v=0.0, omega=0.0))
    out = []
    for _ in range(n):
        if rng.random() < 0.5:
            out.append(rng.integers(0, 256, int(rng.integers(0, 200)), dtype=np.uint8).tobytes())
        else:
            b = bytearray(valid)
            for _ in range(int(rng.integers(1, 4))):
                b[int(rng.integers(0, len(b)))] ^= 1 << int(rng.integers(0, 8))
            out.append(bytes(b))
    return out


def _num(rng: np.random.Generator) -> float:
    return float(rng.choice([0.0, -1.0, 1e9, -1e9, rng.normal(0, 10), 1e-12]))


def _message(rng: np.random.Generator) -> Message:
    """A message that decodes but may be wrong for whoever gets it."""
    h = {"sender": str(rng.choice(IDS)), "seq": int(rng.integers(0, 2**31)), "t_sim": abs(_num(rng)),
         "t_wall": _num(rng)}
    tick = int(rng.choice([0, 1, 2, 5, 10**6, 2**40]))
    rid = str(rng.choice(IDS[:3]))
    kind = int(rng.integers(0, 12))
    xy = (_num(rng), _num(rng))
    if kind == 0:
        return Tick(**h, tick=tick, dt_s=float(rng.choice([0.1, 1e-3, 5.0])), robots=(rid,),
                    obstacles=("obs1",), workcell=bool(rng.integers(0, 2)))  # final=True ends a node: see the module
    if kind == 1:
        return RobotState(**h, robot_id=rid, tick=tick, x=xy[0], y=xy[1], theta=_num(rng), v=_num(rng),
                          omega=_num(rng))
    if kind == 2:
        return SonarScan(**h, robot_id=rid, tick=tick, ranges=tuple(abs(_num(rng)) for _ in range(int(rng.integers(1, 40)))))
    if kind == 3:
        return VelocityCommand(**h, robot_id=rid, tick=tick, v=_num(rng), omega=_num(rng),
                               job=str(rng.choice(IDS)) if rng.random() < 0.5 else None, dock=bool(rng.integers(0, 2)))
    if kind == 4:
        return RobotReport(**h, robot_id=rid, tick=tick, x=xy[0], y=xy[1], theta=0.0, v=_num(rng), omega=0.0,
                           goal=xy, max_speed=abs(_num(rng)), max_turn_rate=1.0, radius=abs(_num(rng)))
    if kind == 5:
        n = int(rng.integers(0, 4))
        ids = tuple(dict.fromkeys(str(rng.choice(IDS)) for _ in range(n)))
        return ObstacleTracks(**h, tick=tick, ids=ids, x=tuple(_num(rng) for _ in ids), y=tuple(_num(rng) for _ in ids),
                              vx=tuple(_num(rng) for _ in ids), vy=tuple(_num(rng) for _ in ids),
                              radius=tuple(abs(_num(rng)) for _ in ids))
    if kind == 6:
        return Subgoal(**h, robot_id=rid, tick=tick, x=xy[0], y=xy[1], advised_speed=abs(_num(rng)),
                       valid_until=abs(_num(rng)), c_min=math.inf)
    if kind == 7:
        pts = tuple((_num(rng), _num(rng)) for _ in range(int(rng.integers(2, 20))))
        return Route(**h, robot_id=rid, tick=tick, version=int(rng.integers(1, 2**31)), valid_from=abs(_num(rng)),
                     goal=xy, waypoints=pts)
    if kind == 8:
        return TickDone(**h, tick=tick, subgoals={rid: int(rng.integers(0, 5))}, routes={rid: int(rng.integers(0, 5))},
                        tasks={rid: int(rng.integers(0, 5))})
    if kind == 9:
        park = rng.random() < 0.3
        return Task(**h, robot_id=rid, tick=tick, task_id=int(rng.integers(1, 2**31)),
                    kind="park" if park else str(rng.choice(["pickup", "dropoff"])),
                    job_id=None if park else str(rng.choice(IDS)), station=None if park else str(rng.choice(IDS)),
                    x=xy[0], y=xy[1], dwell_s=abs(_num(rng)))
    return Heartbeat(**h, role=str(rng.choice(["world", "agent", "workcell", "harness"])))


FAR = 2**40  # a tick no run reaches


def refusals(node: object) -> int:
    """The sum of a node's counters of messages refused as wrong (not the undecodable ones)."""
    c = getattr(node, "counters", None)
    if c is not None:  # the agent
        return c.refused + c.scans_refused + c.subgoals_unknown_sender + c.subgoals_invalid
    return node.refused  # type: ignore[attr-defined]


def _known_wrong(rng: np.random.Generator, cell: str, rid: str, sonar_count: int) -> list[tuple[str, str, Message]]:
    """(node, key, message): each wrong whatever state the node is in, so it must be refused and counted."""
    h = {"seq": int(rng.integers(0, 2**31)), "t_wall": 0.0}
    far = FAR + 1000 * int(rng.integers(1, 2**20))  # never the next of another: no stream to anchor on
    far_t = far * 0.1
    k_tick, k_robot = keys.sim_key(cell, "tick"), (lambda leaf: keys.robot_key(cell, rid, leaf))
    far_tick = Tick(**h, sender="world", t_sim=far_t, tick=far, dt_s=0.1, robots=(rid,), obstacles=("obs1",))
    odd_dt = Tick(**h, sender="world", t_sim=0.0, tick=0, dt_s=0.07, robots=(rid,), obstacles=("obs1",))
    return [
        ("world", k_robot("cmd"), VelocityCommand(**h, sender=f"agent.{rid}", t_sim=far_t, robot_id=rid, tick=far,
                                                  v=0.1, omega=0.0)),
        ("world", keys.sim_key(cell, "tick_done"), TickDone(**h, sender="workcell", t_sim=far_t, tick=far)),
        ("agent", k_tick, far_tick),
        ("agent", k_tick, odd_dt),
        ("agent", k_robot("sonar"), SonarScan(**h, sender="world", t_sim=0.0, robot_id=rid, tick=0,
                                              ranges=(1.0,) * (sonar_count + 1))),
        ("agent", k_robot("subgoal"), Subgoal(**h, sender="x", t_sim=0.0, robot_id=rid, tick=0, x=1.0, y=1.0,
                                              advised_speed=0.1, valid_until=1.0)),
        ("agent", k_robot("subgoal"), Subgoal(**h, sender="workcell", t_sim=far_t, robot_id=rid, tick=far, x=1.0,
                                              y=1.0, advised_speed=0.1, valid_until=far_t + 1)),
        ("workcell", k_tick, far_tick),
        ("workcell", k_tick, odd_dt),
        ("workcell", k_robot("report"), RobotReport(**h, sender=f"agent.{rid}", t_sim=far_t, robot_id=rid, tick=far,
                                                    x=1.0, y=1.0, theta=0.0, v=0.0, omega=0.0, goal=(2.0, 2.0),
                                                    max_speed=0.3, max_turn_rate=1.0, radius=0.25)),
        ("workcell", keys.sim_key(cell, "tracks"), ObstacleTracks(**h, sender="world", t_sim=far_t, tick=far,
                                                                  ids=("obs1",), x=(1.0,), y=(1.0,), vx=(0.0,),
                                                                  vy=(0.0,), radius=(0.25,))),
        ("workcell", keys.sim_key(cell, "tracks"), ObstacleTracks(**h, sender="world", t_sim=0.0, tick=0, ids=(rid,),
                                                                  x=(1.0,), y=(1.0,), vx=(0.0,), vy=(0.0,),
                                                                  radius=(0.25,))),
    ]


def fuzz_nodes(payloads: int, messages: int, seed: int = 0, scenario: str = "table1") -> FuzzReport:
    """Feed every node of ``scenario`` ``payloads`` bad byte strings and ``messages`` wrong
    messages (bounded)."""
    rng = np.random.default_rng([seed, 7])
    t0 = time.monotonic()
    sc = load_scenario(scenario)
    hosts = _hosts(scenario, sc)
    data = _payloads(rng, payloads)
    undecodable = 0
    for b in data:
        try:
            decode(b)
        except ProtocolError:
            undecodable += 1
    wrong = [encode(_message(rng)) for _ in range(messages)]
    for host in hosts.values():
        ks = _keys_for(host)
        for i, b in enumerate(data):
            host.sample(ks[i % len(ks)], b)
        for i, b in enumerate(wrong):
            host.sample(ks[(i * 7 + 3) % len(ks)], b)
    first = encode(Tick(sender="world", t_sim=0.0, tick=0, dt_s=sc.dt_s, robots=tuple(r.id for r in sc.robots)))
    for name in ("agent", "workcell"):  # in a run they hold the world's first tick before anything else
        hosts[name].sample(keys.sim_key(CELL, "tick"), first)
    known = {n: [0, 0] for n in hosts}
    for _ in range(max(1, messages // 10)):
        for name, key, msg in _known_wrong(rng, CELL, sc.robots[0].id, sc.sonar.count):
            before = refusals(hosts[name].node)
            hosts[name].sample(key, encode(msg))
            known[name][0] += 1
            known[name][1] += refusals(hosts[name].node) - before == 1
    return FuzzReport(payloads, undecodable, messages, {n: h.bad.count for n, h in hosts.items()},
                      {n: (fed, counted) for n, (fed, counted) in known.items()},
                      {n: None if h.error is None else repr(h.error) for n, h in hosts.items()},
                      {n: not h.finished for n, h in hosts.items()}, time.monotonic() - t0)


def main(argv: list[str] | None = None) -> int:
    p = Parser(prog="python -m deploy.fuzz", description=__doc__.splitlines()[0])
    p.add_argument("--payloads", type=int, default=100_000)
    p.add_argument("--messages", type=int, default=10_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenario", default="table1", help="whose nodes to feed (shop_floor_fleet: a production run's)")
    a = p.parse_args(argv)
    r = fuzz_nodes(a.payloads, a.messages, a.seed, a.scenario)
    print(f"fed each node {r.payloads} bad payloads ({r.undecodable} undecodable) and {r.messages} wrong messages "
          f"in {r.wall_s:.1f} s")
    for name in r.bad_counted:
        fed, counted = r.refusals[name]
        print(f"  {name}: counted {r.bad_counted[name]} bad, refused {counted} of {fed} known-wrong, "
              f"error: {r.errors[name] or 'none'}, still serving: {r.still_serving[name]}")
    print("OK" if r.ok else "FAILED")
    return 0 if r.ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
