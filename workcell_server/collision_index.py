"""Collision index C(t) of Section III of the paper (pure numpy kernel).

C = |p|^2 / (p . (v_a - v_o)) with p = r_o - r_a: the obstacle's distance divided by the
closing speed along the line of sight, i.e. a collision expectation time in seconds.
Receding or non-closing pairs (denominator <= CLOSING_EPS_M2PS) get ``np.inf`` so a ``min``
ignores them; coincident positions (|p| <= COINCIDENT_EPS_M) get 0.0 (collision now).
All inputs share a trailing axis of size 2 ([m] and [m/s]) and broadcast over leading axes,
e.g. (N, 2) rows, (R, M, 2) or (K, M, 2). Never returns NaN for finite input.

    c_s = collision_index(np.array([[0.0, 4.0]]), np.array([[0.0, 0.3]]), np.array([[0.0, -0.2]]))
    # head-on at 4 m closing at 0.5 m/s: c_s == array([8.0])
"""

from __future__ import annotations

import numpy as np

COINCIDENT_EPS_M = 1e-9  # [m] |p| at or below this counts as coincident -> C = 0
CLOSING_EPS_M2PS = 1e-12  # [m^2/s] p.(v_a - v_o) at or below this counts as not closing -> inf


def collision_index_xy(
    px: np.ndarray, py: np.ndarray, dvx: np.ndarray, dvy: np.ndarray
) -> np.ndarray:
    """Collision index from split components (the fast path used by the search).

    Args:
        px, py: components of p = r_o - r_a [m], any broadcastable shapes.
        dvx, dvy: components of v_a - v_o [m/s].

    Returns:
        C [s], broadcast shape of the inputs; inf when not closing, 0.0 when coincident.
    """
    num = px * px + py * py  # [m^2]
    den = px * dvx + py * dvy  # [m^2/s]
    closing = den > CLOSING_EPS_M2PS
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        c = np.where(closing, num / np.where(closing, den, 1.0), np.inf)
    return np.where(num <= COINCIDENT_EPS_M * COINCIDENT_EPS_M, 0.0, c)


def collision_index(p: np.ndarray, v_a: np.ndarray, v_o: np.ndarray) -> np.ndarray:
    """Collision index between robot and obstacle(s).

    Args:
        p: r_o - r_a, shape (..., 2) [m].
        v_a: robot velocity, shape (..., 2) [m/s].
        v_o: obstacle velocity, shape (..., 2) [m/s].

    Returns:
        C [s], shape of the broadcast leading axes; ``np.inf`` if receding or zero closing
        speed, 0.0 if the positions coincide.
    """
    p = np.asarray(p, dtype=np.float64)
    dv = np.asarray(v_a, dtype=np.float64) - np.asarray(v_o, dtype=np.float64)
    return collision_index_xy(p[..., 0], p[..., 1], dv[..., 0], dv[..., 1])
