"""Children forked from a pre-imported interpreter: a run's processes start in milliseconds.

A process of this system spends most of its start-up importing (numpy, pydantic, zenoh and its own
modules: 0.6-0.8 s each here), and a run starts three or more at once on a machine's few cores. The
harness therefore keeps one *fork server*: an interpreter started once (``python -c "...serve()"``)
that imports the children's modules and then, for each request, forks a child that runs
``python -m <module> <argv>`` as it would have run from the command line: its own session, stdin
from /dev/null, stdout and stderr into its log, the requested environment and working directory,
``sys.argv`` as ``-m`` sets it, the same ``SystemExit`` and traceback handling, and the usual
interpreter shutdown (atexit, non-daemon threads joined). No Zenoh session is ever opened in the
server, so each child opens its own runtime after the fork.

The server reports each child's pid and, when it reaps it, its exit code (negative: killed by that
signal, as ``subprocess`` says it); :class:`ForkedChild` gives the harness the ``Popen`` methods it
uses. Every child dies with the server (``PR_SET_PDEATHSIG``) and the server with its client (its
request pipe closes when the client ends, however it ends), so nothing outlives the harness.

``FMS_PREFORK=0`` in the environment (or a platform without ``fork``) makes the harness start each
child with ``subprocess`` instead; the benchmarks use it to measure both side by side.

    server = prefork.server()                 # started in the background, importing
    child = server.start("world_sim", ["table1", "--connect", ep], log_path, dict(os.environ), os.getcwd())
    child.wait(timeout=10.0)                  # subprocess.TimeoutExpired if still running
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

# what every child of a run imports: the modules behind ``python -m world_sim`` etc., and what a
# standalone process imports only once it needs it (the fuzzy planner; networkx for routes)
PRELOAD = ("world_sim.main", "robot_agent.main", "workcell_server.main", "robot_agent.fuzzy_planner", "networkx")
RUN_PRELOAD = ("deploy.cli", *PRELOAD)  # what ``python -m deploy run`` imports (a sweep forks its runs)
PRELOAD_ENV = "FMS_PREFORK_PRELOAD"  # what a spawned server imports (not inherited by its children)
PR_SET_PDEATHSIG = 1
START_TIMEOUT_S = 60.0  # [s] for the server's imports and one fork


def enabled() -> bool:
    """Whether the harness forks its children from the server (Linux, unless ``FMS_PREFORK=0``)."""
    return sys.platform.startswith("linux") and os.environ.get("FMS_PREFORK", "1") != "0"


def child_env() -> dict[str, str]:
    """This process's environment for a child: unbuffered output, and pydantic's plugin scan off
    (it scans every installed distribution when the first model is built: a tenth of a child's
    start-up, and no child uses a plugin; a value the user set is kept)."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.setdefault("PYDANTIC_DISABLE_PLUGINS", "1")
    return env


