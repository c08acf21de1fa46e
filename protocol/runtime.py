"""The seam between node logic and a bus: nodes are plain objects fed events, returning messages.

A node has an ``identity`` (:class:`protocol.keys.Identity`), ``patterns()`` (the keys it
subscribes to), ``watch_liveliness`` (whether it wants the cell's liveliness events),
``start(now)``, ``on_message(key, msg, now)``, ``on_alive(role, node_id, present, now)``,
``on_timer(now)``, ``next_wakeup()`` and ``done``; each callback returns a list of
``(key, message)`` to publish. The node never touches a bus itself. A node that has an ``emit``
attribute (None by default) is given one by its host: ``emit(outputs)`` publishes at once, in the
middle of a callback, so that a message others wait for (the agent's report) leaves before the
slow part of the callback; without a host the node returns everything as usual.

:class:`NodeHost` is everything between a node and a bus, whichever bus: it decodes samples
(counting bad ones), runs the node under one lock, encodes and publishes what it returns, runs
its timers and sends its heartbeats. Two drivers feed hosts: :func:`run_node` here, on a Zenoh
session (one process), and :class:`protocol.local.LocalBus` (all nodes in one process, no
network) - so a test of one is a test of the other.

    stop = threading.Event()
    with open_session(conf) as session: counters = run_node(session, node, cell, stop)
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import zenoh

from protocol import keys
from protocol.codec import ProtocolError, decode, encode
from protocol.keys import Identity, parse_key
from protocol.messages import Heartbeat, Message

log = logging.getLogger(__name__)
Outputs = list[tuple[str, Message]]
IDLE_WAKEUP_S = 0.1  # [s] a node's timer runs at least this often
HEARTBEAT_S = 1.0  # [s] between heartbeats


class Node(Protocol):
    identity: Identity
    watch_liveliness: bool
    done: bool

    def patterns(self) -> list[str]: ...
    def start(self, now: float) -> Outputs: ...
    def on_message(self, key: str, msg: Message, now: float) -> Outputs: ...
    def on_alive(self, role: str, node_id: str, present: bool, now: float) -> Outputs: ...
    def on_timer(self, now: float) -> Outputs: ...
    def next_wakeup(self) -> float | None: ...


@dataclass(frozen=True)
class TransportCounters:
    """What crossed the bus for one node."""

    received: int  # samples handed to the host
    published: int  # messages the node published (heartbeats included)
    bad_messages: int  # samples that did not decode
    decode_s: float = 0.0  # [s] of wall time decoding samples
    busy_s: float = 0.0  # [s] of wall time in the node's callbacks, encoding and publishing included

    def as_dict(self) -> dict[str, Any]:
        """The counts, and where the host's time went (milliseconds: not part of any deterministic output)."""
        return {"received": self.received, "published": self.published, "bad_messages": self.bad_messages,
                "decode_ms": round(1e3 * self.decode_s, 3), "busy_ms": round(1e3 * self.busy_s, 3)}


class BadMessageCounter:
    """Counts undecodable payloads and logs the first few and then every 100th."""

    def __init__(self) -> None:
        self.count = 0

    def record(self, key: str, err: ProtocolError) -> None:
        self.count += 1
        if self.count <= 10 or self.count % 100 == 0:
            log.warning("dropped bad message #%d on %s: %s", self.count, key, err)


