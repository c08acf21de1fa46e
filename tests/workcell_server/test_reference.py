"""Vectorized planner == a plain scalar loop over robots, candidates and movers."""

from __future__ import annotations

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.workcell_server.views import mover, robot
from workcell_server.config import WorkcellConfig
from workcell_server.planner import WorkcellPlanner

DT_S = 0.1
CFG = WorkcellConfig(c_threshold_s=8.0, speed_grid_size=5, turn_grid_size=7, horizon=1)
TOL = 1e-9





def c_scalar(px: float, py: float, dvx: float, dvy: float) -> float:
    num, den = px * px + py * py, px * dvx + py * dvy
    if num <= 1e-18:
        return 0.0
    return num / den if den > 1e-12 else math.inf


def arc(x, y, th, v, w, t):
    if abs(w) < 1e-9:
        return x + v * t * math.cos(th), y + v * t * math.sin(th), th
    return x + v / w * (math.sin(th + w * t) - math.sin(th)), y - v / w * (
        math.cos(th + w * t) - math.cos(th)
    ), th + w * t


def reference(robots, movers, t_eff, cfg, dt):
    """Scalar transcription of Section III for every robot (returns per-robot dicts)."""
    agents = {}
    for m in movers:
        a = t_eff - m.t_s
        agents[m.id] = ("m", m.x + m.vx * a, m.y + m.vy * a, m.vx, m.vy, None)
    poses = {}
    for r in robots:
        x, y, th = arc(r.x, r.y, r.theta, r.v, r.omega, t_eff - r.t_s)
        poses[r.id] = (x, y, th)
        agents[r.id] = ("r", x, y, r.v * math.cos(th), r.v * math.sin(th), (th, r.v, r.omega))

    def agent_at(aid, k):
        kind, x, y, vx, vy, extra = agents[aid]
        if kind == "m":
            return x + vx * k * dt, y + vy * k * dt, vx, vy
        th, v, w = extra
        x1, y1, th1 = arc(x, y, th, v, w, k * dt)
        return x1, y1, v * math.cos(th1), v * math.sin(th1)

    cap = lambda c: min(max(c, 1e-3), cfg.c_cap_s)  # noqa: E731
    out = []
    for r in robots:
        x, y, th = poses[r.id]
        vax, vay = r.v * math.cos(th), r.v * math.sin(th)
        others = [a for a in agents if a != r.id]
        c_now = {j: c_scalar(agents[j][1] - x, agents[j][2] - y, vax - agents[j][3],
                             vay - agents[j][4]) for j in others}
        res = {"c_now": c_now, "triggered": False}
        out.append(res)
        if not others or min(c_now.values()) >= cfg.c_threshold_s:
            continue
        i = min(others, key=lambda j: c_now[j])
        lo = max(0.0, r.v - r.max_accel_mps2 * dt)
        hi = min(r.max_speed_mps, r.v + r.max_accel_mps2 * dt)
        n_v, n_w = cfg.speed_grid_size, cfg.turn_grid_size
        cands = []
        for a in range(n_v):
            v = lo + (hi - lo) * a / (n_v - 1)
            for b in range(n_w):
                w = r.max_turn_rate_radps * (-1.0 + 2.0 * b / (n_w - 1))
                x1, y1, th1 = arc(x, y, th, v, w, dt)
                c1 = {}
                for j in others:
                    ox, oy, ovx, ovy = agent_at(j, 1)
                    c1[j] = c_scalar(ox - x1, oy - y1, v * math.cos(th1) - ovx,
                                     v * math.sin(th1) - ovy)
                cost = (cap(c1[i]) - cap(c_now[i])) / cap(c_now[i])
                for j in others:
                    if j != i and cap(c1[j]) < cfg.c_threshold_s:
                        cost += (cap(c1[j]) - cap(c_now[j])) / cap(c_now[j])
                cands.append((v, w, cap(c1[i]) > cap(c_now[i]), abs(v - r.v), cost, c1))
        valid = [c for c in cands if c[2]]
        res["triggered"] = True
        if valid:
            min_dv = min(c[3] for c in valid)
            keep = [c for c in valid if c[3] <= min_dv + cfg.speed_change_tol_mps + 1e-9]
            res["best_cost"] = max(c[4] for c in keep)
            res["keep"] = keep
        else:
            res["fallback_ci"] = max(cap(c[5][i]) for c in cands)
    return out


coord = st.floats(-4.0, 4.0)
speed = st.floats(-0.4, 0.4)
robots_st = st.lists(
    st.tuples(coord, coord, st.floats(-math.pi, math.pi), st.floats(0.0, 0.3),
              st.floats(-1.0, 1.0), st.floats(0.0, 0.5)),
    min_size=1, max_size=3,
)
movers_st = st.lists(st.tuples(coord, coord, speed, speed, st.floats(0.0, 0.5)), max_size=4)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(robots_st, movers_st)
def test_vectorized_equals_scalar_reference(robot_rows, mover_rows) -> None:
    t_eff = 5.0
    robots = [robot(f"r{k}", x, y, th, v, w, goal=(0.0, 9.0), t_s=t_eff - age)
              for k, (x, y, th, v, w, age) in enumerate(robot_rows)]
    movers = [mover(f"m{k}", x, y, vx, vy, t_s=t_eff - age)
              for k, (x, y, vx, vy, age) in enumerate(mover_rows)]
    ref = reference(robots, movers, t_eff, CFG, DT_S)
    for prune in (True, False):
        got = WorkcellPlanner(CFG, DT_S, prune=prune).decide(robots, movers, t_eff)
        for d, want in zip(got, ref, strict=True):
            assert d.c_now.keys() == want["c_now"].keys()
            for j, c in want["c_now"].items():
                assert math.isclose(d.c_now[j], c, rel_tol=TOL) or d.c_now[j] == c
            assert d.triggered == want["triggered"]
            if not d.triggered:
                continue
            if "best_cost" in want:
                assert not d.fallback
                assert math.isclose(d.cost, want["best_cost"], rel_tol=1e-7, abs_tol=1e-9)
                assert any(math.isclose(d.v_mps, c[0], abs_tol=1e-12)
                           and math.isclose(d.omega_radps, c[1], abs_tol=1e-12)
                           for c in want["keep"])
            else:
                assert d.fallback
                assert math.isclose(min(max(d.c_next[d.target_id], 1e-3), CFG.c_cap_s),
                                    want["fallback_ci"], rel_tol=1e-7)
