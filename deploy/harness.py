"""Launch one run: the hub session, world_sim, one robot_agent per robot and workcell_server as
separate OS processes over Zenoh on a free loopback port; readiness by liveliness tokens.

The harness opens the hub (a Zenoh router listening on ``tcp/127.0.0.1:<free port>``) before any
child starts, so children connect at once; it watches every child's liveliness token, reports
readiness, waits for the world to finish and stops every child, also on Ctrl-C or when a child
dies (naming it, with the tail of its log). With ``record`` set, the hub also records every bus
message into an MCAP file (deploy.record).

    result = run(RunOptions(RunSpec("table1"), load_scenario("table1"), out=Path("runs/t1")))
    result.exit_code, result.ready_s
"""

from __future__ import annotations

import contextlib
import json
import logging
import queue
import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh

from cell.scenario import Scenario
from deploy import prefork
from deploy.certs import make_certs
from deploy.children import ChildSpec, RunSpec, child_plan
from deploy.procs import ProcessGroup
from deploy.record import BusRecorder
from protocol import keys
from protocol.cli import EXIT_COLLISION, EXIT_FAILED, EXIT_REACHED, EXIT_TIMEOUT
from protocol.keys import parse_key

log = logging.getLogger("deploy")
READY_TIMEOUT_S = 60.0  # [s] children must be up by then
FINISH_GRACE_S = 10.0  # [s] a child that ended cleanly must see the world end within this
EXIT_GRACE_S = 5.0  # [s] after the world's end, before the others are stopped
POLL_S = 0.05  # [s] how often child exit codes are checked while waiting on events


@dataclass
class RunOptions:
    spec: RunSpec
    scenario: Scenario  # the scenario spec.scenario_arg names, loaded
    out: Path
    quiet: bool = False
    record: Path | None = None  # MCAP file to record every bus message into
    record_metadata: dict[str, Any] = field(default_factory=dict)  # run options stored in the recording
    insecure: bool = False  # plain TCP, no certificates, no access control


@dataclass
class RunResult:
    exit_code: int
    failure: str | None
    processes: list[dict[str, Any]]
    wall_time_s: float
    ready_s: float | None
    recording: dict[str, Any] | None = None  # BusRecorder.close() counts when recorded


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def hub_config(endpoint: str) -> zenoh.Config:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/delay", "0")  # nothing to scout for: a router's open waits 500 ms otherwise
    conf.insert_json5("listen/endpoints", json.dumps([endpoint]))
    return conf


def open_hub(secure: tuple[Path, list[str], str] | None = None) -> tuple[zenoh.Session, str, dict[str, Path]]:
    """Open the hub on a free port (a few tries, in case another process takes the port first).

    With ``secure = (folder, robot ids, cell)`` it is a TLS router with access control: a fresh
    CA and every identity's certificate and config are written to the folder (deploy.certs) and
    returned, identity -> config file.
    """
    last: Exception | None = None
    for _ in range(5):
        port = free_port()
        try:
            if secure is None:
                endpoint = f"tcp/127.0.0.1:{port}"
                return zenoh.open(hub_config(endpoint)), endpoint, {}
            folder, robots, cell = secure
            endpoint = f"tls/localhost:{port}"
            configs = make_certs(folder, robots, cell, endpoint, router="hub")
            return zenoh.open(zenoh.Config.from_file(str(configs["hub"]))), endpoint, configs
        except Exception as exc:  # zenoh.ZError when the port was taken meanwhile
            last = exc
    raise RuntimeError(f"could not open the Zenoh hub on a free loopback port: {last}")


