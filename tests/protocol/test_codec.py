"""Codec: every message round-trips; malformed bytes raise ProtocolError naming the field."""

from __future__ import annotations

import contextlib
import math

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol.codec import MAX_MESSAGE_BYTES, ProtocolError, decode, encode
from protocol.messages import (
    MESSAGE_TYPES,
    SCHEMA_VERSION,
    Heartbeat,
    ObstacleTracks,
    RobotReport,
    RobotState,
    Route,
    SonarScan,
    Subgoal,
    Task,
    Tick,
    TickDone,
    VelocityCommand,
)

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
nonneg = st.floats(min_value=0.0, allow_nan=False, allow_infinity=False)
ident = st.from_regex(r"^[A-Za-z0-9_.-]{1,16}$", fullmatch=True)
tick = st.integers(min_value=0, max_value=2**40)
header = {"sender": ident, "seq": st.integers(0, 2**40), "t_sim": nonneg, "t_wall": finite}
index = st.one_of(nonneg, st.just(math.inf), st.floats(max_value=0.0, allow_nan=False))

STRATEGIES = {
    Tick: st.builds(Tick, **header, tick=tick, dt_s=st.floats(min_value=1e-3, max_value=10.0),
                    mode=st.sampled_from(["lockstep", "realtime"]), robots=st.tuples(ident),
                    obstacles=st.lists(ident, max_size=4).map(tuple), workcell=st.booleans(), final=st.booleans()),
    RobotState: st.builds(RobotState, **header, robot_id=ident, tick=tick, x=finite, y=finite, theta=finite,
                          v=finite, omega=finite, status=st.sampled_from(["running", "reached", "collision", "timeout"])),
    SonarScan: st.builds(SonarScan, **header, robot_id=ident, tick=tick,
                         ranges=st.lists(nonneg, min_size=1, max_size=32).map(tuple)),
    VelocityCommand: st.builds(VelocityCommand, **header, robot_id=ident, tick=tick, v=finite, omega=finite,
                               subgoal=st.one_of(st.none(), st.tuples(finite, finite)), planner=st.text(max_size=8),
                               pattern=st.one_of(st.none(), st.integers(0, 400))),
    RobotReport: st.builds(RobotReport, **header, robot_id=ident, tick=tick, x=finite, y=finite, theta=finite,
                           v=finite, omega=finite, goal=st.tuples(finite, finite),
                           mode=st.sampled_from(["goal", "subgoal", "stopped", "done"]), max_speed=nonneg,
                           max_turn_rate=nonneg, max_accel=st.one_of(st.none(), nonneg), radius=nonneg,
                           route_version=st.integers(0, 2**31)),
    ObstacleTracks: st.integers(0, 6).flatmap(lambda n: st.builds(
        ObstacleTracks, **header, tick=tick, ids=st.lists(ident, min_size=n, max_size=n, unique=True).map(tuple),
        x=st.lists(finite, min_size=n, max_size=n).map(tuple), y=st.lists(finite, min_size=n, max_size=n).map(tuple),
        vx=st.lists(finite, min_size=n, max_size=n).map(tuple), vy=st.lists(finite, min_size=n, max_size=n).map(tuple),
        radius=st.lists(nonneg, min_size=n, max_size=n).map(tuple))),
    Subgoal: st.builds(Subgoal, **header, robot_id=ident, x=finite, y=finite, advised_speed=nonneg,
                       valid_until=nonneg, target_id=st.one_of(st.none(), ident), c_min=index,
                       indices=st.dictionaries(ident, index, max_size=5)),
    Route: st.builds(Route, **header, robot_id=ident, tick=tick, version=st.integers(1, 2**31), valid_from=nonneg,
                     goal=st.tuples(finite, finite), waypoints=st.lists(st.tuples(finite, finite), min_size=2,
                                                                        max_size=40).map(tuple),
                     reason=st.sampled_from(["plan", "replan", "stall"])),
    Task: st.builds(Task, **header, robot_id=ident, tick=tick, task_id=st.integers(1, 2**31),
                    kind=st.just("park"), x=finite, y=finite, dwell_s=nonneg) | st.builds(
        Task, **header, robot_id=ident, tick=tick, task_id=st.integers(1, 2**31),
        kind=st.sampled_from(["pickup", "dropoff"]), job_id=ident, station=ident, x=finite, y=finite, dwell_s=nonneg),
    TickDone: st.builds(TickDone, **header, tick=tick,
                        subgoals=st.dictionaries(ident, st.integers(0, 9), max_size=3),
                        routes=st.dictionaries(ident, st.integers(0, 9), max_size=3),
                        tasks=st.dictionaries(ident, st.integers(0, 9), max_size=3)),
    Heartbeat: st.builds(Heartbeat, **header, role=st.sampled_from(["world", "agent", "workcell", "harness"]),
                         status=st.text(max_size=10)),
}


