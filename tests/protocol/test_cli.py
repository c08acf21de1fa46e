"""Usage errors of every command: exit 2 and one line naming the flag, not argparse's usage block."""

from __future__ import annotations

import pytest

from deploy.cli import build_parser as deploy_parser
from robot_agent.main import build_parser as agent_parser
from workcell_server.main import build_parser as workcell_parser
from world_sim.main import build_parser as world_parser

CASES = [
    (world_parser, ["table1", "--seed", "-1"], "--seed"),
    (world_parser, ["table1", "--cell", "a/b"], "--cell"),
    (world_parser, ["table1", "--command-timeout", "0"], "--command-timeout"),
    (world_parser, [], "scenario"),
    (agent_parser, ["table1", "--robot", "amr/1"], "--robot"),
    (agent_parser, ["table1", "--loss", "2"], "--loss"),
    (workcell_parser, ["table1", "--cell", "**"], "--cell"),
    (workcell_parser, ["table1", "--no-such-flag"], "--no-such-flag"),
    (deploy_parser, [], "command"),
    (deploy_parser, ["bogus"], "bogus"),
    (deploy_parser, ["run", "table1", "--speed", "nan"], "--speed"),
    (deploy_parser, ["run", "table1", "--burst", "x"], "--burst"),
    (deploy_parser, ["sweep", "table1", "--jobs", "zero"], "--jobs"),
]


@pytest.mark.parametrize(("build", "argv", "needle"), CASES, ids=[" ".join(c[1]) or "none" for c in CASES])
def test_a_bad_flag_exits_2_with_one_line_naming_it(build, argv, needle, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        build().parse_args(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and needle in lines[0] and "error" in lines[0], err


def test_help_still_prints_the_whole_usage(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        world_parser().parse_args(["--help"])
    assert exc.value.code == 0
    assert "--command-timeout" in capsys.readouterr().out
