"""Record every bus message of a run into an MCAP file that opens in Foxglove.

The harness process hosts the Zenoh router, so it subscribes to ``fms/<cell>/**`` and writes each
decoded message on a channel named after its key, JSON-encoded, with one JSON schema per message
type generated from the pydantic model. ``log_time`` is the message's sim time ``t_sim`` [ns], so
the file plays back in sim time; heartbeats carry no sim time of their own (``t_sim = 0``) and are
logged at the latest sim time seen so far. ``publish_time`` is the sender's wall clock [ns].

Non-finite floats: a collision index may be ``+inf`` (the pair is not closing). JSON has no
infinity, so such a value is written as ``null`` and the schema says ``number | null`` ("null =
+inf"); :func:`read_recording` turns it back into ``inf``. The run's scenario goes in as the
attachment ``scenario.yaml``; run options and message counts go in as metadata.

For Foxglove's 3D panel the recorder also writes ``foxglove.SceneUpdate`` messages
(``deploy.scene``): the static floor once on ``/scene/floor``, then one update per world tick on
``/scene`` (robots, vehicles, routes, subgoals and plans), logged at the tick's sim time. They
are not bus messages: :func:`read_recording` counts them and leaves them out of ``messages``.

    rec = BusRecorder("runs/t1/bus.mcap", scenario, {"planner": "fuzzy"}); rec.attach(hub, "cell1")
    ...; rec.close()                                    # -> {"messages": 2631, "by_type": {...}}
    recording = read_recording("runs/t1/bus.mcap")     # scenario, messages (key, message)
"""

from __future__ import annotations

import json
import logging
import math
import queue
import threading
import time
import typing
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgpack
import yaml
import zenoh
from mcap.reader import make_reader
from mcap.writer import Writer

from cell.scenario import Scenario, scenario_from_dict, scenario_to_yaml_dict
from deploy.scene import (
    FLOOR_TOPIC,
    SCENE_SCHEMA_NAME,
    SCENE_TOPIC,
    SceneBuilder,
    floor_update,
    scene_schema,
)
from protocol import keys
from protocol.codec import ProtocolError, decode
from protocol.messages import MESSAGE_TYPES, CollisionIndex, Header, Message

log = logging.getLogger("deploy")
SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"
SCENARIO_ATTACHMENT = "scenario.yaml"
NS_PER_S = 1_000_000_000
MCAP_MAGIC = b"\x89MCAP0\r\n"  # the first 8 bytes of every MCAP file
INF_NOTE = "null = +inf (not closing)"
_INF_MARKERS = typing.get_args(CollisionIndex)[1:]  # the validators that mark a field as inf-capable


def schema_name(model: type[Header]) -> str:
    """Name of a message type's schema in the recording, e.g. ``fms.RobotState``."""
    return f"fms.{model.__name__}"


def _type_tag(model: type[Header]) -> str:
    return model.model_fields["type"].default


def inf_fields(model: type[Header]) -> dict[str, str]:
    """Fields of ``model`` that may hold +inf: name -> ``"scalar"`` or ``"map"`` (dict values)."""
    out = {}
    for name, info in model.model_fields.items():
        if any(m in info.metadata for m in _INF_MARKERS):
            out[name] = "scalar"
        elif typing.get_origin(info.annotation) is dict and typing.get_args(info.annotation)[1] == CollisionIndex:
            out[name] = "map"
    return out


