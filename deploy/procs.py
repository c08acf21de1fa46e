"""Child-process management for the harness: start ``python -m <pkg>`` children, watch them, and
make sure every one of them is gone at the end, whatever happened.

    with ProcessGroup(log_dir) as group:
        group.start("world_sim", ["table1", "--connect", ep]); ...
"""

from __future__ import annotations

import contextlib
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

from deploy import prefork

TERM_GRACE_S = 5.0  # [s] from SIGTERM to SIGKILL


@dataclass
class Child:
    name: str
    proc: subprocess.Popen | prefork.ForkedChild
    log_path: Path

    @property
    def pid(self) -> int:
        return self.proc.pid

    def tail(self, lines: int = 15) -> str:
        try:
            text = self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return "(no log)"
        return "\n".join(text[-lines:])


class ProcessGroup:
    """The children of one run; ``stop_all`` (also on ``__exit__``) leaves none behind."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.children: list[Child] = []

    def __enter__(self) -> ProcessGroup:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()

    def start(self, name: str, module: str, argv: list[str]) -> Child:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log_path = self.log_dir / f"{name}.log"
        child = Child(name, prefork.start(module, argv, log_path, prefork.child_env()), log_path)
        self.children.append(child)
        return child

    def exited(self) -> list[Child]:
        return [c for c in self.children if c.proc.poll() is not None]

    def wait(self, children: list[Child], timeout_s: float) -> None:
        """Give ``children`` up to ``timeout_s`` to exit by themselves."""
        deadline = time.monotonic() + timeout_s
        for c in children:
            with contextlib.suppress(subprocess.TimeoutExpired):
                c.proc.wait(timeout=max(0.0, deadline - time.monotonic()))

    def stop(self, children: list[Child], grace_s: float = TERM_GRACE_S) -> None:
        alive = [c for c in children if c.proc.poll() is None]
        for c in alive:
            with contextlib.suppress(ProcessLookupError):
                c.proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + grace_s
        for c in alive:
            try:
                c.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                c.proc.kill()
                c.proc.wait()

    def stop_all(self) -> None:
        self.stop(self.children)
