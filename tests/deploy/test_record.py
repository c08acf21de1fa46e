"""Recording: every bus message of a real run into MCAP (JSON + JSON schemas), read back, replayed."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from jsonschema import Draft202012Validator
from mcap.reader import make_reader

from deploy.record import from_json, message_schema, read_recording, to_json
from deploy.replay import replay, trajectory_from_recording
from deploy.scene import scene_schema
from protocol.messages import MESSAGE_TYPES, Subgoal
from tests.deploy.test_sweep import write_short_scenario

pytestmark = pytest.mark.timeout(120)


def test_inf_is_null_in_json_and_comes_back() -> None:
    sg = Subgoal(sender="workcell", seq=3, t_sim=1.5, robot_id="amr1", x=1.0, y=2.0, advised_speed=0.2,
                 valid_until=1.8, target_id="obs1", c_min=math.inf, indices={"obs1": 4.5, "obs2": math.inf})
    text = to_json(sg)
    obj = json.loads(text)  # strict JSON: no Infinity token
    assert obj["c_min"] is None and obj["indices"] == {"obs1": 4.5, "obs2": None}
    assert from_json(text) == sg
    schema = message_schema(Subgoal)
    assert {"type": "null"} in schema["properties"]["c_min"]["anyOf"]
    (value_schema,) = schema["properties"]["indices"]["patternProperties"].values()
    assert {"type": "null"} in value_schema["anyOf"]
    for model in MESSAGE_TYPES:  # every schema is plain JSON
        json.dumps(message_schema(model), allow_nan=False)


def test_a_recording_round_trips(tmp_path) -> None:
    scenario = write_short_scenario(tmp_path)
    out, rec_path = tmp_path / "run", tmp_path / "bus.mcap"
    p = subprocess.run([sys.executable, "-m", "deploy", "run", str(scenario), "--planner", "direct", "--out",
                        str(out), "--record", str(rec_path), "-q", "--no-map", "--latency-ms", "100"],
                       capture_output=True, text=True, timeout=90)
    assert p.returncode in (0, 3, 4), p.stdout + p.stderr
    summary = json.loads((out / "summary.json").read_text())
    world = json.loads((out / "world.json").read_text())
    agent = json.loads((out / "agent-amr1.json").read_text())
    cell = json.loads((out / "workcell.json").read_text())

    rec = read_recording(rec_path)
    counts = rec.by_type()
    # every message any process published, and nothing else
    assert len(rec.messages) == world["published"] + agent["published"] + cell["published"]
    assert summary["recording"]["messages"] == len(rec.messages)
    ticks = world["ticks"]
    assert counts["RobotState"] == counts["SonarScan"] == counts["Tick"] == ticks + 1
    assert counts["ObstacleTracks"] == ticks + 1  # every obstacle of a tick in one message
    assert counts["VelocityCommand"] == ticks and counts["TickDone"] == cell["ticks"]
    assert counts["RobotReport"] == cell["uplink"]["sent"]
    assert counts["Subgoal"] == sum(cell["subgoals_sent"].values()) > 0
    assert counts["Heartbeat"] >= 3
    assert rec.scenario.name == "short" and json.loads(rec.metadata["run"]["planner"]) == "direct"
    assert rec.metadata["counts"]["messages"] == str(len(rec.messages))

    with open(rec_path, "rb") as f:  # what Foxglove needs: JSON messages with JSON schemas, sim-time stamps
        reader = make_reader(f)
        summ = reader.get_summary()
        assert {c.message_encoding for c in summ.channels.values()} == {"json"}
        assert {s.encoding for s in summ.schemas.values()} == {"jsonschema"}
        assert summ.statistics.message_count == len(rec.messages) + rec.scene_updates
        assert summ.statistics.message_end_time == round(world["world"]["sim_time_s"] * 1e9)
        # Foxglove's 3D panel: the floor once on /scene/floor, one SceneUpdate per tick on /scene
        topics = {c.topic: c for c in summ.channels.values()}
        for topic in ("/scene", "/scene/floor"):
            assert summ.schemas[topics[topic].schema_id].name == "foxglove.SceneUpdate"
        counts_by_topic = {c.topic: summ.statistics.channel_message_counts[i] for i, c in summ.channels.items()}
        assert counts_by_topic["/scene"] == ticks + 1 and counts_by_topic["/scene/floor"] == 1
        assert rec.scene_updates == ticks + 2 == int(rec.metadata["counts"]["scene_updates"])
        scene = [(m.log_time, json.loads(m.data)) for _, _, m in reader.iter_messages(topics=["/scene"])]
        validator = Draft202012Validator(scene_schema())
        for _, update in scene[:: max(1, len(scene) // 10)]:
            validator.validate(update)
        ids = {e["id"] for e in scene[-1][1]["entities"]}
        assert {"robot/amr1", "obstacle/obs1"} <= ids
        assert scene[-1][0] == summ.statistics.message_end_time
        assert any("subgoal/amr1" in {e["id"] for e in u["entities"]} for _, u in scene)

    replay_dir = tmp_path / "replay"
    assert replay(rec_path, replay_dir).is_file()
    with open(out / "trajectory.csv", newline="") as f:
        truth = [r for r in csv.DictReader(f) if r["kind"] == "robot"]
    rebuilt = [r for r in trajectory_from_recording(rec) if r["kind"] == "robot"]
    assert len(rebuilt) == len(truth)
    assert np.allclose([[r["x"], r["y"]] for r in rebuilt], [[float(r["x"]), float(r["y"])] for r in truth], atol=1e-6)
    assert [r["subgoal_x"] != "" for r in rebuilt] == [r["subgoal_x"] != "" for r in truth]
