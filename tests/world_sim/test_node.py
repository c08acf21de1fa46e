"""WorldNode logic fed with events, no middleware: readiness, lockstep gating, failure on loss."""

from __future__ import annotations

from cell.scenario import load_scenario
from protocol import keys
from protocol.messages import ObstacleTracks, RobotState, SonarScan, Tick, TickDone, VelocityCommand
from protocol.runtime import IDLE_WAKEUP_S
from world_sim.node import WorldNode, WorldNodeConfig
from world_sim.world import World

CELL = "c"


def make(workcell: bool = True) -> WorldNode:
    return WorldNode(WorldNodeConfig(cell=CELL, workcell=workcell), World(load_scenario("table1"), seed=0))


def tick_of(outputs) -> Tick:
    return next(m for _, m in outputs if isinstance(m, Tick))


def idle(n: WorldNode, t0: float, t1: float) -> list:
    """The world's timer from ``t0`` (exclusive) to ``t1``, every IDLE_WAKEUP_S as its host runs
    it (a longer gap is the world itself stopped); every output."""
    steps = round((t1 - t0) / IDLE_WAKEUP_S)
    return [o for i in range(1, steps + 1) for o in n.on_timer(round(t0 + i * IDLE_WAKEUP_S, 9))]


def cmd(k: int) -> VelocityCommand:
    return VelocityCommand(sender="agent.amr1", t_sim=k * 0.1, robot_id="amr1", tick=k, v=0.3, omega=0.0)


def test_waits_for_every_process_then_sends_frame_in_order() -> None:
    n = make()
    assert n.start(0.0) == []
    assert n.on_alive("agent", "amr1", True, 0.0) == []
    out = n.on_alive("workcell", "workcell", True, 0.0)
    kinds = [type(m) for _, m in out]
    assert kinds == [RobotState, SonarScan, Tick, ObstacleTracks]  # the tick's four obstacles in one
    assert out[3][1].ids == ("obs1", "obs2", "obs3", "obs4")
    tick = out[2][1]
    assert tick.tick == 0 and tick.robots == ("amr1",) and tick.workcell


def test_steps_on_the_command_and_the_tick_done_of_the_tick_before() -> None:
    n = make()
    n.start(0.0)
    n.on_alive("agent", "amr1", True, 0.0)
    n.on_alive("workcell", "workcell", True, 0.0)
    # tick 0: no TickDone is due yet (the workcell decides tick 0 while the world steps)
    assert tick_of(n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(0), 0.0)).tick == 1
    # tick 1: the command alone is not enough, TickDone 0 is due (the agents wait for it too)
    assert n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(1), 0.0) == []
    out = n.on_message(keys.sim_key(CELL, "tick_done"), TickDone(sender="workcell", tick=0), 0.0)
    assert tick_of(out).tick == 2
    # a command for a wrong tick is ignored
    assert n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(1), 0.0) == []
    assert n.world.tick == 2


def test_no_workcell_steps_on_commands_alone() -> None:
    n = make(workcell=False)
    n.start(0.0)
    n.on_alive("agent", "amr1", True, 0.0)
    out = n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(0), 0.0)
    assert tick_of(out).tick == 1


def test_process_going_away_mid_run_fails_the_run() -> None:
    n = make()
    n.start(0.0)
    n.on_alive("agent", "amr1", True, 0.0)
    n.on_alive("workcell", "workcell", True, 0.0)
    n.on_alive("agent", "amr1", False, 1.0)
    assert n.done and "agent amr1 went away" in (n.failure or "")


def test_lockstep_stall_is_reported_with_what_is_missing() -> None:
    n = make()
    n.start(0.0)
    n.on_alive("agent", "amr1", True, 0.0)
    n.on_alive("workcell", "workcell", True, 0.0)
    n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(0), 0.0)
    n.on_message(keys.sim_key(CELL, "tick_done"), TickDone(sender="workcell", tick=0), 0.0)
    idle(n, 0.0, 31.0)  # tick 1: nothing came
    assert n.done and "command of amr1" in (n.failure or "") and "workcell TickDone" not in (n.failure or "")


def test_run_ends_with_final_tick() -> None:
    n = make(workcell=False)
    n.start(0.0)
    out = n.on_alive("agent", "amr1", True, 0.0)
    k = 0
    while not n.done:
        out = n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(k), 0.0)
        k += 1
    assert tick_of(out).final and n.world.summary()["outcome"] == "collision"


def test_realtime_stops_a_robot_whose_commands_stop() -> None:
    n = WorldNode(WorldNodeConfig(cell=CELL, mode="realtime", workcell=False, command_timeout_s=0.3),
                  World(load_scenario("table1"), seed=0))
    n.start(0.0)
    n.on_alive("agent", "amr1", True, 0.0)
    now = 0.0
    for k in range(5):  # fresh commands every tick: it drives
        n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(k), now)
        now += 0.1
        n.on_timer(now)
    moving = n.world.robot_states()["amr1"].v
    for _ in range(10):  # the agent goes silent for 1 s of wall time (0.3 s, then braking at 0.5 m/s^2)
        now += 0.1
        n.on_timer(now)
    assert moving > 0.0 and n.world.robot_states()["amr1"].v == 0.0
    assert n.command_timeouts == 1 and n.stats(now)["command_timeouts"] == 1


def test_the_command_timeout_is_a_flag() -> None:
    from world_sim import main as world_main

    args = world_main.build_parser().parse_args(["table1", "--mode", "realtime", "--command-timeout", "0.5"])
    assert world_main.build_node(args).config.command_timeout_s == 0.5
    assert world_main.build_node(world_main.build_parser().parse_args(["table1"])).config.command_timeout_s == 0.3


