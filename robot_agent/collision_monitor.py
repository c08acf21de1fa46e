"""Last-resort collision monitor on the sonar ring, onboard and independent of the wireless link
(after the "approach" and "stop" models of Nav2's Collision Monitor), pure numpy.

Each reading short of max range is a point at ``radius + range`` along its beam axis, in the robot
frame (x forward, y left; points are ``(N, 2)`` float64 rows [m]). Only points ahead count (bearing
within ``ahead_half_angle_rad`` of the heading; the robot never reverses, and braking cannot escape
what comes from behind). For a command (v, omega) the robot's circle sweeps the arc of curvature
omega / v, and :func:`contact_distances` gives, per point, the path length s [m] the centre travels
before the rim first touches it (inf: the arc passes clear); a reading at min range says only "this
near or nearer", so a swept one counts as touching (s = 0), and within
``blind_ahead_half_angle_rad`` of the heading it is placed on the rim (at min range, a tight turn's
arc would pass it by while the robot creeps into it). A point whose range falls faster than
the robot's own motion explains (:func:`closing_speeds`) is taken to come down the path at that
closing speed u, so its time to contact is s / (v + u). Then

* approach: the time to first contact must be at least ``time_before_collision_s``; if not, v is
  lowered to the largest speed whose own arc (v', omega) meets it (bisection; v' = 0 always does);
* stop: a point closer along the path than the braking distance
  ``v_b^2 / (2 a) + u v_b / a + stop_margin_m`` (v_b: the larger of the current and the limited
  speed, a: the robot's deceleration) makes v = 0.

The turn rate is never changed: turning in place sweeps nothing and is always allowed.

    monitor = CollisionMonitor(MonitorConfig(), sensor_angles(16), radius_m=0.25, max_range_m=5.0, min_range_m=0.15)
    out = monitor.limit(ranges, v_mps=0.5, omega_radps=0.0, speed_mps=0.5)   # out.v_mps, out.action
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

__all__ = ["CollisionMonitor", "MonitorConfig", "MonitorOutput", "Sensed", "closing_speeds", "contact_distances"]

STRAIGHT_CURVATURE_PER_M = 1e-6  # [1/m] below this an arc is a straight line (1e-5 m off it after 5 m)
MIN_SPEED_MPS = 1e-6  # [m/s] a command this slow does not translate: nothing to monitor
BISECT_STEPS = 12  # speed resolution v / 4096
BLIND_RIM_M = 0.0  # [m] where a reading at min range ahead is placed: on the rim

Action = Literal["none", "slow", "stop"]


class MonitorConfig(BaseModel):
    """Collision monitor parameters (SI)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    time_before_collision_s: Annotated[float, Field(gt=0.0)] = 1.2  # [s] keep first contact this far ahead
    stop_margin_m: Annotated[float, Field(ge=0.0)] = 0.1  # [m] kept free beyond the braking distance
    default_decel_mps2: Annotated[float, Field(gt=0.0)] = 0.5  # [m/s^2] when the robot's max_accel is unknown
    ahead_half_angle_rad: Annotated[float, Field(gt=0.0, le=math.pi)] = math.pi / 2  # [rad] beyond: behind
    max_range_tol_m: Annotated[float, Field(ge=0.0)] = 0.05  # [m] this close to max range = nothing sensed
    min_range_tol_m: Annotated[float, Field(ge=0.0)] = 0.02  # [m] this close to min range = this near or nearer
    blind_ahead_half_angle_rad: Annotated[float, Field(ge=0.0, le=math.pi)] = math.pi / 4  # [rad] within: at the rim
    range_rate_baseline_s: Annotated[float, Field(gt=0.0)] = 0.3  # [s] range rate against the scan this old
    min_closing_speed_mps: Annotated[float, Field(ge=0.0)] = 0.15  # [m/s] below: sonar noise, not motion
    max_closing_speed_mps: Annotated[float, Field(gt=0.0)] = 1.5  # [m/s] above: the beam changed target


