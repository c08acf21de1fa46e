"""Plots and a Markdown report of a sweep, from its results.csv (or the rows the sweep collected).

Plots: success and collision rate against latency, one panel per loss level (95 % Wilson
intervals; a variant that uses no link is a dashed level line); mean time ratio of the runs
that reached the goal against latency; the distribution of minimum clearance per variant and
latency. The report tabulates success, collisions, time ratio and clearance per planner x
latency x loss, embeds the plots, and compares the variants pairwise on the same scenarios
and seeds (exact McNemar test on the runs where exactly one of the two collided), saying
plainly where one does better or worse.

    python -m deploy report runs/sweep            # -> runs/sweep/report.md (+ the plots)
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from deploy.results import Run, read_results, to_runs
from deploy.stats import (
    NO_LINK,
    Cell,
    Paired,
    group,
    link_key,
    mean_ci_half,
    paired,
    quantile,
    rate_pct,
    variant_order,
    wilson,
)
from protocol.cli import EXIT_USAGE

ALPHA = 0.05  # significance level of the paired comparisons
PLOTS = ("rates_vs_latency.png", "time_ratio_vs_latency.png", "clearance.png")
COMPARISONS = (  # (a, b): "a vs b", reported when both are in the results
    ("fuzzy+workcell", "fuzzy"),
    ("fuzzy+vo", "fuzzy+workcell"),
    ("fuzzy+vo", "fuzzy"),
    ("fuzzy", "direct"),
)
DODGE = 0.012  # x offset between variants in the latency plots, as a fraction of the latency span


# --------------------------------------------------------------------------- plots


def write_plots(rows: Iterable[dict[str, Any]] | Sequence[Run], out: str | Path) -> list[Path]:
    """Draw the three plots into ``out``; returns their paths (none without runs)."""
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
    groups = group(runs)
    variants = variant_order(runs)
    linked = [v for v in variants if any(k[0] == v and k[1] is not None for k in groups)]
    latencies = sorted({k[1][0] for k in groups if k[1] is not None}) or [0.0]
    losses = sorted({k[1][1] for k in groups if k[1] is not None}) or [0.0]
    colors = dict(zip(variants, plt.rcParams["axes.prop_cycle"].by_key()["color"] * 3, strict=False))
    span = (max(latencies) - min(latencies)) or 100.0
    dodge = {v: (i - (len(linked) - 1) / 2) * DODGE * span for i, v in enumerate(linked)}  # [ms] x offsets
    paths = []

    def rate_panels(ax_row, metric: str, ylabel: str) -> None:
        for ax, loss in zip(ax_row, losses, strict=True):
            for v in variants:
                if v in linked:
                    xs, ys, lo, hi = [], [], [], []
                    for lat in latencies:
                        rs = groups.get((v, (lat, loss)), [])
                        if not rs:
                            continue
                        k = sum(r.outcome == metric for r in rs)
                        a, b = wilson(k, len(rs))
                        xs.append(lat + dodge[v])
                        ys.append(100 * k / len(rs))
                        lo.append(max(0.0, 100 * (k / len(rs) - a)))  # >= 0 despite rounding at 0 % / 100 %
                        hi.append(max(0.0, 100 * (b - k / len(rs))))
                    ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", capsize=3, color=colors[v], label=v)
                elif (v, None) in groups:
                    rs = groups[(v, None)]
                    ax.axhline(100 * sum(r.outcome == metric for r in rs) / len(rs), ls="--", color=colors[v],
                               label=f"{v} ({NO_LINK})")
            ax.set_title(f"loss {loss:g}")
            ax.set_xlabel("one-way latency [ms]")
            ax.set_ylabel(ylabel)
            ax.set_ylim(-3, 103)
            ax.grid(True, alpha=0.3)

    if len(latencies) == 1:  # one link setting per loss level: bars per planner say more than lines
        paths += _bar_plots(plt, runs, groups, variants, latencies[0], losses, colors, out)
        return paths + [_clearance_plot(plt, matplotlib, groups, variants, out)]
    fig, axes = plt.subplots(2, len(losses), figsize=(4.2 * len(losses) + 1, 7), squeeze=False, sharex=True)
    rate_panels(axes[0], "reached", "success rate [%]")
    rate_panels(axes[1], "collision", "collision rate [%]")
    axes[0][0].legend(fontsize=8, loc="best")
    fig.suptitle(f"Success and collisions vs latency ({len(runs)} runs, 95 % Wilson intervals)")
    fig.tight_layout()
    paths.append(_save(fig, out / PLOTS[0], plt))

    fig, axes = plt.subplots(1, len(losses), figsize=(4.2 * len(losses) + 1, 3.8), squeeze=False, sharey=True)
    for ax, loss in zip(axes[0], losses, strict=True):
        for v in variants:
            if v in linked:
                pts = [(lat, Cell.of(groups.get((v, (lat, loss)), [])).time_ratios) for lat in latencies]
                pts = [(lat, tr) for lat, tr in pts if tr]
                ax.errorbar([p[0] + dodge[v] for p in pts], [statistics.fmean(p[1]) for p in pts],
                            yerr=[mean_ci_half(p[1]) for p in pts], marker="o", capsize=3, color=colors[v], label=v)
            elif (v, None) in groups and Cell.of(groups[(v, None)]).time_ratios:
                ax.axhline(statistics.fmean(Cell.of(groups[(v, None)]).time_ratios), ls="--", color=colors[v],
                           label=f"{v} ({NO_LINK})")
        ax.set_title(f"loss {loss:g}")
        ax.set_xlabel("one-way latency [ms]")
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("time to goal / straight-line bound")
    axes[0][0].legend(fontsize=8, loc="best")
    fig.suptitle("Time ratio of the runs that reached the goal (mean, 95 % CI)")
    fig.tight_layout()
    paths.append(_save(fig, out / PLOTS[1], plt))

    paths.append(_clearance_plot(plt, matplotlib, groups, variants, out))
    return paths


def _clearance_plot(plt: Any, matplotlib: Any, groups: dict, variants: list[str], out: Path) -> Path:
    """Box plot of the minimum clearance per variant and latency (all loss levels pooled)."""
    labels, data = [], []
    for v in variants:
        lats = sorted({k[1][0] for k in groups if k[0] == v and k[1] is not None})
        if not lats:
            data.append([r.min_clearance_m for r in groups.get((v, None), []) if r.min_clearance_m is not None])
            labels.append(f"{v} ({NO_LINK})")
        for lat in lats:
            data.append([r.min_clearance_m for (vv, link), rs in groups.items() if vv == v and link and link[0] == lat
                         for r in rs if r.min_clearance_m is not None])
            labels.append(f"{v} @ {lat:g} ms")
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


def _bar_plots(plt: Any, runs: Sequence[Run], groups: dict, variants: list[str], latency: float,
               losses: list[float], colors: dict[str, str], out: Path) -> list[Path]:
    """Rates and time ratio per planner as bars, when the sweep has a single latency."""
    def cell(v: str, loss: float) -> list[Run]:
        return groups.get((v, (latency, loss))) or groups.get((v, None)) or []

    fig, axes = plt.subplots(2, len(losses), figsize=(max(6.5, 4.2 * len(losses) + 1), 7), squeeze=False)
    for row, (metric, ylabel) in enumerate((("reached", "success rate [%]"), ("collision", "collision rate [%]"))):
        for ax, loss in zip(axes[row], losses, strict=True):
            for i, v in enumerate(variants):
                rs = cell(v, loss)
                if rs:
                    y, lo, hi = rate_pct(rs, metric)
                    ax.bar(i, y, color=colors[v], yerr=[[lo], [hi]], capsize=4)
                    ax.annotate(f"{y:.1f}", (i, y + hi + 1), ha="center", fontsize=8)
            ax.set_xticks(range(len(variants)), variants, fontsize=8)
            ax.set_ylabel(ylabel)
            ax.set_ylim(0, 108)
            ax.set_title(f"{latency:g} ms, loss {loss:g} (no-link planners: alone)", fontsize=9)
            ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(f"Success and collisions per planner ({len(runs)} runs, 95 % Wilson intervals)")
    fig.tight_layout()
    paths = [_save(fig, out / PLOTS[0], plt)]
    fig, axes = plt.subplots(1, len(losses), figsize=(max(6.5, 4.2 * len(losses) + 1), 3.8), squeeze=False)
    for ax, loss in zip(axes[0], losses, strict=True):
        for i, v in enumerate(variants):
            tr = Cell.of(cell(v, loss)).time_ratios
            if tr:
                ax.bar(i, statistics.fmean(tr), color=colors[v], yerr=mean_ci_half(tr), capsize=4)
        ax.set_xticks(range(len(variants)), variants, fontsize=8)
        ax.set_ylabel("time to goal / straight-line bound")
        ax.set_title(f"{latency:g} ms, loss {loss:g}", fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle("Time ratio of the runs that reached the goal (mean, 95 % CI)")
    fig.tight_layout()
    return paths + [_save(fig, out / PLOTS[1], plt)]


def _save(fig: Any, path: Path, plt: Any) -> Path:
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------- report


def _pct(k: int, n: int) -> str:
    if n == 0:
        return "-"
    lo, hi = wilson(k, n)
    return f"{100 * k / n:.1f} ({100 * lo:.0f}-{100 * hi:.0f})"


def _f(x: float | None, fmt: str = ".2f") -> str:
    return "-" if x is None else f"{x:{fmt}}"


def results_table(runs: Sequence[Run]) -> list[str]:
    """Markdown table rows: one per variant x latency x loss."""
    lines = ["| planner | latency [ms] | loss | runs | success % (95 % CI) | collision % (95 % CI) | timeout | "
             "failed | time ratio mean / median | min clearance median / 5 % [m] |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    groups = group(runs)
    for v in variant_order(runs):
        links = sorted((k[1] for k in groups if k[0] == v), key=link_key)
        for link in links:
            c = Cell.of(groups[(v, link)])
            lat, loss = (NO_LINK, "-") if link is None else (f"{link[0]:g}", f"{link[1]:g}")
            tr = f"{_f(statistics.fmean(c.time_ratios) if c.time_ratios else None, '.3f')} / " \
                 f"{_f(statistics.median(c.time_ratios) if c.time_ratios else None, '.3f')}"
            cl = f"{_f(statistics.median(c.clearances) if c.clearances else None)} / " \
                 f"{_f(quantile(c.clearances, 0.05))}"
            lines.append(f"| {v} | {lat} | {loss} | {c.n} | {_pct(c.reached, c.n)} | {_pct(c.collided, c.n)} | "
                         f"{c.timeout} | {c.failed} | {tr} | {cl} |")
    return lines


def _setting(link: tuple[float, float] | None) -> str:
    return NO_LINK if link is None else f"{link[0]:g} ms, loss {link[1]:g}"


def a_vs(diff: float, more: str, less: str, eps: float = 5e-4) -> str:
    """Word for the sign of a mean difference."""
    return more if diff > eps else less if diff < -eps else "about as fast"


def verdict(p: Paired) -> list[str]:
    """Plain sentences about one paired comparison."""
    n = p.pairs
    head = f"**{p.a} vs {p.b}** at {_setting(p.link)} ({n} paired runs):"
    if p.p_collision < ALPHA:
        word = "lower" if p.a_collided < p.b_collided else "higher"
        col = (f"{p.a} has a **{word}** collision rate ({100 * p.a_collided / n:.1f} % vs "
               f"{100 * p.b_collided / n:.1f} %; it collided alone in {p.only_a_collided} runs, {p.b} alone in "
               f"{p.only_b_collided}; McNemar p = {p.p_collision:.2g})")
    else:
        col = (f"no clear difference in collisions ({100 * p.a_collided / n:.1f} % vs {100 * p.b_collided / n:.1f} %, "
               f"discordant {p.only_a_collided}/{p.only_b_collided}, p = {p.p_collision:.2g})")
    if p.p_success < ALPHA:
        word = "higher" if p.a_reached > p.b_reached else "lower"
        suc = (f"a **{word}** success rate ({100 * p.a_reached / n:.1f} % vs {100 * p.b_reached / n:.1f} %, "
               f"p = {p.p_success:.2g})")
    else:
        suc = f"similar success ({100 * p.a_reached / n:.1f} % vs {100 * p.b_reached / n:.1f} %, p = {p.p_success:.2g})"
    extra = []
    if p.time_ratio_diff is not None:
        mean = p.time_ratio_mean_diff or 0.0
        extra.append(f"{a_vs(mean, 'slower', 'faster')} where both reached (time-ratio difference median "
                     f"{p.time_ratio_diff:+.3f}, mean {mean:+.3f})")
    if p.clearance_diff is not None:
        mean = p.clearance_mean_diff or 0.0
        extra.append(f"clearance difference median {p.clearance_diff:+.2f} m, mean {mean:+.2f} m")
    return [f"- {head} {col}; {suc}" + (f"; {', '.join(extra)}." if extra else ".")]


def render_report(runs: Sequence[Run], title: str, plots: Sequence[str]) -> str:
    """The Markdown text of the report."""
    scenarios = sorted({r.scenario for r in runs})
    seeds = sorted({r.seed for r in runs})
    lat = sorted({r.latency_ms for r in runs if r.latency_ms is not None})
    loss = sorted({r.loss for r in runs if r.loss is not None})
    lines = [f"# {title}", "",
             f"{len(runs)} runs: {len(scenarios)} scenario(s)"
             f" ({', '.join(scenarios[:6])}{', ...' if len(scenarios) > 6 else ''}), seeds {seeds[0]}-{seeds[-1]}"
             if runs else "No runs.", ""]
    if not runs:
        return "\n".join(lines) + "\n"
    lines += [f"Planners: {', '.join(variant_order(runs))}. Latency [ms]: {', '.join(f'{x:g}' for x in lat) or '-'}; "
              f"loss: {', '.join(f'{x:g}' for x in loss) or '-'}. Every run is the real processes over Zenoh in "
              "lockstep; a planner without the workcell uses no link and is listed once (\"no link\").", "",
              "Success = reached the goal; collision = touched a moving obstacle, a wall or clutter; time ratio = "
              "time to goal / (straight-line distance / top speed), over the runs that reached the goal; "
              "clearance = smallest boundary-to-boundary gap over the run (0 or less = contact). "
              "Intervals are 95 % Wilson intervals.", "", "## Results", ""]
    lines += results_table(runs)
    present = set(variant_order(runs))
    comps = [c for c in COMPARISONS if c[0] in present and c[1] in present]
    if comps:
        lines += ["", "## Comparisons on the same scenarios and seeds", "",
                  f"Paired by scenario and seed; collision and success differences tested with the exact McNemar "
                  f"test on the discordant pairs (significant at p < {ALPHA:g}).", ""]
        for a, b in comps:
            for p in paired(runs, a, b):
                lines += verdict(p)
    if plots:
        lines += ["", "## Plots", ""]
        names = {PLOTS[0]: "Success and collision rate against latency, one column per loss level",
                 PLOTS[1]: "Time ratio against latency", PLOTS[2]: "Distribution of minimum clearance"}
        for p in plots:
            lines += [f"### {names.get(p, p)}", "", f"![{names.get(p, p)}]({p})", ""]
    return "\n".join(lines).rstrip() + "\n"


def write_report(sweep_dir: str | Path, title: str | None = None) -> Path:
    """Read ``sweep_dir/results.csv``, (re)draw the plots and write ``sweep_dir/report.md``."""
    d = Path(sweep_dir)
    csv_path = d / "results.csv"
    if not csv_path.is_file():
        raise FileNotFoundError(f"{csv_path}: no results.csv (run `python -m deploy sweep ... --out {d}` first)")
    runs = read_results(csv_path)
    plots = [p.name for p in write_plots(runs, d)]
    path = d / "report.md"
    path.write_text(render_report(runs, title or f"Sweep report: {d.name}", plots))
    return path


def add_report_parser(sub: Any) -> None:
    r = sub.add_parser("report", help="write DIR/report.md (tables and plots) from a sweep's results.csv")
    r.add_argument("dir", type=Path, help="sweep folder holding results.csv")
    r.add_argument("--title", default=None, help="report title (default: the folder name)")


def cmd_report(args: argparse.Namespace) -> int:
    try:
        path = write_report(args.dir, args.title)
    except (OSError, ValueError, KeyError) as exc:
        print(f"deploy report: {exc}", file=sys.stderr)
        return EXIT_USAGE
    print(f"report written to {path}")
    return 0
