"""The seam between node logic and Zenoh: nodes are plain objects fed events, returning messages.

A node implements ``start()``, ``on_message(key, msg, now)``, ``on_alive(role, node_id, present,
now)``, ``on_timer(now)``, ``next_wakeup()`` and ``done``; each returns a list of ``(key, message)``
to publish. ``run_node`` wires one to a session; the node never touches Zenoh itself, so it can be
tested with a list of events and no middleware.

    node = MyNode(...); stop = threading.Event()
    with open_session(conf) as session: run_node(session, node, [pattern], stop, alive_key)
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import zenoh

from protocol.codec import ProtocolError, decode, encode
from protocol.keys import parse_key
from protocol.messages import Heartbeat, Message

log = logging.getLogger(__name__)
Outputs = list[tuple[str, Message]]
IDLE_WAKEUP_S = 0.1  # the loop checks the stop flag at least this often
HEARTBEAT_S = 1.0  # [s] wall time between heartbeats


class Node(Protocol):
    done: bool

    def start(self, now: float) -> Outputs: ...
    def on_message(self, key: str, msg: Message, now: float) -> Outputs: ...
    def on_alive(self, role: str, node_id: str, present: bool, now: float) -> Outputs: ...
    def on_timer(self, now: float) -> Outputs: ...
    def next_wakeup(self) -> float | None: ...


class BadMessageCounter:
    """Counts undecodable payloads and logs the first few and then every 100th."""

    def __init__(self) -> None:
        self.count = 0

    def record(self, key: str, err: ProtocolError) -> None:
        self.count += 1
        if self.count <= 10 or self.count % 100 == 0:
            log.warning("dropped bad message #%d on %s: %s", self.count, key, err)


class Bus:
    """Publishing side: caches one publisher per key."""

    def __init__(self, session: zenoh.Session) -> None:
        self._session = session
        self._publishers: dict[str, zenoh.Publisher] = {}
        self.published = 0

    def publish(self, key: str, msg: Message) -> None:
        pub = self._publishers.get(key)
        if pub is None:
            pub = self._session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
            self._publishers[key] = pub
        pub.put(encode(msg))
        self.published += 1

    def publish_all(self, outputs: Outputs) -> None:
        for key, msg in outputs:
            self.publish(key, msg)


class _Dispatcher:
    """Feeds a node under one lock, from Zenoh's network thread (inline) or the main thread."""

    def __init__(self, node: Node, bus: Bus, clock: Callable[[], float]) -> None:
        self.node, self.bus, self.clock = node, bus, clock
        self.lock = threading.Lock()
        self.wake = threading.Event()  # set when the node is done or failed
        self.bad = BadMessageCounter()
        self.received = 0
        self.error: BaseException | None = None

    def _run(self, fn: Callable[[], Outputs]) -> None:
        with self.lock:
            if self.error is not None or self.node.done:
                return
            try:
                self.bus.publish_all(fn())
            except Exception as exc:  # a bug in the node: stop the process, don't hang it
                log.exception("node failed")
                self.error = exc
            if self.error is not None or self.node.done:
                self.wake.set()

    def sample(self, key: str, payload: bytes) -> None:
        self.received += 1
        try:
            msg = decode(payload)
        except ProtocolError as err:
            self.bad.record(key, err)
            return
        self._run(lambda: self.node.on_message(key, msg, self.clock()))

    def alive(self, key: str, present: bool) -> None:
        try:
            parsed = parse_key(key)
        except ValueError:
            return
        self._run(lambda: self.node.on_alive(parsed.role, parsed.entity, present, self.clock()))

    def timer(self) -> None:
        self._run(lambda: self.node.on_timer(self.clock()))


def run_node(
    session: zenoh.Session,
    node: Node,
    patterns: Sequence[str],
    stop: threading.Event,
    alive_key: str,
    alive_pattern: str | None = None,
    clock: Callable[[], float] = time.monotonic,
    heartbeat: tuple[str, str, str] | None = None,
) -> dict[str, Any]:
    """Serve ``node`` until it is done or ``stop`` is set; returns transport counters.

    Samples are decoded and handed to the node right on Zenoh's network thread (one lock keeps
    the node single-threaded; a client session has one link, so samples keep their send order),
    which saves a thread hand-off per message; the main thread only runs timers and heartbeats
    and waits for the end. ``heartbeat`` = (key, role, sender): a ``Heartbeat`` every
    ``HEARTBEAT_S`` seconds.
    """
    bus = Bus(session)
    d = _Dispatcher(node, bus, clock)

    def on_sample(sample: zenoh.Sample) -> None:
        d.sample(str(sample.key_expr), sample.payload.to_bytes())

    def on_alive(sample: zenoh.Sample) -> None:
        d.alive(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

    # indirect=False: the callback runs on the network thread, not on a Python thread of its own
    subscribers = [session.declare_subscriber(p, zenoh.handlers.Callback(on_sample, indirect=False))
                   for p in patterns]
    liveliness_sub = None
    if alive_pattern is not None:
        liveliness_sub = session.liveliness().declare_subscriber(
            alive_pattern, zenoh.handlers.Callback(on_alive, indirect=False), history=True)
    token = session.liveliness().declare_token(alive_key)
    next_beat = clock()
    beats = 0
    try:
        d._run(lambda: node.start(clock()))
        while not stop.is_set() and not node.done and d.error is None:
            now = clock()
            if heartbeat is not None and now >= next_beat:
                key, role, sender = heartbeat
                beats += 1
                with d.lock:
                    bus.publish(key, Heartbeat(sender=sender, seq=beats, t_wall=time.time(), role=role))
                next_beat = now + HEARTBEAT_S
            with d.lock:
                wake = node.next_wakeup()
            if wake is not None and clock() >= wake:
                d.timer()
                continue
            timeout = IDLE_WAKEUP_S if wake is None else min(IDLE_WAKEUP_S, max(0.0, wake - clock()))
            if heartbeat is not None:
                timeout = min(timeout, max(0.0, next_beat - clock()))
            d.wake.wait(timeout)
            if wake is None or clock() >= wake:
                d.timer()
    finally:
        token.undeclare()
        for sub in subscribers:
            sub.undeclare()
        if liveliness_sub is not None:
            liveliness_sub.undeclare()
    if d.error is not None:
        raise RuntimeError(f"node failed: {d.error!r}") from d.error
    return {"received": d.received, "published": bus.published, "bad_messages": d.bad.count}
