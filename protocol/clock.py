"""World ticks checked against the receiver's own clock, before a node believes them.

The world alone sends ``Tick``s, and the bus's access control keeps everyone else from doing
so; this is the second line, against a broken or replayed sender. A tick is refused when

- its ``dt_s`` is not the scenario's, or its ``t_sim`` is not ``tick * dt_s``;
- it goes backwards (an older tick after a newer one; the same tick again is a resend, fine);
- lockstep: it skips a tick (the world sends every tick, one by one);
- real time: it is further ahead of the last tick than the world could have run in the time this
  node's own clock says has passed, at ``MAX_SPEED`` times real time, plus ``slack_s``.

The first tick a node sees is its anchor (a workcell that rejoins mid-run starts there). A wrong
anchor (one stray tick before the world's first) must not lock the node out for good: after
``REANCHOR_AFTER`` refused ticks in a row that follow one another (the same tick, resent, or each
the next), the guard believes that stream and anchors on it again (counted in ``reanchors``).

    guard = TickGuard(dt_s=0.1, mode="realtime")
    why = guard.check(tick, now)        # None: believe it; else the reason it is refused
"""

from __future__ import annotations

from dataclasses import dataclass

from protocol.messages import Tick

MAX_SPEED = 100.0  # the world's real-time factor at most (``python -m world_sim --speed``)
CLOCK_SLACK_S = 1.0  # [s] sim time a real-time tick may be ahead of what the receiver's clock allows
FUTURE_SLACK_S = 1.0  # [s] a message stamped later than the newest tick by more than this is refused
T_SIM_TOL_S = 1e-6  # [s] t_sim and tick * dt_s this close are equal
REANCHOR_AFTER = 3  # refused ticks in a row, one after the other, that the guard then believes


@dataclass
class TickGuard:
    """Which world ticks a node believes; see the module docstring."""

    mode: str  # 'lockstep' | 'realtime'
    dt_s: float | None = None  # the scenario's step; None: the first tick's
    max_speed: float = MAX_SPEED
    slack_s: float = CLOCK_SLACK_S
    refused: int = 0
    reanchors: int = 0
    _last: int | None = None
    _last_at: float = 0.0  # receiver clock when the last tick was believed
    _stream: int | None = None  # the last refused tick, when it followed the ones refused before it
    _stream_n: int = 0  # refused ticks in a row that follow one another

    def check(self, tick: Tick, now: float) -> str | None:
        """None if ``tick`` is believed (and becomes the newest, even if older: a new anchor);
        else why it is refused (counted)."""
        wrong = self._wrong(tick)
        out_of_order = self._out_of_order(tick, now) if wrong is None else None
        if wrong is not None or out_of_order is not None:
            if out_of_order is not None:  # refused, unless a stream of them shows the anchor was wrong
                follows = self._stream is not None and tick.tick in (self._stream, self._stream + 1)
                self._stream, self._stream_n = tick.tick, (self._stream_n + 1 if follows else 1)
                if self._stream_n >= REANCHOR_AFTER:
                    self.reanchors += 1
                    self._last = None
                    return self.check(tick, now)
            self.refused += 1
            return wrong or out_of_order
        self._stream, self._stream_n = None, 0
        if self.dt_s is None:
            self.dt_s = tick.dt_s
        if self._last is None or tick.tick > self._last:
            self._last, self._last_at = tick.tick, now
        return None

    def _wrong(self, tick: Tick) -> str | None:
        """What is wrong with the tick on its own: its step or its time."""
        dt = self.dt_s if self.dt_s is not None else tick.dt_s
        if abs(tick.dt_s - dt) > 1e-12:
            return f"tick {tick.tick}: dt {tick.dt_s:g} s is not the scenario's {dt:g} s"
        if abs(tick.t_sim - tick.tick * dt) > T_SIM_TOL_S:
            return f"tick {tick.tick}: t_sim {tick.t_sim:g} s is not tick x dt ({tick.tick * dt:g} s)"
        return None

    def _out_of_order(self, tick: Tick, now: float) -> str | None:
        """Why the tick cannot follow the last one believed (None: it can)."""
        last = self._last
        if last is None or tick.tick == last:
            return None
        if tick.tick < last:
            return f"tick {tick.tick} after tick {last}: backwards"
        if self.mode == "lockstep":
            return None if tick.tick == last + 1 else f"tick {tick.tick} after tick {last}: lockstep ticks come one by one"
        waited = max(0.0, now - self._last_at)
        ahead_s = (tick.tick - last) * (self.dt_s or tick.dt_s)
        if ahead_s > waited * self.max_speed + self.slack_s:
            return f"tick {tick.tick} after tick {last}: {ahead_s:g} s of sim time in {waited:.2f} s of this node's clock"
        return None
