"""Draw the shop_floor scenario's layout (docs/shop-floor.png): machines, stations, the robot's
start and goal, the vehicles' routes, no run.

    .venv/bin/python docs/shop_floor_figure.py [--scenario shop_floor] [--out docs/shop-floor.png]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from cell.scenario import load_scenario  # noqa: E402
from deploy.plot import draw_map  # noqa: E402


def main(scenario: str, out: Path) -> None:
    s = load_scenario(scenario)
    draw_map(s, [], out, title=f"{s.name}: layout, stations and vehicle routes (dotted: scenario routes)")
    print(f"wrote {out}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="shop_floor", help="shipped name or YAML path (default shop_floor)")
    ap.add_argument("--out", type=Path, default=Path("docs/shop-floor.png"))
    args = ap.parse_args()
    main(args.scenario, args.out)
