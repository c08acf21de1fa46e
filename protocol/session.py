"""Zenoh session set-up shared by every process: explicit endpoints, no multicast scouting.

Every process takes the same transport flags: ``--connect``, ``--listen``, ``--zenoh-config FILE``
(a json5 Zenoh config; flags given on the command line override it), ``--zenoh-mode`` and ``--cell``.

    parser = argparse.ArgumentParser(); add_transport_args(parser)
    with zenoh.open(make_config(parser.parse_args())) as session: ...
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import threading
from collections.abc import Sequence
from types import FrameType

import zenoh

from protocol.cli import name

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
DEFAULT_CELL = "cell1"


def add_transport_args(parser: argparse.ArgumentParser) -> None:
    """Add the transport flags every process shares."""
    group = parser.add_argument_group("transport (Zenoh)")
    group.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                       help="endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable)")
    group.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                       help="endpoint to listen on (repeatable)")
    group.add_argument("--zenoh-config", metavar="FILE", help="json5 Zenoh config file")
    group.add_argument("--zenoh-mode", choices=("peer", "client", "router"),
                       help="Zenoh mode (default: router if only listening, client if connecting)")
    group.add_argument("--cell", type=name, default=DEFAULT_CELL, help="workcell name in every key (default %(default)s)")


def make_config(args: argparse.Namespace) -> zenoh.Config:
    """Build a Zenoh config from the transport flags; raises ValueError naming a bad flag or file."""
    if args.zenoh_config:
        if not os.path.isfile(args.zenoh_config):
            raise ValueError(f"--zenoh-config {args.zenoh_config}: no such file")
        try:
            conf = zenoh.Config.from_file(args.zenoh_config)
        except Exception as exc:  # zenoh raises ZError with the parser's message
            raise ValueError(f"--zenoh-config {args.zenoh_config}: {exc}") from None
    else:
        conf = zenoh.Config()
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("scouting/delay", "0")  # nothing to scout for: a router's open waits 500 ms otherwise
    mode = args.zenoh_mode
    if mode is None and not args.zenoh_config:
        mode = "router" if args.listen and not args.connect else "client"
    if mode is not None:
        conf.insert_json5("mode", json.dumps(mode))
    if not args.zenoh_config and mode == "client" and not args.connect:
        args.connect = [DEFAULT_ENDPOINT]
    for flag, key, endpoints in (("--connect", "connect/endpoints", args.connect),
                                 ("--listen", "listen/endpoints", args.listen)):
        for ep in endpoints:
            if "/" not in ep:
                raise ValueError(f"{flag} {ep!r}: expected PROTOCOL/ADDRESS:PORT, e.g. {DEFAULT_ENDPOINT}")
        if endpoints:
            conf.insert_json5(key, json.dumps(list(endpoints)))
    return conf


def open_session(conf: zenoh.Config, what: str = "") -> zenoh.Session:
    """Open a session, turning Zenoh's failure into a ValueError a person can act on."""
    try:
        return zenoh.open(conf)
    except Exception as exc:
        who = f" for {what}" if what else ""
        text = str(exc).split(" at /")[0]  # drop the Rust source location
        raise ValueError(f"could not open a Zenoh session{who}: {text}; is the router (world_sim --listen, "
                         "or the deploy harness) running at the --connect endpoint?") from None


def install_stop_signals(stop: threading.Event) -> None:
    """Make SIGINT and SIGTERM set ``stop`` so the main loop ends and the session closes."""

    def _handler(signum: int, _frame: FrameType | None) -> None:
        logging.getLogger(__name__).info("received %s, stopping", signal.Signals(signum).name)
        stop.set()

    signal.signal(signal.SIGINT, _handler)
    signal.signal(signal.SIGTERM, _handler)


def setup_logging(name: str, verbose: bool = False) -> None:
    """Log to stderr with the process name in each line."""
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format=f"%(asctime)s {name}[%(process)d] %(levelname)s %(name)s: %(message)s",
    )


def endpoints_summary(endpoints: Sequence[str]) -> str:
    return ", ".join(endpoints) if endpoints else "(none)"
