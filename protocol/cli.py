"""Command-line pieces shared by the processes and the harness: link flags, exit codes, errors.

    add_link_args(parser); imp = link_from_args(parser.parse_args(), seed=0)
"""

from __future__ import annotations

import argparse
import math
import re

from protocol.clock import MAX_SPEED
from protocol.link import BurstLoss, LinkImpairment

EXIT_REACHED = 0
EXIT_USAGE = 2
EXIT_COLLISION = 3
EXIT_TIMEOUT = 4
EXIT_FAILED = 5
NAME_RE = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")  # what a key chunk may hold (protocol.keys)


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line: what is wrong, then exit 2.

    argparse prints its whole usage block before the error; a user who typed one bad flag
    wants the one line that names it. ``--help`` still prints everything. Sub-parsers made
    with ``add_subparsers`` are of this class too.
    """

    def error(self, message: str):  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see --help)\n")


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


def speed(text: str) -> float:
    """argparse type: a real-time factor, > 0 and at most MAX_SPEED (the nodes' clock checks assume it)."""
    value = positive(text)
    if value > MAX_SPEED:
        raise argparse.ArgumentTypeError(f"must be at most {MAX_SPEED:g} (times real time), got {text!r}")
    return value


MAX_SEED = 2**63 - 1


def seed(text: str) -> int:
    """argparse type: a seed, an integer in [0, 2^63)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be in [0, 2^63), got {text!r}")
    return value


def name(text: str) -> str:
    """argparse type: a name that goes into bus keys (cell, robot id): [A-Za-z0-9_.-]+."""
    if not NAME_RE.match(text):
        raise argparse.ArgumentTypeError(f"{text!r} must be 1-64 of A-Z a-z 0-9 _ . - (no '/', '*', '$' or spaces)")
    return text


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



def child_argv(parser: argparse.ArgumentParser, **values: object) -> list[str]:
    """The command line on which ``parser`` fills ``values`` and leaves the rest at its defaults.

    The parent that starts a child process builds the child's options with the child's own
    parser: keys are the parser's ``dest`` names (an unknown one is a ``ValueError``), values as
    the parser produces them (numbers, paths, lists for repeatable flags, ``None``, booleans
    for ``store_true`` flags). Positionals come first, in the parser's order.

        argv = child_argv(build_parser(), scenario="table1", seed=3, no_workcell=True)
    """
    actions = {a.dest: a for a in parser._actions if a.dest != argparse.SUPPRESS and a.dest != "help"}
    unknown = sorted(set(values) - set(actions))
    if unknown:
        raise ValueError(f"{parser.prog}: no option {', '.join(unknown)}")
    positional: list[str] = []
    optional: list[str] = []
    for dest, action in actions.items():
        if dest not in values:
            continue
        value = values[dest]
        if not action.option_strings:
            positional.append(_argv_text(value))
            continue
        if value == action.default or value is None:
            continue
        flag = max(action.option_strings, key=len)
        if isinstance(action, argparse._StoreTrueAction):
            optional += [flag] if value else []
        elif isinstance(action, argparse._AppendAction):
            for item in value:  # type: ignore[attr-defined]
                optional += [flag, _argv_text(item)]
        else:
            optional += [flag, _argv_text(value)]
    return positional + optional


def _argv_text(value: object) -> str:
    if isinstance(value, float):
        return repr(value)  # round-trips exactly
    if isinstance(value, BurstLoss):
        return f"{value.p_enter!r},{value.p_exit!r},{value.loss_bad!r}"
    return str(value)
