"""Workcell planner configuration: a frozen pydantic model loaded from YAML.

The shipped defaults live in ``workcell_server/data/workcell.yaml`` (commented field by field).
Errors name the file and the offending field.

    cfg = load_workcell_config()  # shipped defaults
    cfg = load_workcell_config("my_workcell.yaml")
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from cell.scenario import safe_yaml
from protocol.errors import first_error

DEFAULT_CONFIG_PATH = Path(__file__).with_name("data") / "workcell.yaml"


class WorkcellConfigError(ValueError):
    """A workcell config file could not be read or failed validation."""


class WorkcellConfig(BaseModel):
    """Parameters of the workcell computer's collision-index planner (SI units)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    c_threshold_s: float = Field(5.5, gt=0.0)  # [s] trigger threshold C_t (see workcell.yaml)
    c_cap_s: float = Field(100.0, gt=0.0)  # [s] cap for inf / huge C in costs
    speed_grid_size: int = Field(11, ge=1)  # speeds searched per period
    turn_grid_size: int = Field(21, ge=1)  # turn rates searched per period (odd)
    speed_change_tol_mps: float = Field(0.0, ge=0.0)  # [m/s] least-|dv| tolerance
    horizon: int = Field(1, ge=1)  # control periods a candidate is held
    horizon_reduce: Literal["min", "end"] = "min"
    subgoal_lookahead_m: float = Field(1.0, gt=0.0)  # [m]
    subgoal_direction: Literal["heading", "chord"] = "heading"
    # [s] "heading" subgoal direction = theta + omega * lead; None = one control period
    subgoal_turn_lead_s: float | None = Field(0.2, gt=0.0)
    valid_for_s: float = Field(0.3, gt=0.0)  # [s]
    commit_side: bool = True  # keep turning to the side first chosen against the same obstacle

    @model_validator(mode="after")
    def _check_consistency(self) -> WorkcellConfig:
        if self.turn_grid_size % 2 == 0:
            raise ValueError("turn_grid_size must be odd so that omega = 0 is a candidate")
        if self.c_cap_s <= self.c_threshold_s:
            raise ValueError("c_cap_s must be larger than c_threshold_s")
        return self


def load_workcell_config(path: str | Path | None = None) -> WorkcellConfig:
    """Load and validate a workcell config file.

    Args:
        path: YAML file; None loads the shipped ``data/workcell.yaml``.

    Raises:
        WorkcellConfigError: unreadable file, bad YAML, or invalid field (message names
            the file and the field).
    """
    path = Path(path) if path is not None else DEFAULT_CONFIG_PATH
    try:
        raw = safe_yaml(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise WorkcellConfigError(f"{path}: cannot read workcell config: {exc}") from exc
    except yaml.YAMLError as exc:
        raise WorkcellConfigError(f"{path}: invalid YAML: {exc}") from exc
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise WorkcellConfigError(f"{path}: expected a mapping of fields, got {type(raw).__name__}")
    try:
        return WorkcellConfig.model_validate(raw)
    except ValidationError as exc:
        where, problem = first_error(exc)
        raise WorkcellConfigError(f"{path}: {where or '<root>'}: {problem}") from exc
