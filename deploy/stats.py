"""The statistics of a sweep, pure functions over ``Run`` records: 95 % Wilson intervals, the exact
McNemar test, quantiles, per-setting aggregates (``Cell``), grouping by variant and link setting,
and the paired comparison of two variants on the same scenarios and seeds (``Paired``).

    lo, hi = wilson(9, 10)                          # (0.596, 0.982)
    comparisons = paired(runs, "fuzzy+workcell", "fuzzy")
"""

from __future__ import annotations

import math
import statistics
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass

from deploy.results import Run

Z95 = 1.959963984540054  # two-sided 95 % normal quantile
NO_LINK = "no link"  # how the setting None (a variant that uses no link) is shown
KNOWN_VARIANTS = ("direct", "fuzzy", "fuzzy+workcell", "fuzzy+vo", "fuzzy+spacetime", "direct+workcell", "direct+vo",
                  "direct+spacetime")

Link = tuple[float, float] | None  # (latency [ms], loss) of a run; None: the variant uses no link


# --------------------------------------------------------------------------- intervals and tests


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


def rate_pct(runs: Sequence[Run], outcome: str) -> tuple[float, float, float]:
    """Percentage of ``runs`` (not empty) with ``outcome`` and its Wilson error bar (below, above) [%]."""
    k, n = sum(r.outcome == outcome for r in runs), len(runs)
    a, b = wilson(k, n)
    return 100 * k / n, max(0.0, 100 * (k / n - a)), max(0.0, 100 * (b - k / n))  # >= 0 despite rounding


def mean_ci_half(xs: Sequence[float]) -> float:
    """Half width of the 95 % normal confidence interval of the mean of ``xs`` (0 for fewer than two)."""
    return Z95 * statistics.stdev(xs) / math.sqrt(len(xs)) if len(xs) > 1 else 0.0


def quantile(xs: Sequence[float], q: float) -> float | None:
    """The ``q`` quantile (0..1) of ``xs`` by linear interpolation; None when empty."""
    if not xs:
        return None
    s = sorted(xs)
    pos = q * (len(s) - 1)
    lo = math.floor(pos)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (pos - lo)


def mean_or_none(xs: Sequence[float]) -> float | None:
    """The mean of ``xs``; None when empty."""
    return statistics.fmean(xs) if xs else None


def median_or_none(xs: Sequence[float]) -> float | None:
    """The median of ``xs``; None when empty."""
    return statistics.median(xs) if xs else None


# --------------------------------------------------------------------------- aggregates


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
        """Count the outcomes of ``runs`` and keep their time ratios and clearances."""
        count: defaultdict[str, int] = defaultdict(int)
        for r in runs:
            count[r.outcome] += 1
        return Cell(len(runs), count["reached"], count["collision"], count["timeout"], count["failed"],
                    tuple(r.time_ratio for r in runs if r.outcome == "reached" and r.time_ratio is not None),
                    tuple(r.min_clearance_m for r in runs if r.min_clearance_m is not None))


def group(runs: Sequence[Run]) -> dict[tuple[str, Link], list[Run]]:
    """Runs by (variant, link setting); a link-less variant has the single setting None."""
    out: dict[tuple[str, Link], list[Run]] = defaultdict(list)
    for r in runs:
        out[(r.variant, r.link)].append(r)
    return dict(out)


def variant_order(runs: Sequence[Run]) -> list[str]:
    """The variants of ``runs``: the known ones in their usual order, then the others sorted."""
    names = {r.variant for r in runs}
    return [v for v in KNOWN_VARIANTS if v in names] + sorted(names - set(KNOWN_VARIANTS))


def link_key(link: Link) -> tuple[float, float]:
    """Sort key of a link setting: no link first, then by latency and loss."""
    return (-1.0, -1.0) if link is None else link


# --------------------------------------------------------------------------- paired comparisons


@dataclass(frozen=True)
class Paired:
    """Paired comparison of variants a and b at one setting (same scenarios and seeds)."""

    a: str
    b: str
    link: Link  # the setting of the linked variant(s); None: neither uses one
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
        """McNemar p-value of the collision difference."""
        return mcnemar_p(self.only_a_collided, self.only_b_collided)

    @property
    def p_success(self) -> float:
        """McNemar p-value of the success difference."""
        return mcnemar_p(self.only_a_reached, self.only_b_reached)


def paired(runs: Sequence[Run], a: str, b: str) -> list[Paired]:
    """Compare a with b per setting; a link-less variant pairs with every setting of the other."""
    by = {(r.variant, r.link, r.scenario, r.seed): r for r in runs}
    links_b = {r.link for r in runs if r.variant == b}
    out = []
    for la in sorted({r.link for r in runs if r.variant == a}, key=link_key):
        for lb in _partner_settings(la, links_b):
            keys = [(r.scenario, r.seed) for r in runs if r.variant == a and r.link == la]
            pairs = [(by[(a, la, s, sd)], by[(b, lb, s, sd)]) for s, sd in keys if (b, lb, s, sd) in by]
            if pairs:
                out.append(_compare(a, b, la if la is not None else lb, pairs))
    return out


def _partner_settings(la: Link, links_b: set[Link]) -> list[Link]:
    """The settings of b that a's setting ``la`` is compared with."""
    if la is None:
        return sorted(links_b, key=link_key)
    return [la] if la in links_b else ([None] if None in links_b else [])


def _compare(a: str, b: str, link: Link, pairs: Sequence[tuple[Run, Run]]) -> Paired:
    """The Paired record of runs of a and b matched by scenario and seed."""
    ac = [x.outcome == "collision" for x, _ in pairs]
    bc = [y.outcome == "collision" for _, y in pairs]
    ar = [x.outcome == "reached" for x, _ in pairs]
    br = [y.outcome == "reached" for _, y in pairs]
    trd = [x.time_ratio - y.time_ratio for x, y in pairs
           if x.time_ratio is not None and y.time_ratio is not None and x.outcome == y.outcome == "reached"]
    cld = [x.min_clearance_m - y.min_clearance_m for x, y in pairs
           if x.min_clearance_m is not None and y.min_clearance_m is not None]
    return Paired(a, b, link, len(pairs), sum(ac), sum(bc), *_discordant(ac, bc), sum(ar), sum(br),
                  *_discordant(ar, br), median_or_none(trd), median_or_none(cld),
                  mean_or_none(trd), mean_or_none(cld))


def _discordant(xs: Sequence[bool], ys: Sequence[bool]) -> tuple[int, int]:
    """How many pairs have only x true, and how many only y."""
    return (sum(x and not y for x, y in zip(xs, ys, strict=True)),
            sum(y and not x for x, y in zip(xs, ys, strict=True)))
