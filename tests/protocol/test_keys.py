import pytest

from protocol import keys


def test_build_and_parse_round_trip() -> None:
    for topic in keys.ROBOT_TOPICS:
        k = keys.robot_key("cell1", "amr1", topic)
        p = keys.parse_key(k)
        assert (p.cell, p.kind, p.entity, p.topic) == ("cell1", "robot", "amr1", topic)
    p = keys.parse_key(keys.sim_key("c", "tracks"))
    assert (p.kind, p.topic) == ("sim", "tracks")
    p = keys.parse_key(keys.sim_key("c", "tick_done"))
    assert (p.kind, p.topic) == ("sim", "tick_done")
    p = keys.parse_key(keys.alive_key("c", "agent", "amr1"))
    assert (p.kind, p.role, p.entity) == ("alive", "agent", "amr1")


@pytest.mark.parametrize("bad", ["a/b", "*", "a b", "", "$x"])
def test_bad_chunks_refused(bad: str) -> None:
    with pytest.raises(ValueError):
        keys.robot_key("cell1", bad, "state")


@pytest.mark.parametrize("key", ["fms", "fms/c/robot/amr1/teleport", "other/c/sim/tick", "fms/c/alive/ghost/x"])
def test_parse_rejects_unknown(key: str) -> None:
    with pytest.raises(ValueError):
        keys.parse_key(key)


def test_no_key_is_spelled_outside_keys_module() -> None:
    """Nothing but protocol/keys.py spells a key literal like 'fms/'."""
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[2]
    offenders = []
    for path in root.glob("*/**/*.py"):
        if path.parts[-2] == "tests" or "tests" in path.parts or path.name == "keys.py" or ".venv" in path.parts:
            continue
        if '"fms/' in path.read_text() or "'fms/" in path.read_text():
            offenders.append(str(path))
    assert offenders == []
