"""The fork server: a forked child behaves as ``python -m module argv`` would, and dies with the server."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from deploy import prefork
from tests.support import pid_alive

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the fork server is Linux-only")

PROBE = textwrap.dedent("""
    import os, sys, threading, time, atexit
    what = sys.argv[1]
    print("argv", sys.argv[1:], "cwd", os.getcwd(), "env", os.environ.get("PROBE_VALUE"), "main", __name__)
    print("stdin", repr(sys.stdin.read()))
    print("session leader", os.getsid(0) == os.getpid())
    atexit.register(lambda: print("atexit ran"))
    if what == "code":
        sys.exit(int(sys.argv[2]))
    if what == "message":
        sys.exit("a message for stderr")
    if what == "raise":
        raise ValueError("boom")
    if what == "thread":  # a non-daemon thread is joined before the exit, as the interpreter does
        threading.Thread(target=lambda: (time.sleep(0.2), print("thread done"))).start()
    if what == "sleep":
        print("sleeping", flush=True)
        time.sleep(60)
""")


@pytest.fixture
def server() -> Iterator[prefork.Server]:
    s = prefork.Server.spawn(preload=())
    try:
        yield s
    finally:
        s.close()


def _start(server: prefork.Server, tmp_path: Path, *argv: str) -> tuple[prefork.ForkedChild, Path]:
    (tmp_path / "probe_mod.py").write_text(PROBE)
    log = tmp_path / f"probe-{'-'.join(argv)}.log"
    env = dict(os.environ, PROBE_VALUE="42")
    return server.start("probe_mod", list(argv), log, env, str(tmp_path)), log


@pytest.mark.parametrize(("argv", "code", "in_log"), [
    (("code", "0"), 0, "atexit ran"),
    (("code", "3"), 3, "atexit ran"),
    (("message",), 1, "a message for stderr"),
    (("raise",), 1, "ValueError: boom"),
    (("thread",), 0, "thread done"),
])
def test_child_exits_as_python_m_would(server, tmp_path, argv, code, in_log):
    child, log = _start(server, tmp_path, *argv)
    assert child.wait(timeout=30.0) == code
    text = log.read_text()
    assert f"argv {list(argv)!r} cwd {tmp_path} env 42 main __main__" in text
    assert "stdin ''" in text and "session leader True" in text
    assert in_log in text


def test_wait_times_out_then_a_signal_is_the_negative_code(server, tmp_path):
    child, log = _start(server, tmp_path, "sleep")
    with pytest.raises(subprocess.TimeoutExpired):
        child.wait(timeout=0.2)
    assert child.poll() is None and pid_alive(child.pid)
    child.kill()
    assert child.wait(timeout=30.0) == -signal.SIGKILL
    child.kill()  # reaped: no signal goes to a pid that may be someone else's by now


def test_children_die_with_the_server(tmp_path):
    s = prefork.Server.spawn(preload=())
    child, log = _start(s, tmp_path, "sleep")
    os.kill(s.pid, signal.SIGKILL)
    assert child.wait(timeout=30.0) == -signal.SIGTERM  # known once the server is gone
    deadline = time.monotonic() + 30.0
    while pid_alive(child.pid) and time.monotonic() < deadline:  # PR_SET_PDEATHSIG sent it SIGTERM
        time.sleep(0.02)
    assert not pid_alive(child.pid)
    with pytest.raises(RuntimeError, match="fork server"):
        _start(s, tmp_path, "code", "0")


def test_a_relative_log_path_is_relative_to_the_childs_cwd(server, tmp_path):
    (tmp_path / "probe_mod.py").write_text(PROBE)
    child = server.start("probe_mod", ["code", "0"], Path("rel.log"), dict(os.environ), str(tmp_path))
    assert child.wait(timeout=30.0) == 0
    assert "atexit ran" in (tmp_path / "rel.log").read_text()


def test_a_server_outlives_the_thread_that_started_it(tmp_path):
    """A sweep starts its server from a worker thread; the server serves the whole process."""
    got: list[prefork.Server] = []
    t = threading.Thread(target=lambda: got.append(prefork.Server.spawn(preload=())))
    t.start()
    t.join()
    try:
        child, log = _start(got[0], tmp_path, "code", "0")
        assert child.wait(timeout=30.0) == 0
    finally:
        got[0].close()
