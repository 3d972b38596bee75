"""Planner parameters (cost model of Toda & Masuyama, IEEE Access 2024, Eq. 15–18)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PlannerParams:
    """Attributes:
    planner: registry name of the planner (``dijkstra``, ``astar``, ``networkx``, ``ompl``).
    alpha: weight of the slope risk in the edge cost d_ij + α·(R_i + R_j + r_env).
    max_slope_deg: R_i = deg_i / max_slope_deg (∞ above).
    clearance: required distance (m) from non-traversable nodes; ``None`` = half width.
    timeout_s: a search longer than this raises ``PlanningTimedOut``.
    snap_radius: start/goal farther than this (m) from every traversable node are off
        the map (the goal then goes to the sub-goal).
    """

    planner: str = "astar"
    alpha: float = 0.5
    max_slope_deg: float = 20.0
    clearance: float | None = None
    timeout_s: float = 2.0
    snap_radius: float = 1.0

    def __post_init__(self) -> None:
        if not self.planner:
            raise ValueError("planner: must not be empty")
        if self.alpha < 0.0:
            raise ValueError("alpha: must be >= 0")
        if not 0.0 < self.max_slope_deg < 90.0:
            raise ValueError("max_slope_deg: must be in (0, 90)")
        if self.clearance is not None and self.clearance < 0.0:
            raise ValueError("clearance: must be >= 0")
        if self.timeout_s <= 0.0:
            raise ValueError("timeout_s: must be > 0")
        if self.snap_radius <= 0.0:
            raise ValueError("snap_radius: must be > 0")