def die_with_parent() -> None:
    """SIGTERM this process when its parent exits (Linux; a no-op elsewhere)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


class ForkedChild:
    """A child of the fork server, with the ``subprocess.Popen`` methods the harness uses."""

    def __init__(self, server: Server, pid: int) -> None:
        self._server, self.pid = server, pid
        self.returncode: int | None = None

    def poll(self) -> int | None:
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        with self._server.changed:
            if not self._server.changed.wait_for(lambda: self.returncode is not None, timeout):
                raise subprocess.TimeoutExpired(f"pid {self.pid}", timeout or 0.0)
        return self.returncode  # type: ignore[return-value]

    def send_signal(self, sig: int) -> None:
        with self._server.changed:  # not once it is reaped: its pid may be another process's by now
            if self.returncode is None:
                with contextlib.suppress(ProcessLookupError):  # it ended; its exit notice is on its way
                    os.kill(self.pid, sig)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class Server:
    """The client side of one fork server process (thread-safe): :meth:`spawn` starts a new
    interpreter that imports ``preload``, :meth:`fork_here` forks this process (whose imports the
    server then shares; it must not have opened a Zenoh session yet)."""

    def __init__(self, pid: int, requests, replies, popen: subprocess.Popen | None = None) -> None:
        self.pid, self._requests, self._popen = pid, requests, popen
        self.changed = threading.Condition()
        self._children: dict[int, ForkedChild] = {}
        self._replies: dict[int, dict] = {}
        self._next_id = 0
        self._write_lock = threading.Lock()
        self.gone = False
        self._reader = threading.Thread(target=self._read, args=(replies,), name="prefork-reader", daemon=True)
        self._reader.start()

    @classmethod
    def spawn(cls, preload: tuple[str, ...] = PRELOAD) -> Server:
        env = child_env()  # pydantic's plugin scan off: the server builds the models as it imports
        # the modules are named in the environment, not on the command line: pkill -f robot_agent
        # must not find the server
        env[PRELOAD_ENV] = ",".join(preload)
        # no PR_SET_PDEATHSIG here: it would end the server with the thread that started it; the
        # server ends when its request pipe closes, which it does when this process ends in any way
        popen = subprocess.Popen([sys.executable, "-c", "from deploy.prefork import serve; serve()"],
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
        return cls(popen.pid, popen.stdin, popen.stdout, popen)

    @classmethod
    def fork_here(cls) -> Server:
        req_r, req_w = os.pipe()
        rep_r, rep_w = os.pipe()
        for stream in (sys.stdout, sys.stderr):  # what is buffered is printed once, by this process
            stream.flush()
        pid = os.fork()
        if pid == 0:  # the server
            try:
                os.close(req_w)
                os.close(rep_r)
                _set_title(f"fork server of pid {os.getppid()}")
                _serve(req_r, rep_w)
            finally:
                os._exit(0)
        os.close(req_r)
        os.close(rep_w)
        return cls(pid, os.fdopen(req_w, "wb"), os.fdopen(rep_r, "rb"))

    def start(self, module: str, argv: list[str], log_path: Path, env: dict[str, str], cwd: str) -> ForkedChild:
        """Fork ``python -m module *argv`` (output appended to ``log_path``); RuntimeError if the server is gone."""
        with self.changed:
            self._next_id += 1
            rid = self._next_id
        line = json.dumps({"id": rid, "module": module, "argv": list(argv), "log": str(log_path),
                           "env": env, "cwd": cwd}) + "\n"
        try:
            with self._write_lock:
                self._requests.write(line.encode())
                self._requests.flush()
        except (BrokenPipeError, ValueError, OSError) as exc:
            raise RuntimeError(f"the fork server (pid {self.pid}) is gone: {exc}") from None
        with self.changed:
            if not self.changed.wait_for(lambda: rid in self._replies or self.gone, START_TIMEOUT_S):
                raise RuntimeError(f"the fork server (pid {self.pid}) did not fork {module} "
                                   f"within {START_TIMEOUT_S:.0f} s")
            reply = self._replies.pop(rid, None)
            if reply is None:
                raise RuntimeError(f"the fork server (pid {self.pid}) exited before forking {module}")
            if "error" in reply:
                raise RuntimeError(f"the fork server could not start {module}: {reply['error']}")
            return self._children[reply["pid"]]

    def close(self) -> None:
        """End the server (its children get SIGTERM if any is left) and reap it."""
        with contextlib.suppress(OSError, ValueError):
            self._requests.close()
        if self._popen is not None:
            try:
                self._popen.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self._popen.kill()
                self._popen.wait()
            return
        deadline = time.monotonic() + 5.0
        while os.waitpid(self.pid, os.WNOHANG)[0] == 0:
            if time.monotonic() > deadline:
                os.kill(self.pid, signal.SIGKILL)
                os.waitpid(self.pid, 0)
                return
            time.sleep(0.005)

    def _read(self, replies) -> None:
        for raw in replies:
            msg = json.loads(raw)
            with self.changed:
                if "exit" in msg:
                    child = self._children.get(msg["exit"])
                    if child is not None:
                        child.returncode = msg["code"]
                else:
                    if "pid" in msg:
                        self._children[msg["pid"]] = ForkedChild(self, msg["pid"])
                    self._replies[msg["id"]] = msg
                self.changed.notify_all()
        with self.changed:  # the server is gone; its children were sent SIGTERM (PR_SET_PDEATHSIG)
            self.gone = True
            for child in self._children.values():
                if child.returncode is None:
                    child.returncode = -signal.SIGTERM
            self.changed.notify_all()


_servers: dict[tuple[str, ...], Server] = {}
_servers_lock = threading.Lock()


def server(preload: tuple[str, ...] = PRELOAD) -> Server:
    """This process's fork server for ``preload``: the one :func:`fork_here` made, or one spawned on
    first use (it imports in the background meanwhile)."""
    with _servers_lock:
        s = _servers.get(preload) or _servers.get(())
        if s is None or s.gone:
            s = _servers[preload] = Server.spawn(preload)
        return s


def start(module: str, argv: list[str], log_path: Path, env: dict[str, str],
          preload: tuple[str, ...] = PRELOAD) -> subprocess.Popen | ForkedChild:
    """``python -m module *argv``, stdout and stderr into ``log_path`` (truncated), in a session of
    its own and dying with this process: forked from this process's fork server for ``preload``
    when :func:`enabled`, else a new interpreter."""
    with open(log_path, "wb") as log_file:
        if enabled():
            return server(preload).start(module, argv, log_path, env, os.getcwd())
        return subprocess.Popen([sys.executable, "-m", module, *argv], stdin=subprocess.DEVNULL, stdout=log_file,
                                stderr=subprocess.STDOUT, env=env, start_new_session=True,
                                preexec_fn=die_with_parent if sys.platform.startswith("linux") else None)


def close_all() -> None:
    """End this process's fork servers and reap them (their children, if any is left, get SIGTERM)."""
    with _servers_lock:
        servers = list(_servers.values())
        _servers.clear()
    for s in servers:
        s.close()


