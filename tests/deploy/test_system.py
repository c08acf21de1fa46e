"""The whole system as separate OS processes over Zenoh on loopback, through the harness."""

from __future__ import annotations

import json
import os
import re
import signal
import time
from pathlib import Path

import pytest

from tests.support import children_of, first_difference, pid_alive

pytestmark = pytest.mark.timeout(120)


def run_deploy(procs, *args: str, timeout: float = 90.0):
    p = procs.start("-m", "deploy", "run", *args)
    out, _ = p.communicate(timeout=timeout)
    return p.returncode, out


def summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def test_table1_direct_without_workcell_collides_with_obs1(procs, tmp_path) -> None:
    out = tmp_path / "run"
    code, text = run_deploy(procs, "table1", "--planner", "direct", "--no-workcell", "--no-collision-monitor",
                            "--out", str(out))
    assert code == 3, text
    s = summary(out)
    assert s["outcome"] == "collision" and s["collision_monitor"] is False
    assert (s["monitor_slow_ticks"], s["monitor_stop_ticks"]) == (0, 0)
    (col,) = s["collisions"]
    assert col["other_id"] == "obs1"
    # centres would meet at 9.8 s; contact (0.5 m apart) after the start-up acceleration is ~9.0 s
    assert 8.5 <= col["t"] <= 9.9
    assert abs(col["y"] - 2.75) < 0.3
    for field in ("scenario", "seed", "mode", "outcome", "sim_time_s", "time_to_goal_s", "path_length_m",
                  "min_clearance_m", "collisions", "interventions", "ticks", "wall_time_s", "link", "processes",
                  "lower_bound_s"):
        assert field in s, field
    assert s["lower_bound_s"] == pytest.approx(23.0)
    assert {p["name"] for p in s["processes"]} == {"world_sim", "robot_agent.amr1"}
    assert (out / "map.png").stat().st_size > 10_000
    assert "COLLISION" in text


def test_lockstep_is_deterministic_through_the_impaired_link(procs, tmp_path, monkeypatch) -> None:
    """Twice: the children forked from the fork server, then each its own interpreter (FMS_PREFORK=0)."""
    args = ("table1", "--planner", "direct", "--latency-ms", "200", "--jitter-ms", "50", "--loss", "0.1",
            "--seed", "7", "--no-map")
    a, b = tmp_path / "a", tmp_path / "b"
    code_a, text_a = run_deploy(procs, *args, "--out", str(a))
    monkeypatch.setenv("FMS_PREFORK", "0")
    code_b, text_b = run_deploy(procs, *args, "--out", str(b))
    assert code_a == code_b and code_a in (0, 3, 4), text_a + text_b
    diff = first_difference((a / "trajectory.csv").read_bytes(), (b / "trajectory.csv").read_bytes())
    assert diff is None, diff
    sa, sb = summary(a), summary(b)
    assert sa["link"] == sb["link"]
    assert sa["link"]["uplink"]["dropped"] > 0  # the link really dropped reports
    assert sa["interventions"] > 0  # and the workcell really steered


@pytest.mark.serial  # counts late commands in real time: under a loaded CI machine it failed beside other tests
def test_realtime_run_at_speed_5(procs, tmp_path) -> None:
    out = tmp_path / "rt"
    t0 = time.monotonic()
    code, text = run_deploy(procs, "table1", "--planner", "direct", "--mode", "realtime", "--speed", "5",
                            "--out", str(out), "--no-map")
    wall = time.monotonic() - t0
    assert code in (0, 3), text
    s = summary(out)
    assert s["mode"] == "realtime"
    sim = s["sim_time_s"]
    # paced by the wall clock: sim time / 5 within start-up slack, not as fast as lockstep
    assert s["sim_wall_time_s"] == pytest.approx(sim / 5, rel=0.25)
    assert wall < sim / 5 + 20
    assert s["late_commands"] < 0.2 * s["ticks"]
    assert s["late_ticks"] < 0.2 * s["ticks"]  # in summary.json too