def _finite_only(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by None (JSON has no inf/NaN)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite_only(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite_only(v) for v in obj]
    return obj


def message_schema(model: type[Header]) -> dict[str, Any]:
    """JSON schema of one message type, with inf-capable numbers as ``number | null``."""
    schema = _finite_only(model.model_json_schema())
    nullable = {"anyOf": [{"type": "number"}, {"type": "null"}], "description": INF_NOTE}
    for name, kind in inf_fields(model).items():
        prop = schema["properties"][name]
        if kind == "scalar":
            prop.pop("type", None)
            prop.update(nullable)
        else:
            for pattern in prop.get("patternProperties", {}):
                prop["patternProperties"][pattern] = dict(nullable)
            if "additionalProperties" in prop:
                prop["additionalProperties"] = dict(nullable)
    return schema


def to_json(msg: Message) -> bytes:
    """A message as JSON bytes (inf -> null)."""
    return msg.model_dump_json().encode()


def from_json(data: bytes) -> Message:
    """Parse JSON bytes written by :func:`to_json` back into a typed message (null -> inf)."""
    obj = json.loads(data)
    model = next((m for m in MESSAGE_TYPES if _type_tag(m) == obj.get("type")), None)
    if model is None:
        raise ProtocolError("type", f"unknown message type {obj.get('type')!r}")
    for name, kind in inf_fields(model).items():
        if kind == "scalar" and obj.get(name, 0.0) is None:
            obj[name] = math.inf
        elif kind == "map" and isinstance(obj.get(name), dict):
            obj[name] = {k: math.inf if v is None else v for k, v in obj[name].items()}
    return decode(msgpack.packb(obj, use_bin_type=True))  # through the one codec and its checks


class BusRecorder:
    """Writes decoded bus messages to MCAP from a queue filled by a Zenoh callback.

    The callback only enqueues (key, payload) on Zenoh's thread; a writer thread decodes and
    writes, so recording does not slow the router down. ``close`` drains and finishes the file.
    """

    def __init__(self, path: str | Path, scenario: Scenario, metadata: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file)
        self._writer.start(profile="", library="fms-shared-control deploy.record")
        self._schemas = {_type_tag(m): self._writer.register_schema(
            schema_name(m), SCHEMA_ENCODING, json.dumps(message_schema(m), allow_nan=False).encode())
            for m in MESSAGE_TYPES}
        self._channels: dict[str, int] = {}
        scene = self._writer.register_schema(SCENE_SCHEMA_NAME, SCHEMA_ENCODING, json.dumps(scene_schema()).encode())
        self._scene_channel = self._writer.register_channel(SCENE_TOPIC, MESSAGE_ENCODING, scene)
        floor = self._writer.register_channel(FLOOR_TOPIC, MESSAGE_ENCODING, scene)
        self._writer.add_message(floor, 0, json.dumps(floor_update(scenario), allow_nan=False).encode(), 0)
        self._scene = SceneBuilder(scenario)
        self.scene_updates = 1  # the floor's, and one per tick on /scene
        self.scene_skipped = 0  # messages or updates the scene could not use (logged)
        now = time.time_ns()
        text = yaml.safe_dump(scenario_to_yaml_dict(scenario), sort_keys=False).encode()
        self._writer.add_attachment(now, 0, SCENARIO_ATTACHMENT, "application/yaml", text)
        self._writer.add_metadata("run", {k: json.dumps(v) for k, v in (metadata or {}).items()})
        self._queue: queue.SimpleQueue[tuple[str, bytes] | None] = queue.SimpleQueue()
        self._last_t_ns = 0
        self.counts: Counter[str] = Counter()
        self.bad = 0
        self._subscriber: Any = None
        self._thread = threading.Thread(target=self._drain, name="recorder", daemon=True)
        self._thread.start()

    def attach(self, session: zenoh.Session, cell: str) -> None:
        """Subscribe ``session`` to everything of ``cell``; call before any child starts."""
        def on_sample(sample: zenoh.Sample) -> None:
            self._queue.put((str(sample.key_expr), sample.payload.to_bytes()))

        self._subscriber = session.declare_subscriber(
            keys.cell_pattern(cell), zenoh.handlers.Callback(on_sample, indirect=False))

    def write(self, key: str, payload: bytes) -> None:
        """Decode one payload and write it (bad payloads are counted, not written)."""
        try:
            msg = decode(payload)
        except ProtocolError as exc:
            self.bad += 1
            log.warning("recorder: bad message on %s: %s", key, exc)
            return
        channel = self._channels.get(key)
        if channel is None:
            channel = self._channels[key] = self._writer.register_channel(key, MESSAGE_ENCODING, self._schemas[msg.type])
        t_ns = round(msg.t_sim * NS_PER_S) if msg.t_sim > 0 else self._last_t_ns
        self._last_t_ns = max(self._last_t_ns, t_ns)
        wall_ns = round(msg.t_wall * NS_PER_S) if msg.t_wall > 0 else t_ns
        self._writer.add_message(channel, t_ns, to_json(msg), wall_ns, sequence=msg.seq)
        self.counts[type(msg).__name__] += 1
        try:
            updates = self._scene.add(msg)
        except Exception as exc:  # noqa: BLE001 - the picture must never stop the recording
            self.scene_skipped += 1
            log.warning("recorder: no scene update from %s on %s: %s", type(msg).__name__, key, exc)
            return
        self._write_scene(updates)

    def _write_scene(self, updates: list[tuple[float, dict[str, Any]]]) -> None:
        for t_s, update in updates:
            try:
                data = json.dumps(update, allow_nan=False).encode()
            except ValueError as exc:  # a non-finite number: skip this frame, keep recording
                self.scene_skipped += 1
                log.warning("recorder: scene update at t=%.2f s not written: %s", t_s, exc)
                continue
            t_ns = round(t_s * NS_PER_S)
            self._writer.add_message(self._scene_channel, t_ns, data, t_ns, sequence=self.scene_updates)
            self.scene_updates += 1

    def _drain(self) -> None:
        while (item := self._queue.get()) is not None:
            self.write(*item)

    def close(self) -> dict[str, Any]:
        """Stop recording, finish the file; returns the message counts."""
        if self._subscriber is not None:
            self._subscriber.undeclare()
            self._subscriber = None
        self._queue.put(None)
        self._thread.join()
        self._write_scene(self._scene.flush())
        stats = {"path": str(self.path), "messages": sum(self.counts.values()), "bad_messages": self.bad,
                 "by_type": dict(sorted(self.counts.items())), "scene_updates": self.scene_updates,
                 "scene_skipped": self.scene_skipped}
        self._writer.add_metadata("counts", {"messages": str(stats["messages"]), "bad_messages": str(self.bad),
                                             "scene_updates": str(self.scene_updates),
                                             **{k: str(v) for k, v in stats["by_type"].items()}})
        self._writer.finish()
        self._file.close()
        return stats


@dataclass
class Recording:
    """A recording read back: the scenario, run metadata and every message in log-time order."""

    scenario: Scenario
    metadata: dict[str, dict[str, str]]
    messages: list[tuple[str, Message]] = field(default_factory=list)  # (key, message)
    scene_updates: int = 0  # foxglove.SceneUpdate messages on /scene and /scene/floor (not read)

    def by_type(self) -> dict[str, int]:
        return dict(sorted(Counter(type(m).__name__ for _, m in self.messages).items()))


def read_recording(path: str | Path) -> Recording:
    """Read an MCAP written by :class:`BusRecorder`.

    Raises:
        OSError: The file cannot be read.
        ValueError: It is not an MCAP file, or not one this harness wrote (no scenario).
    """
    with open(path, "rb") as f:
        magic = f.read(len(MCAP_MAGIC))
        if magic != MCAP_MAGIC:
            raise ValueError("not an MCAP file (it does not start with the MCAP magic bytes)")
        f.seek(0)
        try:
            return _read(f, path)
        except ValueError:
            raise
        except Exception as exc:  # the mcap reader raises struct and record errors on a damaged file
            raise ValueError(f"damaged MCAP file ({type(exc).__name__}: {exc})") from None


def _read(f, path: str | Path) -> Recording:  # noqa: ANN001 - a binary file object
    reader = make_reader(f)
    scenario = None
    for att in reader.iter_attachments():
        if att.name == SCENARIO_ATTACHMENT:
            scenario = scenario_from_dict(yaml.safe_load(att.data), source=f"{path}:{att.name}")
    if scenario is None:
        raise ValueError(f"no {SCENARIO_ATTACHMENT} attachment; not a deploy recording")
    meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    messages, scene = [], 0
    for _, channel, message in reader.iter_messages(log_time_order=True):
        if channel.topic in (SCENE_TOPIC, FLOOR_TOPIC):
            scene += 1
        else:
            messages.append((channel.topic, from_json(message.data)))
    return Recording(scenario, meta, messages, scene)
