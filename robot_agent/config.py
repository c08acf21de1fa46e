"""Planner configuration: frozen pydantic models loaded from ``robot_agent/data/planner.yaml``.

Everything tunable in the planner (map size, sector layout, membership functions, rule table,
rule weights, speed law) lives in that one file; it is validated once here and passed down as
a :class:`PlannerConfig`. A bad file raises :class:`ConfigError` naming the file and field,
e.g. ``planner.yaml: inference.rules[3][2]: must be in 0..6``.

Example:
    cfg = load_config()                       # the shipped file
    cfg = load_config(Path("my_planner.yaml"))
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from cell.scenario import safe_yaml
from protocol.errors import first_error

__all__ = [
    "ConfigError",
    "PlannerConfig",
    "default_config_path",
    "load_config",
    "parse_config",
]

Fraction = Annotated[float, Field(ge=0.0, le=1.0)]
Positive = Annotated[float, Field(gt=0.0)]
NonNegative = Annotated[float, Field(ge=0.0)]


class ConfigError(ValueError):
    """A planner config file that cannot be used; the message names file and field."""


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class TrainConfig(_Frozen):
    """SOM training schedule (used by ``deploy.tuning.train_som``)."""

    samples: Annotated[int, Field(ge=10)]
    holdout_fraction: Annotated[float, Field(gt=0.0, lt=1.0)]
    epochs: Annotated[int, Field(ge=1)]
    lr_start: Positive
    lr_end: Positive
    sigma_start: Positive  # [nodes]
    sigma_end: Positive  # [nodes]
    seed: int


class SomConfig(_Frozen):
    """Kohonen map size and the shipped weights file name."""

    rows: Annotated[int, Field(ge=1)]
    cols: Annotated[int, Field(ge=1)]
    weights_file: str
    train: TrainConfig


class SectorConfig(_Frozen):
    """Steering sector layout (Fig. 2)."""

    centres_deg: Annotated[list[float], Field(min_length=2)]
    corridor_margin_m: NonNegative  # [m]
    arc_points: Annotated[int, Field(ge=1)]
    live_blend: Fraction

    @field_validator("centres_deg")
    @classmethod
    def _increasing(cls, v: list[float]) -> list[float]:
        if any(b <= a for a, b in zip(v, v[1:], strict=False)):
            raise ValueError("must be strictly increasing")
        if v[0] < -180.0 or v[-1] > 180.0:
            raise ValueError("must lie in -180..180")
        return v


class Term(_Frozen):
    """A linguistic term with a trapezoidal membership function ``[a, b, c, d]``."""

    name: str
    mf: tuple[float, float, float, float]

    @field_validator("mf")
    @classmethod
    def _ordered(cls, v: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        if not (v[0] <= v[1] <= v[2] <= v[3]):
            raise ValueError("must satisfy a <= b <= c <= d")
        return v


class SafetyConfig(_Frozen):
    """Safety terms over a sector's free depth [m] and the safety value of each term."""

    terms: Annotated[list[Term], Field(min_length=2)]
    values: list[Fraction]
    tie_break: Fraction  # safety lost on the yielding side when the front sector is unsafe
    tie_break_side: Literal["left", "right"]  # side preferred when both sides are as open
    tie_break_bias: Fraction  # how much tie_break_side is preferred on equal openness
    tie_break_open_span_m: NonNegative  # [m] openness difference that decides alone; 0 = fixed
    pass_slack: Fraction  # a sector is at most this much safer than its heading-side neighbour
    reach_margin_m: NonNegative  # [m] a sector free this far past the target is fully safe


class DeadReckoningConfig(_Frozen):
    """Dead-reckoning terms over the target direction relative to the heading [deg] (Fig. 3)."""

    terms: Annotated[list[Term], Field(min_length=2)]