def test_harness_leaves_no_child_when_one_is_killed(procs, tmp_path) -> None:
    out = tmp_path / "kill"
    p = procs.start("-m", "deploy", "run", "table1", "--planner", "direct", "--mode", "realtime", "--out", str(out),
                    "--no-map")
    for line in p.stdout:  # readiness is an event: the harness says so
        if "processes ready" in line:
            break
    kids = children_of(p.pid)  # the run's three processes and the fork server they were forked from
    assert sorted(m for pid in kids for m in ("world_sim", "robot_agent", "workcell_server", "deploy.prefork")
                  if f"-m {m}" in Path(f"/proc/{pid}/cmdline").read_text()) == [
        "deploy.prefork", "robot_agent", "workcell_server", "world_sim"]
    agent = next(pid for pid in kids if "robot_agent" in Path(f"/proc/{pid}/cmdline").read_text())
    os.kill(agent, signal.SIGKILL)
    rest, _ = p.communicate(timeout=30)
    assert p.returncode == 5, rest
    assert re.search(r"robot_agent\.amr1 \(pid \d+\) died", rest), rest
    assert not [pid for pid in kids if pid_alive(pid)]


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_when_the_world_is_killed_the_others_exit_by_themselves_and_the_summary_says_so(procs, tmp_path, mode) -> None:
    out = tmp_path / "world"
    p = procs.start("-m", "deploy", "run", "table1", "--mode", mode, "--out", str(out), "--no-map")
    for line in p.stdout:
        if "processes ready" in line:
            break
    kids = children_of(p.pid)
    world = next(pid for pid in kids if "world_sim" in Path(f"/proc/{pid}/cmdline").read_text())
    while not (out / "trajectory.csv").exists() or len((out / "trajectory.csv").read_text().splitlines()) < 50:
        time.sleep(0.05)  # polling a file the world writes as it goes (bounded by the test's timeout)
    os.kill(world, signal.SIGKILL)
    t0 = time.monotonic()
    rest, _ = p.communicate(timeout=30)
    assert p.returncode == 5 and time.monotonic() - t0 < 5.0, rest
    s = summary(out)
    assert s["failure"].startswith("world_sim exited with code -9"), s["failure"]
    codes = {q["name"]: q["exit_code"] for q in s["processes"]}
    assert codes["robot_agent.amr1"] == 0 and codes["workcell_server"] == 0, codes  # they left by themselves
    agent = json.loads((out / "agent-amr1.json").read_text())
    assert agent["world_gone"] is True
    assert len((out / "trajectory.csv").read_text().splitlines()) >= 50  # the trajectory up to the kill
    assert not [pid for pid in kids if pid_alive(pid)]


def test_ctrl_c_stops_every_child(procs, tmp_path) -> None:
    p = procs.start("-m", "deploy", "run", "table1", "--planner", "direct", "--mode", "realtime", "--out",
                    str(tmp_path / "int"), "--no-map")
    for line in p.stdout:
        if "processes ready" in line:
            break
    kids = children_of(p.pid)
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=20)
    assert p.returncode == 130
    assert not [pid for pid in kids if pid_alive(pid)]