class _Watch:
    """Readiness and health of a run's children while it goes on."""

    def __init__(self, plan: list[ChildSpec], group: ProcessGroup, t0: float, quiet: bool) -> None:
        self.names = {(c.identity.role, c.identity.node_id): c.name for c in plan}
        self.group, self.t0, self.quiet = group, t0, quiet
        self.world = group.children[0]
        self.up: set[tuple[str, str]] = set()
        self.ready_s: float | None = None
        self._clean_exit_at: float | None = None
        self._noted: set = set()  # children whose death was logged

    def alive(self, role: str, entity: str, present: bool) -> None:
        who = (role, entity)
        if who not in self.names:
            return
        if present:
            self.up.add(who)
            if self.ready_s is None and len(self.up) == len(self.names):
                self.ready_s = time.monotonic() - self.t0
                if not self.quiet:
                    log.info("all %d processes ready after %.2f s", len(self.names), self.ready_s)
        elif self.names[who] != "world_sim" and self.world.proc.poll() is None:
            self.up.discard(who)

    def verdict(self) -> tuple[int, str | None] | None:
        """(exit code, failure) once the run is over, else None."""
        world = self.world
        if world.proc.poll() is not None:
            code = world.proc.returncode
            if code in (EXIT_REACHED, EXIT_COLLISION, EXIT_TIMEOUT):
                return code, None
            return EXIT_FAILED, f"world_sim exited with code {code}:\n{world.tail()}"
        # a child that ended cleanly saw the final tick; the world is about to exit too
        ended = [c for c in self.group.exited() if c is not world]
        for c in ended:  # the world carries on without the workcell: the robots drive on by themselves
            if c.name == "workcell_server" and c.proc.returncode != 0 and c not in self._noted:
                self._noted.add(c)
                log.warning("workcell_server (pid %d) died with exit code %d; the run goes on without it",
                            c.pid, c.proc.returncode)
        ended = [c for c in ended if c.name != "workcell_server" or c.proc.returncode == 0]
        dead = [c for c in ended if c.proc.returncode != 0]
        if ended and not dead:
            self._clean_exit_at = self._clean_exit_at or time.monotonic()
            if time.monotonic() - self._clean_exit_at > FINISH_GRACE_S:
                dead = ended
        if dead:
            c = dead[0]
            return EXIT_FAILED, f"{c.name} (pid {c.pid}) died with exit code {c.proc.returncode}:\n{c.tail()}"
        if self.ready_s is None and time.monotonic() - self.t0 > READY_TIMEOUT_S:
            missing = [self.names[w] for w in self.names if w not in self.up]
            return EXIT_FAILED, f"not ready after {READY_TIMEOUT_S:.0f} s: {', '.join(missing)}"
        return None


def _watch_liveliness(hub: zenoh.Session, cell: str, events: queue.SimpleQueue) -> zenoh.Subscriber:
    def on_alive(sample: zenoh.Sample) -> None:
        try:
            pk = parse_key(str(sample.key_expr))
        except ValueError:
            return
        events.put((pk.role, pk.entity, sample.kind == zenoh.SampleKind.PUT))

    return hub.liveliness().declare_subscriber(keys.alive_pattern(cell), on_alive, history=True)


def _supervise(opts: RunOptions, endpoint: str, configs: dict[str, Path], events: queue.SimpleQueue,
               stop: threading.Event, t0: float) -> tuple[int, str | None, list[dict[str, Any]], float | None]:
    """Start every child, wait for the end, stop every child: (exit code, failure, processes, ready_s)."""
    with ProcessGroup(opts.out / "logs") as group:
        plan = child_plan(opts.spec, opts.scenario, endpoint, opts.out, configs)
        for c in plan:
            group.start(c.name, c.module, c.argv)
        watch = _Watch(plan, group, t0, opts.quiet)
        verdict: tuple[int, str | None] | None = None
        while verdict is None:
            if stop.is_set():
                verdict = EXIT_FAILED, "interrupted"
                break
            with contextlib.suppress(queue.Empty):
                watch.alive(*events.get(timeout=POLL_S))
            verdict = watch.verdict()
        others = [c for c in group.children if c is not watch.world]
        if verdict[1] is None or watch.world.proc.poll() is not None:
            # the world ended the run (the others saw its final tick) or died (they see its liveliness
            # token go): either way they are exiting by themselves
            group.wait(others, EXIT_GRACE_S)
        group.stop(others)
        group.stop([watch.world])
        processes = [{"name": c.name, "pid": c.pid, "exit_code": c.proc.returncode} for c in group.children]
    return verdict[0], verdict[1], processes, watch.ready_s


def run(opts: RunOptions, stop: threading.Event | None = None) -> RunResult:
    """Run one scenario through all processes; never leaves a child behind."""
    stop = stop or threading.Event()
    opts.out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    if prefork.enabled():
        prefork.server()  # importing meanwhile, if this is its first run
    events: queue.SimpleQueue[tuple[str, str, bool]] = queue.SimpleQueue()
    secure = None if opts.insecure else (opts.out / "certs", [r.id for r in opts.scenario.robots], opts.spec.cell)
    hub, endpoint, configs = open_hub(secure)
    recorder: BusRecorder | None = None
    recording: dict[str, Any] | None = None
    try:
        if opts.record is not None:  # subscribed before any child starts: nothing is missed
            recorder = BusRecorder(opts.record, opts.scenario, opts.record_metadata)
            recorder.attach(hub, opts.spec.cell)
        alive_sub = _watch_liveliness(hub, opts.spec.cell, events)
        exit_code, failure, processes, ready_s = _supervise(opts, endpoint, configs, events, stop, t0)
        alive_sub.undeclare()
    finally:
        if recorder is not None:
            recording = recorder.close()
        hub.close()
    return RunResult(exit_code, failure, processes, time.monotonic() - t0, ready_s, recording)
