"""The three plots of a sweep: success and collision rate against latency, one panel per loss level
(95 % Wilson intervals; a variant that uses no link is a dashed level line); mean time ratio of the
runs that reached the goal against latency; the distribution of minimum clearance per variant and
latency. A sweep with a single latency gets bars per planner instead of lines. matplotlib is
imported only when there is something to draw.

    paths = write_plots(read_results("runs/sw/results.csv"), "runs/sw")
    # -> runs/sw/rates_vs_latency.png, time_ratio_vs_latency.png, clearance.png
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from deploy.results import Run, to_runs
from deploy.stats import NO_LINK, Cell, Link, group, mean_ci_half, rate_pct, variant_order

PLOTS = ("rates_vs_latency.png", "time_ratio_vs_latency.png", "clearance.png")
DODGE = 0.012  # x offset between variants in the latency plots, as a fraction of the latency span
RATES = (("reached", "success rate [%]"), ("collision", "collision rate [%]"))  # (outcome, axis label)
TIME_RATIO_LABEL = "time to goal / straight-line bound"
TIME_RATIO_TITLE = "Time ratio of the runs that reached the goal (mean, 95 % CI)"


@dataclass(frozen=True)
class _Layout:
    """What every plot of one sweep shares: the runs grouped, the axes' values and the colours."""

    groups: dict[tuple[str, Link], list[Run]]
    variants: list[str]
    linked: list[str]  # the variants that use a link
    latencies: list[float]  # [ms]
    losses: list[float]
    colors: dict[str, str]
    dodge: dict[str, float]  # [ms] x offset of each linked variant


def write_plots(rows: Iterable[dict[str, Any]] | Sequence[Run], out: str | Path) -> list[Path]:
    """Draw the three plots into ``out``.

    Args:
        rows: results.csv rows (as read or as collect_rows made them) or Run records.
        out: the folder to draw into (made if missing).

    Returns:
        The paths of the plots, in the order of ``PLOTS``; none without runs.
    """
    runs = list(rows)
    if runs and not isinstance(runs[0], Run):
        runs = to_runs(runs)
    if not runs:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lay = _layout(runs, plt.rcParams["axes.prop_cycle"].by_key()["color"])
    if len(lay.latencies) == 1:  # one link setting per loss level: bars per planner say more than lines
        paths = [_bar_rates_plot(plt, runs, lay, out), _bar_time_ratio_plot(plt, lay, out)]
    else:
        paths = [_rates_plot(plt, runs, lay, out), _time_ratio_plot(plt, lay, out)]
    return paths + [_clearance_plot(plt, matplotlib, lay, out)]


def _layout(runs: Sequence[Run], palette: list[str]) -> _Layout:
    groups = group(runs)
    variants = variant_order(runs)
    linked = [v for v in variants if any(k[0] == v and k[1] is not None for k in groups)]
    latencies = sorted({k[1][0] for k in groups if k[1] is not None}) or [0.0]
    losses = sorted({k[1][1] for k in groups if k[1] is not None}) or [0.0]
    colors = dict(zip(variants, palette * 3, strict=False))
    span = (max(latencies) - min(latencies)) or 100.0
    dodge = {v: (i - (len(linked) - 1) / 2) * DODGE * span for i, v in enumerate(linked)}
    return _Layout(groups, variants, linked, latencies, losses, colors, dodge)


# --------------------------------------------------------------------------- against latency


def _rates_plot(plt: Any, runs: Sequence[Run], lay: _Layout, out: Path) -> Path:
    """Success (top row) and collision rate (bottom row) against latency, a column per loss level."""
    fig, axes = plt.subplots(2, len(lay.losses), figsize=(4.2 * len(lay.losses) + 1, 7), squeeze=False, sharex=True)
    for ax_row, (outcome, ylabel) in zip(axes, RATES, strict=True):
        for ax, loss in zip(ax_row, lay.losses, strict=True):
            _rate_panel(ax, lay, loss, outcome)
            ax.set_ylabel(ylabel)
            ax.set_ylim(-3, 103)
    axes[0][0].legend(fontsize=8, loc="best")
    fig.suptitle(f"Success and collisions vs latency ({len(runs)} runs, 95 % Wilson intervals)")
    fig.tight_layout()
    return _save(fig, out / PLOTS[0], plt)


