"""Each child's command line is built with the child's own parser, and parses back to the same options."""

from __future__ import annotations

from pathlib import Path

import pytest

from cell.scenario import load_scenario
from deploy.children import RunSpec, child_plan, run_parser
from deploy.jobs import Job, Variant
from protocol.cli import child_argv
from protocol.link import BurstLoss
from robot_agent import main as agent_main
from workcell_server import main as workcell_main
from world_sim import main as world_main

CASES = [
    (world_main.build_parser, {"scenario": "table1", "seed": 7, "speed": 2.5, "no_workcell": True,
                               "connect": ["tcp/127.0.0.1:1234"], "zenoh_mode": "client", "out": Path("/tmp/x")}),
    (agent_main.build_parser, {"scenario": "two_robots", "robot": "amr2", "planner": "direct", "seed": 0,
                               "latency_ms": 200.0, "jitter_ms": 0.1 + 0.2, "loss": 0.1,
                               "burst": BurstLoss(0.05, 0.5, 0.9), "cell": "c9", "mode": "realtime"}),
    (workcell_main.build_parser, {"seed": 3, "horizon": 5, "strategy": "vo", "c_threshold": 4.25,
                                  "monitor_only": True, "vo_margin": 0.3}),
    (run_parser, {"scenario": "u_trap", "planner": "direct", "no_workcell": True, "seed": 2, "quiet": True,
                  "no_map": True, "record": Path("/tmp/r.mcap"), "loss": 0.3}),
]


@pytest.mark.parametrize(("make", "values"), CASES, ids=["world", "agent", "workcell", "deploy-run"])
def test_child_argv_parses_back_to_the_same_options(make, values) -> None:
    parser = make()
    args = vars(parser.parse_args(child_argv(parser, **values)))
    assert {k: args[k] for k in values} == values
    defaults = vars(parser.parse_args(child_argv(parser, **{k: v for k, v in values.items()
                                                            if k == "scenario"})))
    assert {k: v for k, v in args.items() if k not in values} == {k: v for k, v in defaults.items()
                                                                    if k not in values}


def test_child_argv_refuses_a_name_the_parser_lacks() -> None:
    with pytest.raises(ValueError, match="no option no_such_flag"):
        child_argv(world_main.build_parser(), scenario="table1", no_such_flag=1)


def test_child_plan_gives_every_child_the_run_spec() -> None:
    scenario = load_scenario("two_robots")
    spec = RunSpec(scenario_arg="two_robots", planner="direct", seed=4, latency_ms=150.0, loss=0.2,
                   workcell_strategy="vo", horizon=3)
    plan = child_plan(spec, scenario, "tcp/127.0.0.1:9", Path("/tmp/run"))
    assert [c.name for c in plan] == ["world_sim", "robot_agent.amr1", "robot_agent.amr2", "workcell_server"]
    assert [c.identity.name for c in plan] == ["world", "agent.amr1", "agent.amr2", "workcell"]
    world, agent, _, wc = (c.args() for c in plan)
    assert (world.seed, world.no_workcell, world.connect) == (4, False, ["tcp/127.0.0.1:9"])
    assert (agent.robot, agent.planner, agent.latency_ms, agent.loss) == ("amr1", "direct", 150.0, 0.2)
    assert (wc.strategy, wc.horizon, wc.seed, wc.out) == ("vo", 3, 4, Path("/tmp/run"))
    no_wc = child_plan(RunSpec(scenario_arg="two_robots", workcell=False), scenario, None, None)
    assert [c.name for c in no_wc] == ["world_sim", "robot_agent.amr1", "robot_agent.amr2"]
    assert no_wc[0].args().no_workcell and no_wc[0].args().seed is None


def test_a_sweep_job_runs_deploy_run_with_its_parameters(tmp_path) -> None:
    job = Job("u_trap", "u_trap", Variant("fuzzy+vo", "fuzzy", "vo"), 200.0, 0.1, 3, 60.0)
    argv = job.argv(tmp_path, "bus.mcap", maps=False)
    assert argv[1:4] == ["-m", "deploy", "run"]
    args = run_parser().parse_args(argv[4:])
    assert (args.scenario, args.planner, args.workcell_strategy, args.seed) == ("u_trap", "fuzzy", "vo", 3)
    assert (args.latency_ms, args.loss, args.no_workcell, args.no_map) == (200.0, 0.1, False, True)
    assert args.record == tmp_path / "bus.mcap" and args.out == tmp_path and args.quiet
