"""Benchmark: lockstep ticks per second through the three processes against the raw Zenoh round trip.

Measured side by side in one run (not a test):

1. ticks/s of ``python -m deploy run table1`` (world_sim + robot_agent + workcell_server over the
   harness hub) for the ``direct`` planner and, when it loads, ``fuzzy``, with the default workcell
   strategy (space-time) and with the paper's: world.json's ``ticks`` over its ``wall_time_s``
   (first tick to the end, start-up excluded), median over ``--repeat`` runs, whether every run of a
   configuration wrote a byte-identical trajectory.csv, and where each process's time went (its
   report's ``busy_ms`` per tick: callbacks, encoding and publishing);
2. the raw round trip of a 64-byte message between a ping and a pong process
   (``zenoh_pingpong.py``), through a router hub opened here as the harness opens it and directly
   peer to peer, median over ``--count`` round trips after warm-up;
3. the ratios: one tick in round trips (target <= 3, about 1,000 ticks/s) and ticks/s as a
   multiple of real time at the scenario's dt.

    /tmp/venv/bin/python benchmarks/bench_lockstep.py
    /tmp/venv/bin/python benchmarks/bench_lockstep.py --repeat 5 --count 5000
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import statistics
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from cell.scenario import load_scenario
from deploy.harness import free_port, open_hub

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PINGPONG = HERE / "zenoh_pingpong.py"
SCENARIO = "table1"
RUN_TIMEOUT_S = 300.0  # [s] one deploy run
PING_TIMEOUT_S = 120.0  # [s] one ping child
TERM_GRACE_S = 3.0  # [s] from SIGTERM to SIGKILL for a child of ours
TARGET_RTT_PER_TICK = 3.0  # the goal: a lockstep tick costs at most this many raw round trips
TARGET_TICKS_PER_S = 1000.0


PROCESSES = ("world", "agent-amr1", "workcell")  # the reports of table1's processes, <name>.json


@dataclass
class LockstepResult:
    planner: str
    strategy: str
    ticks: list[int]
    wall_s: list[float]  # [s] first tick to the end, per run
    trajectory_sha: list[str]
    busy_ms: dict[str, list[float]]  # process -> [ms] busy per tick, per run

    @property
    def label(self) -> str:
        return f"{self.planner}, {self.strategy}"

    @property
    def ticks_per_s(self) -> float:
        return statistics.median(t / w for t, w in zip(self.ticks, self.wall_s, strict=True))

    @property
    def deterministic(self) -> bool:
        return len(set(self.trajectory_sha)) == 1


class Children:
    """Child processes of the benchmark; every one is stopped on exit, also on failure."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def __enter__(self) -> Children:
        return self

    def __exit__(self, *exc: object) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.terminate()
        for p in self.procs:
            try:
                p.wait(TERM_GRACE_S)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()

    def start(self, argv: list[str], **kwargs) -> subprocess.Popen:
        proc = subprocess.Popen([sys.executable, *argv], cwd=ROOT, stdin=subprocess.DEVNULL, **kwargs)
        self.procs.append(proc)
        return proc


