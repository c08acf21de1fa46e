"""One formatter for validation errors: a field path and a sentence a person can act on.

Every place that validates input with pydantic (bus messages, scenario files, planner and
workcell configs, flags) reports its first error through :func:`first_error`, so every message
reads the same: ``<source>: <field path>: <what is wrong>``.

    path, problem = first_error(exc)         # ('robots[0].max_speed', 'must be > 0')
    raise ScenarioError(f"{source}: {path}: {problem}")
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from pydantic import ValidationError

__all__ = ["error_text", "field_path", "first_error"]

_BOUNDS = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}
_CTX_KEY = {"greater_than": "gt", "greater_than_equal": "ge", "less_than": "lt", "less_than_equal": "le"}


def field_path(loc: Sequence[Any]) -> str:
    """``('robots', 0, 'max_speed')`` -> ``robots[0].max_speed`` ('' for the whole input)."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def error_text(err: dict[str, Any]) -> str:
    """What is wrong, in words: bounds with their limit, missing and unknown fields, finiteness,
    list lengths; otherwise pydantic's message (a validator's own text, without its prefix)."""
    kind, ctx = err["type"], err.get("ctx") or {}
    if kind in _BOUNDS:
        limit = ctx[_CTX_KEY[kind]]
        if isinstance(limit, float) and limit.is_integer():
            limit = int(limit)
        return f"must be {_BOUNDS[kind]} {limit}"
    if kind == "missing":
        return "required field is missing"
    if kind == "extra_forbidden":
        return "unknown field"
    if kind == "finite_number":
        return "must be a finite number"
    if kind == "string_pattern_mismatch":
        return f"must match {ctx.get('pattern')}"
    if kind == "too_short":
        return f"needs at least {ctx.get('min_length')} items"
    if ctx.get("error") is not None:
        return str(ctx["error"])
    return str(err["msg"]).removeprefix("Value error, ")


def first_error(exc: ValidationError, skip: int = 0) -> tuple[str, str]:
    """(field path, problem) of the first error, with ``(and N more)`` when there are others.

    Args:
        exc: The validation error.
        skip: Leading path parts to drop (e.g. a discriminated union's tag).
    """
    errs = exc.errors()
    first = errs[0]
    more = f" (and {len(errs) - 1} more)" if len(errs) > 1 else ""
    return field_path(tuple(first.get("loc", ()))[skip:]), error_text(first) + more