@dataclass(frozen=True)
class Sensed:
    """What the ring senses ahead of the robot, one row per reading short of max range."""

    points_m: np.ndarray  # (N, 2) [m] robot frame, at radius + range along the beam axis
    blind: np.ndarray  # (N,) bool: read at min range, so this near or nearer
    closing_mps: np.ndarray  # (N,) [m/s] closing speed beyond the robot's own motion, >= 0


@dataclass(frozen=True)
class MonitorOutput:
    """The limited command and what the monitor did."""

    v_mps: float  # [m/s]
    omega_radps: float  # [rad/s] always the commanded turn rate
    action: Action  # none | slow | stop
    time_to_contact_s: float  # [s] of the command as given (inf: no contact ahead)


def contact_distances(points_m: np.ndarray, radius_m: float, curvature_per_m: float) -> np.ndarray:
    """Path length [m] the centre travels from the origin (heading +x) along an arc of constant
    curvature until a circle of ``radius_m`` first touches each point.

    Args:
        points_m: ``(N, 2)`` points in the robot frame [m], outside the circle.
        radius_m: Robot radius [m].
        curvature_per_m: Signed curvature omega / v [1/m], CCW (left) positive.

    Returns:
        ``(N,)`` path lengths [m]; ``np.inf`` where the swept band (one full turn on an arc)
        passes clear of the point.
    """
    x, y = points_m[:, 0], points_m[:, 1]
    if abs(curvature_per_m) < STRAIGHT_CURVATURE_PER_M:
        half_chord2 = radius_m * radius_m - y * y
        s = x - np.sqrt(np.maximum(half_chord2, 0.0))
        return np.where((half_chord2 >= 0.0) & (x > 0.0), np.maximum(s, 0.0), np.inf)
    rho = 1.0 / curvature_per_m  # [m] signed: the turn centre is (0, rho)
    a = abs(rho)
    qx, qy = x, y - rho
    d = np.hypot(qx, qy)
    off = d - a  # [m] radial offset of the point from the centre's circle
    reach = np.abs(off) <= radius_m  # that circle comes within radius of the point
    # angle (seen from the turn centre) between the robot's centre and the point at first contact,
    # the angle opposite radius_m in the triangle (a, d, radius_m), by the half-angle formula
    # (stable for nearly straight arcs, where the law of cosines cancels)
    num = (radius_m - off) * (radius_m + off)
    den = (a + d - radius_m) * (a + d + radius_m)
    half = 2.0 * np.arctan2(np.sqrt(np.maximum(num, 0.0)), np.sqrt(np.maximum(den, 0.0)))
    sigma = 1.0 if curvature_per_m > 0.0 else -1.0  # CCW about the turn centre for a left turn
    start = -sigma * 0.5 * math.pi  # the origin's angle seen from the turn centre
    gap = np.mod(sigma * (np.arctan2(qy, qx) - start), 2.0 * math.pi)
    return np.where(reach, a * np.maximum(gap - half, 0.0), np.inf)