class OutputConfig(_Frozen):
    """Turning output terms: names and vertex values [deg]."""

    names: Annotated[list[str], Field(min_length=2)]
    vertices_deg: list[float]
    turn_gain_per_s: Positive  # [1/s]


class InferenceConfig(_Frozen):
    """Rule table (output term per DR term x sector), rule weights and aggregation."""

    aggregate: Literal["sum_dr_terms", "max"]
    rules: list[list[int]]
    weights: list[list[Fraction]]


class SpeedConfig(_Frozen):
    """Speed law parameters."""

    term_speed_fraction: list[Fraction]
    brake_decel_mps2: Positive  # [m/s^2]
    brake_margin_m: NonNegative  # [m]
    goal_decel_mps2: Positive  # [m/s^2]
    goal_stop_m: NonNegative  # [m]
    min_goal_speed_mps: NonNegative  # [m/s]


class SubgoalConfig(_Frozen):
    """How a held workcell subgoal is tracked (paper Sec. III: the robot avoids collision
    "while trying to match the prescribed direction as closely as possible")."""

    turn_gain_per_s: Positive  # [1/s] jog rate per rad of (prescribed direction + correction)
    sector_speed: bool  # True: keep the speed-sector law; False: advised speed, brake law only


class PlannerConfig(_Frozen):
    """The whole planner configuration, cross-checked on construction."""

    som: SomConfig
    sectors: SectorConfig
    safety: SafetyConfig
    dead_reckoning: DeadReckoningConfig
    output: OutputConfig
    inference: InferenceConfig
    speed: SpeedConfig
    subgoal: SubgoalConfig

    @model_validator(mode="after")
    def _consistent(self) -> PlannerConfig:
        n_sec = len(self.sectors.centres_deg)
        n_dr = len(self.dead_reckoning.terms)
        n_out = len(self.output.names)
        n_safe = len(self.safety.terms)
        _check_len("safety.values", self.safety.values, n_safe, "safety.terms")
        _check_len("output.vertices_deg", self.output.vertices_deg, n_out, "output.names")
        _check_len("speed.term_speed_fraction", self.speed.term_speed_fraction, n_safe,
                   "safety.terms")
        for name, table in (("inference.rules", self.inference.rules),
                            ("inference.weights", self.inference.weights)):
            _check_len(name, table, n_dr, "dead_reckoning.terms")
            for i, row in enumerate(table):
                _check_len(f"{name}[{i}]", row, n_sec, "sectors.centres_deg")
        for i, row in enumerate(self.inference.rules):
            for j, out in enumerate(row):
                if not 0 <= out < n_out:
                    raise ValueError(f"inference.rules[{i}][{j}]: must be in 0..{n_out - 1}")
        return self


def _check_len(field: str, seq: list, n: int, against: str) -> None:
    if len(seq) != n:
        raise ValueError(f"{field}: must have {n} entries (one per {against}), got {len(seq)}")


def parse_config(data: object, source: str = "planner.yaml") -> PlannerConfig:
    """Validate a parsed YAML mapping into a :class:`PlannerConfig`.

    Args:
        data: The mapping loaded from YAML.
        source: File name used in error messages.

    Raises:
        ConfigError: Naming ``source`` and the first bad field.
    """
    try:
        return PlannerConfig.model_validate(data)
    except ValidationError as exc:
        where, msg = first_error(exc)
        raise ConfigError(f"{source}: {where}: {msg}" if where else f"{source}: {msg}") from exc


def default_config_path() -> Path:
    """Path of the shipped ``planner.yaml``."""
    return Path(__file__).resolve().parent / "data" / "planner.yaml"


def load_config(path: Path | None = None) -> PlannerConfig:
    """Load and validate a planner config file (default: the shipped one).

    Raises:
        ConfigError: If the file is missing, not YAML or fails validation.
    """
    path = default_config_path() if path is None else Path(path)
    try:
        data = safe_yaml(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{path.name}: cannot read: {exc}") from exc
    return parse_config(data, source=path.name)
