"""Kohonen self-organising map for classifying sonar readings into obstacle patterns.

Inputs are normalised as ``x = ranges / max_range_m`` (so each component is in
``[min_range/max_range, 1]``). The map is a ``rows x cols`` rectangular grid; node ``k`` sits
at grid cell ``(k // cols, k % cols)``. Training is online and seeded: per presented reading
the best-matching unit (BMU) and its Gaussian grid neighbourhood move towards it, with the
learning rate and neighbourhood radius decaying exponentially.

Shapes: readings ``(N, S)`` or ``(S,)`` [m]; prototypes ``(rows * cols, S)`` normalised.

Example:
    som = Som(train_weights(x, 10, 10, epochs=4, lr=(0.5, 0.01), sigma=(4.0, 0.6),
                            rng=np.random.default_rng(7)), 10, 10, max_range_m=5.0)
    node = som.classify(ranges)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "Som",
    "SomMeta",
    "grid_coords",
    "load_som",
    "quantization_error",
    "save_som",
    "topographic_error",
    "train_weights",
]


def grid_coords(rows: int, cols: int) -> np.ndarray:
    """``(rows * cols, 2)`` integer grid coordinates ``[row, col]`` of every node."""
    k = np.arange(rows * cols)
    return np.stack([k // cols, k % cols], axis=1)


def train_weights(
    x: np.ndarray,
    rows: int,
    cols: int,
    epochs: int,
    lr: tuple[float, float],
    sigma: tuple[float, float],
    rng: np.random.Generator,
) -> np.ndarray:
    """Train a map online on normalised readings.

    Args:
        x: ``(N, S)`` normalised training readings.
        rows, cols: Map size [nodes].
        epochs: Passes over ``x`` (each in a fresh random order).
        lr: Learning rate at the start and end (exponential decay).
        sigma: Neighbourhood radius [nodes] at the start and end (exponential decay).
        rng: Seeded generator; the only source of randomness.

    Returns:
        ``(rows * cols, S)`` prototypes.
    """
    x = np.asarray(x, dtype=np.float64)
    n_nodes = rows * cols
    w = x[rng.choice(x.shape[0], size=n_nodes, replace=x.shape[0] < n_nodes)].copy()
    g = grid_coords(rows, cols).astype(np.float64)
    grid_d2 = ((g[:, None, :] - g[None, :, :]) ** 2).sum(axis=-1)  # (nodes, nodes)
    order = np.concatenate([rng.permutation(x.shape[0]) for _ in range(epochs)])
    frac = np.arange(order.size) / max(order.size - 1, 1)
    lrs = lr[0] * (lr[1] / lr[0]) ** frac
    inv_2s2 = 0.5 / (sigma[0] * (sigma[1] / sigma[0]) ** frac) ** 2
    for t, i in enumerate(order):
        xi = x[i]
        diff = xi - w
        bmu = int(np.argmin(np.einsum("ij,ij->i", diff, diff)))
        h = lrs[t] * np.exp(-grid_d2[bmu] * inv_2s2[t])
        w += h[:, None] * diff
    return w


def _bmu2(w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``(N, 2)`` indices of the best and second-best matching units."""
    d2 = (x * x).sum(1)[:, None] - 2.0 * x @ w.T + (w * w).sum(1)[None, :]
    return np.argsort(d2, axis=1)[:, :2]


def quantization_error(w: np.ndarray, x: np.ndarray) -> float:
    """Mean Euclidean distance from each normalised reading to its BMU prototype."""
    bmu = _bmu2(w, x)[:, 0]
    return float(np.linalg.norm(x - w[bmu], axis=1).mean())


def topographic_error(w: np.ndarray, x: np.ndarray, rows: int, cols: int) -> float:
    """Fraction of readings whose best and second-best units are not grid neighbours.

    Neighbours are the 8 cells around a node (Chebyshev grid distance 1).
    """
    b = _bmu2(w, x)
    g = grid_coords(rows, cols)
    cheb = np.abs(g[b[:, 0]] - g[b[:, 1]]).max(axis=1)
    return float((cheb > 1).mean())


@dataclass(frozen=True)
class SomMeta:
    """What a weights file was trained for (checked against the live sonar at load)."""

    sonar_count: int
    beam_width_rad: float  # [rad]
    min_range_m: float  # [m]
    max_range_m: float  # [m]
    robot_radius_m: float  # [m]
    seed: int
    samples: int


@dataclass(frozen=True)
class Som:
    """A trained map with a vectorised BMU lookup on raw ranges [m]."""

    weights: np.ndarray  # (nodes, S) normalised prototypes
    rows: int
    cols: int
    max_range_m: float  # [m] normalisation scale
    _wt: np.ndarray = field(init=False, repr=False)
    _wsq: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        w = np.ascontiguousarray(self.weights, dtype=np.float64)
        object.__setattr__(self, "_wt", np.ascontiguousarray(w.T * (2.0 / self.max_range_m)))
        object.__setattr__(self, "_wsq", (w * w).sum(axis=1))

    @property
    def prototypes_m(self) -> np.ndarray:
        """``(nodes, S)`` prototype ranges [m]."""
        return self.weights * self.max_range_m

    def classify(self, readings: np.ndarray) -> np.ndarray | int:
        """Best-matching unit of each reading.

        Args:
            readings: ``(N, S)`` or ``(S,)`` ranges [m].

        Returns:
            ``(N,)`` node indices, or an int for a single reading.
        """
        # argmin |x/s - w|^2 = argmin (|w|^2 - 2 x.w / s)
        scores = self._wsq - readings @ self._wt
        if scores.ndim == 1:
            return int(scores.argmin())
        return scores.argmin(axis=1)


def save_som(path: Path, som: Som, meta: SomMeta) -> None:
    """Write prototypes and metadata to a ``.npz`` file."""
    np.savez_compressed(
        path, weights=som.weights, rows=som.rows, cols=som.cols,
        normalisation="ranges / max_range_m",
        **{k: v for k, v in meta.__dict__.items()},
    )


def load_som(path: Path) -> tuple[Som, SomMeta]:
    """Read a file written by :func:`save_som`."""
    with np.load(path) as f:
        meta = SomMeta(
            sonar_count=int(f["sonar_count"]), beam_width_rad=float(f["beam_width_rad"]),
            min_range_m=float(f["min_range_m"]), max_range_m=float(f["max_range_m"]),
            robot_radius_m=float(f["robot_radius_m"]), seed=int(f["seed"]),
            samples=int(f["samples"]),
        )
        som = Som(np.array(f["weights"]), int(f["rows"]), int(f["cols"]), meta.max_range_m)
    return som, meta