def fork_here() -> None:
    """Import :data:`PRELOAD` and make a fork of this process its fork server for every preload
    (everything it has imported is imported there too). Only before this process opens a Zenoh session."""
    _import(PRELOAD)
    with _servers_lock:
        _servers[()] = Server.fork_here()


# --- the server process -----------------------------------------------------------------------------


def serve() -> None:
    """The spawned server's main: import the modules named in ``$FMS_PREFORK_PRELOAD``, then fork
    one child per request line on stdin until stdin closes; each reply and exit notice is a JSON
    line on stdout."""
    _set_title(f"fork server of pid {os.getppid()}")
    preload = [m for m in os.environ.pop(PRELOAD_ENV, "").split(",") if m]
    _import(preload)
    _serve(sys.stdin.fileno(), sys.stdout.fileno())


def _import(modules) -> None:
    for module in modules:  # a module that fails here fails in the child too, where its log shows why
        with contextlib.suppress(Exception):
            __import__(module)


def _serve(requests: int, replies: int) -> None:
    """Fork a child per JSON request line read from fd ``requests``; reply on fd ``replies``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)
    signal.signal(signal.SIGCHLD, lambda *_: None)  # the wakeup fd does the work
    pending, server_pid = b"", os.getpid()
    while True:
        ready, _, _ = select.select([requests, wake_r], [], [])
        if wake_r in ready:
            os.read(wake_r, 512)
        _reap(replies)
        if requests not in ready:
            continue
        chunk = os.read(requests, 65536)
        if not chunk:
            return  # the client is gone; the children get SIGTERM as this process exits
        pending += chunk
        *lines, pending = pending.split(b"\n")
        for line in lines:
            request = json.loads(line)
            try:
                pid = os.fork()
            except OSError as exc:
                _send(replies, {"id": request["id"], "error": str(exc)})
                continue
            if pid == 0:
                for fd in {requests, replies, wake_r, wake_w} - {0, 1, 2}:  # 0 and 1 are replaced below
                    os.close(fd)
                _run_child(request, server_pid)  # never returns
            _send(replies, {"id": request["id"], "pid": pid})


def _set_title(what: str) -> None:
    import setproctitle

    setproctitle.setproctitle(f"{sys.executable} -m deploy.prefork ({what})")


def _reap(replies: int) -> None:
    while True:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        _send(replies, {"exit": pid, "code": os.waitstatus_to_exitcode(status)})


def _send(replies: int, msg: dict) -> None:
    data = json.dumps(msg).encode() + b"\n"
    while data:
        data = data[os.write(replies, data):]


def _run_child(request: dict, server_pid: int) -> None:
    """In the forked child: become ``python -m module argv`` and exit as that would."""
    import runpy

    import setproctitle

    signal.set_wakeup_fd(-1)
    signal.signal(signal.SIGCHLD, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    code = 1
    try:
        os.setsid()
        die_with_parent()
        if os.getppid() != server_pid:  # the server died before the line above: as if it had come after
            os.kill(os.getpid(), signal.SIGTERM)
        # what ps and pkill -f show: the command line it would have had (the server's otherwise)
        setproctitle.setproctitle(" ".join([sys.executable, "-m", request["module"], *request["argv"]]))
        os.chdir(request["cwd"])  # first: a relative log path is relative to it
        devnull = os.open(os.devnull, os.O_RDONLY)
        log = os.open(request["log"], os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(devnull, 0)  # both are above 2: fds 0-2 are open in the server
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(devnull)
        os.close(log)
        os.environ.clear()
        os.environ.update(request["env"])
        sys.argv = ["-m", *request["argv"]]
        runpy.run_module(request["module"], run_name="__main__", alter_sys=True)
        code = 0
    except SystemExit as exc:
        code = _exit_code(exc)
    except BaseException:  # what the interpreter prints for an uncaught exception
        import traceback

        traceback.print_exc()
    _shutdown(code)


def _exit_code(exc: SystemExit) -> int:
    if exc.code is None:
        return 0
    if isinstance(exc.code, int):
        return exc.code & 0xFF
    print(exc.code, file=sys.stderr)
    return 1


def _shutdown(code: int) -> None:
    """The interpreter's exit without returning into the server's loop: wait for non-daemon threads,
    run atexit, flush, exit."""
    import atexit

    with contextlib.suppress(BaseException):
        threading._shutdown()  # type: ignore[attr-defined]
    with contextlib.suppress(BaseException):
        atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(BaseException):
            stream.flush()
    os._exit(code)
