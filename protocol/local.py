"""All nodes of a run in one process, on a bus without a network: the in-process driver.

Each node joins through the same :class:`protocol.runtime.NodeHost` the Zenoh driver uses, so
decoding, dispatch, timers and heartbeats are the same code. The bus itself is a FIFO queue of
encoded samples routed by Zenoh's own key-expression algebra (``zenoh.KeyExpr.intersects``, no
session is opened), with liveliness tokens that reach a node watching the cell's liveliness
as they are declared or dropped (history included, as ``history=True`` does on Zenoh). Time is
a virtual clock that stands still while messages flow and jumps to the next timer deadline
when the queue is empty, so a lockstep run is as deterministic here as through the processes.

    bus = LocalBus("cell1")
    world_host = bus.join(world_node); ...; bus.run(until=lambda: world_node.done)
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import zenoh

from protocol.runtime import HEARTBEAT_S, Node, NodeHost


class VirtualClock:
    """A clock [s] that moves only when told to."""

    def __init__(self, start_s: float = 0.0) -> None:
        self.now = start_s

    def __call__(self) -> float:
        return self.now


class LocalBus:
    """A deterministic in-process bus for the nodes of one cell.

    Args:
        cell: Cell name (liveliness and heartbeat keys).
        wall: Wall clock handed to the hosts (heartbeat stamps).
        heartbeat_s: Heartbeat period [s] of virtual time; None sends none.
    """

    def __init__(self, cell: str, wall: Callable[[], float] = lambda: 0.0,
                 heartbeat_s: float | None = HEARTBEAT_S) -> None:
        self.cell = cell
        self.clock = VirtualClock()
        self._wall = wall
        self._heartbeat_s = heartbeat_s
        self._queue: deque[Callable[[], None]] = deque()
        self._subs: list[tuple[zenoh.KeyExpr, NodeHost]] = []
        self._routes: dict[str, list[NodeHost]] = {}
        self._watchers: list[NodeHost] = []
        self._tokens: list[str] = []
        self.hosts: list[NodeHost] = []
        self.events = 0

    def join(self, node: Node) -> NodeHost:
        """Subscribe ``node`` to its patterns, declare its token and start it (as run_node does)."""
        host = NodeHost(node, self._post, self.cell, clock=self.clock, wall=self._wall,
                        heartbeat_s=self._heartbeat_s)
        self.hosts.append(host)
        self._subs += [(zenoh.KeyExpr(p), host) for p in node.patterns()]
        self._routes.clear()
        if node.watch_liveliness:
            self._watchers.append(host)
            for token in self._tokens:  # history: tokens declared before the subscription
                self._queue.append(lambda t=token: host.alive(t, True))
        token = node.identity.alive_key(self.cell)
        self._tokens.append(token)
        self._announce(token, True)
        host.start()
        return host

    def leave(self, host: NodeHost) -> None:
        """Drop a node's subscriptions and token (as a process that exits); it gets nothing more."""
        if host in self.hosts:
            self.hosts.remove(host)
        self._subs = [(k, h) for k, h in self._subs if h is not host]
        self._routes.clear()
        if host in self._watchers:
            self._watchers.remove(host)
        token = host.node.identity.alive_key(self.cell)
        if token in self._tokens:
            self._tokens.remove(token)
            self._announce(token, False)

    def _announce(self, token: str, present: bool) -> None:
        for w in self._watchers:
            self._queue.append(lambda w=w: w.alive(token, present))

    def _post(self, key: str, payload: bytes) -> None:
        route = self._routes.get(key)
        if route is None:  # the set of keys of a run is small: match each key once
            ke = zenoh.KeyExpr(key)
            route = self._routes[key] = [h for k, h in self._subs if k.intersects(ke)]
        for host in route:
            self._queue.append(lambda h=host: h.sample(key, payload))

    def run(self, until: Callable[[], bool], max_events: int | None = None,
            max_time_s: float = math.inf) -> None:
        """Deliver messages and run timers until ``until()`` or every host has finished.

        Args:
            until: Stop condition, checked between events.
            max_events: Bound on delivered events (a guard against a routing loop).
            max_time_s: Bound on the virtual clock [s].

        Raises:
            RuntimeError: A bound was passed.
        """
        while not until() and not all(h.finished for h in self.hosts):
            if self._queue:
                self._queue.popleft()()
                self.events += 1
                if max_events is not None and self.events > max_events:
                    raise RuntimeError(f"in-process bus passed {max_events} events: a routing loop?")
                continue
            deadline = min(h.poll() for h in self.hosts if not h.finished)
            if not self._queue:
                if deadline > max_time_s:
                    raise RuntimeError(f"in-process run idle past t={max_time_s:.1f} s of virtual time")
                self.clock.now = max(self.clock.now, deadline)

