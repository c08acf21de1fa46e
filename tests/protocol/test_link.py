"""The impaired link: binomial loss, bounded delays, FIFO, seeded reproducibility, burst loss."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.link import BurstLoss, ImpairedLink, LinkImpairment, derive_seed

N = 10_000


def _run(imp: LinkImpairment, n: int = N, dt: float = 0.1) -> tuple[ImpairedLink, list[tuple[int, float]]]:
    link: ImpairedLink[int] = ImpairedLink(imp, "uplink/amr1")
    delivered: list[tuple[int, float]] = []
    sent_at = {}
    for k in range(n):
        t = k * dt
        sent_at[k] = t
        link.offer(k, t)
        delivered += [(m, t - sent_at[m]) for m in link.due(t)]
    t = n * dt
    while len(link):
        t += dt
        delivered += [(m, t - sent_at[m]) for m in link.due(t)]
    return link, delivered


def test_loss_is_binomial_within_4_sigma() -> None:
    p = 0.2
    link, delivered = _run(LinkImpairment(loss=p, seed=1))
    sigma = math.sqrt(N * p * (1 - p))
    assert abs(link.stats.dropped - N * p) < 4 * sigma
    assert link.stats.sent == N
    assert link.stats.delivered + link.stats.dropped == N == len(delivered) + link.stats.dropped


def test_delays_in_bounds_and_quantized_to_ticks() -> None:
    dt = 0.1
    link, delivered = _run(LinkImpairment(latency_ms=200, jitter_ms=50, seed=2), n=2000, dt=dt)
    delays = np.array([d for _, d in delivered])
    # delivered at the first tick >= t + delay, delay >= 0 (truncated), jitter rarely beyond 5 sigma
    assert delays.min() >= 0.0
    assert delays.max() <= 0.2 + 5 * 0.05 + dt + 1e-9
    assert abs(delays.mean() - 0.25) < 0.06  # ~latency + half a tick of quantization
    order = [m for m, _ in delivered]
    assert order == sorted(order)  # FIFO: no overtaking


def test_zero_latency_delivers_at_the_same_tick() -> None:
    link: ImpairedLink[str] = ImpairedLink(LinkImpairment(), "x")
    link.offer("a", 1.0)
    assert link.due(1.0) == ["a"]
    assert link.stats.mean_delay_s == 0.0


def test_delay_is_delivered_at_first_tick_after() -> None:
    link: ImpairedLink[str] = ImpairedLink(LinkImpairment(latency_ms=150), "x")
    link.offer("a", 1.0)
    assert link.due(1.1) == []
    assert link.due(1.2) == ["a"]


def test_same_seed_same_drops_and_delays() -> None:
    imp = LinkImpairment(latency_ms=100, jitter_ms=40, loss=0.3, seed=11)
    a = _run(imp, n=3000)[1]
    b = _run(imp, n=3000)[1]
    c = _run(LinkImpairment(latency_ms=100, jitter_ms=40, loss=0.3, seed=12), n=3000)[1]
    assert a == b
    assert a != c


def test_burst_loss_is_bursty() -> None:
    """Gilbert-Elliott losses come in runs: same mean loss as Bernoulli but longer loss runs."""
    burst = BurstLoss(p_enter=0.05, p_exit=0.2, loss_bad=1.0)  # stationary bad share 0.2
    link, delivered = _run(LinkImpairment(burst=burst, seed=3))
    got = {m for m, _ in delivered}
    lost = np.array([k not in got for k in range(N)])
    assert abs(lost.mean() - 0.2) < 0.05
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, lost.astype(int), 0]) != 0))[::2]
    assert runs.mean() > 3.0  # Bernoulli(0.2) would give mean run 1.25


def test_bad_parameters_are_named() -> None:
    with pytest.raises(ValueError, match="loss"):
        LinkImpairment(loss=1.5)
    with pytest.raises(ValueError, match="latency_ms"):
        LinkImpairment(latency_ms=-1)
    with pytest.raises(ValueError, match="burst"):
        BurstLoss.parse("0.1")


def test_derive_seed_is_stable() -> None:
    assert derive_seed(0, "link") == derive_seed(0, "link")
    assert derive_seed(0, "link") != derive_seed(1, "link")