def _rate_panel(ax: Any, lay: _Layout, loss: float, outcome: str) -> None:
    """One panel: the rate of ``outcome`` of each variant at one loss level."""
    for v in lay.variants:
        if v in lay.linked:
            xs, ys, lo, hi = [], [], [], []
            for lat in lay.latencies:
                rs = lay.groups.get((v, (lat, loss)), [])
                if not rs:
                    continue
                y, below, above = rate_pct(rs, outcome)
                xs.append(lat + lay.dodge[v])
                ys.append(y)
                lo.append(below)
                hi.append(above)
            ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", capsize=3, color=lay.colors[v], label=v)
        elif (v, None) in lay.groups:
            ax.axhline(rate_pct(lay.groups[(v, None)], outcome)[0], ls="--", color=lay.colors[v],
                       label=f"{v} ({NO_LINK})")
    _latency_axis(ax, loss)


def _time_ratio_plot(plt: Any, lay: _Layout, out: Path) -> Path:
    """Mean time ratio of the runs that reached the goal against latency, a panel per loss level."""
    fig, axes = plt.subplots(1, len(lay.losses), figsize=(4.2 * len(lay.losses) + 1, 3.8), squeeze=False,
                             sharey=True)
    for ax, loss in zip(axes[0], lay.losses, strict=True):
        for v in lay.variants:
            if v in lay.linked:
                pts = [(lat, Cell.of(lay.groups.get((v, (lat, loss)), [])).time_ratios) for lat in lay.latencies]
                pts = [(lat, tr) for lat, tr in pts if tr]
                ax.errorbar([p[0] + lay.dodge[v] for p in pts], [statistics.fmean(p[1]) for p in pts],
                            yerr=[mean_ci_half(p[1]) for p in pts], marker="o", capsize=3, color=lay.colors[v],
                            label=v)
            elif (v, None) in lay.groups and Cell.of(lay.groups[(v, None)]).time_ratios:
                ax.axhline(statistics.fmean(Cell.of(lay.groups[(v, None)]).time_ratios), ls="--",
                           color=lay.colors[v], label=f"{v} ({NO_LINK})")
        _latency_axis(ax, loss)
    axes[0][0].set_ylabel(TIME_RATIO_LABEL)
    axes[0][0].legend(fontsize=8, loc="best")
    fig.suptitle(TIME_RATIO_TITLE)
    fig.tight_layout()
    return _save(fig, out / PLOTS[1], plt)


def _latency_axis(ax: Any, loss: float) -> None:
    ax.set_title(f"loss {loss:g}")
    ax.set_xlabel("one-way latency [ms]")
    ax.grid(True, alpha=0.3)


# --------------------------------------------------------------------------- bars (a single latency)


def _cell_runs(lay: _Layout, v: str, loss: float) -> list[Run]:
    """The runs of ``v`` at the sweep's one latency and ``loss``; a link-less variant's runs alone."""
    return lay.groups.get((v, (lay.latencies[0], loss))) or lay.groups.get((v, None)) or []


