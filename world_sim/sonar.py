"""Sonar ring ray casting against wall segments and circles, pure numpy.

Shapes: points and directions are ``(N, 2)`` float64 rows, wall segments ``(K, 4)`` rows
``[x1, y1, x2, y2]`` [m], circles ``(M, 3)`` rows ``[x, y, r]`` [m]. A ray that hits nothing
has distance ``np.inf`` so that a ``min`` ignores it. Angles are [rad], CCW from +x.

Example:
    ranges = cast_ring(np.array([0.0, 0.0, 0.0]), 0.25, SonarSpec(), segments, circles)
    noisy = add_noise(ranges, SonarSpec(), np.random.default_rng(0))
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from cell.geometry import clamp, sensor_angles
from cell.scenario import SonarSpec

__all__ = ["add_noise", "cast_ring", "ray_distances"]

_EMPTY_SEGMENTS = np.zeros((0, 4))
_EMPTY_CIRCLES = np.zeros((0, 3))


class _Rays:
    """A ray bundle as the constant matrices of the hit-test products.

    Per segment the features are ``[x1, y1, x2, y2, p x e, 1]`` and per circle
    ``[cx, cy, |c|^2 - r^2, 1]``; every quantity the hit tests need (``d x e``,
    ``(p - o) x e``, ``(p - o) x d``, ``(o - c) . d``, ``|o - c|^2 - r^2``) is linear in
    them, so one matrix product per shape kind gives the whole ``(K, R)`` table. Numpy call
    overhead dominates at these sizes, so fewer calls is what makes this fast.
    """

    __slots__ = ("cir_cols", "n", "seg_cols")

    def __init__(self, ox: np.ndarray, oy: np.ndarray, dx: np.ndarray, dy: np.ndarray) -> None:
        n = ox.shape[0]
        zero, one = np.zeros(n), np.ones(n)
        self.n = n
        self.seg_cols = np.block(
            [  # blocks: d x e | (p - o) x e | (p - o) x d
                [dy, -oy, dy],
                [-dx, ox, -dx],
                [-dy, oy, zero],
                [dx, -ox, zero],
                [zero, one, zero],
                [zero, zero, -(ox * dy - oy * dx)],
            ]
        )  # (6, 3R)
        self.cir_cols = np.block(
            [  # blocks: (o - c) . d | |o - c|^2 - r^2
                [-dx, -2.0 * ox],
                [-dy, -2.0 * oy],
                [zero, one],
                [ox * dx + oy * dy, ox * ox + oy * oy],
            ]
        )  # (4, 2R)


@lru_cache(maxsize=64)
def _ring_rays(count: int, beam_width_rad: float, rays_per_cone: int, radius_m: float) -> _Rays:
    """Body-frame rays of a sensor ring, ray-major: index ``j * S + i`` is ray j of sensor i."""
    if rays_per_cone < 1:
        raise ValueError(f"rays_per_cone must be >= 1, got {rays_per_cone}")
    mount = sensor_angles(count)
    if rays_per_cone == 1:
        spread = np.zeros(1)
    else:
        spread = np.linspace(-0.5 * beam_width_rad, 0.5 * beam_width_rad, rays_per_cone)
    ray_ang = (spread[:, None] + mount[None, :]).ravel()
    mount_r = np.tile(mount, rays_per_cone)
    return _Rays(
        radius_m * np.cos(mount_r), radius_m * np.sin(mount_r), np.cos(ray_ang), np.sin(ray_ang)
    )


def _scene_rows(
    segments: np.ndarray, circles: np.ndarray, xy: np.ndarray, c: float, s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Segment ``(K, 6)`` and circle ``(M, 4)`` features in the frame at ``xy`` [m] rotated by
    theta (``c, s = cos, sin``)."""
    rot_t = np.array([[c, -s], [s, c]])  # row @ rot_t == R(-theta) row: world -> frame
    seg = np.empty((segments.shape[0], 6))
    if seg.shape[0]:
        body = ((segments.reshape(-1, 2) - xy) @ rot_t).reshape(-1, 4)
        seg[:, :4] = body
        seg[:, 4] = body[:, 0] * body[:, 3] - body[:, 1] * body[:, 2]
        seg[:, 5] = 1.0
    cir = np.empty((circles.shape[0], 4))
    if cir.shape[0]:
        rel = circles[:, :2] - xy
        cir[:, :2] = rel @ rot_t
        cir[:, 2] = rel[:, 0] ** 2 + rel[:, 1] ** 2 - circles[:, 2] ** 2
        cir[:, 3] = 1.0
    return seg, cir


