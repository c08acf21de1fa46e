"""``deploy sweep --cluster``: a LocalCluster sweep gives the results of ``--jobs``, resumes, stops
without leaving a process behind, and a bad ``--cluster`` is a one-line usage error."""

from __future__ import annotations

import copy
import csv
import signal
import socket
import sys
import time
from pathlib import Path

import pytest
import yaml

from deploy.cli import main as deploy_main
from deploy.cluster import ClusterError, ClusterSpec, check_workers_see, open_cluster, parse_cluster
from deploy.jobs import Job
from deploy.runner import JobRunner
from tests.deploy.test_sweep import SHORT, write_short_scenario
from tests.support import children_of, pid_alive

pytestmark = pytest.mark.timeout(120)

# results.csv columns that differ between two runs of the same lockstep job: wall-clock times and pids
VARYING_COLUMNS = ("wall_time_s", "sim_wall_time_s", "ready_s", "processes")


def read_rows(sweep_dir: Path) -> list[dict[str, str]]:
    with open(sweep_dir / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_a_local_cluster_sweep_gives_the_results_of_jobs_and_resumes(tmp_path, monkeypatch, capsys) -> None:
    scenario = write_short_scenario(tmp_path)
    monkeypatch.chdir(tmp_path)  # a relative --out: the workers are given it absolute
    sweep = ["sweep", str(scenario), "--planners", "direct,fuzzy", "--seeds", "1"]
    assert deploy_main([*sweep, "--jobs", "2", "--out", "jobs"]) == 0
    monkeypatch.setattr(JobRunner, "run", _not_here)  # the workers are spawned processes, without this patch
    assert deploy_main([*sweep, "--cluster", "local:2", "--out", "cluster"]) == 0
    jobs, cluster = read_rows(tmp_path / "jobs"), read_rows(tmp_path / "cluster")
    assert len(cluster) == 2 and {r["outcome"] for r in cluster} <= {"reached", "collision", "timeout"}
    assert list(cluster[0]) == list(jobs[0]) and set(VARYING_COLUMNS) <= set(cluster[0])
    same = [c for c in cluster[0] if c not in VARYING_COLUMNS]
    assert [[r[c] for c in same] for r in cluster] == [[r[c] for c in same] for r in jobs]
    assert (tmp_path / "cluster" / "rates_vs_latency.png").is_file()
    capsys.readouterr()

    assert deploy_main([*sweep, "--cluster", "local:1", "--out", "cluster"]) == 0  # all done: nothing runs
    assert "2 runs planned, 2 already in cluster; this time: nothing to run" in capsys.readouterr().out
    assert read_rows(tmp_path / "cluster") == cluster


def _not_here(self: JobRunner, job: Job) -> str:
    raise AssertionError(f"{job.run_id} ran in the sweep's own process, not on a worker")


def test_sigterm_stops_the_runs_on_the_workers_and_leaves_no_process(procs, tmp_path) -> None:
    long = copy.deepcopy(SHORT) | {"name": "long", "duration": 600, "obstacles": []}
    long["robots"][0]["goal"] = [0.0, 200.0]  # ~20 s in lockstep: still running when it is stopped
    scenario = tmp_path / "long.yaml"
    scenario.write_text(yaml.safe_dump(long))
    out = tmp_path / "sw"
    p = procs.start("-m", "deploy", "sweep", str(scenario), "--planners", "direct", "--seeds", "2",
                    "--cluster", "local:1", "--out", str(out))  # one run on the worker, one queued
    deadline = time.monotonic() + 60
    while not any("robot_agent" in _cmdline(pid) for pid in children_of(p.pid)):  # the run's processes are up
        assert time.monotonic() < deadline and p.poll() is None, p.stdout.read() if p.poll() is not None else ""
        time.sleep(0.1)
    kids = children_of(p.pid)  # the worker, its `deploy run` and that run's processes
    assert sum("deploy run" in _cmdline(pid) for pid in kids) == 1
    p.send_signal(signal.SIGTERM)
    text, _ = p.communicate(timeout=60)
    assert p.returncode == 130, text
    deadline = time.monotonic() + 10  # the last of them (multiprocessing's resource tracker) may still be ending
    while (alive := {pid: _cmdline(pid) for pid in kids if pid_alive(pid)}) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert alive == {}
    (summary,) = out.glob("runs/*/summary.json")  # the queued run never started
    assert '"failure": "interrupted"' in summary.read_text()


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_text().replace("\0", " ")
    except OSError:
        return ""


@pytest.mark.parametrize("value", ["local:0", "local:abc", "local:", "local:-1", "garbage", "tcp://10.0.0.5",
                                   "tcp://host:port", "10.0.0.5:8786 x"])
def test_a_bad_cluster_is_a_one_line_usage_error(value: str, tmp_path, capsys) -> None:
    assert deploy_main(["sweep", "table1", "--cluster", value, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("deploy sweep: --cluster") and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists()


def test_cluster_values_that_parse() -> None:
    assert parse_cluster("local:3") == ClusterSpec(local_workers=3)
    for address in ("tcp://10.0.0.5:8786", "10.0.0.5:8786", "tls://sched.example:8786", "tcp://[::1]:8786"):
        assert parse_cluster(address) == ClusterSpec(address=address)


def test_jobs_with_cluster_and_cluster_without_dask_are_usage_errors(tmp_path, monkeypatch, capsys) -> None:
    out = str(tmp_path / "o")
    assert deploy_main(["sweep", "table1", "--jobs", "2", "--cluster", "local:2", "--out", out]) == 2
    assert "--jobs and --cluster" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed raises ImportError
    assert deploy_main(["sweep", "table1", "--cluster", "local:2", "--out", out]) == 2
    err = capsys.readouterr().err
    assert "--cluster needs dask's distributed package" in err and err.count("\n") == 1


def test_a_scheduler_that_does_not_answer_is_a_cluster_error(tmp_path) -> None:
    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    t0 = time.monotonic()
    with pytest.raises(ClusterError, match=rf"^--cluster {address}: cannot reach a Dask scheduler \(1 s timeout; .*\)$"):
        open_cluster(ClusterSpec(address=address), tmp_path, timeout_s=1.0).__enter__()
    assert time.monotonic() - t0 < 10


class _Workers:
    """A stand-in for ``distributed.Client``: ``run`` on one worker that shares the folder, one that does not."""

    def run(self, fn, path: str) -> dict[str, str | None]:
        return {"tcp://10.0.0.6:4000": fn(path), "tcp://10.0.0.7:4000": None}


def test_a_worker_that_does_not_see_the_sweep_folder_is_named(tmp_path) -> None:
    with pytest.raises(ClusterError, match=r"worker tcp://10.0.0.7:4000 does not see the sweep folder"):
        check_workers_see(_Workers(), tmp_path)
    assert list(tmp_path.iterdir()) == []  # the mark it wrote is gone
