"""The in-process bus: Zenoh key matching, liveliness with history, FIFO order, virtual time."""

from __future__ import annotations

from protocol import keys
from protocol.local import LocalBus
from protocol.messages import Heartbeat, Message, TickDone
from protocol.runtime import NodeHost

CELL = "c1"


class Probe:
    """A node that records what it is handed and can send on start or on a timer."""

    def __init__(self, identity: keys.Identity, patterns: list[str], watch: bool = False,
                 send: list[tuple[str, Message]] | None = None, wakeup: float | None = None) -> None:
        self.identity, self._patterns, self.watch_liveliness = identity, patterns, watch
        self.done = False
        self.got: list[tuple[str, Message, float]] = []
        self.alive: list[tuple[str, str, bool]] = []
        self.timers: list[float] = []
        self._send = send or []
        self._wakeup = wakeup

    def patterns(self) -> list[str]:
        return self._patterns

    def start(self, now: float) -> list[tuple[str, Message]]:
        return list(self._send)

    def on_message(self, key: str, msg: Message, now: float) -> list[tuple[str, Message]]:
        self.got.append((key, msg, now))
        return []

    def on_alive(self, role: str, node_id: str, present: bool, now: float) -> list[tuple[str, Message]]:
        self.alive.append((role, node_id, present))
        return []

    def on_timer(self, now: float) -> list[tuple[str, Message]]:
        self.timers.append(now)
        if self._wakeup is not None and now >= self._wakeup:
            self.done = True
        return []

    def next_wakeup(self) -> float | None:
        return self._wakeup


def done(tick: int) -> TickDone:
    return TickDone(sender="workcell", tick=tick)


def test_routes_by_key_expression_in_send_order() -> None:
    k_done = keys.sim_key(CELL, "tick_done")
    sink = Probe(keys.WORLD, [keys.robot_pattern(CELL, "*", "cmd"), k_done], wakeup=5.0)
    other = Probe(keys.agent_identity("a1"), [keys.robot_key(CELL, "a1", "state")], wakeup=5.0)
    bus = LocalBus(CELL, heartbeat_s=None)
    bus.join(sink)
    bus.join(other)
    sender = Probe(keys.WORKCELL, [], send=[(k_done, done(1)), (keys.robot_key(CELL, "a1", "cmd"), done(2)),
                                           (keys.robot_key(CELL, "a1", "report"), done(3)), (k_done, done(4))],
                   wakeup=5.0)
    bus.join(sender)
    bus.run(until=lambda: len(sink.got) == 3)
    assert [(k, m.tick) for k, m, _ in sink.got] == [(k_done, 1), (keys.robot_key(CELL, "a1", "cmd"), 2), (k_done, 4)]
    assert other.got == []  # the report key matches nobody's pattern


def test_liveliness_reaches_watchers_with_history() -> None:
    bus = LocalBus(CELL, heartbeat_s=None)
    early = Probe(keys.agent_identity("a1"), [], wakeup=1.0)
    bus.join(early)
    watcher = Probe(keys.WORLD, [], watch=True, wakeup=1.0)
    bus.join(watcher)  # sees the token declared before it, and its own
    late = Probe(keys.WORKCELL, [], wakeup=1.0)
    host = bus.join(late)
    bus.run(until=lambda: len(watcher.alive) == 3)
    assert watcher.alive == [("agent", "a1", True), ("world", "world", True), ("workcell", "workcell", True)]
    bus.leave(host)
    bus.run(until=lambda: len(watcher.alive) == 4)
    assert watcher.alive[-1] == ("workcell", "workcell", False)


def test_virtual_time_jumps_to_timers_and_heartbeats_flow() -> None:
    bus = LocalBus(CELL, heartbeat_s=1.0)
    listener = Probe(keys.WORLD, [f"fms/{CELL}/heartbeat/**"], wakeup=3.5)
    ticker = Probe(keys.agent_identity("a1"), [], wakeup=3.5)
    bus.join(listener)
    bus.join(ticker)
    bus.run(until=lambda: False)  # ends when every node is done
    assert bus.clock() == 3.5 and listener.done and ticker.done
    beats = [(m.sender, now) for _, m, now in listener.got if isinstance(m, Heartbeat)]
    assert ("agent.a1", 0.0) in beats and ("agent.a1", 3.0) in beats  # one per virtual second


def test_a_bad_payload_is_counted_not_fatal() -> None:
    bus = LocalBus(CELL, heartbeat_s=None)
    sink = Probe(keys.WORLD, [keys.sim_key(CELL, "tick_done")], wakeup=1.0)
    host = bus.join(sink)
    bus._post(keys.sim_key(CELL, "tick_done"), b"\xc1garbage")
    bus.run(until=lambda: False)
    assert host.counters().bad_messages == 1 and host.counters().received == 1 and sink.got == []


def test_a_host_is_finished_only_once_the_last_messages_are_out() -> None:
    # a node marks itself done before its host publishes what it returned: a process that closed
    # its session on `finished` in between lost the world's final frame (seen once under load)
    class Last:
        identity, watch_liveliness, done = keys.WORLD, False, False

        def patterns(self) -> list[str]:
            return []

        def start(self, now: float) -> list:
            self.done = True
            return [(keys.sim_key(CELL, "tick"), TickDone(sender="world", tick=k)) for k in range(3)]

    seen: list[bool] = []
    host = NodeHost(Last(), lambda key, payload: seen.append(host.finished), CELL, heartbeat_s=None)
    host.start()
    assert seen == [False, False, False] and host.finished
