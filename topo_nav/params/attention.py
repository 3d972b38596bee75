"""Attention-node, relearning and gaze parameters (paper 000 §3.3–3.4)."""

from __future__ import annotations

from dataclasses import dataclass

from topo_nav.dataclass_io import check


@dataclass(frozen=True)
class AttentionParams:
    """Planar-deviation attention (Eq. 3–6) and attention relearning.

    Attributes:
        enabled: run attention detection and relearning.
        r_pos: xy radius (m) of the point subset S_i around node i (Eq. 3).
        th_dev: |signed distance| to the node plane (m) above which a point deviates (Eq. 5).
        th_num: a node is an attention node when at least this many points deviate (Eq. 6).
        r_pos_att: lowered insertion radius (m) near attention nodes (r_pos_att < r_pos).
        relearn_share: share of each frame's samples drawn near attention nodes.
        relearn_radius: points within this xy distance (m) of an attention node are
            "near" it for relearning.
    """

    enabled: bool = True
    r_pos: float = 0.15
    th_dev: float = 0.025
    th_num: int = 5
    r_pos_att: float = 0.05
    relearn_share: float = 0.3
    relearn_radius: float = 0.25

    def __post_init__(self) -> None:
        check(self.r_pos > 0.0, "r_pos", "must be > 0")
        check(self.th_dev > 0.0, "th_dev", "must be > 0")
        check(self.th_num >= 1, "th_num", "must be >= 1")
        check(0.0 < self.r_pos_att < self.r_pos, "r_pos_att", "must be in (0, r_pos)")
        check(0.0 <= self.relearn_share < 1.0, "relearn_share", "must be in [0, 1)")
        check(self.relearn_radius > 0.0, "relearn_radius", "must be > 0")


@dataclass(frozen=True)
class GazeParams:
    """Active pitch gaze: nominal pitch, gaze pitch within ``trigger_distance`` of attention.

    Attributes:
        nominal_deg, gaze_deg: pitch commands (deg, positive looks down).
        trigger_distance: gaze when an attention node is within this distance (m).
        hysteresis: release only beyond ``trigger_distance + hysteresis`` (m).
        max_rate_deg_s: pitch command rate limit (deg/s).
        min_hold_s: minimum time (s) between two switches of the gaze state.
    """

    nominal_deg: float = 0.0
    gaze_deg: float = 15.0
    trigger_distance: float = 0.5
    hysteresis: float = 0.1
    max_rate_deg_s: float = 30.0
    min_hold_s: float = 0.5

    def __post_init__(self) -> None:
        check(self.trigger_distance > 0.0, "trigger_distance", "must be > 0")
        check(self.hysteresis >= 0.0, "hysteresis", "must be >= 0")
        check(self.max_rate_deg_s > 0.0, "max_rate_deg_s", "must be > 0")
        check(self.min_hold_s >= 0.0, "min_hold_s", "must be >= 0")
