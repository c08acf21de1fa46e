"""How good could it be: a relaxed full-knowledge search for a collision-free way to the goal.

The oracle knows the true future of every moving obstacle (their motion is closed-form in time,
``cell.motion``) and lets the robot move like a disc at up to its top speed in any direction, or
wait, with no acceleration limit, no heading and no sensing. It floods the robot's reachable set
forward in time on a grid of the floor, in configuration space (the robot is a point, every wall
and machine grown by the robot's radius, every obstacle a disc of both radii), and returns the
first time the goal tolerance is reached. If the flood never reaches the goal within the
scenario's duration, no robot, however well driven, could have: a collision in that scene is
*unavoidable*; otherwise it is *avoidable*.

Relaxations, each in the robot's favour so "no way" is a safe verdict:
- a grid cell is free when its centre clears every boundary by more than ``-cell/2`` (the robot
  may be anywhere in it), and contact is checked at the grid's time steps only;
- the reachable set grows by one cell per step alternating 4- and 8-neighbours, an octagon whose
  speed is at most 12 % above the top speed in any direction;
- other robots are left out (they could make way), sensors and the link are perfect.

Why a grid flood: it is exact reachability up to the grid, the same cost whatever the vehicles
do (patrols, loops, people), and a few numpy boolean operations per step: about a second for a
shop floor.

    result = oracle(load_scenario("shop_floor"))
    result.way, result.t_s                  # True, 41.3
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cell.motion import obstacle_states
from cell.scenario import RobotSpec, Scenario, scenario_bounds

__all__ = ["OracleResult", "grow_reach", "oracle", "oracle_robot"]

CELL_M = 0.05  # [m] default grid cell
MAX_CELLS = 4_000_000  # a larger floor is refused (ValueError): a coarser cell is needed
MARGIN_M = 1.0  # [m] grid beyond the scenario's bounding box


@dataclass(frozen=True)
class OracleResult:
    """The oracle's verdict for one robot.

    ``way``: a collision-free way to the goal exists within the duration; ``t_s`` its earliest
    arrival [s] (None without one); ``reason``: ``"reached"``, ``"trapped"`` (every way collides
    by ``trapped_at_s``), ``"too_slow"`` (still free but not there by the end) or
    ``"blocked_start"`` (the start itself touches something).
    """

    robot_id: str
    way: bool
    t_s: float | None
    reason: str
    trapped_at_s: float | None
    cell_m: float
    step_s: float


def oracle(scenario: Scenario, cell_m: float = CELL_M) -> list[OracleResult]:
    """The oracle's verdict for every robot of ``scenario``, each on its own (see the module)."""
    return [oracle_robot(scenario, r, cell_m) for r in scenario.robots]


class _Grid:
    """Cell centres of the floor and the static free space of one robot."""

    def __init__(self, scenario: Scenario, radius_m: float, cell_m: float) -> None:
        x0, y0, x1, y1 = scenario_bounds(scenario)
        x0, y0, x1, y1 = x0 - MARGIN_M, y0 - MARGIN_M, x1 + MARGIN_M, y1 + MARGIN_M
        nx, ny = int(math.ceil((x1 - x0) / cell_m)) + 1, int(math.ceil((y1 - y0) / cell_m)) + 1
        if nx * ny > MAX_CELLS:
            raise ValueError(f"oracle: the floor is {nx} x {ny} cells of {cell_m} m (at most {MAX_CELLS:,}); "
                             "use a coarser cell")
        self.cell = cell_m
        self.x0, self.y0 = x0, y0
        self.xs = x0 + cell_m * np.arange(nx)  # (nx,) cell centres [m]
        self.ys = y0 + cell_m * np.arange(ny)  # (ny,)
        self.free = np.ones((nx, ny), dtype=bool)
        self._block_walls(scenario.wall_segments(), radius_m - cell_m / 2.0)

    def index(self, x: float, y: float) -> tuple[int, int]:
        i = int(round((x - self.x0) / self.cell))
        j = int(round((y - self.y0) / self.cell))
        return min(max(i, 0), len(self.xs) - 1), min(max(j, 0), len(self.ys) - 1)

    def window(self, xlo: float, ylo: float, xhi: float, yhi: float) -> tuple[slice, slice]:
        """Index slices of the cells whose centres may lie inside the box."""
        i0 = max(int(math.floor((xlo - self.x0) / self.cell)), 0)
        j0 = max(int(math.floor((ylo - self.y0) / self.cell)), 0)
        i1 = min(int(math.ceil((xhi - self.x0) / self.cell)) + 1, len(self.xs))
        j1 = min(int(math.ceil((yhi - self.y0) / self.cell)) + 1, len(self.ys))
        return slice(i0, max(i0, i1)), slice(j0, max(j0, j1))

    def _block_walls(self, segments: np.ndarray, reach_m: float) -> None:
        """Cells within ``reach_m`` of a wall segment are not free (touching counts)."""
        if reach_m <= 0.0:
            return
        for x1, y1, x2, y2 in segments:
            si, sj = self.window(min(x1, x2) - reach_m, min(y1, y2) - reach_m,
                                 max(x1, x2) + reach_m, max(y1, y2) + reach_m)
            px = self.xs[si][:, None] - x1
            py = self.ys[sj][None, :] - y1
            ex, ey = x2 - x1, y2 - y1
            len_sq = ex * ex + ey * ey
            u = np.clip((px * ex + py * ey) / len_sq, 0.0, 1.0) if len_sq > 0.0 else np.zeros_like(px * py)
            dx, dy = px - u * ex, py - u * ey
            self.free[si, sj] &= dx * dx + dy * dy > reach_m * reach_m

    def block_discs(self, mask: np.ndarray, centres: np.ndarray, reach_m: np.ndarray) -> None:
        """Clear ``mask`` inside each disc (centre (2,), radius [m]); touching counts."""
        for (cx, cy), r in zip(centres, reach_m, strict=True):
            if r <= 0.0:
                continue
            si, sj = self.window(cx - r, cy - r, cx + r, cy + r)
            dx = self.xs[si][:, None] - cx
            dy = self.ys[sj][None, :] - cy
            mask[si, sj] &= dx * dx + dy * dy > r * r


