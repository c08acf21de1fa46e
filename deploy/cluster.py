"""A sweep's runs on a Dask distributed cluster (``deploy sweep --cluster``). Each run is still one
``python -m deploy run`` subprocess, started and watched by a ``JobRunner`` on one worker, in the
sweep folder; a remote cluster's workers must therefore see that folder at the same path (a shared
filesystem) and have the project installed. ``local:N`` starts a LocalCluster of N single-threaded
worker processes on 127.0.0.1 (no dashboard) for the sweep and closes it at the end. dask is
imported only when a cluster is opened, so ``deploy run`` does not pay for it.

    with open_cluster(parse_cluster("local:2"), out) as client:
        for outcome in run_on_cluster(client, RunnerSpec(str(out / "runs"), None, False), todo): ...
"""

from __future__ import annotations

import contextlib
import logging
import re
import signal
import threading
import uuid
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from deploy.jobs import Job
from deploy.runner import JobRunner

CONNECT_TIMEOUT_S = 10.0  # [s] to reach the scheduler, and again for its first worker
_ADDRESS = re.compile(r"(?:(?:tcp|tls|ucx|ws|wss)://)?(?:\[[0-9A-Fa-f:.]+\]|[\w.-]+):\d{1,5}")
FOLDER_CHECK = ".cluster-check"  # written in the sweep folder; every worker must see it


class ClusterError(ValueError):
    """A ``--cluster`` that cannot be used; the message is one line that names the flag."""


@dataclass(frozen=True)
class ClusterSpec:
    """Where a sweep runs: ``local_workers`` processes of a LocalCluster, or the scheduler at ``address``."""

    local_workers: int = 0
    address: str | None = None


@dataclass(frozen=True)
class RunnerSpec:
    """What a worker needs to build the sweep's JobRunner (see deploy.runner)."""

    runs_dir: str  # absolute: the same path on every worker
    record: str | None
    maps: bool


def parse_cluster(text: str) -> ClusterSpec:
    """``local:N`` (N >= 1) or a scheduler address ``[tcp://]HOST:PORT``; ClusterError otherwise."""
    kind, sep, count = text.partition(":")
    if kind == "local" and sep:
        if not count.isdigit() or int(count) < 1:
            raise ClusterError(f"--cluster {text}: expected local:N with N a whole number >= 1")
        return ClusterSpec(local_workers=int(count))
    if not _ADDRESS.fullmatch(text):
        raise ClusterError(f"--cluster {text!r}: expected local:N or a scheduler address like tcp://10.0.0.5:8786")
    return ClusterSpec(address=text)


def require_distributed() -> None:
    """ClusterError unless dask's ``distributed`` package can be imported."""
    try:
        import distributed  # noqa: F401
    except ImportError as exc:
        raise ClusterError(f"--cluster needs dask's distributed package ({exc}): "
                           "pip install 'fms-shared-control[cluster]'") from None


@contextlib.contextmanager
def open_cluster(spec: ClusterSpec, out: Path, timeout_s: float = CONNECT_TIMEOUT_S) -> Iterator[Any]:
    """A connected ``distributed.Client``, with at least one worker that sees the folder ``out``.

    Raises:
        ClusterError: the scheduler or a worker cannot be reached within ``timeout_s``, or a worker
            does not see ``out``.
    """
    import distributed

    with contextlib.ExitStack() as stack:
        dask_log = logging.getLogger("distributed")  # its INFO lines (workers joining, closing) are noise here
        stack.callback(dask_log.setLevel, dask_log.level)
        dask_log.setLevel(logging.WARNING)
        if spec.local_workers:
            with _sigint_ignored():  # inherited by the workers: Ctrl-C reaches this process alone, which stops them
                cluster = stack.enter_context(distributed.LocalCluster(
                    n_workers=spec.local_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                    dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}))  # its http
                # server (health, metrics) always starts: on any free loopback port rather than 8787
            address = cluster.scheduler_address
        else:
            address = spec.address
        try:
            client = stack.enter_context(distributed.Client(address, timeout=timeout_s))
        except Exception as exc:  # OSError when nothing answers; anything when something else does
            raise ClusterError(f"--cluster {address}: cannot reach a Dask scheduler ({timeout_s:g} s timeout; "
                               f"{_one_line(exc)})") from None
        try:
            client.wait_for_workers(1, timeout=timeout_s)
        except TimeoutError:
            raise ClusterError(f"--cluster {address}: the scheduler has no worker after {timeout_s:g} s") from None
        check_workers_see(client, out)
        yield client


