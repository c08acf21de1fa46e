"""The wireless modem between robot agents and the workcell: latency, jitter and loss.

Each direction of each robot's link has its own ``ImpairedLink``, placed at the receiving end:
every message that arrives over Zenoh is *offered* to it at its send time, and is either dropped or
scheduled for delivery at ``t_sent + delay``; the receiver asks for what is ``due`` at each tick
(lockstep: sim time, so a message is delivered at the first tick >= t_sent + delay) or each wake-up
(real time: wall time). Delay = latency + N(0, jitter) truncated at 0; loss is independent
(Bernoulli) with an optional Gilbert-Elliott two-state burst model on top. The link is FIFO, like a
serial modem: a message is never delivered before one offered earlier. Same seed, same drops and
delays: every offer draws the same random numbers whatever it decides.

    link = ImpairedLink(LinkImpairment(latency_ms=200, jitter_ms=50, loss=0.1, seed=7), "uplink/amr1")
    link.offer(msg, t_sent=1.0); link.due(t_now=1.3)   # -> [msg] unless it was dropped
"""

from __future__ import annotations

import hashlib
import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np

T = TypeVar("T")
TIME_EPS = 1e-9  # [s] slack when comparing delivery times with a tick time


@dataclass(frozen=True)
class BurstLoss:
    """Gilbert-Elliott channel: good <-> bad state per message; loss_bad applies in the bad state."""

    p_enter: float  # P(good -> bad) per message
    p_exit: float  # P(bad -> good) per message
    loss_bad: float = 1.0

    def __post_init__(self) -> None:
        for name in ("p_enter", "p_exit", "loss_bad"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"burst.{name}: must be in [0, 1], got {value}")

    @classmethod
    def parse(cls, text: str) -> BurstLoss:
        """Parse 'P_ENTER,P_EXIT[,LOSS_BAD]' as given on a command line."""
        try:
            values = [float(v) for v in text.split(",")]
        except ValueError:
            raise ValueError(f"--burst {text!r}: expected P_ENTER,P_EXIT[,LOSS_BAD] numbers") from None
        if len(values) not in (2, 3):
            raise ValueError(f"--burst {text!r}: expected 2 or 3 comma-separated numbers")
        return cls(*values)


@dataclass(frozen=True)
class LinkImpairment:
    """Parameters of one link direction."""

    latency_ms: float = 0.0
    jitter_ms: float = 0.0
    loss: float = 0.0
    burst: BurstLoss | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("latency_ms", "jitter_ms"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}: must be a finite number >= 0, got {value}")
        if not 0.0 <= self.loss <= 1.0:
            raise ValueError(f"loss: must be in [0, 1], got {self.loss}")

    @property
    def ideal(self) -> bool:
        """True when the link neither delays nor drops."""
        return self.latency_ms == 0 and self.jitter_ms == 0 and self.loss == 0 and self.burst is None


def derive_seed(seed: int, *names: str) -> int:
    """A stable 63-bit seed for a named stream (independent of PYTHONHASHSEED)."""
    digest = hashlib.sha256("/".join([str(seed), *names]).encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


@dataclass
class LinkStats:
    """Counters of one link direction."""

    sent: int = 0
    dropped: int = 0
    delivered: int = 0
    delay_sum_s: float = 0.0
    delay_max_s: float = 0.0

    @property
    def mean_delay_s(self) -> float | None:
        return self.delay_sum_s / self.delivered if self.delivered else None

    def as_dict(self) -> dict[str, Any]:
        return {
            "sent": self.sent,
            "dropped": self.dropped,
            "delivered": self.delivered,
            "in_flight": self.sent - self.dropped - self.delivered,
            "mean_delay_s": self.mean_delay_s,
            "max_delay_s": self.delay_max_s if self.delivered else None,
        }

    def merge(self, other: LinkStats) -> LinkStats:
        return LinkStats(
            self.sent + other.sent,
            self.dropped + other.dropped,
            self.delivered + other.delivered,
            self.delay_sum_s + other.delay_sum_s,
            max(self.delay_max_s, other.delay_max_s),
        )


class ImpairedLink(Generic[T]):
    """One direction of the modem: offer messages at their send time, collect them when due."""

    def __init__(self, impairment: LinkImpairment, name: str = "link") -> None:
        self.impairment = impairment
        self.name = name
        self.stats = LinkStats()
        self._rng = np.random.default_rng(derive_seed(impairment.seed, name))
        self._bad = False  # Gilbert-Elliott state
        self._queue: deque[tuple[float, float, T]] = deque()  # (t_deliver, t_sent, item), FIFO
        self._last_deliver = -math.inf

    def offer(self, item: T, t_sent: float) -> bool:
        """Hand a message to the link at its send time; returns False if the link dropped it."""
        imp = self.impairment
        u_state, u_loss, z = self._rng.random(), self._rng.random(), self._rng.standard_normal()
        self.stats.sent += 1
        if imp.burst is not None:
            flip = imp.burst.p_exit if self._bad else imp.burst.p_enter
            if u_state < flip:
                self._bad = not self._bad
        p_loss = imp.burst.loss_bad if (imp.burst is not None and self._bad) else imp.loss
        if u_loss < p_loss:
            self.stats.dropped += 1
            return False
        delay_s = max(0.0, (imp.latency_ms + imp.jitter_ms * z) * 1e-3)
        t_deliver = max(t_sent + delay_s, self._last_deliver)  # FIFO: no overtaking
        self._last_deliver = t_deliver
        self._queue.append((t_deliver, t_sent, item))
        return True

    def due(self, t_now: float) -> list[T]:
        """Messages whose delivery time is <= t_now, in order; they count as delivered at t_now."""
        out: list[T] = []
        while self._queue and self._queue[0][0] <= t_now + TIME_EPS:
            _, t_sent, item = self._queue.popleft()
            delay = max(0.0, t_now - t_sent)
            self.stats.delivered += 1
            self.stats.delay_sum_s += delay
            self.stats.delay_max_s = max(self.stats.delay_max_s, delay)
            out.append(item)
        return out

    def next_due(self) -> float | None:
        """Delivery time of the next queued message, if any (for real-time wake-ups)."""
        return self._queue[0][0] if self._queue else None

    def __len__(self) -> int:
        return len(self._queue)
