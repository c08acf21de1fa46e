"""Command-line pieces shared by the processes and the harness: link flags, exit codes, errors.

    add_link_args(parser); imp = link_from_args(parser.parse_args(), seed=0)
"""

from __future__ import annotations

import argparse
import math

from protocol.link import BurstLoss, LinkImpairment

EXIT_REACHED = 0
EXIT_USAGE = 2
EXIT_COLLISION = 3
EXIT_TIMEOUT = 4
EXIT_FAILED = 5


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return value


def positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def _probability(text: str) -> float:
    value = _non_negative(text)
    if value > 1:
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {text!r}")
    return value


def _burst(text: str) -> BurstLoss:
    try:
        return BurstLoss.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_link_args(parser: argparse.ArgumentParser) -> None:
    """Flags of the impaired robot-workcell link (both directions get the same parameters)."""
    group = parser.add_argument_group("wireless link impairment (robot <-> workcell)")
    group.add_argument("--latency-ms", type=_non_negative, default=0.0, help="fixed one-way latency [ms]")
    group.add_argument("--jitter-ms", type=_non_negative, default=0.0, help="std of added delay [ms], truncated at 0")
    group.add_argument("--loss", type=_probability, default=0.0, help="independent loss probability")
    group.add_argument("--burst", type=_burst, default=None, metavar="P_ENTER,P_EXIT[,LOSS_BAD]",
                       help="Gilbert-Elliott burst loss on top of --loss")


def link_from_args(args: argparse.Namespace, seed: int) -> LinkImpairment:
    return LinkImpairment(latency_ms=args.latency_ms, jitter_ms=args.jitter_ms, loss=args.loss,
                          burst=args.burst, seed=seed)


def link_argv(args: argparse.Namespace) -> list[str]:
    """The same link flags, to pass on to a child process."""
    argv = ["--latency-ms", repr(args.latency_ms), "--jitter-ms", repr(args.jitter_ms), "--loss", repr(args.loss)]
    if args.burst is not None:
        b = args.burst
        argv += ["--burst", f"{b.p_enter!r},{b.p_exit!r},{b.loss_bad!r}"]
    return argv


def transport_argv(args: argparse.Namespace) -> list[str]:
    """The transport flags, to pass on to a child process."""
    argv = ["--cell", args.cell]
    for ep in args.connect:
        argv += ["--connect", ep]
    for ep in args.listen:
        argv += ["--listen", ep]
    if args.zenoh_config:
        argv += ["--zenoh-config", args.zenoh_config]
    if args.zenoh_mode:
        argv += ["--zenoh-mode", args.zenoh_mode]
    return argv
