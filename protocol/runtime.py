"""The seam between node logic and Zenoh: nodes are plain objects fed events, returning messages.

A node implements ``start()``, ``on_message(key, msg, now)``, ``on_alive(role, node_id, present,
now)``, ``on_timer(now)``, ``next_wakeup()`` and ``done``; each returns a list of ``(key, message)``
to publish. ``run_node`` wires one to a session: callbacks only enqueue raw samples, the main
thread decodes, dispatches and publishes, so a node never runs inside a Zenoh callback and can be
tested with a list of events and no middleware.

    node = MyNode(...); stop = threading.Event()
    with open_session(conf) as session: run_node(session, node, [pattern], stop, alive_key)
"""

from __future__ import annotations

import logging
import queue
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
_ALIVE = object()  # marker for liveliness events in the inbox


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

    ``heartbeat`` = (key, role, sender): publish a ``Heartbeat`` every ``HEARTBEAT_S`` seconds.
    """
    inbox: queue.SimpleQueue[tuple[Any, str, Any]] = queue.SimpleQueue()
    bad = BadMessageCounter()
    bus = Bus(session)
    def on_sample(sample: zenoh.Sample) -> None:  # runs on Zenoh's network thread: enqueue only
        inbox.put((None, str(sample.key_expr), sample.payload.to_bytes()))

    # indirect=False: no extra Python thread per subscriber, so samples of one link reach the
    # inbox in the order they were sent, across subscribers
    subscribers = [session.declare_subscriber(p, zenoh.handlers.Callback(on_sample, indirect=False))
                   for p in patterns]
    liveliness_sub = None
    if alive_pattern is not None:
        liveliness_sub = session.liveliness().declare_subscriber(
            alive_pattern,
            lambda s: inbox.put((_ALIVE, str(s.key_expr), s.kind == zenoh.SampleKind.PUT)),
            history=True,
        )
    token = session.liveliness().declare_token(alive_key)
    received = 0
    next_beat = clock()
    beats = 0
    try:
        bus.publish_all(node.start(clock()))
        while not stop.is_set() and not node.done:
            if heartbeat is not None and clock() >= next_beat:
                key, role, sender = heartbeat
                beats += 1
                bus.publish(key, Heartbeat(sender=sender, seq=beats, t_wall=time.time(), role=role))
                next_beat = clock() + HEARTBEAT_S
            wake = node.next_wakeup()
            timeout = IDLE_WAKEUP_S if wake is None else min(IDLE_WAKEUP_S, max(0.0, wake - clock()))
            try:
                marker, key, payload = inbox.get(timeout=timeout)
            except queue.Empty:
                bus.publish_all(node.on_timer(clock()))
                continue
            now = clock()
            if marker is _ALIVE:
                try:
                    parsed = parse_key(key)
                except ValueError:
                    continue
                bus.publish_all(node.on_alive(parsed.role, parsed.entity, payload, now))
                continue
            received += 1
            try:
                msg = decode(payload)
            except ProtocolError as err:
                bad.record(key, err)
                continue
            bus.publish_all(node.on_message(key, msg, now))
            if wake is not None and clock() >= wake:
                bus.publish_all(node.on_timer(clock()))
    finally:
        token.undeclare()
        for sub in subscribers:
            sub.undeclare()
        if liveliness_sub is not None:
            liveliness_sub.undeclare()
    return {"received": received, "published": bus.published, "bad_messages": bad.count}
