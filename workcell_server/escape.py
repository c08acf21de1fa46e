"""Escape search: a time-expanded grid search for when no way along the route is free.

The space-time planner samples ways *along* the robot's route (an offset, a speed). Where every
one of them meets a vehicle (a cart overtaking in a narrow aisle with a head-on one coming, an
AGV turning into the robot's aisle), the way out is often off the route: back into the bay it
came from, into a side aisle, round the far side of an intersection. This search floods the
robot's reachable set forward in time over a local grid of the floor, in configuration space
(walls and machines grown by the robot's radius and wall margin, every vehicle a disc of both
radii, the clearance margin, and its growing uncertainty, at its predicted position), as the
oracle (``cell.oracle``) does for a whole run, but with the robot's own limits: at most its top
speed, at most what it can reach from its current speed with its acceleration, waiting allowed.
Of the cells still free at the horizon (and free for ``hold_s`` more if it waits there) it picks
the one nearest the goal along the floor (a geodesic distance field, one per goal, cached), and
walks the flood back to a path: the robot's positions at the planner's steps.

Why a grid flood: it is exact reachability up to the grid, whatever the vehicles do, and costs a
few numpy boolean operations per step on a window of the floor (a couple of milliseconds); the
sampler stays the first choice because it keeps to the route and is cheaper.

    escape = EscapeSearch(layout.obstacles, bounds, radius_m=0.25)
    way = escape.plan(x, y, v, goal, v_max, accel, t, fut_x, fut_y, reach_m, t_out)  # (len(t_out), 2) or None
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from shapely.geometry.base import BaseGeometry

from cell.oracle import grow_reach

__all__ = ["WALL_SLACK_M", "EscapeSearch"]

CELL_M = 0.1  # [m] grid cell
MAX_CELLS = 2_000_000  # a larger floor gets no escape search
GOAL_FIELDS = 16  # distance fields kept (one per goal)
WALL_SLACK_M = 0.01  # [m] a robot inside its wall margin may come this much closer still
_MOVES = np.array([(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)])


class EscapeSearch:
    """The escape search over one floor for robots of one radius (see the module)."""

    def __init__(self, obstacles: BaseGeometry, bounds: Sequence[float], radius_m: float,
                 wall_margin_m: float = 0.15, cell_m: float = CELL_M, hold_s: float = 1.0) -> None:
        x0, y0, x1, y1 = (float(b) for b in bounds)
        nx, ny = int(math.ceil((x1 - x0) / cell_m)) + 1, int(math.ceil((y1 - y0) / cell_m)) + 1
        self.ok = nx * ny <= MAX_CELLS and not obstacles.is_empty
        self.cell, self.x0, self.y0, self.shape = cell_m, x0, y0, (nx, ny)
        self.radius_m, self.wall_margin_m, self.hold_s = radius_m, wall_margin_m, hold_s
        self._obstacles = obstacles
        self._clear: np.ndarray | None = None  # (nx, ny) [m] distance of each cell centre to the layout
        self._fields: OrderedDict[tuple[int, int], np.ndarray] = OrderedDict()

    # ------------------------------------------------------------------ static grid

    @property
    def clear(self) -> np.ndarray:
        """(nx, ny) [m] each cell centre's distance to the walls and machines (computed once)."""
        if self._clear is None:
            xs = self.x0 + self.cell * np.arange(self.shape[0])
            ys = self.y0 + self.cell * np.arange(self.shape[1])
            gx, gy = np.meshgrid(xs, ys, indexing="ij")
            self._clear = shapely.distance(self._obstacles, shapely.points(gx.ravel(), gy.ravel())).reshape(self.shape)
        return self._clear

    def index(self, x: float, y: float) -> tuple[int, int]:
        i = int(round((x - self.x0) / self.cell))
        j = int(round((y - self.y0) / self.cell))
        return min(max(i, 0), self.shape[0] - 1), min(max(j, 0), self.shape[1] - 1)

    def goal_field(self, goal: Sequence[float]) -> np.ndarray:
        """(nx, ny) [m] distance to ``goal`` along the free floor (inf where cut off), cached."""
        key = self.index(*goal)
        field = self._fields.get(key)
        if field is not None:
            self._fields.move_to_end(key)
            return field
        free = self.clear > self.radius_m
        free[key] = True
        nx, ny = self.shape
        ids = np.arange(nx * ny).reshape(nx, ny)
        rows, cols, w = [], [], []
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):  # each edge once, both ways below
            sa = (slice(0, nx - di), slice(max(0, -dj), ny - max(0, dj)))
            sb = (slice(di, nx), slice(max(0, dj), ny + min(0, dj)))
            both = free[sa] & free[sb]
            ia, ib = ids[sa][both], ids[sb][both]
            rows += [ia, ib]
            cols += [ib, ia]
            w.append(np.full(2 * ia.size, self.cell * math.hypot(di, dj)))
        graph = coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), shape=(nx * ny,) * 2)
        field = dijkstra(graph.tocsr(), indices=int(ids[key])).reshape(nx, ny)
        self._fields[key] = field
        if len(self._fields) > GOAL_FIELDS:
            self._fields.popitem(last=False)
        return field

    # ------------------------------------------------------------------ search

    def plan(self, x: float, y: float, v: float, goal: Sequence[float], v_max: float, accel: float,
             t: np.ndarray, fut_x: np.ndarray, fut_y: np.ndarray, reach_m: np.ndarray,
             t_out: np.ndarray) -> np.ndarray | None:
        """The robot's positions (len(t_out), 2) at times ``t_out`` [s from now] on the best escape,
        or None when no cell is free at the horizon (or there is no grid).

        Args:
            x, y, v: the robot's position [m] and speed [m/s] now.
            goal: where it is going [m]; v_max, accel: its top speed and acceleration limit.
            t: (N,) [s from now, increasing, from 0] the times of the predictions.
            fut_x, fut_y: (V, N) every vehicle's predicted position at ``t``.
            reach_m: (V, N) [m] centre distance that counts as contact (radii + margins).
            t_out: the times of the answer; the search runs to ``t_out[-1]``.
        """
        if not self.ok or v_max <= 0.0 or len(t_out) < 1:
            return None
        h, horizon = self.cell, float(t_out[-1])
        dt = h / v_max  # one cell per step at the top speed
        n = max(int(math.floor(horizon / dt + 1e-9)), 1)
        n_hold = int(math.ceil(self.hold_s / dt))
        tau = dt * np.arange(n + n_hold + 1)  # grid step times [s], from 0
        half = v_max * horizon + 2 * h
        i0, j0 = self.index(x - half, y - half)
        i1, j1 = self.index(x + half, y + half)
        si, sj = slice(i0, i1 + 1), slice(j0, j1 + 1)
        xs = self.x0 + h * np.arange(i0, i1 + 1)
        ys = self.y0 + h * np.arange(j0, j1 + 1)
        here = float(shapely.distance(self._obstacles, shapely.Point(x, y)))
        keep = max(min(self.radius_m + self.wall_margin_m, here - WALL_SLACK_M), self.radius_m - h / 2)
        static = self.clear[si, sj] > keep
        i, j = self.index(x, y)
        start = (i - i0, j - j0)
        static[start] = True  # where it is now is where it is
        d_start = np.hypot(xs[:, None] - x, ys[None, :] - y)
        reach_all = np.array([_max_distance(tk, v, v_max, accel) for tk in tau]) + h
        # every vehicle at every grid step (held at its last prediction beyond it)
        vx = np.array([np.interp(tau, t, f) for f in fut_x]).reshape(-1, len(tau))
        vy = np.array([np.interp(tau, t, f) for f in fut_y]).reshape(-1, len(tau))
        vr = np.array([np.interp(tau, t, r) for r in reach_m]).reshape(-1, len(tau)) + h / 2

        def free(k: int) -> np.ndarray:
            mask = static & (d_start <= reach_all[k])
            if len(vx):
                dx = xs[None, :, None] - vx[:, k, None, None]
                dy = ys[None, None, :] - vy[:, k, None, None]
                mask &= (dx * dx + dy * dy > (vr[:, k] ** 2)[:, None, None]).all(axis=0)
            return mask

        reach = np.zeros((n + 1, *static.shape), dtype=bool)
        reach[0][start] = free(0)[start]
        if not reach[0].any():
            return None
        for k in range(1, n + 1):
            reach[k] = grow_reach(reach[k - 1], diagonal=bool(k % 2)) & free(k)
            if not reach[k].any():
                return None
        ends = reach[n].copy()
        for k in range(n + 1, n + n_hold + 1):  # it must be able to wait there a little longer
            ends &= free(k)
        score = np.where(ends, self.goal_field(goal)[si, sj], np.inf)
        if not np.isfinite(score).any():
            return None
        e = np.unravel_index(int(np.argmin(score)), score.shape)
        cells = _walk_back(reach, (int(e[0]), int(e[1])))
        px, py = xs[cells[:, 0]], ys[cells[:, 1]]
        px[0], py[0] = x, y
        return np.stack([np.interp(t_out, tau[:n + 1], px), np.interp(t_out, tau[:n + 1], py)], axis=-1)


