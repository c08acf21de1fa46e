"""Max-min inference: a hand-computed case and agreement with scikit-fuzzy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_agent.config import load_config
from robot_agent.fuzzy import infer, infer_rows, rule_relation, trapezoid

skfuzzy = pytest.importorskip("skfuzzy")
from skfuzzy import control as ctrl  # noqa: E402

RECT_HALF_DEG = 10.0  # [deg] half width of the rectangles standing in for vertex values
OUT_STEP_DEG = 0.02  # [deg] output universe step (skfuzzy slopes edges over one step)


def test_trapezoid_shapes() -> None:
    mf = np.array([[0.0, 1.0, 2.0, 4.0], [-1.0, -1.0, 0.0, 1.0], [3.0, 4.0, 9.0, 9.0]])
    x = np.array([-1.0, 0.0, 0.5, 1.5, 3.0, 4.0, 9.0])
    expect = np.array([
        [0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.5, 0.0], [1.0, 0.0, 0.0],
        [0.5, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0],
    ])  # fmt: skip
    assert np.allclose(trapezoid(x, mf), expect)


def test_inference_hand_computed() -> None:
    # Two dead-reckoning terms, two sectors, three output terms at -30, 0, +30.
    mu_d = np.array([0.6, 0.4])
    safety = np.array([0.3, 0.9])
    rules = np.array([[0, 1], [1, 2]])
    weights = np.array([[1.0, 0.5], [0.8, 1.0]])
    relation = rule_relation(rules, weights, 3)
    vertices = np.array([-30.0, 0.0, 30.0])
    # k=0: (0,0)->A0: min(.6,.3,1)=.3 ; (0,1)->A1: min(.6,.9,.5)=.5
    # k=1: (1,0)->A1: min(.4,.3,.8)=.3 ; (1,1)->A2: min(.4,.9,1)=.4
    steer, mu_a = infer(mu_d, safety, relation, vertices, "sum_dr_terms")
    assert np.allclose(mu_a, [[0.3, 0.5, 0.0], [0.0, 0.3, 0.4]])
    assert steer == pytest.approx((-30 * 0.3 + 0 * 0.5 + 0 * 0.3 + 30 * 0.4) / 1.5)  # 2.0
    # max over all rules: mu_A = [.3, max(.5, .3), .4]
    steer, mu_a = infer(mu_d, safety, relation, vertices, "max")
    assert np.allclose(mu_a, [[0.3, 0.5, 0.4]])
    assert steer == pytest.approx((-30 * 0.3 + 30 * 0.4) / 1.2)  # 2.5


def test_no_rule_fires_gives_zero() -> None:
    relation = rule_relation(np.zeros((2, 2), int), np.ones((2, 2)), 2)
    steer, _ = infer(np.zeros(2), np.ones(2), relation, np.array([-1.0, 1.0]))
    assert steer == 0.0


@pytest.mark.parametrize("aggregate", ["sum_dr_terms", "max"])
def test_infer_rows_is_infer_row_by_row(aggregate) -> None:
    rng = np.random.default_rng(7)
    relation = rule_relation(rng.integers(0, 5, (7, 7)), rng.uniform(0, 1, (7, 7)), 5)
    vertices = np.linspace(-60.0, 60.0, 5)
    mu_dr = rng.uniform(0, 1, (40, 7)) * (rng.uniform(0, 1, (40, 7)) > 0.3)
    mu_dr[3] = 0.0  # no rule fires: 0, as infer says
    safety = rng.uniform(0, 1, 7)
    rows = [infer(m, safety, relation, vertices, aggregate)[0] for m in mu_dr]
    assert np.array_equal(infer_rows(mu_dr, safety, relation, vertices, aggregate), rows)


def _rect(x: np.ndarray, centre: float) -> np.ndarray:
    """0/1 rectangle of half width RECT_HALF_DEG around ``centre`` on grid ``x``."""
    return (np.abs(x - centre) <= RECT_HALF_DEG + 1e-9).astype(np.float64)


def _tables():
    cfg = load_config()
    dr_mf = np.array([t.mf for t in cfg.dead_reckoning.terms])  # [deg]
    rules = np.array(cfg.inference.rules)
    weights = np.array(cfg.inference.weights)
    vertices = np.array(cfg.output.vertices_deg)
    return cfg, dr_mf, rules, weights, vertices


def _skfuzzy_system(cfg, dr_mf, rules, weights, vertices):
    """The same terms and 49 rules in skfuzzy.control.

    Rule strength enters as a third AND-ed antecedent (constant membership ``w``) so that the
    firing is ``min(mu_D, t, w)`` as in the paper (a skfuzzy consequent weight would multiply).
    Output terms are narrow equal rectangles at the vertex values: clipping a 0/1 shape at
    ``h`` scales its area by ``h``, so the centroid equals the centre of area over vertices.
    """
    dr = ctrl.Antecedent(np.arange(-180.0, 180.25, 0.25), "dr")
    for term, mf in zip(cfg.dead_reckoning.terms, dr_mf, strict=True):
        dr[term.name] = skfuzzy.trapmf(dr.universe, mf)
    unit = np.linspace(0.0, 1.0, 101)
    sectors = []
    for m in range(rules.shape[1]):
        s = ctrl.Antecedent(unit, f"s{m}")
        s["safe"] = unit.copy()  # membership = the safety value itself
        sectors.append(s)
    strength = ctrl.Antecedent(unit, "w")
    for v in np.unique(weights):
        strength[f"{v:.4f}"] = np.full(unit.size, v)
    out = ctrl.Consequent(np.arange(-110.0, 110.0 + OUT_STEP_DEG, OUT_STEP_DEG), "steer")
    for name, v in zip(cfg.output.names, vertices, strict=True):
        out[name] = _rect(out.universe, v)
    names = [t.name for t in cfg.dead_reckoning.terms]
    rule_list = [
        ctrl.Rule(dr[names[i]] & sectors[j]["safe"] & strength[f"{weights[i, j]:.4f}"],
                  out[cfg.output.names[rules[i, j]]])
        for i in range(rules.shape[0]) for j in range(rules.shape[1])
    ]  # fmt: skip
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rule_list))


def test_matches_skfuzzy_control_over_grid() -> None:
    cfg, dr_mf, rules, weights, vertices = _tables()
    sim = _skfuzzy_system(cfg, dr_mf, rules, weights, vertices)
    relation = rule_relation(rules, weights, vertices.size)
    rng = np.random.default_rng(3)
    worst = 0.0
    for phi in np.arange(-175.0, 180.0, 17.5):
        for _ in range(3):
            safety = np.round(rng.uniform(0.05, 1.0, rules.shape[1]), 2)
            sim.input["dr"] = phi
            sim.input["w"] = 1.0
            for m, t in enumerate(safety):
                sim.input[f"s{m}"] = t
            sim.compute()
            ours, _ = infer(trapezoid(phi, dr_mf), safety, relation, vertices, "max")
            worst = max(worst, abs(ours - sim.output["steer"]))
    assert worst < 0.05  # [deg] (edge slopes cost ~ OUT_STEP / RECT_HALF of the span)


def test_sum_over_dr_terms_matches_skfuzzy_primitives() -> None:
    """The paper's jograte (COA over 7 components per active DR term) with skfuzzy parts."""
    cfg, dr_mf, rules, weights, vertices = _tables()
    relation = rule_relation(rules, weights, vertices.size)
    x = np.arange(-100.0, 100.125, 0.125)
    rects = [_rect(x, v) for v in vertices]
    u_dr = np.arange(-180.0, 180.25, 0.25)
    rng = np.random.default_rng(4)
    for phi in (-150.0, -75.0, -20.0, 0.0, 12.0, 44.0, 95.0):
        safety = rng.uniform(0.05, 1.0, rules.shape[1])
        total = np.zeros_like(x)
        for i, term in enumerate(dr_mf):
            mu_d = skfuzzy.interp_membership(u_dr, skfuzzy.trapmf(u_dr, term), phi)
            agg = np.zeros_like(x)
            for j in range(rules.shape[1]):
                fire = min(mu_d, safety[j], weights[i, j])
                agg = np.fmax(agg, np.fmin(fire, rects[rules[i, j]]))
            total += agg
        expect = skfuzzy.defuzz(x, total, "centroid")
        ours, _ = infer(trapezoid(phi, dr_mf), safety, relation, vertices, "sum_dr_terms")
        assert ours == pytest.approx(expect, abs=0.05)


def test_open_space_target_ahead_is_straight() -> None:
    _, dr_mf, rules, weights, vertices = _tables()
    relation = rule_relation(rules, weights, vertices.size)
    steer, _ = infer(trapezoid(0.0, dr_mf), np.ones(rules.shape[1]), relation, vertices)
    assert steer == pytest.approx(0.0, abs=1e-12)
    left, _ = infer(trapezoid(40.0, dr_mf), np.ones(rules.shape[1]), relation, vertices)
    assert left > 0.0 and math.isfinite(left)
