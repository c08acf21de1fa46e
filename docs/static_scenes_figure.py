"""Draw the fuzzy planner alone on generated static scenes (docs/static-scenes.png).

    .venv/bin/python docs/static_scenes_figure.py [--seed 0] [--out docs/static-scenes.png]

One row per kind (U trap, door, zig-zag, post room), five scenes each, from the generator in
``tests/robot_agent/static_scenes.py``; run in process with ``deploy.tuning.onboard_loop``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from cell.scenario import scenario_from_dict  # noqa: E402
from deploy.tuning.onboard_loop import run_closed_loop  # noqa: E402
from robot_agent.fuzzy_planner import FuzzyPlanner  # noqa: E402
from tests.robot_agent.static_scenes import generated_scenes  # noqa: E402

KINDS = ("u", "door", "zigzag", "posts")


def main(seed: int, out: Path) -> None:
    scenes = generated_scenes(per_kind=5, seed=seed)
    planner = FuzzyPlanner.from_package()
    fig, axes = plt.subplots(len(KINDS), 5, figsize=(15, 12))
    for row, kind in enumerate(KINDS):
        for col in range(5):
            key = f"{kind}_{col}"
            scene = scenes[key]
            summary, rows = run_closed_loop(scenario_from_dict(scene, key), seed=0, planner=planner)
            r = summary["robots"]["amr1"]
            ax = axes[row, col]
            for wall in scene["walls"]:
                xs, ys = zip(*wall, strict=True)
                ax.plot(xs, ys, color="0.2", lw=1.5)
            ax.plot([float(p["x"]) for p in rows], [float(p["y"]) for p in rows], "b-", lw=1.0)
            ax.plot(*scene["robots"][0]["start"], "gs", ms=6)
            ax.plot(*scene["robots"][0]["goal"], "r*", ms=10)
            time = f"{r['time_to_goal_s']:.0f} s" if r["outcome"] == "reached" else ""
            ax.set_title(f"{key}: {r['outcome']} {time}", fontsize=9)
            ax.set_aspect("equal")
            ax.tick_params(labelsize=7)
    fig.suptitle(f"Fuzzy planner alone on generated static scenes (generator seed {seed})")
    fig.tight_layout()
    fig.savefig(out, dpi=70)
    print(f"wrote {out}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="generator seed (default 0)")
    ap.add_argument("--out", type=Path, default=Path("docs/static-scenes.png"))
    args = ap.parse_args()
    main(args.seed, args.out)
