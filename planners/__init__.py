"""Global planners on the learned topological map (imports as ``topo_nav.planners``)."""

from __future__ import annotations

from topo_nav.planners.params import PlannerParams

__all__ = ["PlannerParams"]