def _hit_distances(rays: _Rays, seg_rows: np.ndarray, cir_rows: np.ndarray) -> np.ndarray:
    """Distances ``(R,)`` [m] from ``rays`` to the shapes given as :func:`_scene_rows`."""
    n = rays.n
    best = np.full(n, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        if seg_rows.shape[0]:
            # o + t d = p + s e:  t = (p - o) x e / (d x e),  s = (p - o) x d / (d x e)
            prod = seg_rows @ rays.seg_cols
            denom = prod[:, :n]
            t = prod[:, n : 2 * n] / denom
            s = prod[:, 2 * n :] / denom
            # Parallel rays give inf or nan here and fail every test.
            ok = (t >= 0.0) & (s >= 0.0) & (s <= 1.0)
            np.minimum(best, np.where(ok, t, np.inf).min(axis=0), out=best)
        if cir_rows.shape[0]:
            # |o + t d - c|^2 = r^2 with |d| = 1:  t^2 + 2 b t + c0 = 0
            prod = cir_rows @ rays.cir_cols
            b, c0 = prod[:, :n], prod[:, n:]
            root = np.sqrt(b * b - c0)  # nan when the line misses the circle
            # Hit when the far root is ahead; from inside, the near root is <= 0 -> 0.
            t = np.where(root >= b, np.maximum(-(b + root), 0.0), np.inf)
            np.minimum(best, t.min(axis=0), out=best)
    return best


def ray_distances(
    origins: np.ndarray,
    dirs: np.ndarray,
    segments: np.ndarray | None = None,
    circles: np.ndarray | None = None,
) -> np.ndarray:
    """Distance along each ray to its first hit.

    Args:
        origins: ``(R, 2)`` ray start points [m].
        dirs: ``(R, 2)`` unit direction vectors.
        segments: ``(K, 4)`` wall segments ``[x1, y1, x2, y2]`` [m]; K may be 0.
        circles: ``(M, 3)`` circles ``[x, y, r]`` [m]; M may be 0.

    Returns:
        ``(R,)`` distances [m]; ``np.inf`` where nothing is hit, 0 for a ray starting
        inside a circle. A ray parallel to a segment does not hit it.
    """
    o = np.asarray(origins, dtype=np.float64).reshape(-1, 2)
    d = np.asarray(dirs, dtype=np.float64).reshape(-1, 2)
    seg = _EMPTY_SEGMENTS if segments is None else np.asarray(segments, np.float64).reshape(-1, 4)
    cir = _EMPTY_CIRCLES if circles is None else np.asarray(circles, np.float64).reshape(-1, 3)
    rays = _Rays(o[:, 0], o[:, 1], d[:, 0], d[:, 1])
    return _hit_distances(rays, *_scene_rows(seg, cir, np.zeros(2), 1.0, 0.0))


def cast_ring(
    pose: np.ndarray,
    robot_radius_m: float,
    spec: SonarSpec,
    segments: np.ndarray,
    circles: np.ndarray,
    rays_per_cone: int = 5,
) -> np.ndarray:
    """Noise-free ranges of a sonar ring mounted on the robot rim.

    Each sensor sits on the rim at its mounting angle and casts ``rays_per_cone`` rays
    spread evenly across its full cone; its reading is the smallest ray distance measured
    from the sensor, ``max_range`` when nothing is hit, clipped to ``[min_range, max_range]``.
    The scene is moved into the robot frame so the rays themselves are cached constants.

    Args:
        pose: ``(3,)`` robot pose ``[x, y, theta]`` [m, m, rad].
        robot_radius_m: Rim radius [m].
        spec: Sonar ring parameters.
        segments: ``(K, 4)`` wall segments ``[x1, y1, x2, y2]`` [m] (K may be 0).
        circles: ``(M, 3)`` circles ``[x, y, r]`` [m], not including this robot (M may be 0).
        rays_per_cone: Rays per sensor cone, >= 1.

    Returns:
        ``(S,)`` ranges [m], sensor order as :func:`sensor_angles`.
    """
    rays = _ring_rays(
        int(spec.count), float(spec.beam_width_rad), int(rays_per_cone), float(robot_radius_m)
    )
    pose = np.asarray(pose, dtype=np.float64)
    theta = float(pose[2])
    seg_rows, cir_rows = _scene_rows(segments, circles, pose[:2], math.cos(theta), math.sin(theta))
    dist = _hit_distances(rays, seg_rows, cir_rows)
    ranges = dist.reshape(-1, spec.count).min(axis=0)
    np.maximum(ranges, spec.min_range_m, out=ranges)
    np.minimum(ranges, spec.max_range_m, out=ranges)
    return ranges


def add_noise(ranges: np.ndarray, spec: SonarSpec, rng: np.random.Generator) -> np.ndarray:
    """Gaussian range noise plus dropouts, clipped to the sensor limits.

    Always draws ``2 * S`` random numbers (S normals, then S uniforms), whatever the values,
    so a seeded generator stays in step across runs.

    Args:
        ranges: ``(S,)`` true ranges [m].
        spec: Sonar parameters (``noise_std_m``, ``dropout``, range limits).
        rng: Generator owned by the caller.

    Returns:
        ``(S,)`` noisy ranges [m] in ``[min_range, max_range]``.
    """
    r = np.asarray(ranges, dtype=np.float64)
    noisy = r + spec.noise_std_m * rng.standard_normal(r.shape)
    dropped = rng.random(r.shape) < spec.dropout
    noisy = np.where(dropped, spec.max_range_m, noisy)
    return clamp(noisy, spec.min_range_m, spec.max_range_m)
