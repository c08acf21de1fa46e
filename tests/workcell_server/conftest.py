"""Shared fixtures for workcell planner tests."""

from __future__ import annotations

import pytest

from workcell_server.config import WorkcellConfig


@pytest.fixture
def config() -> WorkcellConfig:
    return WorkcellConfig(c_threshold_s=8.5)