def _running(workcell: bool = True) -> WorldNode:
    n = WorldNode(WorldNodeConfig(cell=CELL, workcell=workcell, workcell_timeout_s=2.0),
                  World(load_scenario("table1"), seed=0))
    n.start(0.0)
    n.on_alive("agent", "amr1", True, 0.0)
    n.on_alive("workcell", "workcell", True, 0.0)
    return n


def _done(k: int) -> TickDone:
    return TickDone(sender="workcell", t_sim=k * 0.1, tick=k)


def test_a_silent_workcell_is_left_out_and_rejoins_caught_up_from_the_next_tick() -> None:
    n = _running()
    assert tick_of(n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(0), 1.0)).tick == 1  # TickDone 0 now due
    assert idle(n, 0.0, 2.5) == []  # 1.5 s: still waiting (the agent waits for it as well)
    out = idle(n, 2.5, 3.1)  # 2.1 s silent: left out; tick 1 is sent again, saying so, for the waiting agents
    assert tick_of(out).tick == 1 and not tick_of(out).workcell and n.world.tick == 1
    assert n.workcell_degraded == [{"t_start_s": 0.1, "t_end_s": None, "why": "silent for 2.1 s"}]
    out = n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(1), 3.15)  # the agent acts alone: the world steps
    assert tick_of(out).tick == 2 and not tick_of(out).workcell
    n.on_message(keys.sim_key(CELL, "tick_done"), _done(0), 3.2)  # it answers again, still a tick behind:
    assert n.workcell_degraded[0]["t_end_s"] is None  # left out while it works off what it missed
    n.on_message(keys.sim_key(CELL, "tick_done"), _done(1), 3.25)  # caught up: it rejoins
    assert n.workcell_degraded[0]["t_end_s"] == 0.2
    out = n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(2), 3.3)  # tick 2: nothing due of it yet
    t3 = tick_of(out)
    assert t3.tick == 3 and t3.workcell and t3.workcell_since == 3
    out = n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(3), 3.4)  # tick 3 decided from tick 3 on
    assert tick_of(out).tick == 4
    assert n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(4), 3.5) == []  # TickDone 3 due


def test_a_stop_of_the_world_itself_is_nobodys_silence() -> None:
    # a SIGSTOP of the world while TickDone 0 is due: the TickDone waits in its socket, and the
    # first timer after the stop must not call the workcell silent (lockstep stays deterministic)
    n = _running()
    n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(0), 1.0)
    assert idle(n, 0.0, 1.5) == [] and n.on_timer(6.5) == []  # stopped 5 s
    assert n.workcell_degraded == [] and n.stats(6.5)["stopped_s"] == 5.0
    n.on_message(keys.sim_key(CELL, "tick_done"), _done(0), 6.51)
    out = n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(1), 6.52)
    assert tick_of(out).tick == 2 and tick_of(out).workcell
    # a silence still counts while the world runs: 0.5 s before the stop and 1.6 s after it
    m = _running()
    m.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(0), 1.0)
    assert idle(m, 0.0, 1.5) == [] and m.on_timer(6.5) == [] and idle(m, 6.5, 8.0) == []
    assert not tick_of(m.on_timer(8.1)).workcell and m.workcell_degraded[0]["why"] == "silent for 2.1 s"


def test_a_workcell_that_goes_away_leaves_the_robots_to_themselves() -> None:
    n = _running()
    n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(0), 1.0)
    out = n.on_alive("workcell", "workcell", False, 1.1)  # tick 1 again, for agents waiting for TickDone 0
    assert not n.done and tick_of(out).tick == 1 and not tick_of(out).workcell
    assert tick_of(n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(1), 1.15)).tick == 2
    assert n.workcell_degraded[0]["why"] == "went away"
    n.on_alive("agent", "amr1", False, 1.2)  # an agent going away still ends the run
    assert n.done and "agent amr1 went away" in (n.failure or "")


def test_a_tick_done_from_the_future_is_refused() -> None:
    n = _running()
    n.on_message(keys.sim_key(CELL, "tick_done"), _done(10**9), 1.0)  # would stop it ever waiting again
    assert n.refused == 1
    n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(0), 1.0)
    assert n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(1), 1.0) == []  # still waits for TickDone 0
    assert tick_of(n.on_message(keys.sim_key(CELL, "tick_done"), _done(0), 1.1)).tick == 2


def test_a_command_from_the_future_is_refused_and_counted() -> None:
    n = _running()
    assert n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(10**6), 1.0) == [] and n.refused == 1
    out = n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(0), 1.0)  # the real one still steps the world
    assert tick_of(out).tick == 1 and n.refused == 1


def test_a_frame_no_command_came_for_is_sent_again() -> None:
    # an agent up as the first frame went out can miss it: after FRAME_RESEND_S the same frame
    # again, once per period, until the command comes; not while the workcell is awaited
    n = make()
    first = n.start(0.0) + n.on_alive("agent", "amr1", True, 0.0) + n.on_alive("workcell", "workcell", True, 0.0)
    assert tick_of(first).tick == 0
    assert n.on_timer(0.5) == []
    again = n.on_timer(1.2)
    assert [m for _, m in again] == [m for _, m in first if m.tick == 0] and n.frames_resent == 1
    assert n.on_timer(1.5) == [] and len(n.on_timer(2.3)) == len(again) and n.frames_resent == 2
    assert tick_of(n.on_message(keys.robot_key(CELL, "amr1", "cmd"), cmd(0), 2.4)).tick == 1
    assert idle(n, 2.3, 4.0) == []  # now it waits for the workcell's TickDone 0, not a lost frame
    assert n.stats(4.0)["frames_resent"] == 2
