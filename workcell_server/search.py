"""Vectorized control search of the workcell planner (Section III of the paper).

For T triggered robots, K candidate controls (forward speed x turn rate reachable within one
control period) and M movers, every candidate is held for ``horizon`` periods and scored with
the collision index. Shapes: robots (T,), candidates (T, K), mover tracks (A, N) for N horizon
steps, indices (T, M) -> (T, K, M). No Python loop over candidates or movers.

    v_c, w_c = candidate_controls(v, v_max, a_max, w_max, dt_s=0.1, n_speed=11, n_turn=21)
    result = search_controls(robots, v_c, w_c, tracks, c_now, target, self_idx, params)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.geometry import arc_pose
from workcell_server.collision_index import collision_index_xy

C_FLOOR_S = 1e-3  # [s] C below this is treated as this in relative costs (no division by 0)
DV_EPS_MPS = 1e-9  # [m/s] float slack in the least-speed-change comparison
PRUNE_MARGIN_S = 1e-6  # [s] slack of the exact mover-pruning bound
COST_TIE_EPS = 1e-9  # scores this close to the best count as tied
TIE_CANDIDATES = 4  # at most this many tied candidates go to the tie-break


@dataclass(frozen=True)
class SearchParams:
    """Scalars the search needs (taken from WorkcellConfig and dt)."""

    dt_s: float  # [s] control period
    horizon: int  # periods each candidate is held
    reduce_min: bool  # True: min of C over steps 1..N; False: C at step N
    c_threshold_s: float  # [s] C_t
    c_cap_s: float  # [s] cap for inf
    speed_change_tol_mps: float  # [m/s]
    prune: bool = True  # drop movers that provably cannot reach C < C_t (exact)


@dataclass(frozen=True)
class RobotArrays:
    """Extrapolated state of the robots being searched, each (T,)."""

    x: np.ndarray  # [m]
    y: np.ndarray  # [m]
    theta: np.ndarray  # [rad]
    v: np.ndarray  # [m/s]


@dataclass(frozen=True)
class Tracks:
    """Positions and velocities of all A agents at steps 1..N, each (A, N)."""

    x0: np.ndarray  # (A,) [m] positions now (step 0)
    y0: np.ndarray  # (A,) [m]
    x: np.ndarray  # [m]
    y: np.ndarray  # [m]
    vx: np.ndarray  # [m/s]
    vy: np.ndarray  # [m/s]
    speed: np.ndarray  # (A,) [m/s] constant speed of each agent


@dataclass(frozen=True)
class SearchResult:
    """Chosen control per searched robot, each (T,) unless noted."""

    index: np.ndarray  # chosen candidate column
    v_mps: np.ndarray
    omega_radps: np.ndarray
    cost: np.ndarray
    fallback: np.ndarray  # bool: no candidate raised C_i; max C_i(t+1) taken instead
    c_next: np.ndarray  # (T, A) raw C_j(t+1) under the chosen control (reduced over steps)
    x_next: np.ndarray  # [m] position after one period under the chosen control
    y_next: np.ndarray
    theta_next: np.ndarray  # [rad]


def candidate_controls(
    v_mps: np.ndarray,
    max_speed_mps: np.ndarray,
    max_accel_mps2: np.ndarray,
    max_turn_radps: np.ndarray,
    dt_s: float,
    n_speed: int,
    n_turn: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Grid of controls reachable within one period, flattened speed-major.

    Args:
        v_mps, max_speed_mps, max_turn_radps: (T,) current speed and limits.
        max_accel_mps2: (T,) acceleration limit; NaN means unlimited (full speed range).
        dt_s: control period [s]; n_speed, n_turn: grid sizes.

    Returns:
        (v_c, w_c), each (T, n_speed * n_turn).
    """
    v_now = np.clip(v_mps, 0.0, max_speed_mps)
    dv = np.where(np.isnan(max_accel_mps2), np.inf, max_accel_mps2 * dt_s)
    lo = np.maximum(0.0, v_now - dv)
    hi = np.minimum(max_speed_mps, v_now + dv)
    if n_speed == 1:
        speeds = v_now[:, None]
    else:
        frac = np.linspace(0.0, 1.0, n_speed)
        speeds = lo[:, None] + (hi - lo)[:, None] * frac[None, :]
    turn_frac = np.linspace(-1.0, 1.0, n_turn) if n_turn > 1 else np.zeros(1)
    turns = max_turn_radps[:, None] * turn_frac[None, :]
    t = v_mps.shape[0]
    v_c = np.repeat(speeds, n_turn, axis=1).reshape(t, -1)
    w_c = np.tile(turns, (1, n_speed)).reshape(t, -1)
    return v_c, w_c


