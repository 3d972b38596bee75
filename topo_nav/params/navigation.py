"""Navigator parameters (goal API, path following, replanning)."""

from __future__ import annotations

from dataclasses import dataclass

from topo_nav.dataclass_io import check


@dataclass(frozen=True)
class NavigatorParams:
    """Attributes:
    lookahead: pure-pursuit lookahead distance (m).
    goal_tolerance: the goal is reached within this distance (m).
    replan_fallback_s: replan at least this often (s) even without a map change.
    max_linear, max_angular: speed caps (m/s, rad/s); ``None`` takes the profile's.
    """

    lookahead: float = 0.6
    goal_tolerance: float = 0.3
    replan_fallback_s: float = 5.0
    max_linear: float | None = None
    max_angular: float | None = None

    def __post_init__(self) -> None:
        check(self.lookahead > 0.0, "lookahead", "must be > 0")
        check(self.goal_tolerance > 0.0, "goal_tolerance", "must be > 0")
        check(self.replan_fallback_s > 0.0, "replan_fallback_s", "must be > 0")
