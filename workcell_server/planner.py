"""Workcell computer planning core: collision-index trigger, control search, virtual subgoal.

Each decide() call (1) extrapolates every robot (unicycle arc) and mover (constant velocity)
from its own time stamp to the time the advice takes effect, (2) computes C_j(t) for every
robot against all movers and all other robots, (3) for robots whose smallest approaching C_i
is below C_t searches the reachable (speed x turn-rate) grid (workcell_server.search), and
(4) turns the chosen control into a virtual subgoal and an advised speed. Pure numpy.

    planner = WorkcellPlanner(load_workcell_config(), dt_s=0.1)
    decisions = planner.decide(robot_views, mover_views, t_effect_s=12.3)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from cell.geometry import arc_pose
from workcell_server.collision_index import collision_index_xy
from workcell_server.config import WorkcellConfig
from workcell_server.search import (
    RobotArrays,
    SearchParams,
    agent_tracks,
    candidate_controls,
    search_controls,
)
from workcell_server.subgoal import virtual_subgoal
from workcell_server.views import Decision, MoverView, RobotView


class WorkcellPlanner:
    """Collision-index planner of the workcell computer (Section III), vectorized over
    robots x candidates x movers."""

    def __init__(self, config: WorkcellConfig, dt_s: float, *, prune: bool = True) -> None:
        """Args:
        config: validated planner parameters.
        dt_s: control period of the robots [s].
        prune: skip movers that provably cannot get below C_t (exact; off for testing).
        """
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s}")
        self.config = config
        self.dt_s = float(dt_s)
        self._params = SearchParams(
            dt_s=self.dt_s,
            horizon=config.horizon,
            reduce_min=config.horizon_reduce == "min",
            c_threshold_s=config.c_threshold_s,
            c_cap_s=config.c_cap_s,
            speed_change_tol_mps=config.speed_change_tol_mps,
            prune=prune,
        )
        # robot id -> (obstacle id, turn side +1/-1) of the running avoidance episode
        self._commit: dict[str, tuple[str, int]] = {}

    def decide(
        self, robots: Sequence[RobotView], movers: Sequence[MoverView], t_effect_s: float
    ) -> list[Decision]:
        """One planning round; returns one Decision per robot, in input order."""
        if not robots:
            return []
        cfg, n_rob, n_mov = self.config, len(robots), len(movers)
        ids = [m.id for m in movers] + [r.id for r in robots]
        if len(set(ids)) != len(ids):
            raise ValueError("robot and mover ids must be unique across both sequences")

        # --- latency compensation: every report moved from its own stamp to t_effect_s
        r_age = t_effect_s - np.array([r.t_s for r in robots], dtype=np.float64)
        r_v = np.array([r.v for r in robots], dtype=np.float64)
        r_w = np.array([r.omega for r in robots], dtype=np.float64)
        r_x, r_y, r_th = arc_pose(
            np.array([r.x for r in robots], dtype=np.float64),
            np.array([r.y for r in robots], dtype=np.float64),
            np.array([r.theta for r in robots], dtype=np.float64),
            r_v,
            r_w,
            r_age,
        )
        m_arr = np.array([[m.t_s, m.x, m.y, m.vx, m.vy] for m in movers], dtype=np.float64)
        m_arr = m_arr.reshape(n_mov, 5)
        m_age = t_effect_s - m_arr[:, 0]
        m_vx, m_vy = m_arr[:, 3], m_arr[:, 4]
        m_x, m_y = m_arr[:, 1] + m_vx * m_age, m_arr[:, 2] + m_vy * m_age

        # --- all agents: movers (straight unicycles) then robots
        a_x = np.concatenate([m_x, r_x])
        a_y = np.concatenate([m_y, r_y])
        a_vx = np.concatenate([m_vx, r_v * np.cos(r_th)])
        a_vy = np.concatenate([m_vy, r_v * np.sin(r_th)])
        a_th = np.concatenate([np.arctan2(m_vy, m_vx), r_th])
        a_v = np.concatenate([np.hypot(m_vx, m_vy), r_v])
        a_w = np.concatenate([np.zeros(n_mov), r_w])
        self_idx = n_mov + np.arange(n_rob)
        rows = np.arange(n_rob)

        c_now = collision_index_xy(
            a_x[None, :] - r_x[:, None],
            a_y[None, :] - r_y[:, None],
            a_vx[self_idx][:, None] - a_vx[None, :],
            a_vy[self_idx][:, None] - a_vy[None, :],
        )
        c_now[rows, self_idx] = np.inf
        target = c_now.argmin(axis=1)
        c_min = c_now[rows, target]
        triggered = c_min < cfg.c_threshold_s

        decisions_data = {}
        trig = np.flatnonzero(triggered)
        for k in np.flatnonzero(~triggered).tolist():
            self._commit.pop(robots[k].id, None)
        if trig.size:
            side = np.zeros(trig.size)
            if cfg.commit_side:
                for n, k in enumerate(trig.tolist()):
                    held = self._commit.get(robots[k].id)
                    if held is not None and held[0] == ids[target[k]]:
                        side[n] = held[1]
            decisions_data = self._search(
                robots, trig, r_x, r_y, r_th, r_v, a_x, a_y, a_th, a_v, a_w, c_now, target,
                self_idx, t_effect_s, side,
            )
            for k, d in decisions_data.items():
                rid, tid = robots[k].id, ids[target[k]]
                held = self._commit.get(rid)
                if (held is None or held[0] != tid) and abs(d["w"]) > 0.0:
                    self._commit[rid] = (tid, 1 if d["w"] > 0.0 else -1)

        ages = dict(zip(ids, np.concatenate([m_age, r_age]).tolist(), strict=True))
        c_rows = c_now.tolist()
        out = []
        for k, robot in enumerate(robots):
            others = ids[:n_mov] + ids[n_mov : n_mov + k] + ids[n_mov + k + 1 :]
            row = c_rows[k]
            c_dict = dict(zip(others, row[: n_mov + k] + row[n_mov + k + 1 :], strict=True))
            mover_age = {j: ages[j] for j in others}
            tgt = ids[target[k]] if math.isfinite(c_min[k]) else None
            if k in decisions_data:
                d = decisions_data[k]
                out.append(
                    Decision(
                        robot.id, True, tgt, c_dict, dict(zip(others, d["c_next"], strict=True)),
                        d["v"], d["w"], d["cost"], d["subgoal"], d["v"],
                        t_effect_s + cfg.valid_for_s, d["fallback"], float(r_age[k]), mover_age,
                    )
                )
            else:
                out.append(
                    Decision(
                        robot.id, False, tgt, c_dict, {}, float(r_v[k]), float(r_w[k]), 0.0,
                        None, None, None, False, float(r_age[k]), mover_age,
                    )
                )
        return out

    def _search(
        self, robots, trig, r_x, r_y, r_th, r_v, a_x, a_y, a_th, a_v, a_w, c_now, target,
        self_idx, t_effect_s, side,
    ) -> dict[int, dict]:
        """Run the vectorized search for the triggered robot rows ``trig``."""
        cfg = self.config
        sel = [robots[k] for k in trig]
        vmax = np.array([r.max_speed_mps for r in sel], dtype=np.float64)
        wmax = np.array([r.max_turn_rate_radps for r in sel], dtype=np.float64)
        amax = np.array(
            [np.nan if r.max_accel_mps2 is None else r.max_accel_mps2 for r in sel],
            dtype=np.float64,
        )
        v_c, w_c = candidate_controls(
            r_v[trig], vmax, amax, wmax, self.dt_s, cfg.speed_grid_size, cfg.turn_grid_size
        )
        tracks = agent_tracks(a_x, a_y, a_th, a_v, a_w, self.dt_s, cfg.horizon)
        res = search_controls(
            RobotArrays(r_x[trig], r_y[trig], r_th[trig], r_v[trig]),
            v_c, w_c, tracks, c_now[trig], target[trig], self_idx[trig], self._params,
            side if cfg.commit_side else None,
        )
        goals = np.array([r.goal for r in sel], dtype=np.float64).reshape(-1, 2)
        sub = virtual_subgoal(
            np.stack([r_x[trig], r_y[trig]], axis=1),
            np.stack([res.x_next, res.y_next], axis=1),
            res.theta_next
            if cfg.subgoal_turn_lead_s is None
            else r_th[trig] + res.omega_radps * cfg.subgoal_turn_lead_s,
            goals,
            cfg.subgoal_lookahead_m,
            along_heading=cfg.subgoal_direction == "heading",
        )
        out = {}
        for n, k in enumerate(trig.tolist()):
            row = res.c_next[n].tolist()
            s = int(self_idx[k])
            out[k] = {
                "v": float(res.v_mps[n]),
                "w": float(res.omega_radps[n]),
                "cost": float(res.cost[n]),
                "fallback": bool(res.fallback[n]),
                "subgoal": (float(sub[n, 0]), float(sub[n, 1])),
                "c_next": row[:s] + row[s + 1 :],
            }
        return out
