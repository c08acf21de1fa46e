"""Onboard planner facade: Kohonen classification + fuzzy steering + speed (paper Sec. II-III).

Per step: classify the reading into a map node (pattern); take the pattern's precomputed
sector depths and safeties; lower them where the live reading's own sector depth is smaller
(see ``sectors.live_blend`` in ``planner.yaml``); cap each safety by the sectors between it and
the heading (``safety.pass_slack``); when the front is blocked, let the less open side yield
(``safety.tie_break*``); fuzzify the direction to the target over the dead-reckoning terms;
max-min inference over the rule base gives the steering direction by centre of area; jog rate
= gain x steering direction; the speed comes from the speed sectors covering the steering
direction, capped by braking, goal and advised-speed limits.

Example:
    planner = FuzzyPlanner.from_package()
    out = planner.step(ranges, (x, y, theta), goal, 0.3, math.radians(100.0))
    command = (out.v_mps, out.omega_radps)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cell.geometry import sensor_angles, wrap_angle
from robot_agent.config import PlannerConfig, load_config
from robot_agent.fuzzy import infer, infer_rows, rule_relation, trapezoid
from robot_agent.sectors import DepthTable, SectorGeometry, depth_value
from robot_agent.som import Som, SomMeta, load_som
from robot_agent.speed import cap_speed, sector_speed_fraction, speed_sector_mf

__all__ = ["FuzzyPlanner", "PlannerOutput"]

_BEAM_TOL_RAD = 1e-6  # [rad] beam width match tolerance against the trained map
_OPEN_STEP_RAD = math.radians(0.25)  # [rad] grid step of the open-space steering table
_SIDE_TOL_RAD = 1e-6  # [rad] sonars this close to the heading or the beam count for no side


@dataclass(frozen=True)
class PlannerOutput:
    """One planner decision."""

    v_mps: float  # [m/s] forward speed command
    omega_radps: float  # [rad/s] jog (turn) rate, CCW positive
    pattern: int  # map node the reading was classified into
    safety: np.ndarray  # (M,) sector safeties t(T_m) in [0, 1], sector order right to left
    depth: np.ndarray  # (M,) sector depths used [m]
    steer_rad: float  # [rad] crisp steering direction relative to the heading


class FuzzyPlanner:
    """Kohonen-pattern fuzzy planner with all tables precomputed at construction."""

    def __init__(self, cfg: PlannerConfig, som: Som, meta: SomMeta) -> None:
        """Build every lookup table from a validated config and a trained map.

        Args:
            cfg: Planner configuration.
            som: Trained map (its inputs are ``ranges / meta.max_range_m``).
            meta: What the map was trained for (sonar ring, robot radius).
        """
        self.cfg = cfg
        self.som = som
        self.meta = meta
        sc = cfg.sectors
        centres = np.radians(sc.centres_deg)
        self.n_sectors = centres.size
        angles = sensor_angles(meta.sonar_count)
        # Live geometry has one extra row: the heading itself, for the braking law.
        self._geom = SectorGeometry.build(
            np.append(centres, 0.0), angles, meta.beam_width_rad, sc.arc_points,
            meta.robot_radius_m, sc.corridor_margin_m, meta.max_range_m)
        safety_mf = np.array([t.mf for t in cfg.safety.terms])
        safety_values = np.array(cfg.safety.values)
        speed_values = np.array(cfg.speed.term_speed_fraction)
        self._safety_of = DepthTable.build(safety_mf, safety_values, meta.max_range_m)
        self._speed_of = DepthTable.build(safety_mf, speed_values, meta.max_range_m)
        # Per-pattern lookup tables (nodes, M): the paper's linguistic values per pattern.
        self.pattern_depth = self._geom.free_depth(som.prototypes_m)[:, : self.n_sectors]
        self.pattern_safety = depth_value(self.pattern_depth, safety_mf, safety_values)
        self._dr_mf = np.radians(np.array([t.mf for t in cfg.dead_reckoning.terms]))
        self._vertices = np.radians(np.array(cfg.output.vertices_deg))
        self._relation = rule_relation(np.array(cfg.inference.rules),
                                       np.array(cfg.inference.weights), self._vertices.size)
        self._speed_mf = speed_sector_mf(centres)
        self._beta = sc.live_blend
        self._front = int(np.argmin(np.abs(centres)))
        side = np.arange(self.n_sectors)
        sf = cfg.safety
        self._tie = sf.tie_break
        self._open_span = sf.tie_break_open_span_m
        self._tie_bias = sf.tie_break_bias if sf.tie_break_side == "left" else -sf.tie_break_bias
        self._fixed_left = 1.0 if sf.tie_break_side == "left" else 0.0
        # Openness of each side: the sonars strictly between the heading and the beam.
        rel = np.array([wrap_angle(a) for a in angles])
        left = (rel > _SIDE_TOL_RAD) & (rel < 0.5 * math.pi - _SIDE_TOL_RAD)
        right = (rel < -_SIDE_TOL_RAD) & (rel > -0.5 * math.pi + _SIDE_TOL_RAD)
        self._left_sonars, self._right_sonars = np.flatnonzero(left), np.flatnonzero(right)
        if not (left.any() and right.any()):
            self._open_span = 0.0  # too few sonars to compare the sides
        self._factor = np.ones(self.n_sectors)  # scratch: per-sector tie-break factor
        # Pass-through bound: t'_m = min over sectors j from m to the front of t_j + slack|j-m|.
        far = np.abs(side[:, None] - side[None, :])
        between = ((side[None, :] - self._front) * (side[:, None] - self._front) >= 0) & (
            np.abs(side[None, :] - self._front) <= np.abs(side[:, None] - self._front))
        self._pass_bound = np.where(between, sf.pass_slack * far, np.inf)
        self._reach_margin = sf.reach_margin_m
        # Open-space answer steer(phi, all sectors safe), tabulated over phi: the subgoal
        # tracker keeps only the deviation the surroundings cause from it.
        self._open_phi = np.arange(-math.pi, math.pi + _OPEN_STEP_RAD, _OPEN_STEP_RAD)
        self._open_steer = infer_rows(trapezoid(self._open_phi, self._dr_mf), np.ones(self.n_sectors),
                                      self._relation, self._vertices, cfg.inference.aggregate)

    @classmethod
    def from_package(
        cls,
        sonar_count: int = 16,
        beam_width_rad: float | None = None,
        config_path: Path | None = None,
    ) -> FuzzyPlanner:
        """The shipped config and weights, checked against the robot's sonar ring.

        Args:
            sonar_count: Sensors on the robot's ring.
            beam_width_rad: Beam width of the ring [rad]; None skips that check.
            config_path: Another planner YAML (default: the shipped one).

        Raises:
            ValueError: If the ring does not match what the shipped map was trained for.
        """
        cfg = load_config(config_path)
        path = Path(__file__).resolve().parent / "data" / cfg.som.weights_file
        som, meta = load_som(path)
        if sonar_count != meta.sonar_count:
            raise ValueError(
                f"{path.name}: map trained for {meta.sonar_count} sonars, robot has "
                f"{sonar_count}; retrain with python -m deploy.tuning.train_som")
        if beam_width_rad is not None and abs(beam_width_rad - meta.beam_width_rad) > _BEAM_TOL_RAD:
            raise ValueError(
                f"{path.name}: map trained for {math.degrees(meta.beam_width_rad):.1f} deg "
                f"beams, robot has {math.degrees(beam_width_rad):.1f} deg; retrain the map")
        if (som.rows, som.cols) != (cfg.som.rows, cfg.som.cols):
            raise ValueError(
                f"{path.name}: map is {som.rows}x{som.cols}, planner.yaml som asks for "
                f"{cfg.som.rows}x{cfg.som.cols}; retrain the map")
        return cls(cfg, som, meta)

    def sector_depths(
        self, ranges: np.ndarray, target_distance_m: float = math.inf
    ) -> tuple[int, np.ndarray, np.ndarray, float]:
        """Pattern, sector depths ``(M,)`` [m], their safeties, and the forward depth [m].

        A sector free for at least ``target_distance_m + reach_margin_m`` is fully safe: what
        lies beyond the target does not matter.
        """
        r = np.asarray(ranges, dtype=np.float64)
        node = self.som.classify(r)
        live = self._geom.free_depth(r)
        live_sec = live[: self.n_sectors]
        pattern = self.pattern_depth[node]
        depth = np.minimum(live_sec, pattern + self._beta * (live_sec - pattern))
        reach = target_distance_m + self._reach_margin
        safety = self._safety_of(np.where(depth >= reach, self.meta.max_range_m, depth))
        # Pass-through bound: steering out to a sector sweeps the ones between it and the
        # heading, so it can be at most a little safer than they are.
        safety = np.minimum.reduce(safety[None, :] + self._pass_bound, axis=1)
        if self._tie > 0.0:
            # Tie-break: the less the front is safe, the more the yielding side loses.
            blocked = 1.0 - float(safety[self._front])
            if blocked > 0.0:
                p_left = self._pass_left(r)
                yield_ = self._tie * blocked
                f = self._factor
                f[: self._front] = 1.0 - yield_ * p_left  # right sectors
                f[self._front + 1 :] = 1.0 - yield_ * (1.0 - p_left)  # left sectors
                safety = safety * f
        return node, depth, safety, float(live[-1])

    def _pass_left(self, ranges: np.ndarray) -> float:
        """How much a blocked front is passed on the left, in [0, 1] (1 = right side yields).

        Openness of a side is the mean range of its front-quarter sonars; the more open side
        is preferred, ``tie_break_side`` by ``tie_break_bias`` on a tie, and an openness
        difference of ``tie_break_open_span_m`` decides alone. Span 0 = always that side.
        """
        if self._open_span <= 0.0:
            return self._fixed_left
        left, right = ranges[self._left_sonars], ranges[self._right_sonars]
        diff = float(np.add.reduce(left) / left.size - np.add.reduce(right) / right.size)
        return min(1.0, max(0.0, 0.5 + 0.5 * (diff / self._open_span + self._tie_bias)))

    def step(
        self,
        ranges: np.ndarray,
        pose: tuple[float, float, float],
        target: tuple[float, float],
        max_speed_mps: float,
        max_turn_rate_radps: float,
        speed_cap_mps: float | None = None,
        goal_distance_m: float | None = None,
    ) -> PlannerOutput:
        """One control decision.

        Args:
            ranges: ``(S,)`` sonar ranges [m], sensor order as ``world_sim.sonar``.
            pose: ``(x, y, theta)`` [m, m, rad].
            target: Goal or the workcell's virtual subgoal ``(x, y)`` [m].
            max_speed_mps: Robot speed limit [m/s].
            max_turn_rate_radps: Robot turn-rate limit [rad/s].
            speed_cap_mps: Advised speed from the workcell [m/s]. Given only while a
                workcell subgoal is held, so it also switches to subgoal tracking: jog rate
                ``subgoal.turn_gain_per_s * (phi + steer - steer_open(phi))`` and (unless
                ``subgoal.sector_speed``) the advised speed capped by the braking law.
            goal_distance_m: Distance to the final goal [m]; None = distance to ``target``.
        """
        r = np.asarray(ranges, dtype=np.float64)
        dx, dy = target[0] - pose[0], target[1] - pose[1]
        dist = math.hypot(dx, dy)
        node, depth, safety, forward = self.sector_depths(r, dist)
        # Bearing in [-pi, pi) by floor-mod, not cell.geometry.wrap_angle: the two differ by an
        # ulp, and the trained tables and every recorded trajectory were made with this one.
        phi = (math.atan2(dy, dx) - pose[2] + math.pi) % (2.0 * math.pi) - math.pi
        mu_dr = trapezoid(phi, self._dr_mf)
        steer, _ = infer(mu_dr, safety, self._relation, self._vertices, self.cfg.inference.aggregate)
        tracking = speed_cap_mps is not None
        if tracking:
            sg = self.cfg.subgoal
            steer = phi + steer - float(np.interp(phi, self._open_phi, self._open_steer))
            omega = sg.turn_gain_per_s * steer
        else:
            omega = self.cfg.output.turn_gain_per_s * steer
        omega = max(-max_turn_rate_radps, min(max_turn_rate_radps, omega))
        if tracking and not self.cfg.subgoal.sector_speed:
            frac = 1.0
        else:
            frac = sector_speed_fraction(steer, self._speed_mf, self._speed_of(depth))
        limit = max_speed_mps if speed_cap_mps is None else min(max_speed_mps, speed_cap_mps)
        to_goal = dist if goal_distance_m is None else goal_distance_m
        s = self.cfg.speed
        v = cap_speed(frac * max_speed_mps, forward, to_goal, limit, s.brake_decel_mps2,
                      s.brake_margin_m, s.goal_decel_mps2, s.goal_stop_m, s.min_goal_speed_mps)
        return PlannerOutput(v_mps=v, omega_radps=omega, pattern=int(node), safety=safety,
                             depth=depth, steer_rad=steer)
