"""A sweep's results.csv, both ways: one flat row per run folder written out (parameters, derived
columns, then every summary.json field flattened with dots), and the rows read back as ``Run``
records, the fields the statistics, plots and report use.

    write_results(collect_rows(Path("runs/sw")), Path("runs/sw/results.csv"))
    runs = read_results("runs/sw/results.csv")
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from deploy.summary import RunSummary

PARAM_COLUMNS = ("run_id", "variant", "scenario", "seed", "latency_ms", "loss", "link_used",
                 "agent_planner", "workcell_strategy", "fleet")
DERIVED_COLUMNS = ("reached", "collided", "n_collisions")


# --------------------------------------------------------------------------- writing


def flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts -> dotted keys; lists -> JSON text; scalars as they are."""
    if isinstance(obj, dict):
        out: dict[str, Any] = {}
        for k, v in obj.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(obj, list | tuple):
        return {prefix: json.dumps(obj)}
    return {prefix: obj}


def collect_rows(out: Path) -> list[dict[str, Any]]:
    """One flat row per run folder in ``out/runs`` that has params.json and summary.json."""
    rows = []
    for run_dir in sorted((out / "runs").glob("*")):
        try:
            params = json.loads((run_dir / "params.json").read_text())
            summary = RunSummary.read(run_dir / "summary.json")
        except (OSError, ValueError):  # json.JSONDecodeError and pydantic's ValidationError are ValueErrors
            continue
        if summary.failure == "interrupted":
            continue
        row = dict(params)
        for k, v in flatten(summary.model_dump()).items():
            row.setdefault(k, v)  # the sweep's parameters win over the summary's echo of them
        row["reached"] = summary.outcome == "reached"
        row["collided"] = summary.outcome == "collision"
        row["n_collisions"] = len(summary.collisions)
        rows.append(row)
    return rows


def write_results(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """results.csv: parameter columns, derived columns, then every other field in first-seen order."""
    columns = list(PARAM_COLUMNS) + list(DERIVED_COLUMNS)
    for row in rows:
        columns += [k for k in row if k not in columns]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, restval="")
        w.writeheader()
        for row in rows:
            w.writerow({k: "" if v is None else v for k, v in row.items()})
    return path


# --------------------------------------------------------------------------- reading


@dataclass(frozen=True)
class Run:
    """The fields of one results.csv row the report uses."""

    variant: str
    scenario: str
    seed: int
    latency_ms: float | None  # None: the variant uses no link
    loss: float | None
    outcome: str
    time_ratio: float | None
    min_clearance_m: float | None

    @property
    def link(self) -> tuple[float, float] | None:
        """The link setting (latency [ms], loss); None for a variant that uses no link."""
        return None if self.latency_ms is None else (self.latency_ms, self.loss or 0.0)


def number_or_none(v: Any) -> float | None:
    if v is None or v == "":
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def to_runs(rows: Iterable[dict[str, Any]]) -> list[Run]:
    """Rows of results.csv (strings) or of collect_rows (Python values) -> Run records."""
    out = []
    for r in rows:
        link_used = str(r.get("link_used", "")).lower() in ("true", "1")
        out.append(Run(variant=str(r["variant"]), scenario=str(r.get("scenario", "")), seed=int(float(r.get("seed") or 0)),
                       latency_ms=number_or_none(r.get("latency_ms")) if link_used else None,
                       loss=number_or_none(r.get("loss")) if link_used else None, outcome=str(r.get("outcome") or "failed"),
                       time_ratio=number_or_none(r.get("time_ratio")), min_clearance_m=number_or_none(r.get("min_clearance_m"))))
    return out


def read_results(path: str | Path) -> list[Run]:
    """The rows of a results.csv file as Run records."""
    with open(path, newline="") as f:
        return to_runs(csv.DictReader(f))