def run_lockstep(planner: str, strategy: str, out: Path) -> tuple[int, float, str, dict[str, float]]:
    """One lockstep run of the scenario: (ticks, wall time [s], sha256 of trajectory.csv, busy ms per
    tick of each process)."""
    argv = ["-m", "deploy", "run", SCENARIO, "--planner", planner, "--workcell-strategy", strategy, "--quiet",
            "--no-map", "--insecure", "--out", str(out)]  # plain TCP, like the raw round trips it is compared with
    with Children() as children:
        proc = children.start(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        try:
            text, _ = proc.communicate(timeout=RUN_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise RuntimeError(f"deploy run {SCENARIO} --planner {planner} took over {RUN_TIMEOUT_S:.0f} s") from None
    world_json = out / "world.json"
    if not world_json.exists():
        tail = "\n".join(text.decode(errors="replace").splitlines()[-10:])
        raise RuntimeError(f"deploy run --planner {planner} (exit {proc.returncode}) wrote no {world_json}:\n{tail}")
    stats = json.loads(world_json.read_text())
    if stats.get("failure"):
        raise RuntimeError(f"deploy run --planner {planner}: {stats['failure']}")
    sha = hashlib.sha256((out / "trajectory.csv").read_bytes()).hexdigest()
    ticks = int(stats["ticks"])
    busy = {p: float(json.loads((out / f"{p}.json").read_text()).get("busy_ms", 0.0)) / max(ticks, 1)
            for p in PROCESSES}
    return ticks, float(stats["wall_time_s"]), sha, busy


def bench_lockstep(planner: str, strategy: str, repeat: int, tmp: Path) -> LockstepResult:
    result = LockstepResult(planner, strategy, [], [], [], {p: [] for p in PROCESSES})
    for i in range(repeat):
        ticks, wall_s, sha, busy = run_lockstep(planner, strategy, tmp / f"{planner}-{strategy}-{i}")
        result.ticks.append(ticks)
        result.wall_s.append(wall_s)
        result.trajectory_sha.append(sha)
        for p, ms in busy.items():
            result.busy_ms[p].append(ms)
    return result


def ping_pong(children: Children, pong_flags: list[str], ping_flags: list[str], count: int,
              variant: str, express: bool) -> dict[str, float]:
    """Start a pong and a ping child; the ping's summary of round trips [us]."""
    extra = ["--express"] if express else []
    children.start([str(PINGPONG), "pong", *pong_flags, "--variant", variant, *extra])
    ping = children.start([str(PINGPONG), "ping", *ping_flags, "--count", str(count), *extra],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        out, err = ping.communicate(timeout=PING_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"ping {' '.join(ping_flags)} took over {PING_TIMEOUT_S:.0f} s") from None
    if ping.returncode != 0:
        raise RuntimeError(f"ping {' '.join(ping_flags)} failed (exit {ping.returncode}): {err.decode().strip()}")
    return json.loads(out)


def rtt_hub(count: int, variant: str = "callback", express: bool = False) -> dict[str, float]:
    """Round trip between two Zenoh clients through a router, as the harness wires the system."""
    hub, endpoint, _ = open_hub()
    try:
        with Children() as children:
            flags = ["--connect", endpoint, "--zenoh-mode", "client"]
            return ping_pong(children, flags, flags, count, variant, express)
    finally:
        hub.close()


def rtt_peer(count: int, variant: str = "callback", express: bool = False) -> dict[str, float]:
    """Round trip between two Zenoh peers, the ping connecting straight to the pong's listener."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with Children() as children:
        return ping_pong(children, ["--listen", endpoint, "--zenoh-mode", "peer"],
                         ["--connect", endpoint, "--zenoh-mode", "peer"], count, variant, express)


def fuzzy_available() -> bool:
    if not (ROOT / "robot_agent" / "fuzzy_planner.py").exists():
        return False
    try:
        from robot_agent.planners import make_planner

        make_planner("fuzzy", sonar_count=load_scenario(SCENARIO).sonar.count)
    except Exception as exc:  # any failure to load means: skip it, say why
        print(f"  (fuzzy planner skipped: {type(exc).__name__}: {exc})")
        return False
    return True


def main(repeat: int, count: int, variants: bool) -> int:
    dt_s = load_scenario(SCENARIO).dt_s
    configs = [("direct", "spacetime"), *([("fuzzy", "spacetime"), ("fuzzy", "paper")] if fuzzy_available() else [])]
    print(f"lockstep {SCENARIO} (dt {dt_s:g} s), median of {repeat} runs; Zenoh RTT 64 B, median of {count}")
    lockstep: list[LockstepResult] = []
    with tempfile.TemporaryDirectory(prefix="bench_lockstep-") as tmp:
        for planner, strategy in configs:
            try:
                lockstep.append(bench_lockstep(planner, strategy, repeat, Path(tmp)))
            except RuntimeError as exc:
                print(f"  lockstep --planner {planner} --workcell-strategy {strategy} failed: {exc}")
    rows = [("hub: client -> router -> client", rtt_hub(count)),
            ("peer to peer", rtt_peer(count))]
    if variants:
        rows += [("hub, express=True", rtt_hub(count, express=True)),
                 ("hub, pong echoes via a queue hop", rtt_hub(count, variant="queue"))]
    print(f"\n{'raw round trip':<34} {'median':>8} {'p10':>8} {'p90':>8} {'p99':>8}  [us]")
    for name, s in rows:
        print(f"{name:<34} {s['median_us']:8.1f} {s['p10_us']:8.1f} {s['p90_us']:8.1f} {s['p99_us']:8.1f}")
    rtt_hub_s, rtt_peer_s = 1e-6 * rows[0][1]["median_us"], 1e-6 * rows[1][1]["median_us"]
    print(f"\n{'lockstep':<18} {'ticks':>6} {'ticks/s':>8} {'ms/tick':>8} {'RTT(hub)':>9} {'RTT(peer)':>10} "
          f"{'x real time':>12} {'same csv':>9}   busy ms/tick: world agent workcell")
    for r in lockstep:
        tick_s = 1.0 / r.ticks_per_s
        busy = "  ".join(f"{statistics.median(r.busy_ms[p]):5.2f}" for p in PROCESSES)
        print(f"{r.label:<18} {statistics.median(r.ticks):6.0f} {r.ticks_per_s:8.1f} {1e3 * tick_s:8.2f} "
              f"{tick_s / rtt_hub_s:9.1f} {tick_s / rtt_peer_s:10.1f} {r.ticks_per_s * dt_s:12.1f} "
              f"{'yes' if r.deterministic else 'NO':>9}   {busy}")
    print(f"\ntarget: <= {TARGET_RTT_PER_TICK:g} hub RTT per tick "
          f"({1.0 / (TARGET_RTT_PER_TICK * rtt_hub_s):.0f} ticks/s here), about {TARGET_TICKS_PER_S:.0f} ticks/s "
          f"= {TARGET_TICKS_PER_S * dt_s:.0f}x real time; a tick is two chains side by side, each two one-way "
          f"hops (1 RTT): agent -> world -> agent and agent -> workcell -> agent")
    return 0 if len(lockstep) == len(configs) and all(r.deterministic for r in lockstep) else 1


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="lockstep runs per planner (median)")
    parser.add_argument("--count", type=int, default=2000, help="timed round trips per topology")
    parser.add_argument("--no-variants", dest="variants", action="store_false",
                        help="skip the express and queue-hop round-trip variants")
    args = parser.parse_args()
    with contextlib.suppress(KeyboardInterrupt):
        sys.exit(main(args.repeat, args.count, args.variants))
    sys.exit(130)
