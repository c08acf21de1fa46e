"""The workcell's decision rule behind one interface, built once the world's dt is known.

    planner = StrategyPlanner(load_workcell_config(), "paper")
    decisions = planner.decide(robots, movers, t_effect_s, dt_s)
"""

from __future__ import annotations

from workcell_server.planner import WorkcellPlanner
from workcell_server.routes import RouteManager
from workcell_server.spacetime import SpacetimeConfig, SpacetimePlanner
from workcell_server.vo import VOConfig, VOPlanner

STRATEGIES = ("paper", "vo", "spacetime")  # the paper's search, the VO baseline, space-time along the route
DEFAULT_STRATEGY = "spacetime"  # the paper's search ("paper") stays the baseline and reproduces Table I


class StrategyPlanner:
    """Builds the planner of ``strategy`` on the first decision, once the world's dt is known."""

    def __init__(self, config, strategy: str = DEFAULT_STRATEGY, vo_config: VOConfig | None = None,
                 routes: RouteManager | None = None, known_routes: dict | None = None,
                 spacetime: SpacetimeConfig | None = None, arrival_m: float | None = None) -> None:
        if strategy not in STRATEGIES:
            raise ValueError(f"strategy {strategy!r}: expected one of {', '.join(STRATEGIES)}")
        self.config = config
        self.strategy = strategy
        self.vo_config = vo_config or VOConfig()
        self.routes, self.known_routes = routes, known_routes or {}
        self.spacetime = spacetime or SpacetimeConfig()
        self.arrival_m = arrival_m  # the space-time planner's (see SpacetimePlanner)
        self._planners: dict[float, WorkcellPlanner | VOPlanner | SpacetimePlanner] = {}

    @property
    def escapes(self) -> dict[str, int] | None:
        """Robot id -> decisions that took the space-time escape search's way (None: another strategy)."""
        if self.strategy != "spacetime":
            return None
        out: dict[str, int] = {}
        for planner in self._planners.values():
            for rid, n in getattr(planner, "escapes", {}).items():
                out[rid] = out.get(rid, 0) + n
        return out

    @property
    def plans_from_next_tick(self) -> bool:
        """Whether its advice is a time-stamped plan that starts at the next tick (read at the robot's
        own time), not at its expected arrival (``SpacetimeConfig.plan_from``)."""
        return self.strategy == "spacetime" and self.spacetime.send_plan and self.spacetime.plan_from == "next_tick"

    def decide(self, robots, movers, t_effect_s, dt_s, valid_from_s=None, learned=None, standing=()):
        """One round: advice from ``t_effect_s``; a space-time plan valid from ``valid_from_s``, with
        the routes ``learned`` from tracks and the tracks ``standing`` (``workcell_server.patrol``;
        the other strategies ignore both)."""
        planner = self._planners.get(dt_s)
        if planner is None:
            if self.strategy == "paper":
                planner = WorkcellPlanner(self.config, dt_s)
            elif self.strategy == "vo":
                planner = VOPlanner(self.config, dt_s, self.vo_config)
            else:
                planner = SpacetimePlanner(self.config, dt_s, self.spacetime, self.routes, self.known_routes,
                                           self.arrival_m)
            self._planners[dt_s] = planner
        if isinstance(planner, SpacetimePlanner):
            return planner.decide(robots, movers, t_effect_s, valid_from_s, learned, standing)
        return planner.decide(robots, movers, t_effect_s)
