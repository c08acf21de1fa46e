"""The agent's legs of work: a task sets its goal, it docks at the station, the world's word ends
the leg, and it waits where it stopped; a task far off the floor is refused."""

from __future__ import annotations

from protocol import keys
from protocol.messages import RobotReport, RobotState, SonarScan, Task, Tick, VelocityCommand
from robot_agent.direct import DirectPlanner
from robot_agent.node import AgentConfig, AgentNode
from tests.robot_agent.test_node import CELL, LIMITS, first


def production_node() -> AgentNode:
    cfg = AgentConfig(cell=CELL, robot=LIMITS, bounds=(0.0, 0.0, 10.0, 10.0), production=True, goal_tolerance_m=0.15)
    return AgentNode(cfg, DirectPlanner())


def step(n: AgentNode, k: int, x: float, y: float, cargo: str | None = None, delivered: str | None = None):
    t = k * 0.1
    out = n.on_message(keys.robot_key(CELL, "amr1", "state"), RobotState(
        sender="world", t_sim=t, robot_id="amr1", tick=k, x=x, y=y, theta=0.0, v=0.0, omega=0.0, cargo=cargo,
        last_delivered=delivered), 0.0)
    out += n.on_message(keys.robot_key(CELL, "amr1", "sonar"),
                        SonarScan(sender="world", t_sim=t, robot_id="amr1", tick=k, ranges=(5.0,) * 16), 0.0)
    out += n.on_message(keys.sim_key(CELL, "tick"),
                        Tick(sender="world", t_sim=t, tick=k, dt_s=0.1, robots=("amr1",), workcell=False), 0.0)
    return first(out, RobotReport), first(out, VelocityCommand)


def task(n: AgentNode, k: int, task_id: int, kind: str, x: float, y: float, job: str | None = "j1") -> None:
    n.on_message(keys.robot_key(CELL, "amr1", "task"), Task(
        sender="workcell", t_sim=k * 0.1, tick=k, robot_id="amr1", task_id=task_id, kind=kind, x=x, y=y,
        job_id=job if kind != "park" else None, station="s1" if kind != "park" else None, dwell_s=2.0), 0.0)


def test_a_pickup_leg_drives_docks_and_ends_on_the_worlds_word() -> None:
    n = production_node()
    report, cmd = step(n, 0, 1.0, 1.0)
    assert (report.goal, report.task_state, cmd.v, cmd.job) == ((1.0, 1.0), "none", 0.0, None)  # waits where it is
    task(n, 0, 1, "pickup", 5.0, 1.0)
    report, cmd = step(n, 1, 1.0, 1.0)
    assert (report.goal, report.task_id, report.task_state) == ((5.0, 1.0), 1, "driving")
    assert cmd.v > 0 and cmd.job == "j1" and not cmd.dock
    report, cmd = step(n, 2, 4.95, 1.0)  # at the station: docked, standing still
    assert report.task_state == "docking" and (cmd.v, cmd.omega, cmd.dock, cmd.job) == (0.0, 0.0, True, "j1")
    report, cmd = step(n, 3, 4.95, 1.0, cargo="j1")  # the world loaded it
    assert report.task_state == "done" and report.cargo == "j1" and cmd.job == "j1" and not cmd.dock
    assert cmd.v == 0.0 and n.counters.legs_done == 1  # it waits there for its dropoff
    task(n, 3, 2, "dropoff", 8.0, 5.0)
    report, cmd = step(n, 4, 4.95, 1.0, cargo="j1")
    assert report.goal == (8.0, 5.0) and report.task_state == "driving"
    report, cmd = step(n, 5, 8.0, 5.05, delivered="j1")  # unloaded: done, nothing on board, no job
    assert report.task_state == "done" and cmd.job is None and n.counters.tasks_applied == 2


def test_an_old_or_far_off_task_is_not_taken() -> None:
    n = production_node()
    task(n, 0, 5, "park", 2.0, 2.0)
    step(n, 0, 1.0, 1.0)
    task(n, 1, 4, "pickup", 5.0, 5.0)  # an older task id: ignored
    task(n, 1, 6, "pickup", 500.0, 5.0)  # far outside the floor: refused
    report, _ = step(n, 1, 1.0, 1.0)
    assert (report.task_id, report.goal) == (5, (2.0, 2.0)) and n.counters.refused == 1
