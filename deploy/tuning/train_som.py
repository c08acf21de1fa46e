"""Train the Kohonen map on readings from random local scenes and write the weights file.

Readings come from :mod:`deploy.tuning.sonar_scenes` cast with the simulator's sonar model
(``world_sim.sonar.cast_ring`` + ``add_noise``); a held-back fraction is used only to report
the quantization and topographic errors. Same seed, same weights.

Example:
    python -m deploy.tuning.train_som --seed 7 --size 10x10 --samples 12000
    python -m deploy.tuning.train_som --out /tmp/som.npz --size 4x4 --samples 500
"""

from __future__ import annotations

import argparse
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cell.scenario import SonarSpec
from deploy.tuning.sonar_scenes import random_readings
from protocol.cli import Parser
from robot_agent.config import PlannerConfig, TrainConfig, load_config
from robot_agent.som import (
    Som,
    SomMeta,
    quantization_error,
    save_som,
    topographic_error,
    train_weights,
)

__all__ = ["TrainResult", "default_weights_path", "main", "train"]

log = logging.getLogger("deploy.tuning.train_som")
ROBOT_RADIUS_M = 0.25  # [m] rim radius of the robots the map is trained for


@dataclass(frozen=True)
class TrainResult:
    """A trained map with its metadata and held-back errors."""

    som: Som
    meta: SomMeta
    quantization_error: float  # normalised range units
    topographic_error: float  # fraction of held-back readings


def train(
    rows: int,
    cols: int,
    samples: int,
    seed: int,
    schedule: TrainConfig,
    spec: SonarSpec | None = None,
    robot_radius_m: float = ROBOT_RADIUS_M,
) -> TrainResult:
    """Generate readings, train a ``rows x cols`` map and measure it on held-back readings.

    Args:
        rows, cols: Map size [nodes].
        samples: Readings generated in total (training + held back).
        seed: Seed of the one generator used for scenes, noise and training.
        schedule: Epochs, learning-rate and neighbourhood schedule, hold-back fraction.
        spec: Sonar model (default: the simulator's default ring).
        robot_radius_m: Rim radius the sonars sit on [m].
    """
    spec = SonarSpec() if spec is None else spec
    rng = np.random.default_rng(seed)
    x = random_readings(rng, samples, robot_radius_m, spec) / spec.max_range_m
    n_hold = max(1, int(round(schedule.holdout_fraction * samples)))
    x_train, x_hold = x[n_hold:], x[:n_hold]
    w = train_weights(x_train, rows, cols, schedule.epochs, (schedule.lr_start, schedule.lr_end),
                      (schedule.sigma_start, schedule.sigma_end), rng)
    meta = SomMeta(sonar_count=spec.count, beam_width_rad=spec.beam_width_rad,
                   min_range_m=spec.min_range_m, max_range_m=spec.max_range_m,
                   robot_radius_m=robot_radius_m, seed=seed, samples=samples)
    return TrainResult(
        som=Som(w, rows, cols, spec.max_range_m),
        meta=meta,
        quantization_error=quantization_error(w, x_hold),
        topographic_error=topographic_error(w, x_hold, rows, cols),
    )


def default_weights_path(cfg: PlannerConfig) -> Path:
    """Where the shipped weights file lives (``robot_agent/data/<som.weights_file>``)."""
    return Path(__file__).resolve().parent / "data" / cfg.som.weights_file


def _size(text: str) -> tuple[int, int]:
    try:
        rows, cols = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--size: expected ROWSxCOLS, got {text!r}") from None
    if rows < 1 or cols < 1:
        raise argparse.ArgumentTypeError(f"--size: rows and cols must be >= 1, got {text!r}")
    return rows, cols


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; prints the held-back errors and the output path."""
    cfg = load_config()
    t = cfg.som.train
    ap = Parser(prog="python -m deploy.tuning.train_som", description=__doc__,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=t.seed, help=f"RNG seed (default {t.seed})")
    ap.add_argument("--size", type=_size, default=(cfg.som.rows, cfg.som.cols),
                    help=f"map ROWSxCOLS (default {cfg.som.rows}x{cfg.som.cols})")
    ap.add_argument("--samples", type=int, default=t.samples,
                    help=f"readings generated (default {t.samples})")
    ap.add_argument("--out", type=Path, default=default_weights_path(cfg), help="weights .npz")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s train_som %(levelname)s %(message)s")
    t0 = time.perf_counter()
    rows, cols = args.size
    res = train(rows, cols, args.samples, args.seed, t)
    save_som(args.out, res.som, res.meta)
    log.info("trained %dx%d map on %d readings in %.1f s", rows, cols, args.samples,
             time.perf_counter() - t0)
    print(f"seed={args.seed} size={rows}x{cols} samples={args.samples} "
          f"quantization_error={res.quantization_error:.4f} "
          f"topographic_error={res.topographic_error:.4f} -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