def closing_speeds(ranges_m: np.ndarray, prev_ranges_m: np.ndarray, dt_s: float, own_speed_mps: float,
                   cos_bearing: np.ndarray, max_range_m: float, cfg: MonitorConfig,
                   min_range_m: float = 0.0) -> np.ndarray:
    """Per beam, how fast [m/s] what it sees comes towards the robot beyond its own motion.

    A static point on beam i comes closer at ``own_speed * cos(bearing_i)``; the excess of the
    observed fall rate over that is the point's own closing speed. Zero where either reading is
    at max or min range (nothing sensed, or a range that no longer falls), the excess is below ``min_closing_speed_mps`` (noise) or above
    ``max_closing_speed_mps`` (the beam jumped to another target).

    Args:
        ranges_m: ``(S,)`` ranges now [m].
        prev_ranges_m: ``(S,)`` ranges ``dt_s`` ago [m].
        dt_s: Time between the two scans [s], > 0.
        own_speed_mps: Robot's mean forward speed over that time [m/s].
        cos_bearing: ``(S,)`` cosine of each beam's bearing from the heading.
        max_range_m: Sonar max range [m].
        cfg: Thresholds.
        min_range_m: Sonar min range [m].

    Returns:
        ``(S,)`` closing speeds [m/s], >= 0.
    """
    far, near = max_range_m - cfg.max_range_tol_m, min_range_m + cfg.min_range_tol_m
    excess = (prev_ranges_m - ranges_m) / dt_s - own_speed_mps * cos_bearing
    ok = ((ranges_m < far) & (prev_ranges_m < far) & (ranges_m > near) & (prev_ranges_m > near)
          & (excess >= cfg.min_closing_speed_mps) & (excess <= cfg.max_closing_speed_mps))
    return np.where(ok, excess, 0.0)


