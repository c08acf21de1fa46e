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
import math
import statistics
import sys
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from deploy.results import Run, read_results, to_runs
from protocol.cli import EXIT_USAGE

Z95 = 1.959963984540054  # two-sided 95 % normal quantile
ALPHA = 0.05  # significance level of the paired comparisons
PLOTS = ("rates_vs_latency.png", "time_ratio_vs_latency.png", "clearance.png")
COMPARISONS = (  # (a, b): "a vs b", reported when both are in the results
    ("fuzzy+workcell", "fuzzy"),
    ("fuzzy+vo", "fuzzy+workcell"),
    ("fuzzy+vo", "fuzzy"),
    ("fuzzy", "direct"),
)
NO_LINK = "no link"
DODGE = 0.012  # x offset between variants in the latency plots, as a fraction of the latency span


# --------------------------------------------------------------------------- statistics


def wilson(k: int, n: int) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k/n (0..1); (0, 1) when n == 0."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    den = 1 + Z95**2 / n
    centre = (p + Z95**2 / (2 * n)) / den
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n)) / den
    return min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half))


def mcnemar_p(b: int, c: int) -> float:
    """Exact two-sided McNemar p-value for b vs c discordant pairs."""
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2**n
    return min(1.0, 2 * tail)


@dataclass(frozen=True)
class Cell:
    """Aggregates of one variant at one link setting."""

    n: int
    reached: int
    collided: int
    timeout: int
    failed: int
    time_ratios: tuple[float, ...]  # of the runs that reached the goal
    clearances: tuple[float, ...]

    @staticmethod
    def of(runs: Sequence[Run]) -> Cell:
        count = defaultdict(int)
        for r in runs:
            count[r.outcome] += 1
        return Cell(len(runs), count["reached"], count["collision"], count["timeout"], count["failed"],
                    tuple(r.time_ratio for r in runs if r.outcome == "reached" and r.time_ratio is not None),
                    tuple(r.min_clearance_m for r in runs if r.min_clearance_m is not None))


def _quantile(xs: Sequence[float], q: float) -> float | None:
    if not xs:
        return None
    s = sorted(xs)
    pos = q * (len(s) - 1)
    lo = math.floor(pos)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (pos - lo)


def group(runs: Sequence[Run]) -> dict[tuple[str, tuple[float, float] | None], list[Run]]:
    """Runs by (variant, link setting); a link-less variant has the single setting None."""
    out: dict[tuple[str, tuple[float, float] | None], list[Run]] = defaultdict(list)
    for r in runs:
        out[(r.variant, r.link)].append(r)
    return dict(out)


def variant_order(runs: Sequence[Run]) -> list[str]:
    known = ["direct", "fuzzy", "fuzzy+workcell", "fuzzy+vo", "direct+workcell", "direct+vo"]
    names = {r.variant for r in runs}
    return [v for v in known if v in names] + sorted(names - set(known))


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
                            yerr=[_ci_half(p[1]) for p in pts], marker="o", capsize=3, color=colors[v], label=v)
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