def grow_reach(reach: np.ndarray, diagonal: bool) -> np.ndarray:
    """``reach`` grown by one cell (staying put included): 4-neighbours, or 8 when ``diagonal``."""
    out = reach.copy()
    out[1:, :] |= reach[:-1, :]
    out[:-1, :] |= reach[1:, :]
    out[:, 1:] |= reach[:, :-1]
    out[:, :-1] |= reach[:, 1:]
    if diagonal:
        out[1:, 1:] |= reach[:-1, :-1]
        out[1:, :-1] |= reach[:-1, 1:]
        out[:-1, 1:] |= reach[1:, :-1]
        out[:-1, :-1] |= reach[1:, 1:]
    return out


def oracle_robot(scenario: Scenario, robot: RobotSpec, cell_m: float = CELL_M) -> OracleResult:
    """Earliest collision-free arrival of ``robot`` at its goal, others robots left out."""
    if not cell_m > 0.0:
        raise ValueError(f"oracle: cell_m must be > 0, got {cell_m}")
    if not robot.max_speed_mps > 0.0:
        return OracleResult(robot.id, False, None, "too_slow", None, cell_m, math.inf)
    grid = _Grid(scenario, robot.radius_m, cell_m)
    step_s = cell_m / robot.max_speed_mps  # one cell per step at the top speed
    obstacles = scenario.obstacles
    reach_m = np.array([robot.radius_m + o.radius_m for o in obstacles]) - cell_m / 2.0
    gx, gy = robot.goal
    tol = scenario.goal_tolerance_m + cell_m / 2.0
    gi, gj = grid.window(gx - tol, gy - tol, gx + tol, gy + tol)
    goal = np.zeros_like(grid.free)
    goal[gi, gj] = ((grid.xs[gi][:, None] - gx) ** 2 + (grid.ys[gj][None, :] - gy) ** 2) <= tol * tol

    def free_at(t_s: float) -> np.ndarray:
        if not obstacles:
            return grid.free
        mask = grid.free.copy()
        grid.block_discs(mask, obstacle_states(obstacles, t_s)[:, :2], reach_m)
        return mask

    reach = np.zeros_like(grid.free)
    reach[grid.index(*robot.start)] = True
    reach &= free_at(0.0)
    if not reach.any():
        return OracleResult(robot.id, False, None, "blocked_start", 0.0, cell_m, step_s)
    n_steps = int(math.floor(scenario.duration_s / step_s + 1e-9))
    for k in range(1, n_steps + 1):
        if (reach & goal).any():
            return OracleResult(robot.id, True, (k - 1) * step_s, "reached", None, cell_m, step_s)
        reach = grow_reach(reach, diagonal=bool(k % 2)) & free_at(k * step_s)
        if not reach.any():
            return OracleResult(robot.id, False, None, "trapped", k * step_s, cell_m, step_s)
    if (reach & goal).any():
        return OracleResult(robot.id, True, n_steps * step_s, "reached", None, cell_m, step_s)
    return OracleResult(robot.id, False, None, "too_slow", None, cell_m, step_s)