class CollisionMonitor:
    """The monitor for one robot's ring; see the module docstring."""

    def __init__(self, cfg: MonitorConfig, sensor_angles_rad: np.ndarray, radius_m: float, max_range_m: float,
                 max_decel_mps2: float | None = None, min_range_m: float = 0.0) -> None:
        """
        Args:
            cfg: Parameters.
            sensor_angles_rad: ``(S,)`` beam bearings from the heading [rad], sensor order.
            radius_m: Robot radius [m]; the sensors sit on its rim.
            max_range_m: Sonar max range [m].
            max_decel_mps2: Robot's deceleration [m/s^2]; None = ``cfg.default_decel_mps2``.
            min_range_m: Sonar min range [m].
        """
        self.cfg = cfg
        angles = np.asarray(sensor_angles_rad, dtype=np.float64)
        self.sensor_count = angles.size
        self.radius_m = float(radius_m)
        self.max_range_m = float(max_range_m)
        self.min_range_m = float(min_range_m)
        self.decel_mps2 = float(max_decel_mps2) if max_decel_mps2 is not None else cfg.default_decel_mps2
        self._dirs = np.column_stack([np.cos(angles), np.sin(angles)])  # (S, 2) beam axes
        bearing = np.abs(np.mod(angles + math.pi, 2.0 * math.pi) - math.pi)
        self._ahead = bearing <= cfg.ahead_half_angle_rad + 1e-9
        self._blind_ahead = bearing <= cfg.blind_ahead_half_angle_rad + 1e-9

    def sense(self, ranges_m: np.ndarray, prev_ranges_m: np.ndarray | None = None, dt_s: float | None = None,
              own_speed_mps: float = 0.0) -> Sensed:
        """The points ahead of a scan, with their range rates against ``prev_ranges_m`` (if given)."""
        r = np.asarray(ranges_m, dtype=np.float64)
        idx = np.flatnonzero(self._ahead & (r < self.max_range_m - self.cfg.max_range_tol_m))
        if prev_ranges_m is None or dt_s is None or dt_s <= 0.0:
            closing = np.zeros(idx.size)
        else:
            closing = closing_speeds(r, np.asarray(prev_ranges_m, dtype=np.float64), dt_s, own_speed_mps,
                                     self._dirs[:, 0], self.max_range_m, self.cfg, self.min_range_m)[idx]
        blind = r[idx] <= self.min_range_m + self.cfg.min_range_tol_m
        # a reading at min range says "this near or nearer": ahead, where the robot drives into it,
        # the point may be at the rim (placed at min range, a tight turn's arc would pass it by)
        reach = np.where(blind & self._blind_ahead[idx], BLIND_RIM_M, r[idx])
        return Sensed(points_m=(self.radius_m + reach[:, None]) * self._dirs[idx], blind=blind, closing_mps=closing)

    def contacts(self, sensed: Sensed, v_mps: float, omega_radps: float) -> np.ndarray:
        """``(N,)`` path length [m] to contact with each point on the arc of (v > 0, omega); a point at
        min range that the arc sweeps counts as touching (0)."""
        s = contact_distances(sensed.points_m, self.radius_m, omega_radps / v_mps)
        return np.where(sensed.blind & np.isfinite(s), 0.0, s)

    def time_to_contact(self, sensed: Sensed, v_mps: float, omega_radps: float) -> float:
        """[s] until the first contact on the arc of (v, omega), points closing at their speeds."""
        if v_mps < MIN_SPEED_MPS or sensed.points_m.shape[0] == 0:
            return math.inf
        return float(np.min(self.contacts(sensed, v_mps, omega_radps) / (v_mps + sensed.closing_mps)))

    def limit(self, ranges_m: np.ndarray, v_mps: float, omega_radps: float, speed_mps: float,
              prev_ranges_m: np.ndarray | None = None, dt_s: float | None = None,
              own_speed_mps: float | None = None, brake_only: bool = False) -> MonitorOutput:
        """The command (v, omega) limited by the approach and stop rules.

        With ``brake_only`` (the robot follows a workcell plan that already times its way past
        the moving vehicles) only the stop rule acts, on the sensed points as they are: slowing
        for a vehicle the plan passes in front of would make the robot late where it must not be.

        Args:
            ranges_m: ``(S,)`` sonar ranges now [m], sensor order.
            v_mps: Commanded forward speed [m/s].
            omega_radps: Commanded turn rate [rad/s] (returned as is).
            speed_mps: Robot's current forward speed [m/s].
            prev_ranges_m: ``(S,)`` an earlier scan [m] for the range rates (None: no rates).
            dt_s: Time since that scan [s].
            own_speed_mps: Robot's mean speed since that scan [m/s]; None = ``speed_mps``.
        """
        v = float(v_mps)
        if v < MIN_SPEED_MPS:
            return MonitorOutput(v, omega_radps, "none", math.inf)
        if brake_only:
            prev_ranges_m = None
        sensed = self.sense(ranges_m, prev_ranges_m, dt_s, speed_mps if own_speed_mps is None else own_speed_mps)
        ttc = self.time_to_contact(sensed, v, omega_radps)
        approach = not brake_only and ttc < self.cfg.time_before_collision_s
        v_lim = self._approach_speed(sensed, v, omega_radps) if approach else v
        if v_lim >= MIN_SPEED_MPS and self._within_braking(sensed, v_lim, omega_radps, speed_mps):
            v_lim = 0.0
        if v_lim < MIN_SPEED_MPS:
            return MonitorOutput(0.0, omega_radps, "stop", ttc)
        return MonitorOutput(v_lim, omega_radps, "none" if v_lim == v else "slow", ttc)

    def _approach_speed(self, sensed: Sensed, v_mps: float, omega_radps: float) -> float:
        """The largest v' in [0, v] (to v / 2^BISECT_STEPS) whose arc keeps contact far enough ahead."""
        lo, hi = 0.0, v_mps  # lo always meets it: a robot that does not translate touches nothing
        for _ in range(BISECT_STEPS):
            mid = 0.5 * (lo + hi)
            if self.time_to_contact(sensed, mid, omega_radps) >= self.cfg.time_before_collision_s:
                lo = mid
            else:
                hi = mid
        return lo

    def _within_braking(self, sensed: Sensed, v_mps: float, omega_radps: float, speed_mps: float) -> bool:
        """Whether a point on the arc of (v, omega) is closer than the braking distance."""
        if sensed.points_m.shape[0] == 0:
            return False
        vb = max(float(speed_mps), v_mps)
        a = self.decel_mps2
        brake = vb * vb / (2.0 * a) + sensed.closing_mps * (vb / a) + self.cfg.stop_margin_m
        return bool(np.any(self.contacts(sensed, v_mps, omega_radps) < brake))
