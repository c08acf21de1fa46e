"""Runs a sweep's jobs, each one a ``python -m deploy run`` subprocess in its own run folder
(params.json, deploy.log, summary.json), with a wall-time limit; a run that ends without a summary
gets a stub one with outcome ``failed``. ``stop`` ends the running ones (SIGTERM, then SIGKILL).

    runner = JobRunner(out / "runs", record=None, maps=False)
    outcome = runner.run(job)                       # "reached", "collision", "timeout", "failed", ...
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
from pathlib import Path

from deploy import prefork
from deploy.jobs import Job
from deploy.summary import RunSummary

RUN_TIMEOUT_BASE_S = 60.0  # [s] wall allowance of one run on top of ...
RUN_TIMEOUT_PER_SIM_S = 2.0  # ... this many wall seconds per second of scenario duration
STOP_GRACE_S = 15.0  # [s] from SIGTERM to SIGKILL of a run that is over time or interrupted


class JobRunner:
    """Runs jobs as subprocesses, from any number of threads at once.

    Attributes:
        runs_dir: the folder that holds one folder per run id.
        record: file name of a bus recording in each run folder (None: no recording).
        maps: whether each run draws its map.png.
        stopping: set by ``stop``; no job starts after it, and a running one counts as interrupted.
    """

    def __init__(self, runs_dir: Path, record: str | None, maps: bool) -> None:
        self.runs_dir, self.record, self.maps = runs_dir, record, maps
        self.stopping = threading.Event()
        self._lock = threading.Lock()
        self._running: dict[int, subprocess.Popen | prefork.ForkedChild] = {}

    def run(self, job: Job) -> str:
        """Run ``job`` in ``runs_dir/<run id>`` and wait for it.

        Returns:
            The run's outcome from its summary.json; ``"failed"`` (with a stub summary saying why)
            when it left none; ``"skipped"`` or ``"interrupted"`` once ``stop`` was called.
        """
        out = self._prepare(job)
        if self.stopping.is_set():
            return "skipped"
        returncode, why = self._run_process(job, out)
        if self.stopping.is_set():
            return "interrupted"
        return _outcome(job, out, why or f"deploy run exited with code {returncode} without a summary")

    def stop(self) -> None:
        """Start no more jobs and end the running ones (SIGTERM, then SIGKILL after a grace)."""
        self.stopping.set()
        with self._lock:
            running = list(self._running.values())
        for p in running:
            _terminate(p)

    def failed(self, job: Job, why: str) -> str:
        """The outcome of a run that could not be watched to its end (``why``, e.g. its worker was
        lost): its summary's, or ``"failed"`` with a stub summary saying why."""
        return _outcome(job, self._prepare(job), why)

    def _prepare(self, job: Job) -> Path:
        """The run's folder, with its params.json."""
        out = self.runs_dir / job.run_id
        out.mkdir(parents=True, exist_ok=True)
        (out / "params.json").write_text(json.dumps(job.params(), indent=2))
        return out

    def _run_process(self, job: Job, out: Path) -> tuple[int | None, str | None]:
        """Start ``deploy run`` for ``job`` and wait; (exit code, why it was ended or None)."""
        timeout = RUN_TIMEOUT_BASE_S + RUN_TIMEOUT_PER_SIM_S * job.duration_s
        _python, _m, module, *args = job.argv(out, self.record, self.maps)  # python -m deploy run ...
        p = prefork.start(module, args, out / "deploy.log", dict(os.environ), prefork.RUN_PRELOAD)
        with self._lock:
            self._running[p.pid] = p
        try:
            p.wait(timeout=timeout)
            why = None
        except subprocess.TimeoutExpired:
            why = f"run exceeded {timeout:.0f} s wall time"
            _terminate(p)
        finally:
            with self._lock:
                self._running.pop(p.pid, None)
        return p.returncode, why


def _outcome(job: Job, out: Path, failure: str) -> str:
    """The outcome in ``out/summary.json``; without one, write a failed stub (``failure`` + the log's tail)."""
    try:
        return RunSummary.read(out / "summary.json").outcome
    except (OSError, ValueError):
        try:
            tail = (out / "deploy.log").read_text(errors="replace").splitlines()[-10:]
        except OSError:
            tail = ["(no deploy.log)"]
        RunSummary(scenario=job.scenario, seed=job.seed, planner=job.variant.agent,
                   workcell=job.variant.strategy is not None, workcell_strategy=job.variant.strategy,
                   outcome="failed", failure=failure + "\n" + "\n".join(tail)).write(out / "summary.json")
        return "failed"


def _terminate(p: subprocess.Popen | prefork.ForkedChild) -> None:
    """SIGTERM ``p`` (unless it has ended), and SIGKILL it after STOP_GRACE_S."""
    if p.poll() is not None:
        return
    p.send_signal(signal.SIGTERM)  # deploy run stops its children and writes its summary
    try:
        p.wait(timeout=STOP_GRACE_S)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()
