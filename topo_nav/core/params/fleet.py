"""Fleet parameters: what the navigator plans on, and how this robot's frame is tied to
the fleet frame (``docs/algorithms/map_sharing.md`` §7-8)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from topo_nav.core.dataclass_io import check

PlanOn = Literal["own", "fleet"]
FrameMode = Literal["given", "estimate"]


@dataclass(frozen=True)
class AlignParams:
    """Registration of a robot's map against the fleet map (``maps.align``).

    Attributes:
        grid: cell of the xy images of the global search (m, default 0.25).
        yaw_step_deg: yaw step of the global search (°, default 2).
        distinct_deg, distinct_m: a competitor pose differs from the best by more
            than this yaw (°, default 15) or translation (m, default 1.0).
        inlier_m: a source node within this distance (m) of a target node after the
            refinement is an inlier (default 0.35, about 0.7 V_thv).
        min_overlap: inliers needed before an alignment is accepted (default 60 nodes,
            about 15 m² of shared ground at V_thv = 0.5 m).
        min_fitness: accepted when at least this share of the source nodes lying where
            the target has nodes are inliers (default 0.6).
        max_rmse: accepted when the inliers' RMS distance across the target's surface
            (along its node normal) is at most this (m, default 0.1).
        max_ambiguity: accepted when the best distinct competitor of the global
            search scores at most this fraction of the best (default 0.9).
        max_iterations: GICP iterations (default 40).
    """

    grid: float = 0.25
    yaw_step_deg: float = 2.0
    distinct_deg: float = 15.0
    distinct_m: float = 1.0
    inlier_m: float = 0.35
    min_overlap: int = 60
    min_fitness: float = 0.6
    max_rmse: float = 0.1
    max_ambiguity: float = 0.9
    max_iterations: int = 40

    def __post_init__(self) -> None:
        check(0.01 <= self.grid <= 5.0, "grid", "must be in [0.01, 5] m")
        check(0.1 <= self.yaw_step_deg <= 30.0, "yaw_step_deg", "must be in [0.1, 30]°")
        check(self.distinct_deg > 0.0, "distinct_deg", "must be > 0")
        check(self.distinct_m > 0.0, "distinct_m", "must be > 0")
        check(self.inlier_m > 0.0, "inlier_m", "must be > 0 m")
        check(self.min_overlap >= 3, "min_overlap", "must be >= 3 nodes")
        check(0.0 < self.min_fitness <= 1.0, "min_fitness", "must be in (0, 1]")
        check(self.max_rmse > 0.0, "max_rmse", "must be > 0 m")
        check(0.0 < self.max_ambiguity <= 1.0, "max_ambiguity", "must be in (0, 1]")
        check(self.max_iterations >= 1, "max_iterations", "must be >= 1")


@dataclass(frozen=True)
class FleetParams:
    """Attributes:
    plan_on: ``own`` plans on this robot's map only (default); ``fleet`` plans on its
        map merged with the other robots' replicas (in this robot's frame, other
        robots' nodes re-judged with this robot's profile).
    frame_id: the fleet frame (default ``map``: robots that all map in one world frame
        need nothing else).
    alignment: ``given``: this robot's frame is tied to the fleet frame by
        ``transform``; ``estimate``: by registering its map against the fleet map
        (``align``), gated, re-estimated every ``realign_s``.
    transform: fleet <- robot as (x m, y m, z m, yaw °), used with ``given``
        (default identity: the robot maps in the fleet frame).
    refresh_s: the planning map is re-merged at most this often (s of the frames'
        time, default 1.0) when replicas or the own map changed; a goal that comes
        meanwhile makes it re-merge first when replicas or transforms changed.
    realign_s: seconds between registrations with ``estimate`` (default 2).
    confirm: a first or a changed transform is adopted after this many consecutive
        accepted estimates agreeing within ``agree_m`` / ``agree_deg`` (default 2); an
        estimate that disagrees with the adopted transform is counted as a flip.
    agree_m, agree_deg: two estimates agree within this translation (m, default 0.3)
        and yaw (°, default 3).
    align: the registration's parameters and gates.
    """

    plan_on: PlanOn = "own"
    frame_id: str = "map"
    alignment: FrameMode = "given"
    transform: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    refresh_s: float = 1.0
    realign_s: float = 2.0
    confirm: int = 2
    agree_m: float = 0.3
    agree_deg: float = 3.0
    align: AlignParams = field(default_factory=AlignParams)

    def __post_init__(self) -> None:
        check(self.plan_on in ("own", "fleet"), "plan_on", "must be 'own' or 'fleet'")
        check(self.alignment in ("given", "estimate"), "alignment", "must be 'given' or 'estimate'")
        check(bool(self.frame_id.strip()), "frame_id", "must be a non-empty frame name")
        check(
            len(self.transform) == 4
            and all(math.isfinite(v) for v in self.transform)
            and all(abs(v) < 1e5 for v in self.transform[:3]),
            "transform",
            "must be (x, y, z, yaw_deg), finite, |x|, |y|, |z| < 1e5 m",
        )
        check(self.refresh_s >= 0.0, "refresh_s", "must be >= 0 s")
        check(self.realign_s > 0.0, "realign_s", "must be > 0 s")
        check(self.confirm >= 1, "confirm", "must be >= 1")
        check(self.agree_m > 0.0, "agree_m", "must be > 0 m")
        check(self.agree_deg > 0.0, "agree_deg", "must be > 0°")
