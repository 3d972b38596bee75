"""Node-deletion parameters: free area (paper 001 §V, Eq. 8–11) and ray visibility."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from topo_nav.dataclass_io import check

DeletionMode = Literal["none", "free_area", "visibility", "both"]


@dataclass(frozen=True)
class DeletionParams:
    """How stale nodes are found and deleted.

    Attributes:
        mode: which rule runs after each frame.
        sectors: N, angular sectors of the free area.
        span_deg: angular span of the free area centred on the robot's heading.
        band_min, band_max: height band (m above the robot base) whose points count as
            obstacles when finding proximity points (the ground is below ``band_min``).
        thv_dis: a free-area node whose nearest input point is farther than this (m)
            is deleted (Eq. 8).
        az_bins, el_bins: angular resolution of the range image used by the
            visibility rule.
        miss_margin: a ray "passed through" a node when its return is at least this
            much (m) farther than the node.
        hit_radius: a return within this distance (m) of the node counts as a hit.
        log_odds_hit, log_odds_miss: increments per hit and per miss.
        log_odds_min, log_odds_max: clamping bounds (as OctoMap).
        delete_below: a node whose log-odds falls below this is deleted.
    """

    mode: DeletionMode = "visibility"
    sectors: int = 24
    span_deg: float = 180.0
    band_min: float = 0.10
    band_max: float = 1.0
    thv_dis: float = 0.5
    az_bins: int = 720
    el_bins: int = 120
    miss_margin: float = 0.3
    hit_radius: float = 0.25
    log_odds_hit: float = 0.85
    log_odds_miss: float = -0.4
    log_odds_min: float = -2.0
    log_odds_max: float = 3.5
    delete_below: float = -1.2

    def __post_init__(self) -> None:
        check(self.sectors >= 1, "sectors", "must be >= 1")
        check(0.0 < self.span_deg <= 360.0, "span_deg", "must be in (0, 360]")
        check(self.band_min < self.band_max, "band_max", "must be > band_min")
        check(self.thv_dis > 0.0, "thv_dis", "must be > 0")
        check(self.az_bins >= 8 and self.el_bins >= 2, "az_bins", "range image too coarse")
        check(self.miss_margin > 0.0, "miss_margin", "must be > 0")
        check(self.hit_radius > 0.0, "hit_radius", "must be > 0")
        check(self.log_odds_hit > 0.0, "log_odds_hit", "must be > 0")
        check(self.log_odds_miss < 0.0, "log_odds_miss", "must be < 0")
        check(
            self.log_odds_min < self.delete_below < 0.0,
            "delete_below",
            "must lie in (log_odds_min, 0)",
        )
        check(self.log_odds_max > 0.0, "log_odds_max", "must be > 0")