def _max_distance(t_s: float, v: float, v_max: float, accel: float) -> float:
    """[m] the farthest the robot gets in ``t_s`` from speed ``v`` with its acceleration and top speed."""
    if not accel > 0.0 or not math.isfinite(accel):
        return v_max * t_s
    v = min(max(v, 0.0), v_max)
    t_up = (v_max - v) / accel
    if t_s <= t_up:
        return v * t_s + 0.5 * accel * t_s * t_s
    return v * t_up + 0.5 * accel * t_up * t_up + v_max * (t_s - t_up)


def _walk_back(reach: np.ndarray, end: tuple[int, int]) -> np.ndarray:
    """(n+1, 2) window cells of a path through ``reach`` (n+1, W, H) ending at ``end``: from the
    end back, each step keeps to the cell it is in when it can (so the path moves early and
    then waits), else keeps its last direction, else any neighbour the flood came from."""
    n = reach.shape[0] - 1
    cells = np.zeros((n + 1, 2), dtype=int)
    cells[n] = end
    last = (0, 0)
    for k in range(n, 0, -1):
        i, j = cells[k]
        moves = [tuple(m) for m in (_MOVES if k % 2 else _MOVES[:5])]  # step k grew 8-neighbours when k is odd
        for di, dj in [(0, 0), last, *moves]:
            a, b = i - di, j - dj
            if (di, dj) in moves and 0 <= a < reach.shape[1] and 0 <= b < reach.shape[2] and reach[k - 1, a, b]:
                cells[k - 1] = (a, b)
                last = (di, dj)
                break
        else:  # cannot happen: every reached cell was grown from one
            raise AssertionError("escape flood has a cell with no parent")
    return cells
