"""A short fuzz run of every node (the long one: python -m deploy.fuzz)."""

from __future__ import annotations

from deploy.fuzz import fuzz_nodes


def test_random_and_wrong_messages_crash_nothing_and_are_counted_exactly() -> None:
    r = fuzz_nodes(payloads=3000, messages=1000, seed=1)
    assert r.errors == {"world": None, "agent": None, "workcell": None}
    assert r.undecodable > 2000 and r.bad_counted == dict.fromkeys(("world", "agent", "workcell"), r.undecodable)
    assert all(r.still_serving.values()) and r.ok
    # every known-wrong message (a tick from the far future, a scan of the wrong length, ...) counted once
    assert r.refusals == {"world": (200, 200), "agent": (500, 500), "workcell": (500, 500)}


def test_a_production_runs_nodes_survive_the_fuzz_too() -> None:
    r = fuzz_nodes(payloads=1000, messages=1500, seed=2, scenario="shop_floor_fleet")  # tasks, docks, job reports
    assert r.ok and r.bad_counted["workcell"] == r.undecodable