def _bar_rates_plot(plt: Any, runs: Sequence[Run], lay: _Layout, out: Path) -> Path:
    """Success and collision rate per planner as bars, a column per loss level."""
    latency = lay.latencies[0]
    fig, axes = plt.subplots(2, len(lay.losses), figsize=(max(6.5, 4.2 * len(lay.losses) + 1), 7), squeeze=False)
    for ax_row, (outcome, ylabel) in zip(axes, RATES, strict=True):
        for ax, loss in zip(ax_row, lay.losses, strict=True):
            for i, v in enumerate(lay.variants):
                rs = _cell_runs(lay, v, loss)
                if rs:
                    y, lo, hi = rate_pct(rs, outcome)
                    ax.bar(i, y, color=lay.colors[v], yerr=[[lo], [hi]], capsize=4)
                    ax.annotate(f"{y:.1f}", (i, y + hi + 1), ha="center", fontsize=8)
            ax.set_xticks(range(len(lay.variants)), lay.variants, fontsize=8)
            ax.set_ylabel(ylabel)
            ax.set_ylim(0, 108)
            ax.set_title(f"{latency:g} ms, loss {loss:g} (no-link planners: alone)", fontsize=9)
            ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(f"Success and collisions per planner ({len(runs)} runs, 95 % Wilson intervals)")
    fig.tight_layout()
    return _save(fig, out / PLOTS[0], plt)


def _bar_time_ratio_plot(plt: Any, lay: _Layout, out: Path) -> Path:
    """Mean time ratio per planner as bars, a panel per loss level."""
    fig, axes = plt.subplots(1, len(lay.losses), figsize=(max(6.5, 4.2 * len(lay.losses) + 1), 3.8), squeeze=False)
    for ax, loss in zip(axes[0], lay.losses, strict=True):
        for i, v in enumerate(lay.variants):
            tr = Cell.of(_cell_runs(lay, v, loss)).time_ratios
            if tr:
                ax.bar(i, statistics.fmean(tr), color=lay.colors[v], yerr=mean_ci_half(tr), capsize=4)
        ax.set_xticks(range(len(lay.variants)), lay.variants, fontsize=8)
        ax.set_ylabel(TIME_RATIO_LABEL)
        ax.set_title(f"{lay.latencies[0]:g} ms, loss {loss:g}", fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(TIME_RATIO_TITLE)
    fig.tight_layout()
    return _save(fig, out / PLOTS[1], plt)


# --------------------------------------------------------------------------- clearance


def _clearance_plot(plt: Any, matplotlib: Any, lay: _Layout, out: Path) -> Path:
    """Box plot of the minimum clearance per variant and latency (all loss levels pooled)."""
    labels, data = _clearance_boxes(lay)
    fig, ax = plt.subplots(figsize=(7.5, 0.45 * len(labels) + 1.6))
    horizontal = ({"orientation": "horizontal"} if tuple(int(x) for x in matplotlib.__version__.split(".")[:2]) >= (3, 10)
                  else {"vert": False})
    ax.boxplot(data, whis=(5, 95), showfliers=True, flierprops={"markersize": 2}, **horizontal)
    ax.set_yticks(range(1, len(labels) + 1), labels, fontsize=8)
    ax.axvline(0.0, color="red", lw=1, ls=":", label="contact")
    ax.invert_yaxis()
    ax.set_xlabel("minimum clearance over the run [m] (boundary to boundary; all loss levels)")
    ax.grid(True, axis="x", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("Distribution of minimum clearance (box: quartiles, whiskers: 5-95 %)")
    fig.tight_layout()
    return _save(fig, out / PLOTS[2], plt)


def _clearance_boxes(lay: _Layout) -> tuple[list[str], list[list[float]]]:
    """A label and the clearances [m] of each box: per variant and latency, or once without a link."""
    labels, data = [], []
    for v in lay.variants:
        lats = sorted({k[1][0] for k in lay.groups if k[0] == v and k[1] is not None})
        if not lats:
            data.append([r.min_clearance_m for r in lay.groups.get((v, None), []) if r.min_clearance_m is not None])
            labels.append(f"{v} ({NO_LINK})")
        for lat in lats:
            data.append([r.min_clearance_m for (vv, link), rs in lay.groups.items() if vv == v and link and link[0] == lat
                         for r in rs if r.min_clearance_m is not None])
            labels.append(f"{v} @ {lat:g} ms")
    return labels, data


def _save(fig: Any, path: Path, plt: Any) -> Path:
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
