"""Steering sectors (Fig. 2): free depth of each sector from a sonar reading, and its safety.

A steering sector ``m`` is a direction ``phi_m`` relative to the heading. Its *depth* is how
far the robot centre can travel along ``phi_m`` before a disk of radius
``robot_radius + corridor_margin`` touches an obstacle point that the sonar ring cannot rule
out. Each reading ``r_i`` is modelled as an arc of ``arc_points`` points across sensor ``i``'s
cone at distance ``r_i`` from the sensor on the rim, so the sonars covering a sector are those
whose cones cross its swept corridor. Safety ``t(T_m)`` and the speed component are read from
linguistic terms over the depth via tables precomputed at load.

Shapes: readings ``(S,)`` or ``(N, S)`` ranges [m]; depths ``(M,)`` or ``(N, M)`` [m].

Example:
    geom = SectorGeometry.build(np.radians([-90, -60, -30, 0, 30, 60, 90]), sensor_angles(16),
                                np.radians(25.0), 7, 0.25, 0.07, 5.0)
    depth = geom.free_depth(ranges)                   # (7,) [m]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.geometry import clamp
from robot_agent.fuzzy import trapezoid

__all__ = ["DepthTable", "SectorGeometry"]

_TABLE_STEP_M = 0.002  # [m] grid step of the precomputed depth -> value tables


@dataclass(frozen=True)
class SectorGeometry:
    """Precomputed projections of every sonar arc point onto every sector direction.

    A point at range ``r`` of arc point ``p`` has ``along = along0 + r * along_r`` and
    ``lat = lat0 + r * lat_r`` in sector ``m``'s frame; all four arrays are ``(M, P)`` with
    ``P = S * arc_points`` (sensor-major).
    """

    centres_rad: np.ndarray  # (M,) [rad]
    along0: np.ndarray
    along_r: np.ndarray
    lat0: np.ndarray
    lat_r: np.ndarray
    arc_points: int
    half_width_m: float  # [m] robot radius + margin
    max_range_m: float  # [m]

    @classmethod
    def build(
        cls,
        centres_rad: np.ndarray,
        sensor_angles_rad: np.ndarray,
        beam_width_rad: float,
        arc_points: int,
        robot_radius_m: float,
        margin_m: float,
        max_range_m: float,
    ) -> SectorGeometry:
        """Precompute the projections for one sonar ring and sector layout."""
        centres = np.asarray(centres_rad, dtype=np.float64)
        mount = np.asarray(sensor_angles_rad, dtype=np.float64)
        spread = (np.zeros(1) if arc_points == 1
                  else np.linspace(-0.5 * beam_width_rad, 0.5 * beam_width_rad, arc_points))
        ray = (mount[:, None] + spread[None, :]).ravel()  # (P,)
        base = np.repeat(mount, arc_points)  # (P,) sensor mounting angle per point
        rel_base = base[None, :] - centres[:, None]  # (M, P)
        rel_ray = ray[None, :] - centres[:, None]
        return cls(
            centres_rad=centres,
            along0=robot_radius_m * np.cos(rel_base),
            along_r=np.cos(rel_ray),
            lat0=robot_radius_m * np.sin(rel_base),
            lat_r=np.sin(rel_ray),
            arc_points=arc_points,
            half_width_m=robot_radius_m + margin_m,
            max_range_m=max_range_m,
        )

    def free_depth(self, ranges: np.ndarray) -> np.ndarray:
        """Free travel depth along each sector direction.

        Args:
            ranges: ``(S,)`` or ``(N, S)`` sonar ranges from the rim [m].

        Returns:
            ``(M,)`` or ``(N, M)`` depths in ``[0, max_range]`` [m].
        """
        r = np.repeat(np.asarray(ranges, dtype=np.float64), self.arc_points, axis=-1)
        r = r[..., None, :]  # (..., 1, P)
        along = self.along0 + r * self.along_r
        lat = self.lat0 + r * self.lat_r
        gap = self.half_width_m**2 - lat * lat
        blocks = (gap > 0.0) & (along > 0.0)
        reach = np.where(blocks, along - np.sqrt(np.maximum(gap, 0.0)), np.inf)
        return clamp(reach.min(axis=-1), 0.0, self.max_range_m)


@dataclass(frozen=True)
class DepthTable:
    """A depth [m] -> value map through linguistic terms, tabulated on a fine grid.

    ``value(d) = sum_j mu_j(d) v_j / sum_j mu_j(d)`` (0 where no term covers ``d``).
    """

    grid_m: np.ndarray  # (G,) [m]
    table: np.ndarray  # (G,)

    @classmethod
    def build(cls, term_mf: np.ndarray, term_values: np.ndarray, max_depth_m: float) -> DepthTable:
        """Tabulate the map for ``(T, 4)`` term trapezoids [m] and ``(T,)`` term values."""
        grid = np.arange(0.0, max_depth_m + _TABLE_STEP_M, _TABLE_STEP_M)
        return cls(grid_m=grid, table=depth_value(grid, term_mf, term_values))

    def __call__(self, depth_m: np.ndarray) -> np.ndarray:
        """Value at each depth [m] (linear between grid points), same shape as the input."""
        return np.interp(depth_m, self.grid_m, self.table)


def depth_value(depth_m: np.ndarray, term_mf: np.ndarray, term_values: np.ndarray) -> np.ndarray:
    """Exact ``sum_j mu_j(d) v_j / sum_j mu_j(d)`` for an array of depths [m]."""
    mu = trapezoid(depth_m, term_mf)
    total = mu.sum(axis=-1)
    return np.divide(mu @ term_values, total, out=np.zeros_like(total), where=total > 0.0)
