"""The Markdown report of a sweep, from its results.csv: success, collisions, time ratio and
clearance per planner x latency x loss, the plots embedded (drawn again by deploy.sweep_plots), and the
variants compared pairwise on the same scenarios and seeds (exact McNemar test on the runs where
exactly one of the two collided, deploy.stats), saying plainly where one does better or worse; with
the folder's oracle.csv (``python -m deploy oracle DIR``), collisions split into avoidable and
unavoidable and time ratios next to the oracle's.

    python -m deploy report runs/sweep            # -> runs/sweep/report.md (+ the plots)
    write_report("runs/sweep", title="Table I")    # the same from Python
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from deploy.oracle import OracleRow, read_oracle
from deploy.results import Run, read_results
from deploy.stats import (
    NO_LINK,
    Cell,
    Paired,
    group,
    link_key,
    mean_or_none,
    median_or_none,
    paired,
    quantile,
    variant_order,
    wilson,
)
from deploy.sweep_plots import PLOTS, write_plots
from protocol.cli import EXIT_USAGE

ALPHA = 0.05  # significance level of the paired comparisons
COMPARISONS = (  # (a, b): "a vs b", reported when both are in the results
    ("fuzzy+spacetime", "fuzzy+workcell"),
    ("fuzzy+spacetime", "fuzzy+vo"),
    ("fuzzy+workcell", "fuzzy"),
    ("fuzzy+vo", "fuzzy+workcell"),
    ("fuzzy+vo", "fuzzy"),
    ("fuzzy", "direct"),
)
PLOT_CAPTIONS = {PLOTS[0]: "Success and collision rate against latency, one column per loss level",
                 PLOTS[1]: "Time ratio against latency", PLOTS[2]: "Distribution of minimum clearance"}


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
            tr = f"{_f(mean_or_none(c.time_ratios), '.3f')} / {_f(median_or_none(c.time_ratios), '.3f')}"
            cl = f"{_f(median_or_none(c.clearances))} / {_f(quantile(c.clearances, 0.05))}"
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
    head = f"**{p.a} vs {p.b}** at {_setting(p.link)} ({p.pairs} paired runs):"
    extra = _differences(p)
    return [f"- {head} {_collisions(p)}; {_successes(p)}" + (f"; {', '.join(extra)}." if extra else ".")]


def _collisions(p: Paired) -> str:
    n = p.pairs
    if p.p_collision < ALPHA:
        word = "lower" if p.a_collided < p.b_collided else "higher"
        return (f"{p.a} has a **{word}** collision rate ({100 * p.a_collided / n:.1f} % vs "
                f"{100 * p.b_collided / n:.1f} %; it collided alone in {p.only_a_collided} runs, {p.b} alone in "
                f"{p.only_b_collided}; McNemar p = {p.p_collision:.2g})")
    return (f"no clear difference in collisions ({100 * p.a_collided / n:.1f} % vs {100 * p.b_collided / n:.1f} %, "
            f"discordant {p.only_a_collided}/{p.only_b_collided}, p = {p.p_collision:.2g})")


def _successes(p: Paired) -> str:
    n = p.pairs
    if p.p_success < ALPHA:
        word = "higher" if p.a_reached > p.b_reached else "lower"
        return (f"a **{word}** success rate ({100 * p.a_reached / n:.1f} % vs {100 * p.b_reached / n:.1f} %, "
                f"p = {p.p_success:.2g})")
    return f"similar success ({100 * p.a_reached / n:.1f} % vs {100 * p.b_reached / n:.1f} %, p = {p.p_success:.2g})"


def _differences(p: Paired) -> list[str]:
    """Phrases on the time-ratio and clearance differences, where there are any."""
    extra = []
    if p.time_ratio_diff is not None:
        mean = p.time_ratio_mean_diff or 0.0
        extra.append(f"{a_vs(mean, 'slower', 'faster')} where both reached (time-ratio difference median "
                     f"{p.time_ratio_diff:+.3f}, mean {mean:+.3f})")
    if p.clearance_diff is not None:
        mean = p.clearance_mean_diff or 0.0
        extra.append(f"clearance difference median {p.clearance_diff:+.2f} m, mean {mean:+.2f} m")
    return extra


def oracle_table(runs: Sequence[Run], oracle: dict[str, OracleRow]) -> list[str]:
    """The section against the oracle: collisions split into avoidable (the oracle found a
    collision-free way in that scenario) and unavoidable, and time ratios next to the oracle's on
    the same scenarios."""
    if not oracle:
        return []
    missing = sorted({r.scenario for r in runs} - set(oracle))
    no_way = sorted(name for name in {r.scenario for r in runs} if name in oracle and not oracle[name].way)
    lines = ["", "## Against the oracle", "",
             "The oracle (`python -m deploy oracle`) knows every vehicle's future and lets the robot move at up to "
             "its top speed in any direction or wait; where it finds a collision-free way, a collision was "
             f"**avoidable**. {len(oracle) - sum(not o.way for o in oracle.values())} of {len(oracle)} scenario(s) "
             "have a way" + (f"; none in {', '.join(no_way[:8])}{' ...' if len(no_way) > 8 else ''}" if no_way else "")
             + "." + (f" Not in oracle.csv (left out below): {len(missing)} scenario(s)." if missing else ""), "",
             "| planner | latency [ms] | loss | runs | collisions | avoidable | unavoidable | time ratio mean | "
             "oracle's, same scenarios |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    groups = group([r for r in runs if r.scenario in oracle])
    for v in variant_order(runs):
        for link in sorted((k[1] for k in groups if k[0] == v), key=link_key):
            rs = groups[(v, link)]
            hit = [r for r in rs if r.outcome == "collision"]
            avoidable = sum(oracle[r.scenario].way for r in hit)
            both = [(r.time_ratio, oracle[r.scenario].oracle_time_ratio) for r in rs
                    if r.outcome == "reached" and r.time_ratio is not None
                    and oracle[r.scenario].oracle_time_ratio is not None]
            mine = mean_or_none([a for a, _ in both])
            best = mean_or_none([b for _, b in both])
            lat, loss = (NO_LINK, "-") if link is None else (f"{link[0]:g}", f"{link[1]:g}")
            lines.append(f"| {v} | {lat} | {loss} | {len(rs)} | {len(hit)} | {avoidable} | {len(hit) - avoidable} | "
                         f"{_f(mine, '.3f')} | {_f(best, '.3f')} |")
    return lines


def render_report(runs: Sequence[Run], title: str, plots: Sequence[str],
                  oracle: dict[str, OracleRow] | None = None) -> str:
    """The Markdown text of the report.

    Args:
        runs: the sweep's runs.
        title: the report's heading.
        plots: file names of the plots to embed (relative to the report).
        oracle: the oracle's verdict per scenario (a sweep folder's oracle.csv), if there is one.
    """
    if not runs:
        return "\n".join([f"# {title}", "", "No runs.", ""]) + "\n"
    lines = (_intro(runs, title) + results_table(runs) + oracle_table(runs, oracle or {}) + _comparisons(runs)
             + _plot_section(plots))
    return "\n".join(lines).rstrip() + "\n"


def _intro(runs: Sequence[Run], title: str) -> list[str]:
    """Title, what was run and what the columns mean, down to the Results heading."""
    scenarios = sorted({r.scenario for r in runs})
    seeds = sorted({r.seed for r in runs})
    lat = sorted({r.latency_ms for r in runs if r.latency_ms is not None})
    loss = sorted({r.loss for r in runs if r.loss is not None})
    return [f"# {title}", "",
            f"{len(runs)} runs: {len(scenarios)} scenario(s)"
            f" ({', '.join(scenarios[:6])}{', ...' if len(scenarios) > 6 else ''}), seeds {seeds[0]}-{seeds[-1]}", "",
            f"Planners: {', '.join(variant_order(runs))}. Latency [ms]: {', '.join(f'{x:g}' for x in lat) or '-'}; "
            f"loss: {', '.join(f'{x:g}' for x in loss) or '-'}. Every run is the real processes over Zenoh in "
            "lockstep; a planner without the workcell uses no link and is listed once (\"no link\").", "",
            "Success = reached the goal; collision = touched a moving obstacle, a wall or clutter; time ratio = "
            "time to goal / lower bound (the shortest collision-free route through the layout / top speed; the "
            "straight line on an open floor), over the runs that reached the goal; "
            "clearance = smallest boundary-to-boundary gap over the run (0 or less = contact). "
            "Intervals are 95 % Wilson intervals.", "", "## Results", ""]


def _comparisons(runs: Sequence[Run]) -> list[str]:
    """The paired comparisons of the COMPARISONS whose two variants are both in ``runs``."""
    present = set(variant_order(runs))
    comps = [c for c in COMPARISONS if c[0] in present and c[1] in present]
    if not comps:
        return []
    lines = ["", "## Comparisons on the same scenarios and seeds", "",
             f"Paired by scenario and seed; collision and success differences tested with the exact McNemar "
             f"test on the discordant pairs (significant at p < {ALPHA:g}).", ""]
    for a, b in comps:
        for p in paired(runs, a, b):
            lines += verdict(p)
    return lines


def _plot_section(plots: Sequence[str]) -> list[str]:
    if not plots:
        return []
    lines = ["", "## Plots", ""]
    for p in plots:
        caption = PLOT_CAPTIONS.get(p, p)
        lines += [f"### {caption}", "", f"![{caption}]({p})", ""]
    return lines


def write_report(sweep_dir: str | Path, title: str | None = None) -> Path:
    """Read ``sweep_dir/results.csv``, (re)draw the plots and write ``sweep_dir/report.md``."""
    d = Path(sweep_dir)
    csv_path = d / "results.csv"
    if not csv_path.is_file():
        raise FileNotFoundError(f"{csv_path}: no results.csv (run `python -m deploy sweep ... --out {d}` first)")
    runs = read_results(csv_path)
    plots = [p.name for p in write_plots(runs, d)]
    oracle = read_oracle(d / "oracle.csv") if (d / "oracle.csv").is_file() else None
    path = d / "report.md"
    path.write_text(render_report(runs, title or f"Sweep report: {d.name}", plots, oracle))
    return path


def add_report_parser(sub: Any) -> None:
    """Add the ``report`` subcommand to an argparse subparsers object."""
    r = sub.add_parser("report", help="write DIR/report.md (tables and plots) from a sweep's results.csv")
    r.add_argument("dir", type=Path, help="sweep folder holding results.csv")
    r.add_argument("--title", default=None, help="report title (default: the folder name)")


def cmd_report(args: argparse.Namespace) -> int:
    """Run ``deploy report``; returns the exit code (EXIT_USAGE without a readable results.csv)."""
    try:
        path = write_report(args.dir, args.title)
    except (OSError, ValueError, KeyError) as exc:
        print(f"deploy report: {exc}", file=sys.stderr)
        return EXIT_USAGE
    print(f"report written to {path}")
    return 0
