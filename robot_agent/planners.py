"""Planner registry of the agent: ``direct`` (baseline) and ``fuzzy`` (the paper's Section II).

    planner = make_planner("direct", sonar_count=16)
"""

from __future__ import annotations

from robot_agent.direct import DirectPlanner

PLANNERS = ("fuzzy", "direct")
DEFAULT_PLANNER = "fuzzy"


def make_planner(name: str, sonar_count: int = 16):
    """Build a planner by name; raises ValueError for an unknown name or a planner that can't load."""
    if name == "direct":
        return DirectPlanner()
    if name == "fuzzy":
        from robot_agent.fuzzy_planner import FuzzyPlanner

        planner = FuzzyPlanner.from_package(sonar_count=sonar_count)
        if not getattr(planner, "name", None):
            planner.name = "fuzzy"
        return planner
    raise ValueError(f"--planner {name!r}: expected one of {', '.join(PLANNERS)}")
