"""Which world ticks a node believes (protocol.clock.TickGuard)."""

from __future__ import annotations

import pytest

from protocol.clock import TickGuard
from protocol.messages import Tick


def tick(k: int, dt: float = 0.1, t: float | None = None) -> Tick:
    return Tick(sender="world", tick=k, dt_s=dt, t_sim=k * dt if t is None else t)


def test_lockstep_ticks_one_by_one_and_resends_are_believed() -> None:
    g = TickGuard(mode="lockstep", dt_s=0.1)
    assert [g.check(tick(k), 0.0) for k in (0, 1, 1, 2, 3)] == [None] * 5
    assert g.refused == 0


@pytest.mark.parametrize(("bad", "needle"), [
    (tick(5), "one by one"),                 # a jump
    (tick(1), "backwards"),                  # a step back
    (tick(3, dt=0.2), "dt 0.2 s"),           # another step
    (tick(3, t=99.0), "not tick x dt"),      # a time that is not the tick's
])
def test_lockstep_refuses_jumps_steps_back_and_wrong_clocks(bad, needle) -> None:
    g = TickGuard(mode="lockstep", dt_s=0.1)
    for k in (0, 1, 2):
        assert g.check(tick(k), 0.0) is None
    why = g.check(bad, 0.0)
    assert why is not None and needle in why and g.refused == 1
    assert g.check(tick(3), 0.0) is None  # the real next tick is still believed


def test_realtime_lets_ticks_skip_as_far_as_the_receivers_clock_allows() -> None:
    g = TickGuard(mode="realtime", dt_s=0.1, max_speed=10.0, slack_s=1.0)
    assert g.check(tick(0), 100.0) is None
    assert g.check(tick(15), 100.5) is None      # 1.5 s of sim time in 0.5 s: within 10x + 1 s
    assert g.check(tick(1000), 100.6) is not None  # 98.5 s in 0.1 s: the far future
    assert g.check(tick(80), 106.0) is None      # after a 5.5 s freeze: 6.5 s skipped, allowed 56 s
    assert g.refused == 1


def test_the_first_tick_anchors_a_node_that_joins_late_and_its_dt_when_unknown() -> None:
    g = TickGuard(mode="lockstep")
    assert g.check(tick(500, dt=0.05), 0.0) is None
    assert g.check(tick(501, dt=0.05), 0.0) is None
    assert "dt 0.1 s" in (g.check(tick(502, dt=0.1), 0.0) or "")


def test_a_stray_first_tick_does_not_lock_the_node_out() -> None:
    g = TickGuard(mode="lockstep", dt_s=0.1)
    assert g.check(tick(10**6), 0.0) is None  # nothing to check a first tick against
    assert g.check(tick(0), 0.0) is not None  # the world's own first tick: backwards
    assert g.check(tick(0), 1.0) is not None  # resent
    assert g.check(tick(0), 2.0) is None  # third in a row: the world, anchored on again
    assert (g.refused, g.reanchors) == (2, 1)
    assert g.check(tick(1), 2.1) is None and g.check(tick(10**6 + 1), 2.2) is not None


def test_stray_ticks_that_do_not_follow_one_another_never_reanchor() -> None:
    g = TickGuard(mode="lockstep", dt_s=0.1)
    assert g.check(tick(0), 0.0) is None
    assert all(g.check(tick(10**6 + 7 * i), 0.0) is not None for i in range(10))
    assert (g.refused, g.reanchors) == (10, 0)
