"""Workcell computer planning core: collision-index trigger, control search, virtual subgoal.

Each decide() call (1) extrapolates every robot (unicycle arc) and mover (constant velocity)
from its own time stamp to the time the advice takes effect (workcell_server.predict), (2)
computes C_j(t) for every robot against all movers and all other robots, (3) for robots whose
smallest approaching C_i is below C_t searches the reachable (speed x turn-rate) grid
(workcell_server.search), and (4) turns the chosen control into a virtual subgoal and an
advised speed. Pure numpy.

    planner = WorkcellPlanner(load_workcell_config(), dt_s=0.1)
    decisions = planner.decide(robot_views, mover_views, t_effect_s=12.3)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from workcell_server.collision_index import collision_index_xy
from workcell_server.config import WorkcellConfig
from workcell_server.predict import Prediction, predict_agents
from workcell_server.search import (
    RobotArrays,
    SearchParams,
    SearchResult,
    agent_tracks,
    candidate_controls,
    search_controls,
)
from workcell_server.subgoal import virtual_subgoal
from workcell_server.views import Decision, MoverView, RobotView


@dataclass(frozen=True)
class Trigger:
    """Collision indices of every robot against every agent at t_effect_s (R robots, A agents)."""

    c_now: np.ndarray  # (R, A) [s] raw C_j(t); inf in the robot's own column
    target: np.ndarray  # (R,) agent column of the smallest C
    c_min: np.ndarray  # (R,) [s] that smallest C
    triggered: np.ndarray  # (R,) bool: c_min < C_t


@dataclass(frozen=True)
class Choice:
    """The searched control of one triggered robot."""

    v_mps: float  # [m/s]
    omega_radps: float  # [rad/s]
    cost: float
    fallback: bool  # no candidate raised C_i; the max C_i(t+1) one was taken
    subgoal: tuple[float, float]  # [m]
    c_next: tuple[float, ...]  # [s] C_j(t+1) of every other agent, in agent order


def collision_trigger(pred: Prediction, c_threshold_s: float) -> Trigger:
    """C_j(t) of every robot against every other agent (movers and robots) and the trigger."""
    self_idx = pred.robot_rows
    rows = np.arange(self_idx.size)
    r_x, r_y = pred.x[self_idx], pred.y[self_idx]
    c_now = collision_index_xy(
        pred.x[None, :] - r_x[:, None],
        pred.y[None, :] - r_y[:, None],
        pred.vx[self_idx][:, None] - pred.vx[None, :],
        pred.vy[self_idx][:, None] - pred.vy[None, :],
    )
    c_now[rows, self_idx] = np.inf
    target = c_now.argmin(axis=1)
    c_min = c_now[rows, target]
    return Trigger(c_now=c_now, target=target, c_min=c_min, triggered=c_min < c_threshold_s)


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
        pred = predict_agents(robots, movers, t_effect_s)
        trigger = collision_trigger(pred, self.config.c_threshold_s)
        choices = self._choose(robots, pred, trigger)
        return self._decisions(robots, pred, trigger, choices, t_effect_s)

    def _choose(
        self, robots: Sequence[RobotView], pred: Prediction, trigger: Trigger
    ) -> dict[int, Choice]:
        """Search the triggered robots (by robot row) and keep the avoidance turn sides."""
        for k in np.flatnonzero(~trigger.triggered).tolist():
            self._commit.pop(robots[k].id, None)
        trig = np.flatnonzero(trigger.triggered)
        if not trig.size:
            return {}
        choices = self._search(robots, pred, trigger, self._held_sides(robots, pred, trigger))
        for k, ch in choices.items():
            rid, tid = robots[k].id, pred.ids[trigger.target[k]]
            held = self._commit.get(rid)
            if (held is None or held[0] != tid) and abs(ch.omega_radps) > 0.0:
                self._commit[rid] = (tid, 1 if ch.omega_radps > 0.0 else -1)
        return choices

    def _held_sides(
        self, robots: Sequence[RobotView], pred: Prediction, trigger: Trigger
    ) -> np.ndarray:
        """(T,) turn side (+1 left, -1 right, 0 none) each triggered robot is committed to."""
        trig = np.flatnonzero(trigger.triggered)
        side = np.zeros(trig.size)
        if self.config.commit_side:
            for n, k in enumerate(trig.tolist()):
                held = self._commit.get(robots[k].id)
                if held is not None and held[0] == pred.ids[trigger.target[k]]:
                    side[n] = held[1]
        return side

    def _search(
        self, robots: Sequence[RobotView], pred: Prediction, trigger: Trigger, side: np.ndarray
    ) -> dict[int, Choice]:
        """Run the vectorized search for the triggered robots; their choices by robot row."""
        cfg = self.config
        trig = np.flatnonzero(trigger.triggered)
        sel = [robots[k] for k in trig]
        me = pred.robot_rows[trig]  # agent rows of the searched robots
        v_c, w_c = self._candidates(sel, pred.v[me])
        tracks = agent_tracks(pred.x, pred.y, pred.theta, pred.v, pred.omega, self.dt_s, cfg.horizon)
        res = search_controls(
            RobotArrays(pred.x[me], pred.y[me], pred.theta[me], pred.v[me]),
            v_c, w_c, tracks, trigger.c_now[trig], trigger.target[trig], me, self._params,
            side if cfg.commit_side else None,
        )
        sub = self._subgoals(sel, pred, me, res)
        out = {}
        for n, k in enumerate(trig.tolist()):
            row = res.c_next[n].tolist()
            s = int(me[n])
            out[k] = Choice(
                v_mps=float(res.v_mps[n]),
                omega_radps=float(res.omega_radps[n]),
                cost=float(res.cost[n]),
                fallback=bool(res.fallback[n]),
                subgoal=(float(sub[n, 0]), float(sub[n, 1])),
                c_next=tuple(row[:s] + row[s + 1 :]),
            )
        return out

    def _candidates(
        self, sel: Sequence[RobotView], v_mps: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(T, K) candidate speeds [m/s] and turn rates [rad/s] of the searched robots."""
        cfg = self.config
        vmax = np.array([r.max_speed_mps for r in sel], dtype=np.float64)
        wmax = np.array([r.max_turn_rate_radps for r in sel], dtype=np.float64)
        amax = np.array(
            [np.nan if r.max_accel_mps2 is None else r.max_accel_mps2 for r in sel],
            dtype=np.float64,
        )
        return candidate_controls(
            v_mps, vmax, amax, wmax, self.dt_s, cfg.speed_grid_size, cfg.turn_grid_size
        )

    def _subgoals(
        self, sel: Sequence[RobotView], pred: Prediction, me: np.ndarray, res: SearchResult
    ) -> np.ndarray:
        """(T, 2) virtual subgoals [m] of the chosen controls."""
        cfg = self.config
        goals = np.array([r.goal for r in sel], dtype=np.float64).reshape(-1, 2)
        return virtual_subgoal(
            np.stack([pred.x[me], pred.y[me]], axis=1),
            np.stack([res.x_next, res.y_next], axis=1),
            res.theta_next
            if cfg.subgoal_turn_lead_s is None
            else pred.theta[me] + res.omega_radps * cfg.subgoal_turn_lead_s,
            goals,
            cfg.subgoal_lookahead_m,
            along_heading=cfg.subgoal_direction == "heading",
        )

    def _decisions(
        self,
        robots: Sequence[RobotView],
        pred: Prediction,
        trigger: Trigger,
        choices: dict[int, Choice],
        t_effect_s: float,
    ) -> list[Decision]:
        """One Decision per robot: the choice when searched, else its extrapolated control."""
        ids, n_mov = list(pred.ids), pred.n_movers
        ages = dict(zip(ids, pred.age_s.tolist(), strict=True))
        c_rows = trigger.c_now.tolist()
        out = []
        for k, robot in enumerate(robots):
            others = ids[:n_mov] + ids[n_mov : n_mov + k] + ids[n_mov + k + 1 :]
            row = c_rows[k]
            c_now = dict(zip(others, row[: n_mov + k] + row[n_mov + k + 1 :], strict=True))
            target_id = ids[trigger.target[k]] if math.isfinite(trigger.c_min[k]) else None
            age_s, mover_age_s = float(pred.age_s[n_mov + k]), {j: ages[j] for j in others}
            ch = choices.get(k)
            if ch is None:
                out.append(Decision(
                    robot_id=robot.id, triggered=False, target_id=target_id, c_now=c_now, c_next={},
                    v_mps=float(pred.v[n_mov + k]), omega_radps=float(pred.omega[n_mov + k]),
                    cost=0.0, subgoal=None, advised_speed_mps=None, valid_until_s=None,
                    fallback=False, data_age_s=age_s, mover_age_s=mover_age_s,
                ))  # fmt: skip
            else:
                out.append(Decision(
                    robot_id=robot.id, triggered=True, target_id=target_id, c_now=c_now,
                    c_next=dict(zip(others, ch.c_next, strict=True)), v_mps=ch.v_mps,
                    omega_radps=ch.omega_radps, cost=ch.cost, subgoal=ch.subgoal,
                    advised_speed_mps=ch.v_mps, valid_until_s=t_effect_s + self.config.valid_for_s,
                    fallback=ch.fallback, data_age_s=age_s, mover_age_s=mover_age_s,
                ))  # fmt: skip
        return out
