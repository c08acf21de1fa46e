"""One codec for the bus: msgpack bytes <-> typed message, through one discriminated union.

Anything that is not a valid message of a known type and a supported schema version raises
``ProtocolError`` naming the offending field; callers log it, count it and keep serving.

    data = encode(TickDone(sender="workcell", tick=3))
    assert decode(data) == TickDone(sender="workcell", tick=3)
"""

from __future__ import annotations

from typing import Annotated

import msgpack
from pydantic import Field, TypeAdapter, ValidationError

from protocol.errors import first_error
from protocol.messages import SCHEMA_VERSION, Message

MAX_MESSAGE_BYTES = 64 * 1024  # larger payloads are refused before unpacking

_ADAPTER: TypeAdapter[Message] = TypeAdapter(Annotated[Message, Field(discriminator="type")])


class ProtocolError(ValueError):
    """A payload that is not a valid message. ``field`` names what is wrong ('' = whole payload)."""

    def __init__(self, field: str, reason: str) -> None:
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}" if field else reason)


def encode(msg: Message) -> bytes:
    """Serialize a message to msgpack bytes."""
    return msgpack.packb(msg.__dict__, use_bin_type=True)  # flat models: the field dict is the dump


def decode(data: bytes | bytearray | memoryview) -> Message:
    """Parse msgpack bytes into a typed message, or raise ``ProtocolError``."""
    if len(data) > MAX_MESSAGE_BYTES:
        raise ProtocolError("", f"payload of {len(data)} bytes exceeds {MAX_MESSAGE_BYTES}")
    try:
        obj = msgpack.unpackb(bytes(data), raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated exception types
        raise ProtocolError("", f"not valid msgpack ({type(exc).__name__}: {exc})") from None
    if not isinstance(obj, dict):
        raise ProtocolError("", f"expected a map, got {type(obj).__name__}")
    version = obj.get("schema_version")
    if isinstance(version, int) and version > SCHEMA_VERSION:
        raise ProtocolError(
            "schema_version", f"version {version} is newer than supported {SCHEMA_VERSION}"
        )
    if "type" not in obj:
        raise ProtocolError("type", "missing message type tag")
    try:
        return _ADAPTER.validate_python(obj)
    except ValidationError as exc:
        err = exc.errors()[0]
        if err.get("type") == "union_tag_invalid":
            raise ProtocolError("type", f"unknown message type {obj.get('type')!r}") from None
        loc = tuple(err.get("loc", ()))
        raise ProtocolError(*first_error(exc, skip=1 if loc and loc[0] == obj.get("type") else 0)) from None
