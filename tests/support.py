"""Shared fixtures: a Zenoh hub on a free loopback port, child-process helpers that never leak."""

from __future__ import annotations

import contextlib
import os
import queue
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from deploy.harness import hub_config, open_hub


def children_of(pid: int) -> list[int]:
    """Direct and indirect child pids of ``pid`` (from /proc)."""
    kids: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        kids.setdefault(ppid, []).append(int(entry.name))
    out, todo = [], [pid]
    while todo:
        for c in kids.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def pid_alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


class Hub:
    """A router session for a test: subscribe into queues, publish raw bytes."""

    def __init__(self, session: zenoh.Session, endpoint: str) -> None:
        self.session = session
        self.endpoint = endpoint

    def queue(self, pattern: str) -> queue.SimpleQueue:
        q: queue.SimpleQueue = queue.SimpleQueue()
        self.session.declare_subscriber(pattern, lambda s: q.put((str(s.key_expr), s.payload.to_bytes())))
        return q

    def put(self, key: str, payload: bytes) -> None:
        """Publish reliably (congestion control BLOCK, like the system's own publishers)."""
        self.session.put(key, payload, congestion_control=zenoh.CongestionControl.BLOCK)

    def alive_queue(self, pattern: str) -> queue.SimpleQueue:
        q: queue.SimpleQueue = queue.SimpleQueue()
        self.session.liveliness().declare_subscriber(
            pattern, lambda s: q.put((str(s.key_expr), s.kind == zenoh.SampleKind.PUT)), history=True)
        return q


@pytest.fixture
def hub() -> Iterator[Hub]:
    session, endpoint, _ = open_hub()
    try:
        yield Hub(session, endpoint)
    finally:
        session.close()


class Procs:
    """Child processes started by a test; all are killed at teardown, pass or fail."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def start(self, *argv: str, **kw) -> subprocess.Popen:
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        p = subprocess.Popen([sys.executable, *argv], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             stdin=subprocess.DEVNULL, env=env, text=True, **kw)
        self.procs.append(p)
        return p

    def cleanup(self) -> None:
        for p in self.procs:
            for pid in children_of(p.pid):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
            if p.poll() is None:
                p.kill()
            p.wait()


@pytest.fixture
def procs() -> Iterator[Procs]:
    p = Procs()
    try:
        yield p
    finally:
        p.cleanup()


def wait_for(q: queue.SimpleQueue, predicate, timeout: float = 20.0):
    """First item of ``q`` satisfying ``predicate``, or fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise AssertionError("timed out waiting for an event")
        try:
            item = q.get(timeout=left)
        except queue.Empty:
            continue
        if predicate(item):
            return item


__all__ = ["Hub", "Procs", "children_of", "hub_config", "pid_alive", "wait_for"]