def run_on_cluster(client: Any, runner: RunnerSpec, todo: Sequence[Job]) -> Iterator[str]:
    """Run ``todo`` on the cluster's workers and yield each outcome as its run ends.

    A run whose task raised (a worker lost three times, say) yields ``failed``, with a stub
    summary saying why. When the caller stops early (Ctrl-C, SIGTERM), the queued runs are
    cancelled and the running ones ended, as ``JobRunner.stop`` does, before this returns.
    """
    import distributed

    sweep_id = uuid.uuid4().hex
    futures = {client.submit(run_job, runner, job, sweep_id, key=f"deploy-run-{job.run_id}-{sweep_id}"): job
               for job in todo}
    finished = False
    try:
        for fut in distributed.as_completed(futures):
            job = futures[fut]
            if fut.status == "finished":
                yield fut.result()
                continue
            why = f"on the cluster: {_one_line(fut.exception())}" if fut.status == "error" else \
                f"its task was {fut.status} on the cluster"
            yield JobRunner(Path(runner.runs_dir), runner.record, runner.maps).failed(job, why)
        finished = True
    finally:
        if not finished:
            with contextlib.suppress(OSError):  # a worker that is gone took its runs along (PR_SET_PDEATHSIG)
                client.cancel(list(futures))  # the queued ones never start
                client.run(stop_runs, sweep_id)  # the running ones end (their summaries say interrupted)


# --------------------------------------------------------------------------- on a worker


class _WorkerRuns:
    """The JobRunners running in this worker process, by sweep id, for ``stop_runs`` to reach."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.running: dict[str, set[JobRunner]] = {}
        self.stopped: set[str] = set()


_RUNS = _WorkerRuns()


def run_job(runner: RunnerSpec, job: Job, sweep_id: str) -> str:
    """On a worker: run ``job`` with a JobRunner for the sweep folder; its outcome (JobRunner.run)."""
    job_runner = JobRunner(Path(runner.runs_dir), runner.record, runner.maps)
    with _RUNS.lock:
        if sweep_id in _RUNS.stopped:
            job_runner.stopping.set()
        _RUNS.running.setdefault(sweep_id, set()).add(job_runner)
    try:
        return job_runner.run(job)
    finally:
        with _RUNS.lock:
            _RUNS.running[sweep_id].discard(job_runner)


async def stop_runs(sweep_id: str) -> int:
    """On every worker (``client.run``): start none of the sweep's runs any more and end the
    running ones (SIGTERM, then SIGKILL); returns how many were running."""
    import asyncio  # here, not at the top: `deploy run` imports this module and need not pay for asyncio

    with _RUNS.lock:
        _RUNS.stopped.add(sweep_id)
        runners = list(_RUNS.running.get(sweep_id, ()))
    await asyncio.gather(*(asyncio.to_thread(r.stop) for r in runners))  # off the worker's event loop
    return len(runners)


# --------------------------------------------------------------------------- helpers


def check_workers_see(client: Any, out: Path) -> None:
    """ClusterError unless every worker sees ``out`` (reads back a token written here)."""
    mark, token = out / FOLDER_CHECK, uuid.uuid4().hex
    mark.write_text(token)
    try:
        seen = client.run(_reads, str(mark))
    finally:
        mark.unlink(missing_ok=True)
    blind = sorted(worker for worker, text in seen.items() if text != token)
    if blind:
        raise ClusterError(f"--cluster: worker {', '.join(blind)} does not see the sweep folder {out} "
                           "(workers need it at the same path, e.g. on a shared filesystem)")


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored here and in the processes started meanwhile (a Ctrl-C then is lost); only
    from the main thread, where Python handles signals."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _reads(path: str) -> str | None:
    """On a worker: the text of ``path``, or None when it cannot be read."""
    try:
        return Path(path).read_text()
    except OSError:
        return None


def _one_line(exc: BaseException | None) -> str:
    return " ".join(f"{type(exc).__name__}: {exc}".split())

