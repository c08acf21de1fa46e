"""Fleet deadlocks: two robots that block each other, found and broken by having one yield.

Each robot's onboard avoidance keeps it off the others, so two robots meeting nose to nose in an
aisle (or one waiting idle in another's way) can stand off for good, each waiting for the other.
The guard watches every robot with a leg to drive: one that has come less than
``min_progress_m`` nearer its goal over ``window_s`` (standing, or dithering round the other)
with another robot within ``near_m`` is blocked. If that
other robot is docked, it will leave by itself (no action); if it is waiting (no leg, or its leg
done), it yields; if it is blocked too, the pair is a deadlock and the one of lower priority
yields (priority: a robot with a load on board first, then the one whose leg came first, then
id order). To yield is to step ``step_m`` aside, to the right of the line between the two, else
to the left, else straight back, wherever the floor leaves room (``clear``), for
``yield_s``; the step is a subgoal like any other. Every deadlock is counted. Pure logic, no bus.

    guard = DeadlockGuard(clear=lambda a, b: b)          # the node passes the layout's free reach
    yields = guard.update(t, [FleetRobot(...), ...])     # -> [Yield(robot_id, x, y, ...)]
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from workcell_server.dispatch import FleetRobot

log = logging.getLogger(__name__)
Point = tuple[float, float]


@dataclass(frozen=True)
class DeadlockConfig:
    window_s: float = 6.0  # [s] progress window
    min_progress_m: float = 0.4  # [m] a robot that came less nearer its goal in the window is blocked
    goal_slack_m: float = 0.5  # [m] not this near its goal (docking)
    near_m: float = 1.6  # [m] centre distance within which another robot is what blocks it
    step_m: float = 1.2  # [m] how far the yielding robot steps aside
    min_step_m: float = 0.6  # [m] a step shorter than this (no room) is not taken
    yield_s: float = 5.0  # [s] validity of the yield subgoal; no new deadlock for the pair meanwhile
    speed_frac: float = 0.5  # the yield's advised speed, share of top speed


@dataclass(frozen=True)
class Yield:
    robot_id: str
    x: float  # [m]
    y: float  # [m]
    advised_speed_mps: float
    valid_until_s: float  # [s]
    other_id: str  # the robot it makes way for
    deadlock: bool  # both were blocked (else the yielder was waiting in the other's way)


@dataclass
class _History:
    samples: deque = field(default_factory=deque)  # (t, x, y)
    quiet_until_s: float = -math.inf


class DeadlockGuard:
    """See the module docstring; ``clear(a, b)`` is the farthest point towards b a robot can
    reach in a straight line from a (None: none)."""

    def __init__(self, clear: Callable[[Point, Point, float], Point | None] | None = None,
                 config: DeadlockConfig | None = None) -> None:
        self.config = config or DeadlockConfig()
        self._clear = clear or (lambda a, b, r: b)
        self._hist: dict[str, _History] = {}
        self.deadlocks = 0  # both blocked: one yielded
        self.blockers = 0  # a waiting robot in a driving one's way: it made room
        self.events: list[dict] = []

    def update(self, t: float, robots: Sequence[FleetRobot]) -> list[Yield]:
        cfg = self.config
        blocked = {r.id for r in robots if self._observe(t, r)}
        out: list[Yield] = []
        busy: set[str] = set()
        for r in (r for r in robots if r.id in blocked):  # in the robots' order
            rid = r.id
            other = min((o for o in robots if o.id != rid and o.running),
                        key=lambda o: math.hypot(o.x - r.x, o.y - r.y), default=None)
            if other is None or math.hypot(other.x - r.x, other.y - r.y) > cfg.near_m or {rid, other.id} & busy:
                continue
            if other.task_state == "docking":
                continue  # it leaves when it is done
            if other.id in blocked:
                keeper, yielder = sorted((r, other), key=self._priority)
                deadlock = True
            elif other.task_state in ("none", "done"):
                yielder, keeper, deadlock = other, r, False
            else:
                continue
            if t < self._hist.setdefault(yielder.id, _History()).quiet_until_s:
                continue
            step = self._step(yielder, keeper)
            if step is None:
                continue
            busy |= {yielder.id, keeper.id}
            until = t + cfg.yield_s
            for rob in (yielder, keeper):
                h = self._hist.setdefault(rob.id, _History())
                h.quiet_until_s = until
                h.samples.clear()
            if deadlock:
                self.deadlocks += 1
            else:
                self.blockers += 1
            self.events.append({"t_s": t, "yielder": yielder.id, "for": keeper.id, "deadlock": deadlock,
                                "step": [step[0], step[1]]})
            log.info("t=%.1f s: %s %s: %s steps aside to (%.2f, %.2f)", t, "deadlock" if deadlock else "blocked by",
                     f"{r.id}/{other.id}", yielder.id, *step)
            out.append(Yield(yielder.id, step[0], step[1], cfg.speed_frac * yielder.max_speed_mps, until, keeper.id,
                             deadlock))
        return out

    def _observe(self, t: float, r: FleetRobot) -> bool:
        """Record the robot's position; whether it is driving a leg and blocked."""
        cfg = self.config
        h = self._hist.setdefault(r.id, _History())
        h.samples.append((t, r.x, r.y))
        while h.samples and h.samples[0][0] < t - cfg.window_s - 1e-9:
            h.samples.popleft()
        if not r.running or r.task_state != "driving" or t < h.quiet_until_s:
            h.samples.clear()  # the window starts when it drives (standing parked is not being blocked)
            h.samples.append((t, r.x, r.y))
            return False
        t0, x0, y0 = h.samples[0]
        if t - t0 < cfg.window_s - 1e-6:
            return False
        if r.goal is None:  # no goal known: blocked if it stayed put
            return max(math.hypot(x - r.x, y - r.y) for _, x, y in h.samples) < cfg.min_progress_m
        # no nearer to its goal: standing, or dithering round the other robot
        gx, gy = r.goal
        progress = math.hypot(gx - x0, gy - y0) - math.hypot(gx - r.x, gy - r.y)
        return progress < cfg.min_progress_m and math.hypot(gx - r.x, gy - r.y) > cfg.goal_slack_m

    @staticmethod
    def _priority(r: FleetRobot) -> tuple:
        return (r.cargo is None, r.task_id == 0, r.task_id, r.id)

    def _step(self, yielder: FleetRobot, keeper: FleetRobot) -> Point | None:
        """Where the yielder steps: right of the line from the keeper to it, left, or back."""
        cfg = self.config
        dx, dy = yielder.x - keeper.x, yielder.y - keeper.y
        n = math.hypot(dx, dy) or 1.0
        ux, uy = dx / n, dy / n  # away from the keeper
        # right of the yielder as it faces the keeper (-u): rotate -u by -90 degrees
        half = math.sqrt(0.5)
        for vx, vy in ((half * (ux - uy), half * (uy + ux)), (half * (ux + uy), half * (uy - ux)), (ux, uy)):
            goal = (yielder.x + cfg.step_m * vx, yielder.y + cfg.step_m * vy)  # aside and back, or straight back
            reach = self._clear((yielder.x, yielder.y), goal, yielder.radius_m)
            if reach is not None and math.hypot(reach[0] - yielder.x, reach[1] - yielder.y) >= cfg.min_step_m:
                return reach
        return None

    def as_dict(self) -> dict:
        return {"deadlocks": self.deadlocks, "blockers": self.blockers, "events": list(self.events)}