class NodeHost:
    """One node on a bus: decoding, dispatch under one lock, publishing, timers, heartbeats.

    Args:
        node: The node logic.
        publish: Sends one encoded payload on a key.
        cell: Cell name (the heartbeat key).
        clock: Monotonic clock [s] handed to the node as ``now``.
        wall: Wall clock [s since the epoch] for heartbeat stamps.
        heartbeat_s: Period of heartbeats [s] on ``clock``; None sends none.
    """

    def __init__(self, node: Node, publish: Callable[[str, bytes], None], cell: str,
                 clock: Callable[[], float] = time.monotonic, wall: Callable[[], float] = time.time,
                 heartbeat_s: float | None = HEARTBEAT_S) -> None:
        self.node, self.cell, self.clock, self.wall = node, cell, clock, wall
        self._publish = publish
        self._heartbeat_s = heartbeat_s
        self.lock = threading.Lock()
        self.wake = threading.Event()  # set when the node is done or failed
        self.bad = BadMessageCounter()
        self.received = 0
        self.published = 0
        self.decode_s = 0.0
        self.busy_s = 0.0
        self.error: BaseException | None = None
        self._beats = 0
        self._next_beat = clock()
        self._next_timer = clock()
        self._finished = False
        if hasattr(node, "emit"):
            node.emit = self._send  # called only inside a callback, under the lock

    @property
    def finished(self) -> bool:
        """The node is done, or failed, and everything it returned up to then is published (a
        node marks itself done before its host sends its last messages: the process must not
        close its session in between)."""
        return self._finished

    def _ended(self) -> bool:
        return self.error is not None or self.node.done

    def counters(self) -> TransportCounters:
        return TransportCounters(self.received, self.published, self.bad.count, self.decode_s, self.busy_s)

    def _send(self, outputs: Outputs) -> None:
        for key, msg in outputs:
            self._publish(key, encode(msg))
            self.published += 1

    def _run(self, fn: Callable[[float], Outputs]) -> None:
        with self.lock:
            if self._ended():
                self._finished = True
                return
            t0 = time.perf_counter()
            try:
                self._send(fn(self.clock()))
            except Exception as exc:  # a bug in the node: stop the process, don't hang it
                log.exception("node failed")
                self.error = exc
            self.busy_s += time.perf_counter() - t0
            if self._ended():
                self._finished = True  # only now: the last frame is out
                self.wake.set()

    def start(self) -> None:
        self._run(self.node.start)

    def sample(self, key: str, payload: bytes) -> None:
        """A sample arrived on one of the node's patterns."""
        self.received += 1
        t0 = time.perf_counter()
        try:
            msg = decode(payload)
        except ProtocolError as err:
            self.bad.record(key, err)
            return
        finally:
            self.decode_s += time.perf_counter() - t0
        self._run(lambda now: self.node.on_message(key, msg, now))

    def alive(self, key: str, present: bool) -> None:
        """A liveliness token of the cell appeared or went away."""
        try:
            parsed = parse_key(key)
        except ValueError:
            return
        self._run(lambda now: self.node.on_alive(parsed.role, parsed.entity, present, now))

    def poll(self) -> float:
        """Send a due heartbeat and run a due timer; returns the next deadline on ``clock``."""
        now = self.clock()
        if self._heartbeat_s is not None and now >= self._next_beat and not self.finished:
            self._beats += 1
            ident = self.node.identity
            beat = Heartbeat(sender=ident.name, seq=self._beats, t_wall=self.wall(), role=ident.role)
            with self.lock:
                self._send([(ident.heartbeat_key(self.cell), beat)])
            self._next_beat = now + self._heartbeat_s
        with self.lock:
            wake = self.node.next_wakeup()
        due = now >= wake if wake is not None else now >= self._next_timer
        if due:
            self._run(self.node.on_timer)
            self._next_timer = self.clock() + IDLE_WAKEUP_S
            with self.lock:
                wake = self.node.next_wakeup()
        deadline = wake if wake is not None else self._next_timer
        if self._heartbeat_s is not None:
            deadline = min(deadline, self._next_beat)
        return deadline


class _ZenohPublisher:
    """Publishing side on a session: one cached publisher per key, congestion control BLOCK."""

    def __init__(self, session: zenoh.Session) -> None:
        self._session = session
        self._publishers: dict[str, zenoh.Publisher] = {}

    def __call__(self, key: str, payload: bytes) -> None:
        pub = self._publishers.get(key)
        if pub is None:
            pub = self._session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
            self._publishers[key] = pub
        pub.put(payload)


def run_node(session: zenoh.Session, node: Node, cell: str, stop: threading.Event,
             clock: Callable[[], float] = time.monotonic,
             heartbeat_s: float | None = HEARTBEAT_S) -> TransportCounters:
    """Serve ``node`` on a Zenoh session until it is done or ``stop`` is set.

    Samples are decoded and handed to the node right on Zenoh's network thread (the host's lock
    keeps the node single-threaded; a client session has one link, so samples keep their send
    order), which saves a thread hand-off per message; the main thread only runs timers and
    heartbeats and waits for the end. Raises RuntimeError when the node failed.
    """
    host = NodeHost(node, _ZenohPublisher(session), cell, clock=clock, heartbeat_s=heartbeat_s)

    def on_sample(sample: zenoh.Sample) -> None:
        host.sample(str(sample.key_expr), sample.payload.to_bytes())

    def on_alive(sample: zenoh.Sample) -> None:
        host.alive(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

    # indirect=False: the callback runs on the network thread, not on a Python thread of its own
    subscribers = [session.declare_subscriber(p, zenoh.handlers.Callback(on_sample, indirect=False))
                   for p in node.patterns()]
    liveliness_sub = None
    if node.watch_liveliness:
        liveliness_sub = session.liveliness().declare_subscriber(
            keys.alive_pattern(cell), zenoh.handlers.Callback(on_alive, indirect=False), history=True)
    token = session.liveliness().declare_token(node.identity.alive_key(cell))
    try:
        host.start()
        while not stop.is_set() and not host.finished:
            deadline = host.poll()
            host.wake.wait(min(IDLE_WAKEUP_S, max(0.0, deadline - clock())))
    finally:
        token.undeclare()
        for sub in subscribers:
            sub.undeclare()
        if liveliness_sub is not None:
            liveliness_sub.undeclare()
    if host.error is not None:
        raise RuntimeError(f"node failed: {host.error!r}") from host.error
    return host.counters()