def test_every_message_type_has_a_strategy() -> None:
    assert set(STRATEGIES) == set(MESSAGE_TYPES)


@pytest.mark.parametrize("cls", MESSAGE_TYPES, ids=lambda c: c.__name__)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_round_trip(cls, data) -> None:
    msg = data.draw(STRATEGIES[cls])
    back = decode(encode(msg))
    assert type(back) is cls
    assert back == msg


def _raw(msg) -> dict:
    return msg.model_dump(mode="python")


GOOD = RobotState(sender="world", seq=3, t_sim=0.3, robot_id="amr1", tick=3, x=1.0, y=2.0, theta=0.1, v=0.3, omega=0.0)


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d.update(x=float("nan")), "x"),
        (lambda d: d.update(y=float("inf")), "y"),
        (lambda d: d.update(tick="three"), "tick"),
        (lambda d: d.update(tick=-1), "tick"),
        (lambda d: d.update(type="teleport"), "type"),
        (lambda d: d.pop("type"), "type"),
        (lambda d: d.update(schema_version=SCHEMA_VERSION + 1), "schema_version"),
        (lambda d: d.pop("robot_id"), "robot_id"),
        (lambda d: d.update(robot_id="a/b"), "robot_id"),
        (lambda d: d.update(extra_field=1), "extra_field"),
    ],
)
def test_bad_fields_name_the_field(mutate, field) -> None:
    d = _raw(GOOD)
    mutate(d)
    with pytest.raises(ProtocolError) as err:
        decode(msgpack.packb(d))
    assert err.value.field == field


def test_nan_in_subgoal_indices_refused_but_inf_kept() -> None:
    sg = Subgoal(sender="workcell", robot_id="amr1", x=1, y=2, advised_speed=0.2, valid_until=1.0,
                 indices={"obs1": math.inf})
    assert decode(encode(sg)).indices["obs1"] == math.inf
    d = _raw(sg)
    d["indices"]["obs1"] = float("nan")
    with pytest.raises(ProtocolError) as err:
        decode(msgpack.packb(d))
    assert err.value.field.startswith("indices")


@pytest.mark.parametrize(
    "payload",
    [b"", b"\xc1", encode(GOOD)[:7], b"\x93\x01\x02\x03", b"\xa5hello", b"\x00" * 10, msgpack.packb({1: 2})],
    ids=["empty", "reserved-byte", "truncated", "array", "string", "zeros", "int-keys"],
)
def test_malformed_bytes(payload: bytes) -> None:
    with pytest.raises(ProtocolError):
        decode(payload)


def test_oversized_refused_before_unpacking() -> None:
    big = msgpack.packb({**_raw(GOOD), "pad": "x" * MAX_MESSAGE_BYTES})
    with pytest.raises(ProtocolError, match="exceeds"):
        decode(big)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_never_crash(payload: bytes) -> None:
    with contextlib.suppress(ProtocolError):
        decode(payload)


def test_messages_are_frozen() -> None:
    with pytest.raises(Exception):  # noqa: B017 - pydantic raises ValidationError on frozen assignment
        GOOD.x = 5.0  # type: ignore[misc]