def agent_tracks(
    x: np.ndarray,
    y: np.ndarray,
    theta: np.ndarray,
    v: np.ndarray,
    omega: np.ndarray,
    dt_s: float,
    horizon: int,
) -> Tracks:
    """Advance A agents (unicycles; a constant-velocity mover has omega = 0) by 1..N periods."""
    t_s = dt_s * np.arange(1, horizon + 1)[None, :]
    px, py, th = arc_pose(x[:, None], y[:, None], theta[:, None], v[:, None], omega[:, None], t_s)
    return Tracks(x, y, px, py, v[:, None] * np.cos(th), v[:, None] * np.sin(th), np.abs(v))


def _reduce(c: np.ndarray, reduce_min: bool) -> np.ndarray:
    return c.min(axis=-1) if reduce_min else c[..., -1]


def _c_against_all(
    rx: np.ndarray, ry: np.ndarray, rth: np.ndarray, v: np.ndarray, tracks: Tracks,
    reduce_min: bool,
) -> np.ndarray:
    """C of (T, n) candidate tracks (T, n, N) against all A agents -> (T, n, A), raw."""
    c = collision_index_xy(
        tracks.x[None, None] - rx[:, :, None],
        tracks.y[None, None] - ry[:, :, None],
        (v[..., None] * np.cos(rth))[:, :, None] - tracks.vx[None, None],
        (v[..., None] * np.sin(rth))[:, :, None] - tracks.vy[None, None],
    )
    return _reduce(c, reduce_min)


def _relevant_columns(
    robots: RobotArrays,
    v_hi: np.ndarray,
    tracks: Tracks,
    c_now: np.ndarray,
    target: np.ndarray,
    self_idx: np.ndarray,
    params: SearchParams,
) -> tuple[np.ndarray, np.ndarray]:
    """Mover columns per robot, target first: (T, Mr) indices and a (T, Mr) validity mask.

    A mover j is dropped only if C_j >= C_t is guaranteed at every step for every candidate:
    C >= |p| / |v_rel| and |p| shrinks by at most (v_hi + s_j) per second.
    """
    rows = np.arange(c_now.shape[0])
    dist = np.hypot(
        tracks.x0[None, :] - robots.x[:, None], tracks.y0[None, :] - robots.y[:, None]
    )
    rel_speed = v_hi[:, None] + tracks.speed[None, :]
    travel = rel_speed * params.horizon * params.dt_s * (1.0 + 1e-6) + 1e-9
    with np.errstate(divide="ignore"):
        bound = np.maximum(dist - travel, 0.0) / rel_speed
    relevant = bound < params.c_threshold_s + PRUNE_MARGIN_S
    if not params.prune:
        relevant[:] = True
    relevant[rows, self_idx] = False
    rank = np.where(relevant, 1, 2)
    rank[rows, target] = 0
    order = np.argsort(rank, axis=1, kind="stable")
    m_r = max(1, int((rank < 2).sum(axis=1).max()))
    cols = order[:, :m_r]
    return cols, np.take_along_axis(rank, cols, axis=1) < 2


