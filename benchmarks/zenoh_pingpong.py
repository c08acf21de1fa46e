"""Raw Zenoh round trip between two processes: a ``pong`` that echoes and a ``ping`` that times.

Helper of ``bench_lockstep.py`` (which starts both as children); runnable on its own. Both sides
use callback subscribers, explicit endpoints and multicast scouting off. The pong declares its
subscriber and publisher first and then a liveliness token; the ping waits for that token, then
for a first echoed message, warms up and times ``--count`` round trips of a ``--size``-byte
payload whose first 8 bytes carry a sequence number, so a late echo is never mistaken for the
current one. The ping prints one JSON line with the round trips [us].

Pong variants: ``callback`` echoes inside the Zenoh callback (the raw round trip); ``queue``
hands the sample to the main thread through a ``queue.SimpleQueue`` and publishes from there, as
``protocol.runtime.run_node`` does, which isolates the cost of that thread hop.

    python benchmarks/zenoh_pingpong.py pong --listen tcp/127.0.0.1:7448 --zenoh-mode peer &
    python benchmarks/zenoh_pingpong.py ping --connect tcp/127.0.0.1:7448 --zenoh-mode peer
"""

from __future__ import annotations

import argparse
import contextlib
import json
import queue
import signal
import statistics
import struct
import sys
import threading
import time

import zenoh

PING_KEY = "bench/rtt/ping"
PONG_KEY = "bench/rtt/pong"
ALIVE_KEY = "bench/rtt/alive/pong"
READY_TIMEOUT_S = 20.0  # [s] the pong's token and a first echo must arrive by then
ECHO_TIMEOUT_S = 2.0  # [s] one round trip longer than this is a failure
SEQ = struct.Struct("<Q")  # sequence number at the start of every payload


def make_config(mode: str, connect: list[str], listen: list[str]) -> zenoh.Config:
    """Zenoh config with explicit endpoints and multicast scouting off."""
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("scouting/multicast/enabled", "false")
    if connect:
        conf.insert_json5("connect/endpoints", json.dumps(connect))
    if listen:
        conf.insert_json5("listen/endpoints", json.dumps(listen))
    return conf


def pong(conf: zenoh.Config, variant: str, express: bool, stop: threading.Event) -> None:
    """Echo every ping until ``stop`` is set."""
    with zenoh.open(conf) as session:
        pub = session.declare_publisher(PONG_KEY, express=express)
        if variant == "callback":
            sub = session.declare_subscriber(PING_KEY, lambda s: pub.put(s.payload.to_bytes()))
        else:
            inbox: queue.SimpleQueue[bytes] = queue.SimpleQueue()
            sub = session.declare_subscriber(PING_KEY, lambda s: inbox.put(s.payload.to_bytes()))
        token = session.liveliness().declare_token(ALIVE_KEY)
        while not stop.is_set():
            if variant == "callback":
                stop.wait(0.1)
                continue
            with contextlib.suppress(queue.Empty):
                pub.put(inbox.get(timeout=0.1))
        token.undeclare()
        sub.undeclare()
        pub.undeclare()


def ping(conf: zenoh.Config, count: int, warmup: int, size: int, express: bool) -> list[float]:
    """Round trips [s] of ``count`` pings after ``warmup`` untimed ones."""
    if size < SEQ.size:
        raise ValueError(f"--size {size}: must be >= {SEQ.size} bytes (the sequence number)")
    with zenoh.open(conf) as session:
        up = threading.Event()
        alive = session.liveliness().declare_subscriber(
            ALIVE_KEY, lambda s: up.set() if s.kind == zenoh.SampleKind.PUT else None, history=True)
        echoes: queue.SimpleQueue[bytes] = queue.SimpleQueue()
        sub = session.declare_subscriber(PONG_KEY, lambda s: echoes.put(s.payload.to_bytes()))
        pub = session.declare_publisher(PING_KEY, express=express)
        if not up.wait(READY_TIMEOUT_S):
            raise RuntimeError(f"no pong liveliness token on {ALIVE_KEY} after {READY_TIMEOUT_S:.0f} s")
        padding = bytes(size - SEQ.size)
        seq = 0

        def round_trip(timeout_s: float) -> float | None:
            nonlocal seq
            seq += 1
            payload = SEQ.pack(seq) + padding
            t0 = time.perf_counter()
            pub.put(payload)
            deadline = t0 + timeout_s
            while True:
                try:
                    got = echoes.get(timeout=max(0.0, deadline - time.perf_counter()))
                except queue.Empty:
                    return None
                if SEQ.unpack_from(got)[0] == seq:
                    return time.perf_counter() - t0

        # the token can overtake the route of the pong's subscriber: retry until a first echo
        deadline = time.monotonic() + READY_TIMEOUT_S
        while round_trip(0.2) is None:
            if time.monotonic() > deadline:
                raise RuntimeError(f"pong token seen but no echo after {READY_TIMEOUT_S:.0f} s")
        for _ in range(warmup):
            round_trip(ECHO_TIMEOUT_S)
        rtts = []
        for i in range(count):
            rtt = round_trip(ECHO_TIMEOUT_S)
            if rtt is None:
                raise RuntimeError(f"round trip {i + 1}/{count} timed out after {ECHO_TIMEOUT_S} s")
            rtts.append(rtt)
        pub.undeclare()
        sub.undeclare()
        alive.undeclare()
    return rtts


def summarize(rtts: list[float]) -> dict[str, float]:
    """Median, mean and percentiles [us] of round trips [s]."""
    us = sorted(1e6 * r for r in rtts)
    q = statistics.quantiles(us, n=100)
    return {"n": len(us), "median_us": statistics.median(us), "mean_us": statistics.fmean(us),
            "p10_us": q[9], "p90_us": q[89], "p99_us": q[98], "min_us": us[0]}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description="Zenoh ping/pong between two processes.")
    p.add_argument("role", choices=("ping", "pong"))
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT")
    p.add_argument("--zenoh-mode", choices=("peer", "client"), default="client")
    p.add_argument("--count", type=int, default=2000, help="timed round trips")
    p.add_argument("--warmup", type=int, default=200, help="untimed round trips first")
    p.add_argument("--size", type=int, default=64, help="[bytes] payload size")
    p.add_argument("--variant", choices=("callback", "queue"), default="callback",
                   help="pong: echo in the callback or from the main thread via a queue")
    p.add_argument("--express", action="store_true", help="publish with express=True (no batching)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if not (args.connect or args.listen):
        print("zenoh_pingpong: give --connect or --listen (explicit endpoints only)", file=sys.stderr)
        return 2
    conf = make_config(args.zenoh_mode, args.connect, args.listen)
    if args.role == "pong":
        stop = threading.Event()
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, lambda *_: stop.set())
        pong(conf, args.variant, args.express, stop)
        return 0
    try:
        rtts = ping(conf, args.count, args.warmup, args.size, args.express)
    except (RuntimeError, ValueError) as exc:
        print(f"zenoh_pingpong: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(summarize(rtts)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