def _rate(rs: Sequence[Run], metric: str) -> tuple[float, float, float]:
    """Percentage of ``rs`` with outcome ``metric`` and its Wilson error bar (below, above)."""
    k, n = sum(r.outcome == metric for r in rs), len(rs)
    a, b = wilson(k, n)
    return 100 * k / n, max(0.0, 100 * (k / n - a)), max(0.0, 100 * (b - k / n))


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
                    y, lo, hi = _rate(rs, metric)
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
                ax.bar(i, statistics.fmean(tr), color=colors[v], yerr=_ci_half(tr), capsize=4)
        ax.set_xticks(range(len(variants)), variants, fontsize=8)
        ax.set_ylabel("time to goal / straight-line bound")
        ax.set_title(f"{latency:g} ms, loss {loss:g}", fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle("Time ratio of the runs that reached the goal (mean, 95 % CI)")
    fig.tight_layout()
    return paths + [_save(fig, out / PLOTS[1], plt)]


def _ci_half(xs: Sequence[float]) -> float:
    return Z95 * statistics.stdev(xs) / math.sqrt(len(xs)) if len(xs) > 1 else 0.0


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
        links = sorted((k[1] for k in groups if k[0] == v), key=lambda x: (-1.0, -1.0) if x is None else x)
        for link in links:
            c = Cell.of(groups[(v, link)])
            lat, loss = (NO_LINK, "-") if link is None else (f"{link[0]:g}", f"{link[1]:g}")
            tr = f"{_f(statistics.fmean(c.time_ratios) if c.time_ratios else None, '.3f')} / " \
                 f"{_f(statistics.median(c.time_ratios) if c.time_ratios else None, '.3f')}"
            cl = f"{_f(statistics.median(c.clearances) if c.clearances else None)} / " \
                 f"{_f(_quantile(c.clearances, 0.05))}"
            lines.append(f"| {v} | {lat} | {loss} | {c.n} | {_pct(c.reached, c.n)} | {_pct(c.collided, c.n)} | "
                         f"{c.timeout} | {c.failed} | {tr} | {cl} |")
    return lines


@dataclass(frozen=True)
class Paired:
    """Paired comparison of variants a and b at one setting (same scenarios and seeds)."""

    a: str
    b: str
    link: tuple[float, float] | None  # the setting of the linked variant(s); None: neither uses one
    pairs: int
    a_collided: int
    b_collided: int
    only_a_collided: int
    only_b_collided: int
    a_reached: int
    b_reached: int
    only_a_reached: int
    only_b_reached: int
    time_ratio_diff: float | None  # median of a - b over pairs where both reached
    clearance_diff: float | None  # median of a - b over all pairs
    time_ratio_mean_diff: float | None = None  # mean of a - b over pairs where both reached
    clearance_mean_diff: float | None = None  # mean of a - b over all pairs

    @property
    def p_collision(self) -> float:
        return mcnemar_p(self.only_a_collided, self.only_b_collided)

    @property
    def p_success(self) -> float:
        return mcnemar_p(self.only_a_reached, self.only_b_reached)


def paired(runs: Sequence[Run], a: str, b: str) -> list[Paired]:
    """Compare a with b per setting; a link-less variant pairs with every setting of the other."""
    by = {(r.variant, r.link, r.scenario, r.seed): r for r in runs}
    links_a = sorted({r.link for r in runs if r.variant == a}, key=lambda x: (-1.0, -1.0) if x is None else x)
    links_b = {r.link for r in runs if r.variant == b}
    out = []
    for la in links_a:
        if la is None:
            settings = sorted(links_b, key=lambda x: (-1.0, -1.0) if x is None else x)
        else:
            settings = [la] if la in links_b else ([None] if None in links_b else [])
        for lb in settings:
            link = la if la is not None else lb
            keys = [(r.scenario, r.seed) for r in runs if r.variant == a and r.link == la]
            pairs = [(by[(a, la, s, sd)], by[(b, lb, s, sd)]) for s, sd in keys if (b, lb, s, sd) in by]
            if not pairs:
                continue
            ac = [x.outcome == "collision" for x, _ in pairs]
            bc = [y.outcome == "collision" for _, y in pairs]
            ar = [x.outcome == "reached" for x, _ in pairs]
            br = [y.outcome == "reached" for _, y in pairs]
            trd = [x.time_ratio - y.time_ratio for x, y in pairs
                   if x.time_ratio is not None and y.time_ratio is not None and x.outcome == y.outcome == "reached"]
            cld = [x.min_clearance_m - y.min_clearance_m for x, y in pairs
                   if x.min_clearance_m is not None and y.min_clearance_m is not None]
            out.append(Paired(a, b, link, len(pairs), sum(ac), sum(bc),
                              sum(x and not y for x, y in zip(ac, bc, strict=True)),
                              sum(y and not x for x, y in zip(ac, bc, strict=True)), sum(ar), sum(br),
                              sum(x and not y for x, y in zip(ar, br, strict=True)),
                              sum(y and not x for x, y in zip(ar, br, strict=True)),
                              statistics.median(trd) if trd else None, statistics.median(cld) if cld else None,
                              statistics.fmean(trd) if trd else None, statistics.fmean(cld) if cld else None))
    return out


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
