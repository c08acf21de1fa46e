"""The simulated world as a bus node: publishes every robot's state and sonar scan, the Tick and
the moving obstacles' tracks; steps when it has what the mode requires.

Lockstep: tick k+1 is simulated once the command of every robot for tick k is here and (unless
there is no workcell) the workcell's TickDone k-1, so the same scenario, seed and flags give the
same trajectory. The workcell's decision of tick k runs while the world steps: its advice is first
used by the agents at tick k+1, and they wait for TickDone k themselves, so the world does not need
to. The world starts once the liveliness token of every expected process is up, and stops
with an error if one of them goes away mid-run. Real time: it steps every dt/speed seconds of wall
time; a robot whose command for the last tick is missing keeps its previous one (counted late).

    node = WorldNode(WorldNodeConfig(cell="cell1"), World(load_scenario("table1"), seed=0))
    outputs = node.start(now)   # waits for readiness, then frame 0

A frame is, in this order: each robot's state and scan, the Tick (the agents can start), then the
obstacles' tracks in one ObstacleTracks message (the workcell waits for every track of the tick).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from protocol import keys
from protocol.messages import (
    MAX_TRACKS,
    Message,
    ObstacleTracks,
    RobotState,
    SonarScan,
    Tick,
    TickDone,
    VelocityCommand,
)
from world_sim.world import Command, World

log = logging.getLogger(__name__)
FRAME_RESEND_S = 1.0  # [s] lockstep: a frame no command came for this long is sent again
# [s] lockstep: the host runs on_timer at least every IDLE_WAKEUP_S (0.1 s); a gap this long between
# two runs means the world itself did not run (stopped, or starved of CPU), and that time is
# nobody's silence: a workcell's TickDone waiting in the socket is read before it is judged
OWN_STOP_S = 1.0


@dataclass(frozen=True)
class WorldNodeConfig:
    cell: str
    mode: str = "lockstep"  # 'lockstep' | 'realtime'
    speed: float = 1.0  # real-time factor (realtime mode)
    workcell: bool = True  # expect a workcell (lockstep waits for its TickDone)
    stall_timeout_s: float = 30.0  # [s] wall time without progress in lockstep -> failure
    command_timeout_s: float = 0.3  # [s] real time: a robot without a fresh command this long is stopped
    workcell_timeout_s: float = 2.0  # [s] a workcell silent this long is left out until it is back


class WorldNode:
    """Node logic of world_sim; see the module docstring."""

    identity = keys.WORLD
    sender = keys.WORLD.name
    watch_liveliness = True  # the world starts when every expected process is up

    def __init__(self, config: WorldNodeConfig, world: World, wall: Callable[[], float] = time.time) -> None:
        self.config = config
        self._wall = wall  # stamps t_wall of what it sends
        self.world = world
        self.scenario = world.scenario
        self.robot_ids = tuple(r.id for r in self.scenario.robots)
        self.obstacle_ids = tuple(o.id for o in self.scenario.obstacles)
        c = config.cell
        self._k_state = {r: keys.robot_key(c, r, "state") for r in self.robot_ids}
        self._k_sonar = {r: keys.robot_key(c, r, "sonar") for r in self.robot_ids}
        self._k_cmd = {keys.robot_key(c, r, "cmd"): r for r in self.robot_ids}
        self._k_tracks = keys.sim_key(c, "tracks")
        self._k_tick = keys.sim_key(c, "tick")
        self._k_done = keys.sim_key(c, "tick_done")
        self.expected = {keys.agent_identity(r) for r in self.robot_ids}
        if config.workcell:
            self.expected.add(keys.WORKCELL)
        self._present: set[keys.Identity] = set()
        self.started = False
        self.done = False
        self.failure: str | None = None
        self._seq = 0
        self._commands: dict[str, VelocityCommand] = {}  # latest command per robot
        self._last: dict[str, Command] = {r: Command(0.0, 0.0) for r in self.robot_ids}
        self._workcell_done = -1
        self._workcell_live = config.workcell  # False while the workcell is gone or frozen
        self._last_done_wall: float | None = None  # real time: clock time of the newest TickDone
        self._workcell_since = 0  # first tick whose TickDone is expected (after a rejoin: the next one)
        self._waiting_since: float | None = None  # clock time since the workcell's TickDone of the last tick is due
        self.workcell_degraded: list[dict[str, Any]] = []  # intervals it was left out
        self.late_commands = 0
        self.late_ticks = 0  # real time: ticks stepped more than a period after they were due
        self.refused = 0  # messages refused as impossible (a TickDone from the future)
        self.frames_resent = 0  # lockstep frames sent again because no command came for them
        self._last_frame: list[tuple[str, Message]] = []
        self._resent_at = -math.inf
        self.command_timeouts = 0  # robots stopped because their commands stopped (real time)
        self._cmd_at: dict[str, float] = {}  # robot id -> clock time of its last fresh command
        self.t_wall_start: float | None = None
        self.t_wall_first_tick: float | None = None
        self._next_step_wall: float | None = None
        self._last_progress = 0.0  # [s] clock time of the last step (set by start)
        self._last_timer = 0.0  # [s] clock time on_timer last ran (set by start)
        self.stopped_s = 0.0  # [s] lockstep: time the world itself did not run (OWN_STOP_S)

    def patterns(self) -> list[str]:
        return [keys.robot_pattern(self.config.cell, "*", "cmd"), self._k_done]

    # -- node interface ---------------------------------------------------------------------
    def start(self, now: float) -> list[tuple[str, Message]]:
        self.t_wall_start = now
        self._last_progress = self._last_timer = now
        return self._maybe_begin(now)

    def on_alive(self, role: str, node_id: str, present: bool, now: float) -> list[tuple[str, Message]]:
        who = keys.Identity(role, node_id)
        if who not in self.expected:
            return []
        if present:
            self._present.add(who)
            log.info("%s %s is up (%d/%d)", role, node_id, len(self._present), len(self.expected))
            if who == keys.WORKCELL and self.started:
                self._workcell_back("its liveliness token is back")
            return self._maybe_begin(now)
        self._present.discard(who)
        if not self.started or self.done:
            return []
        if who == keys.WORKCELL:  # the robots go on with their onboard planners
            self._workcell_lost("went away")
            return self._resume_without_workcell(now) if self.config.mode == "lockstep" else []
        self._fail(f"{role} {node_id} went away at t={self.world.t:.1f} s")
        return []

    def on_message(self, key: str, msg: Message, now: float) -> list[tuple[str, Message]]:
        if isinstance(msg, VelocityCommand):
            robot = self._k_cmd.get(key)
            if robot is None or msg.robot_id != robot:
                return []
            if msg.tick > self.world.tick:  # no agent can act on a tick the world has not sent
                self.refused += 1
                log.warning("command of %s for tick %d from the future (world at tick %d) refused", robot, msg.tick,
                            self.world.tick)
                return []
            if msg.tick == self.world.tick:
                self._commands[robot] = msg
        elif isinstance(msg, TickDone) and key == self._k_done:
            if msg.tick > self.world.tick:  # no workcell can be done with a tick the world has not sent
                self.refused += 1
                log.warning("TickDone %d from the future (world at tick %d) refused", msg.tick, self.world.tick)
                return []
            self._workcell_done = max(self._workcell_done, msg.tick)
            self._last_done_wall = now
            if not self._workcell_live and self.config.workcell and keys.WORKCELL in self._present and (
                    self.config.mode != "lockstep" or msg.tick >= self.world.tick - 1):
                # lockstep: only once it has caught up; while it works off the ticks it slept
                # through, waiting for it would stall the run (and leave it out a second time)
                self._workcell_back("it answers again")
        else:
            return []
        if self.config.mode == "lockstep":
            return self._try_step_lockstep(now)
        return []

    def on_timer(self, now: float) -> list[tuple[str, Message]]:
        gap, self._last_timer = now - self._last_timer, now
        if not self.started or self.done:
            return []
        if self.config.mode == "lockstep" and gap > OWN_STOP_S:
            self._did_not_run(gap)
            return []
        if self.config.mode == "realtime":
            if self._next_step_wall is not None and now >= self._next_step_wall:
                return self._step_realtime(now)
        elif self._waiting_since is not None and now - self._waiting_since > self.config.workcell_timeout_s:
            self._workcell_lost(f"silent for {now - self._waiting_since:.1f} s")
            return self._resume_without_workcell(now)
        elif now - self._last_progress > self.config.stall_timeout_s:
            self._fail(f"lockstep stalled at tick {self.world.tick}: waiting for {', '.join(self._waiting_for())}")
        elif self._frame_lost(now):
            # an agent that came up as the first frame went out can miss it (its subscription not
            # yet known where the frame was routed): the same frame again; agent and workcell
            # act on a tick once, so a copy changes nothing for one that had it
            self._resent_at = now
            self.frames_resent += 1
            log.warning("no command of %s for tick %d after %.1f s: its frame is sent again",
                        ", ".join(self._missing_commands(self.world.tick)), self.world.tick, now - self._last_progress)
            return list(self._last_frame)
        return []

    def _did_not_run(self, gap: float) -> None:
        """Lockstep: the world itself was stopped for ``gap`` s; every wait it judges moves on by
        as much, so a stop of the world alone changes nothing (the trajectory is the same)."""
        log.warning("the world did not run for %.1f s: the others' silence is counted without it", gap)
        self.stopped_s += gap
        self._last_progress += gap
        self._resent_at += gap
        if self._waiting_since is not None:
            self._waiting_since += gap

    def _frame_lost(self, now: float) -> bool:
        """Lockstep: only commands are missing, and none came for FRAME_RESEND_S since the frame
        (or since it was last sent again)."""
        k = self.world.tick
        return (bool(self._last_frame) and not self._needs_workcell(k - 1) and bool(self._missing_commands(k))
                and now - max(self._last_progress, self._resent_at) > FRAME_RESEND_S)

    def next_wakeup(self) -> float | None:
        if self.config.mode == "realtime" and self.started and not self.done:
            return self._next_step_wall
        return None

    # -- logic ------------------------------------------------------------------------------
    def _needs_workcell(self, k: int) -> bool:
        """Lockstep still lacks the workcell's TickDone k (the agents wait for it before tick k+1)."""
        return self._workcell_live and k >= self._workcell_since and self._workcell_done < k

    def _resume_without_workcell(self, now: float) -> list[tuple[str, Message]]:
        """Lockstep, the workcell just left out: the agents may be waiting for its TickDone of the
        last tick, so the Tick is sent again saying there is no workcell, and the world steps if it can."""
        if not self.started or self.done:
            return []
        w = self.world
        resent = [(self._k_tick, self._tick_message(w.t, w.tick, self._wall(), final=False))]
        return resent + self._try_step_lockstep(now)

    def _workcell_lost(self, why: str) -> None:
        if not self._workcell_live:
            return
        self._workcell_live = False
        self._waiting_since = None
        t = self.world.t
        log.warning("t=%.1f s: the workcell %s; the robots go on with their onboard planners", t, why)
        self.workcell_degraded.append({"t_start_s": t, "t_end_s": None, "why": why})

    def _workcell_back(self, why: str) -> None:
        if self._workcell_live or not self.config.workcell:
            return
        self._workcell_live = True
        self._workcell_since = self.world.tick + 1  # it has not seen the frame of this tick
        t = self.world.t
        log.info("t=%.1f s: the workcell rejoins (%s); it advises from tick %d", t, why, self._workcell_since)
        if self.workcell_degraded and self.workcell_degraded[-1]["t_end_s"] is None:
            self.workcell_degraded[-1]["t_end_s"] = t

    def _fail(self, why: str) -> None:
        log.error("%s", why)
        self.failure = why
        self.done = True

    def _missing_commands(self, k: int) -> list[str]:
        """The robots whose command for tick k is not here yet."""
        return [r for r in self.robot_ids if self._commands.get(r) is None or self._commands[r].tick != k]

    def _waiting_for(self) -> list[str]:
        k = self.world.tick
        out = [f"command of {r}" for r in self._missing_commands(k)]
        if self._needs_workcell(k - 1):
            out.append("workcell TickDone")
        return out

    def _maybe_begin(self, now: float) -> list[tuple[str, Message]]:
        if self.started or not self.expected <= self._present:
            return []
        self.started = True
        self.t_wall_first_tick = now
        self._last_progress = now
        log.info("all %d processes up: starting %s in %s mode", len(self.expected), self.scenario.name, self.config.mode)
        if self.config.mode == "realtime":
            self._next_step_wall = now + self.scenario.dt_s / self.config.speed
        return self._frame(final=False)

    def _next_seq(self) -> int:
        self._seq += 1
        return self._seq

    def _frame(self, final: bool) -> list[tuple[str, Message]]:
        w = self.world
        t, k, wall = w.t, w.tick, self._wall()
        out: list[tuple[str, Message]] = []
        states = w.robot_states()
        for rid in self.robot_ids:
            s = states[rid]
            out.append((self._k_state[rid], RobotState(
                sender=self.sender, seq=self._next_seq(), t_sim=t, t_wall=wall, robot_id=rid, tick=k,
                x=s.x, y=s.y, theta=s.theta, v=s.v, omega=s.omega, status=s.status, cargo=s.cargo,
                last_delivered=s.last_delivered, dock_s=s.dock_s)))
            out.append((self._k_sonar[rid], SonarScan(
                sender=self.sender, seq=self._next_seq(), t_sim=t, t_wall=wall, robot_id=rid, tick=k,
                ranges=tuple(float(r) for r in w.sonar(rid)))))
        out.append((self._k_tick, self._tick_message(t, k, wall, final)))
        obstacles = w.obstacle_states()
        for i in range(0, len(obstacles), MAX_TRACKS):  # one message per tick (per MAX_TRACKS of them)
            part = obstacles[i:i + MAX_TRACKS]
            out.append((self._k_tracks, ObstacleTracks(
                sender=self.sender, seq=self._next_seq(), t_sim=t, t_wall=wall, tick=k,
                ids=tuple(o.id for o in part), x=tuple(o.x for o in part), y=tuple(o.y for o in part),
                vx=tuple(o.vx for o in part), vy=tuple(o.vy for o in part), radius=tuple(o.radius for o in part))))
        self._last_frame = out
        return out

    def _tick_message(self, t: float, k: int, wall: float, final: bool) -> Tick:
        return Tick(sender=self.sender, seq=self._next_seq(), t_sim=t, t_wall=wall, tick=k, dt_s=self.scenario.dt_s,
                    mode=self.config.mode, robots=self.robot_ids, obstacles=self.obstacle_ids,
                    workcell=self._workcell_live, workcell_since=self._workcell_since, final=final)

    def _apply(self, k: int, now: float) -> list[tuple[str, Message]]:
        commands: dict[str, Command] = {}
        for rid in self.robot_ids:
            msg = self._commands.get(rid)
            if msg is not None and msg.tick == k:
                commands[rid] = Command(msg.v, msg.omega, msg.subgoal, msg.job, msg.dock)
                self._cmd_at[rid] = now
            else:
                self.late_commands += 1
                prev = self._last[rid]
                if now - self._cmd_at.get(rid, now) > self.config.command_timeout_s:
                    self.command_timeouts += prev.v_mps > 0.0  # counted once per stop
                    prev = Command(0.0, 0.0, job=prev.job)  # fail safe: no commands, no motion
                commands[rid] = Command(prev.v_mps, prev.omega_radps, None, prev.job, prev.dock)
        self._last = commands
        for ev in self.world.step(commands):
            other = "" if not ev.other_id else f" {ev.other_id}" if ev.kind in ("loaded", "delivered") else f" with {ev.other_id}"
            log.info("t=%.1f s: %s %s%s at (%.2f, %.2f)", ev.t, ev.robot_id, ev.kind, other, ev.x, ev.y)
        if self.world.done:
            self.done = True
            return self._frame(final=True)
        return self._frame(final=False)

    def _try_step_lockstep(self, now: float) -> list[tuple[str, Message]]:
        if not self.started or self.done:
            return []
        k = self.world.tick
        if self._needs_workcell(k - 1):  # the agents cannot have acted on tick k without it
            self._waiting_since = self._waiting_since if self._waiting_since is not None else now
            return []
        self._waiting_since = None
        if self._missing_commands(k):
            return []
        self._last_progress = now
        out = self._apply(k, now)
        if self._needs_workcell(k):  # its decision of tick k runs now: due before tick k+1 can be
            self._waiting_since = now
        return out

    def _step_realtime(self, now: float) -> list[tuple[str, Message]]:
        assert self._next_step_wall is not None
        if self._last_done_wall is None:
            self._last_done_wall = now  # the workcell's silence counts from the first tick
        elif self._workcell_live and self.config.workcell and now - self._last_done_wall > self.config.workcell_timeout_s:
            # a frozen workcell: the robots go on with their onboard planners (it rejoins when it answers)
            self._workcell_lost(f"silent for {now - self._last_done_wall:.1f} s")
        period = self.scenario.dt_s / self.config.speed
        self._next_step_wall += period
        if self._next_step_wall < now:  # fell behind: do not try to catch up in a burst
            self.late_ticks += 1
            self._next_step_wall = now + period
        return self._apply(self.world.tick, now)

    def stats(self, now: float) -> dict[str, Any]:
        start = self.t_wall_first_tick
        return {
            "mode": self.config.mode,
            "ticks": self.world.tick,
            "late_commands": self.late_commands,
            "late_ticks": self.late_ticks,
            "command_timeouts": self.command_timeouts,
            "refused": self.refused,
            "frames_resent": self.frames_resent,
            "stopped_s": round(self.stopped_s, 3),
            "workcell_degraded": self.workcell_degraded,
            "wall_time_s": (now - start) if start is not None else 0.0,
            "failure": self.failure,
        }
