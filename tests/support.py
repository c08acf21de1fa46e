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

from deploy import prefork
from deploy.harness import hub_config, open_hub

OUTPUT_POLL_S = 0.01  # [s] between looks at a forked child's log for more output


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


class _Output:
    """The text a forked child writes to its log, read as a pipe would be: lines as they come, and
    the end once the child has exited and everything is read."""

    def __init__(self, path: Path, child: prefork.ForkedChild) -> None:
        self._file = open(path, encoding="utf-8", errors="replace")  # noqa: SIM115 - closed at the end
        self._child = child
        self._partial = ""

    def __iter__(self) -> _Output:
        return self

    def __next__(self) -> str:
        while True:
            exited = self._child.poll() is not None  # before the read: nothing written is missed
            self._partial += self._file.readline()
            if self._partial.endswith("\n") or (exited and self._partial):
                line, self._partial = self._partial, ""
                return line
            if exited:
                self._file.close()
                raise StopIteration
            time.sleep(OUTPUT_POLL_S)

    def read(self) -> str:
        return "".join(self)


class ForkedProc:
    """A test's child forked from the fork server (``deploy.prefork``): the ``Popen`` surface the
    tests use, with ``stdout`` as text."""

    def __init__(self, child: prefork.ForkedChild, log: Path) -> None:
        self._child, self.pid = child, child.pid
        self.stdout = _Output(log, child)

    @property
    def returncode(self) -> int | None:
        return self._child.returncode

    def poll(self) -> int | None:
        return self._child.poll()

    def wait(self, timeout: float | None = None) -> int:
        return self._child.wait(timeout)

    def communicate(self, timeout: float | None = None) -> tuple[str, None]:
        self._child.wait(timeout)
        return self.stdout.read(), None

    def send_signal(self, sig: int) -> None:
        self._child.send_signal(sig)

    def kill(self) -> None:
        self._child.kill()


class Procs:
    """Child processes started by a test; all are killed at teardown, pass or fail.

    ``start("-m", module, ...)`` forks the child from the test session's fork server (the system's
    modules imported once, as the harness does); ``fork=False`` starts an interpreter, as a user
    typing the command would.
    """

    def __init__(self, log_dir: Path) -> None:
        self.procs: list[subprocess.Popen | ForkedProc] = []
        self.log_dir = log_dir

    def start(self, *argv: str, fork: bool = True, **kw) -> subprocess.Popen | ForkedProc:
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        if fork and argv[0] == "-m" and not kw and prefork.enabled():
            log = self.log_dir / f"proc-{len(self.procs)}.log"
            p: subprocess.Popen | ForkedProc = ForkedProc(
                prefork.start(argv[1], list(argv[2:]), log, env, prefork.RUN_PRELOAD), log)
        else:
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
def procs(tmp_path_factory) -> Iterator[Procs]:
    p = Procs(tmp_path_factory.mktemp("procs"))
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


def first_difference(a: bytes, b: bytes) -> str | None:
    """Where two outputs first differ, line by line, or None if they are the same bytes; for
    ``assert first_difference(x, y) is None, ...`` (pytest's own diff of two trajectories takes
    minutes)."""
    if a == b:
        return None
    la, lb = a.splitlines(), b.splitlines()
    i = next((i for i, (x, y) in enumerate(zip(la, lb, strict=False)) if x != y), min(len(la), len(lb)))
    x, y = (lines[i].decode(errors="replace") if i < len(lines) else "(ended)" for lines in (la, lb))
    return f"line {i + 1} of {len(la)} / {len(lb)}: {x!r} vs {y!r}"


__all__ = ["ForkedProc", "Hub", "Procs", "children_of", "first_difference", "hub_config", "pid_alive", "wait_for"]