def _candidate_poses(
    robots: RobotArrays, v_c: np.ndarray, w_c: np.ndarray, params: SearchParams
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Robot poses (x [m], y [m], theta [rad]) per candidate and step 1..N, each (T, K, N)."""
    t_steps = params.dt_s * np.arange(1, params.horizon + 1)
    return arc_pose(
        robots.x[:, None, None],
        robots.y[:, None, None],
        robots.theta[:, None, None],
        v_c[..., None],
        w_c[..., None],
        t_steps[None, None, :],
    )


def _c_relevant(
    rx: np.ndarray, ry: np.ndarray, rth: np.ndarray, v_c: np.ndarray, tracks: Tracks,
    cols: np.ndarray, params: SearchParams,
) -> np.ndarray:
    """C of every candidate against the relevant mover columns ``cols`` (T, Mr) -> (T, K, Mr),
    reduced over the steps and clipped to [C_FLOOR_S, c_cap_s]."""
    rvx = v_c[..., None] * np.cos(rth)
    rvy = v_c[..., None] * np.sin(rth)
    # (T, 1, Mr, N) mover tracks against (T, K, 1, N) robot tracks -> (T, K, Mr, N)
    c_new = collision_index_xy(
        tracks.x[cols][:, None] - rx[:, :, None],
        tracks.y[cols][:, None] - ry[:, :, None],
        rvx[:, :, None] - tracks.vx[cols][:, None],
        rvy[:, :, None] - tracks.vy[cols][:, None],
    )
    return np.clip(_reduce(c_new, params.reduce_min), C_FLOOR_S, params.c_cap_s)


def _valid_and_kept(
    ci_new: np.ndarray, ci_old: np.ndarray, v_c: np.ndarray, w_c: np.ndarray, v_now: np.ndarray,
    side: np.ndarray | None, params: SearchParams,
) -> tuple[np.ndarray, np.ndarray]:
    """(T, K) masks: candidates raising C_i (on the committed side while any does), and those
    among them within ``speed_change_tol_mps`` of the least speed change."""
    valid = ci_new > ci_old
    if side is not None:
        same = (side[:, None] == 0) | (w_c * side[:, None] >= 0.0)
        on_side = valid & same
        valid = np.where(on_side.any(axis=1, keepdims=True), on_side, valid)
    d_v = np.abs(v_c - v_now[:, None])
    min_dv = np.where(valid, d_v, np.inf).min(axis=1, keepdims=True)
    return valid, valid & (d_v <= min_dv + params.speed_change_tol_mps + DV_EPS_MPS)


def _paper_cost(
    c_new: np.ndarray, c_old: np.ndarray, col_ok: np.ndarray, params: SearchParams
) -> np.ndarray:
    """(T, K) cost (C_i' - C_i)/C_i + sum over other threats below C_t of (C_j' - C_j)/C_j.

    c_new: (T, K, Mr) and c_old: (T, Mr) clipped indices, target in column 0; col_ok: (T, Mr).
    """
    ci_new, ci_old = c_new[..., 0], c_old[:, :1]
    others = col_ok.copy()
    others[:, 0] = False
    threat = others[:, None, :] & (c_new < params.c_threshold_s)
    rel = (c_new - c_old[:, None, :]) / c_old[:, None, :]
    return (ci_new - ci_old) / ci_old + np.where(threat, rel, 0.0).sum(axis=2)


def _tie_break(
    score: np.ndarray, poses: tuple[np.ndarray, np.ndarray, np.ndarray], v_c: np.ndarray,
    tracks: Tracks, c_now: np.ndarray, target: np.ndarray, self_idx: np.ndarray,
    params: SearchParams,
) -> tuple[np.ndarray, np.ndarray]:
    """Among the (near-)equal best ``score`` (T, K), e.g. the mirror turns of a head-on meeting,
    the larger summed relative rise of C over all other movers, thresholded or not.

    Returns:
        (T,) chosen candidate columns and (T, A) raw C_j(t+1) under them.
    """
    rx, ry, rth = poses
    rows = np.arange(score.shape[0])
    top = np.argsort(-score, axis=1, kind="stable")[:, :TIE_CANDIDATES]  # (T, n)
    top_score = np.take_along_axis(score, top, axis=1)
    tied = top_score >= top_score[:, :1] - COST_TIE_EPS
    c_top = _c_against_all(
        rx[rows[:, None], top], ry[rows[:, None], top], rth[rows[:, None], top],
        v_c[rows[:, None], top], tracks, params.reduce_min,
    )  # (T, n, A)
    c_top[rows, :, self_idx] = np.inf
    old_all = np.clip(c_now, C_FLOOR_S, params.c_cap_s)
    rise = (np.clip(c_top, C_FLOOR_S, params.c_cap_s) - old_all[:, None, :]) / old_all[:, None, :]
    rise[rows, :, self_idx] = 0.0
    rise[rows, :, target] = 0.0
    pick = np.where(tied, rise.sum(axis=2), -np.inf).argmax(axis=1)
    return top[rows, pick], c_top[rows, pick]


def search_controls(
    robots: RobotArrays,
    v_c: np.ndarray,
    w_c: np.ndarray,
    tracks: Tracks,
    c_now: np.ndarray,
    target: np.ndarray,
    self_idx: np.ndarray,
    params: SearchParams,
    side: np.ndarray | None = None,
) -> SearchResult:
    """Pick, per robot, the control that raises C_i with the least speed change and max cost.

    Rule: valid = C_i(t+N) > C_i(t) (capped values); keep valid candidates whose |dv| is within
    ``speed_change_tol_mps`` of the smallest valid |dv|; among them take the max of
    (C_i' - C_i)/C_i + sum_{j != i, C_j' < C_t} (C_j' - C_j)/C_j with every C clipped to
    [C_FLOOR_S, c_cap_s]. No valid candidate: take max C_i(t+N) (``fallback``). Ties (within
    COST_TIE_EPS, e.g. the two mirror turns of a head-on meeting) go to the candidate with the
    larger sum of relative C rises over all other movers, below C_t or not.

    Args:
        robots: (T,) extrapolated robot states; v_c, w_c: (T, K) candidate controls.
        tracks: agent tracks (A, N); c_now: (T, A) raw C_j(t) (self column is ignored).
        target: (T,) column i of the smallest C; self_idx: (T,) the robot's own column.
        params: search scalars.
        side: (T,) turn side the robot is committed to (+1 left, -1 right, 0 none): valid
            candidates turning the other way are dropped while any valid one is left.
    """
    rows = np.arange(v_c.shape[0])
    rx, ry, rth = _candidate_poses(robots, v_c, w_c, params)
    cols, col_ok = _relevant_columns(
        robots, v_c.max(axis=1), tracks, c_now, target, self_idx, params
    )
    c_new = _c_relevant(rx, ry, rth, v_c, tracks, cols, params)  # (T, K, Mr)
    c_old = np.clip(np.take_along_axis(c_now, cols, axis=1), C_FLOOR_S, params.c_cap_s)  # (T, Mr)
    valid, keep = _valid_and_kept(c_new[..., 0], c_old[:, :1], v_c, w_c, robots.v, side, params)
    cost = _paper_cost(c_new, c_old, col_ok, params)
    fallback = ~valid.any(axis=1)
    score = np.where(fallback[:, None], c_new[..., 0], np.where(keep, cost, -np.inf))
    best, c_next = _tie_break(score, (rx, ry, rth), v_c, tracks, c_now, target, self_idx, params)
    return SearchResult(
        index=best,
        v_mps=v_c[rows, best],
        omega_radps=w_c[rows, best],
        cost=cost[rows, best],
        fallback=fallback,
        c_next=c_next,
        x_next=rx[rows, best][:, 0],
        y_next=ry[rows, best][:, 0],
        theta_next=rth[rows, best][:, 0],
    )
