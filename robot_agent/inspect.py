"""Draw the learned map: each prototype as a small polar range plot with its sector safeties,
plus the rule table, to a PNG.

Example:
    python -m robot_agent.inspect --out /tmp/som.png
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from cell.geometry import sensor_angles
from protocol.cli import Parser
from robot_agent.fuzzy_planner import FuzzyPlanner

__all__ = ["draw", "main"]

log = logging.getLogger("robot_agent.inspect")


def draw(planner: FuzzyPlanner, out: Path) -> None:
    """Render prototypes (rows x cols polar plots) and the rule table into ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    som, cfg = planner.som, planner.cfg
    rows, cols = som.rows, som.cols
    fig = plt.figure(figsize=(1.5 * cols + 5.5, 1.5 * rows + 0.6))
    grid = fig.add_gridspec(rows, cols + 4)
    ang = sensor_angles(planner.meta.sonar_count)
    ang_closed = np.append(ang, ang[0])
    centres = np.radians(cfg.sectors.centres_deg)
    cmap = plt.get_cmap("RdYlGn")
    rmax = planner.meta.max_range_m
    for k, proto in enumerate(som.prototypes_m):
        ax = fig.add_subplot(grid[k // cols, k % cols], projection="polar")
        ax.set_theta_zero_location("N")  # heading up, CCW = left
        ax.bar(centres, planner.pattern_depth[k], width=np.radians(26.0), bottom=0.0,
               color=cmap(planner.pattern_safety[k]), alpha=0.6, linewidth=0)
        ax.plot(ang_closed, np.append(proto, proto[0]), "k-", lw=0.8)
        ax.set_ylim(0.0, rmax)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(str(k), fontsize=6, pad=1)
    ax = fig.add_subplot(grid[:, cols:])
    rules = np.array(cfg.inference.rules)
    weights = np.array(cfg.inference.weights)
    ax.imshow(weights, cmap="Blues", vmin=0.0, vmax=1.0)
    names = cfg.output.names
    for (i, j), n in np.ndenumerate(rules):
        ax.text(j, i, f"{names[n]}\n{weights[i, j]:.2f}", ha="center", va="center", fontsize=6)
    ax.set_xticks(range(len(centres)), [f"{c:+.0f}" for c in cfg.sectors.centres_deg],
                  fontsize=7)
    ax.set_yticks(range(rules.shape[0]), [t.name for t in cfg.dead_reckoning.terms], fontsize=7)
    ax.set_xlabel("steering sector [deg] (safe)")
    ax.set_ylabel("dead-reckoning term")
    ax.set_title("rules: output term / weight", fontsize=9)
    fig.suptitle(f"Kohonen prototypes {rows}x{cols} (black: ranges, heading up; bars: sector "
                 f"depth coloured by safety, red 0 .. green 1)", fontsize=9)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """CLI entry point."""
    ap = Parser(prog="python -m robot_agent.inspect", description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("som_prototypes.png"), help="PNG path")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s inspect %(levelname)s %(message)s")
    draw(FuzzyPlanner.from_package(), args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