def test_bad_scenario_exits_2_with_one_line(procs, tmp_path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text((Path(__file__).parents[2] / "cell/scenarios/table1.yaml").read_text()
                   .replace("max_speed: 0.3", "max_speed: 0"))
    code, text = run_deploy(procs, str(bad))
    assert code == 2
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert len(lines) == 1 and "robots[0].max_speed" in lines[0] and "bad.yaml" in lines[0], text
    code, text = run_deploy(procs, "no_such_scenario")
    assert code == 2 and "table1" in text  # lists the shipped names


def test_bad_flag_exits_2(procs) -> None:
    code, text = run_deploy(procs, "table1", "--loss", "1.5")
    assert code == 2 and "--loss" in text


def test_two_robots_through_the_processes(procs, tmp_path) -> None:
    out = tmp_path / "two"
    code, text = run_deploy(procs, "two_robots", "--out", str(out), "--no-map")
    s = summary(out)
    assert {p["name"] for p in s["processes"]} == {"world_sim", "robot_agent.amr1", "robot_agent.amr2",
                                                   "workcell_server"}
    assert set(s["robots"]) == {"amr1", "amr2"}
    assert s["robots"]["amr2"]["outcome"] == "reached", text
    # Clean link, seed 0: both reach (over an impaired link the cart can still hit amr1, README).
    assert code == 0 and s["robots"]["amr1"]["outcome"] == "reached", text
    # each robot is a moving obstacle of the other: watched (its collision index) and, for one of
    # them at least, advised round (keeping right, the other may need no advice)
    index = s["min_collision_index"]
    assert index["amr1"]["robot_id"] == "amr2" and index["amr2"]["robot_id"] == "amr1"
    causes = {k for ep in s["intervention_episodes"] for k in ep["obstacles"]}
    assert {"amr1", "amr2"} & causes
    # both robots report every tick (the workcell counts the uplink as it receives it, and it may
    # see the final tick before the two reports of the tick before it)
    assert s["link"]["uplink"]["sent"] >= 2 * (s["ticks"] - 1)


def test_inprocess_runner_matches_the_processes(procs, tmp_path) -> None:
    """deploy.inprocess wires the same node objects without Zenoh: same trajectory, byte for byte."""
    from cell.scenario import load_scenario
    from deploy.inprocess import run_inprocess
    from world_sim.recorder import write_trajectory_csv

    out = tmp_path / "p"
    code, text = run_deploy(procs, "table1", "--planner", "direct", "--latency-ms", "100", "--loss", "0.2",
                            "--seed", "3", "--no-map", "--out", str(out))
    assert code in (0, 3, 4), text
    r = run_inprocess(load_scenario("table1"), planner="direct", latency_ms=100, loss=0.2, seed=3)
    write_trajectory_csv(r.world.trajectory_rows(), tmp_path / "inproc.csv")
    diff = first_difference((tmp_path / "inproc.csv").read_bytes(), (out / "trajectory.csv").read_bytes())
    assert diff is None, diff


WALL_FIELDS = ("wall_time_s", "sim_wall_time_s", "ready_s")


def _comparable(summary: dict) -> dict:
    """summary.json without wall times and pids."""
    s = {k: v for k, v in summary.items() if k not in WALL_FIELDS}
    s["processes"] = sorted((p["name"], p["exit_code"]) for p in s["processes"])
    return s


@pytest.mark.parametrize("name", ["table1", "two_robots"])
def test_inprocess_and_processes_write_the_same_summary(procs, tmp_path, name) -> None:
    """One bus driver, one summary builder: the same run in process and through the processes
    gives the same summary.json apart from wall times and pids."""
    from cell.scenario import load_scenario
    from deploy.children import RunSpec
    from deploy.inprocess import run_spec

    out = tmp_path / "p"
    code, text = run_deploy(procs, name, "--latency-ms", "100", "--loss", "0.2", "--seed", "3", "--no-map",
                            "--out", str(out))
    assert code in (0, 3, 4), text
    spec = RunSpec(scenario_arg=name, latency_ms=100.0, loss=0.2, seed=3)
    run_spec(spec, load_scenario(name), out=tmp_path / "i")
    a, b = summary(out), summary(tmp_path / "i")
    assert _comparable(a) == _comparable(b)
    assert a["ticks"] > 100 and a["interventions"] > 0  # a real run with advice over the link
    diff = first_difference((tmp_path / "i" / "trajectory.csv").read_bytes(), (out / "trajectory.csv").read_bytes())
    assert diff is None, diff


def test_unreachable_goal_exits_2_naming_robot_and_goal(procs, tmp_path) -> None:
    import yaml

    from cell.scenario import load_scenario, scenario_to_yaml_dict

    d = scenario_to_yaml_dict(load_scenario("shop_floor"))
    goal = d["robots"][0]["goal"]
    port = next(s for s in d["stations"] if s["id"] == goal)
    x, y = port["pose"][:2]
    d["walls"].append([[x - 0.6, y - 0.6], [x + 0.6, y - 0.6], [x + 0.6, y + 0.6], [x - 0.6, y + 0.6], [x - 0.6, y - 0.6]])
    bad = tmp_path / "boxed.yaml"
    bad.write_text(yaml.safe_dump(d))
    code, text = run_deploy(procs, str(bad), "--out", str(tmp_path / "o"))
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1, text
    assert f"robot {d['robots'][0]['id']}" in lines[0] and goal in lines[0] and "no route" in lines[0]


def test_shop_floor_routes_the_robot_through_the_aisles(procs, tmp_path) -> None:
    """The workcell plans the route over the layout and the agent holds it; the map draws it."""
    out = tmp_path / "sf"
    code, text = run_deploy(procs, "shop_floor", "--out", str(out))
    assert code in (0, 3, 4), text
    s = summary(out)
    first = s["routes"][0]
    assert first["robot_id"] == "amr1" and first["version"] == 1 and len(first["waypoints"]) >= 3
    assert s["lower_bound_s"] > s["straight_lower_bound_s"]  # the straight line crosses a machine
    agent = json.loads((out / "agent-amr1.json").read_text())
    assert agent["routes_applied"] >= 1 and agent["route_ticks"] > 100
    assert (out / "map.png").stat().st_size > 10_000


@pytest.mark.parametrize(("args", "needle"), [
    (("table1", "--seed", "-1"), "--seed"),
    (("table1", "--cell", "a/b"), "--cell"),
])
def test_bad_names_and_seeds_exit_2_in_one_line(procs, args, needle) -> None:
    code, text = run_deploy(procs, *args)
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and needle in lines[0], text


def test_replay_of_a_file_that_is_not_mcap_exits_2_in_one_line(procs, tmp_path) -> None:
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"not an mcap at all")
    p = procs.start("-m", "deploy", "replay", str(bad), "--out", str(tmp_path / "r"))
    out, _ = p.communicate(timeout=60)
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert p.returncode == 2 and len(lines) == 1 and "not an MCAP file" in lines[0], out
