"""The production plot of a sweep with transport jobs: throughput and lateness against fleet size,
one line per planner variant and link (latency, loss), means over seeds; the throughput bound
(every robot back to back with the floor to itself) dashed; runs that collided or left jobs
undone marked with a cross.

    path = write_fleet_plot(collect_rows(Path("runs/fleet")), Path("runs/fleet/production.png"))
"""

from __future__ import annotations

import statistics
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from deploy.results import number_or_none


def fleet_size(row: dict[str, Any]) -> int:
    """Robots in the run: the sweep's --fleet, else the robots of its production record."""
    if row.get("fleet") not in (None, ""):
        return int(float(row["fleet"]))
    return len({k.split(".")[2] for k in row if k.startswith("production.robots.")})


def _series(rows: Sequence[dict[str, Any]]) -> dict[str, dict[int, list[dict[str, Any]]]]:
    """label -> fleet size -> rows."""
    out: dict[str, dict[int, list[dict[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        if not number_or_none(r.get("production.total")):
            continue
        lat, loss = number_or_none(r.get("latency_ms")), number_or_none(r.get("loss"))
        link = "no link" if lat is None else f"{lat:g} ms, {100 * (loss or 0):g} % loss"
        out[f"{r.get('variant', '?')}, {link}"][fleet_size(r)].append(r)
    return out


def write_fleet_plot(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Draw the plot (see the module docstring) to ``path``; returns it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = _series(rows)
    fig, (ax_t, ax_l) = plt.subplots(1, 2, figsize=(11, 4.2))
    bound: dict[int, list[float]] = defaultdict(list)
    for label, by_size in sorted(series.items()):
        sizes = sorted(by_size)
        thr = [statistics.fmean(number_or_none(r.get("production.throughput_per_h")) or 0.0 for r in by_size[n])
               for n in sizes]
        late = [statistics.fmean(number_or_none(r.get("production.lateness_mean_s")) or 0.0 for r in by_size[n])
                for n in sizes]
        (line,) = ax_t.plot(sizes, thr, "o-", label=label)
        ax_l.plot(sizes, late, "o-", color=line.get_color(), label=label)
        for n in sizes:
            for r in by_size[n]:
                b = number_or_none(r.get("production.throughput_bound_per_h"))
                if b:
                    bound[n].append(b)
                bad = r.get("collided") in (True, "True", "true") or (
                    number_or_none(r.get("production.completed")) != number_or_none(r.get("production.total")))
                if bad:
                    ax_t.plot([n], [number_or_none(r.get("production.throughput_per_h")) or 0.0], "x",
                              color="red", markersize=9)
    if bound:
        sizes = sorted(bound)
        ax_t.plot(sizes, [statistics.fmean(bound[n]) for n in sizes], "k--", label="bound: floor to itself")
    ax_t.set(xlabel="robots", ylabel="throughput [jobs/h]", title="Throughput (x: collision or jobs left)")
    ax_l.set(xlabel="robots", ylabel="mean lateness [s] (delivery - deadline)", title="Lateness")
    ax_l.axhline(0.0, color="grey", linewidth=0.8)
    for ax in (ax_t, ax_l):
        ax.grid(alpha=0.3)
        ax.xaxis.get_major_locator().set_params(integer=True)
    ax_t.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
