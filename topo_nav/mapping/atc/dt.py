"""ATC-DT: the online global topological map (paper 001 §IV; docs/PAPERS.md §1).

Scikit-learn style::

    atc = ATCDT(ATCDTParams(), load_profile("crawler"), seed=0)
    for frame in frames:
        atc.partial_fit(frame)        # λ samples from the newest frame, compiled loop
    atc.map_                          # TopoMap: pos / nor / tra topologies, flags

Each ``partial_fit`` draws λ sample indices from the frame with the learner's
``numpy.random.Generator`` (so the numpy reference can be fed the same stream), adds
the robot's footprint samples (the ground it stands on), runs the numba loop of
``atc_kernel.fit_frame`` and then refreshes normals, traversability, ``nor``/``tra``
bits and contour flags for the touched nodes and their neighbours.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from topo_nav.core.dataclass_io import to_dict
from topo_nav.core.errors import FrameError
from topo_nav.core.frame import Frame
from topo_nav.core.params.atc_dt import ATCDTParams
from topo_nav.core.robots import RobotProfile
from topo_nav.mapping.atc.kernel import (
    E_DEL_AGE_SUM,
    E_DEL_COUNT,
    FRAME_POINTS_MAX,
    FRAME_POINTS_RADIUS,
    fit_frame,
    fold_frame_points,
)
from topo_nav.mapping.deletion.common import build_point_grid
from topo_nav.maps import TopoMap
from topo_nav.maps import geometry as G
from topo_nav.maps import state as S

_NO_ORIGIN = np.full(3, np.nan)

#: key of the learner's running statistics in ``TopoMap.params`` (saved with the map)
STATE_KEY = "atc_dt_state"


class ATCDT:
    """Adaptive Resonance Theory-based Topological Clustering with Different Topologies.

    Args:
        params: hyper-parameters (``vigilance=None`` takes ``robot.vigilance_m``).
        robot: embodiment: vigilance, max slope (traversable), max step height (``tra``).
        seed: seed of the sample-drawing generator.
        frame_id: world frame of the map.
        robot_id: default robot name (a frame's own ``robot_id`` is what nodes record).
        map_: continue learning on this map instead of starting empty.

    Attributes:
        map_: the learned ``TopoMap``.
        vigilance_: V_thv in metres.
        n_samples_seen_, n_frames_seen_: totals.
        touched_: (T,) int64 slots the last ``partial_fit`` moved, added or re-wired.
        added_: (A,) int64 slots it added.
        first_new_id_: the first id the last fit could hand out (ids at or above it
            were created by that fit).
        refreshed_: (R,) int64 slots whose geometry it recomputed (2-ring of ``touched_``).
        timings_ms_: {"learn": ..., "geometry": ...} of the last fit.
    """

    def __init__(
        self,
        params: ATCDTParams,
        robot: RobotProfile,
        *,
        seed: int = 0,
        frame_id: str = "map",
        robot_id: str = "robot",
        map_: TopoMap | None = None,
    ) -> None:
        self.params = params
        self.robot = robot
        self.robot_id = robot_id
        self.vigilance_ = float(
            params.vigilance if params.vigilance is not None else robot.vigilance_m
        )
        self._rng = np.random.default_rng(seed)
        if map_ is None:
            map_ = TopoMap(
                cell_size=self.vigilance_,
                max_degree=params.max_degree,
                frame_id=frame_id,
                profile=robot.name,
                params={"atc_dt": to_dict(params)},
                capacity=4096,
            )
        self.map_ = map_
        state = self.map_.params.get(STATE_KEY, {})
        self._edge_stats = np.array(
            [float(state.get("deleted_edges", 0.0)), float(state.get("deleted_age_sum", 0.0))]
        )
        self._mark = np.full(self.map_.capacity, -1, np.int64)
        self._touched_buf = np.empty(self.map_.capacity, np.int64)
        self.n_samples_seen_ = 0
        self.n_frames_seen_ = 0
        self.touched_: NDArray[np.int64] = np.zeros(0, np.int64)
        self.added_: NDArray[np.int64] = np.zeros(0, np.int64)
        self.refreshed_: NDArray[np.int64] = np.zeros(0, np.int64)
        self.timings_ms_: dict[str, float] = {}
        self.first_new_id_ = self.map_.next_id

    # ------------------------------------------------------------------ derived constants
    @property
    def cos_nor(self) -> float:
        return math.cos(math.radians(self.params.theta_nor_deg))

    @property
    def contour_gap(self) -> float:
        return math.radians(self.params.contour_gap_deg)

    @property
    def deleted_edges_(self) -> int:
        """Edges removed so far by the adaptive age threshold (|Γ_del|)."""
        return int(self._edge_stats[E_DEL_COUNT])

    # ------------------------------------------------------------------ learning
    def sample_indices(self, n_points: int) -> NDArray[np.int64]:
        """The λ indices (with replacement) the next fit will learn, drawn up front."""
        return self._rng.integers(0, n_points, size=self.params.samples_per_frame, dtype=np.int64)

    def footprint_points(self, pose: NDArray[np.float64]) -> NDArray[np.float64]:
        """(F, 3) m: ``footprint_samples`` points on a grid over the robot's footprint
        rectangle in the plane of the base ``pose`` (4, 4), the cell centres of a g × g
        grid (g = ⌈√F⌉) taken row by row."""
        k = int(self.params.footprint_samples)
        if k == 0:
            return np.zeros((0, 3))
        g = math.ceil(math.sqrt(k))
        u = (np.arange(g) + 0.5) / g - 0.5
        fx, fy = np.meshgrid(u * self.robot.footprint.length, u * self.robot.footprint.width)
        local = np.stack([fx.ravel(), fy.ravel(), np.zeros(g * g), np.ones(g * g)])[:, :k]
        return np.ascontiguousarray((pose @ local)[:3].T)

    def partial_fit(self, frame: Frame) -> ATCDT:
        """Learn λ samples of ``frame`` (its points are the data set V) and then the
        ``footprint_samples`` points under the robot's footprint. Returns ``self``.

        Raises:
            FrameError: the frame has no point, or a NaN/Inf point (sanitize first:
                ``topo_nav.core.sanitize.FrameSanitizer``; ``GlobalMapper`` does).
        """
        if len(frame) == 0:
            raise FrameError(f"ATC-DT got an empty frame (stamp {frame.stamp})")
        points = frame.points.astype(np.float64)
        if not np.isfinite(points).all():
            raise FrameError(f"ATC-DT got NaN/Inf points (frame stamp {frame.stamp})")
        idx = self.sample_indices(len(points))
        under = self.footprint_points(frame.pose)
        if len(under):
            idx = np.concatenate([idx, len(points) + np.arange(len(under), dtype=np.int64)])
            points = np.vstack([points, under])
        return self.fit_samples(
            points, idx, stamp=frame.stamp, robot_id=frame.robot_id, origin=frame.origin
        )

    def fit_samples(
        self,
        points: NDArray[np.float64],
        idx: NDArray[np.int64],
        *,
        stamp: float = 0.0,
        robot_id: str | None = None,
        origin: NDArray[np.float64] | None = None,
    ) -> ATCDT:
        """Learn ``points[idx]`` ((P, 3) float64 m, (λ,) int64): the frame-free core of
        ``partial_fit``, used by the reference-equivalence tests and the bench.
        ``origin`` (3,) m is the sensor that saw the points: each input tells its
        winner from which side its surface was seen (a node learned from below is an
        underside, not traversable) and, with ``sided_winners``, which nodes may win it;
        ``None`` gives no side evidence."""
        m = self.map_
        o = _NO_ORIGIN if origin is None else np.asarray(origin, dtype=np.float64).reshape(3)
        t0 = time.perf_counter()
        m.bump_revision()
        m.reserve(len(idx))
        first_new_id = m.next_id
        self.first_new_id_ = first_new_id
        if len(self._mark) < m.capacity:
            grown = np.full(m.capacity, -1, np.int64)
            grown[: len(self._mark)] = self._mark
            self._mark = grown
            self._touched_buf = np.empty(m.capacity, np.int64)
        touched = self._touched_buf  # each slot at most once per fit: capacity suffices
        robot = m.robot_index(robot_id if robot_id is not None else self.robot_id)
        n_t, n_added = fit_frame(
            m.state,
            np.ascontiguousarray(points, dtype=np.float64),
            np.ascontiguousarray(idx, dtype=np.int64),
            self.vigilance_,
            float(self.params.winner_divisor),
            float(self.params.neighbour_divisor),
            int(self.params.edge_age_reset),
            self.cos_nor,
            float(self.robot.max_step_height),
            float(stamp),
            robot,
            self._edge_stats,
            float(self.params.min_edge_age_threshold),
            float(self.params.edge_age_win_fraction),
            self._mark,
            m.revision,
            touched,
            np.ascontiguousarray(o, dtype=np.float64),
            G.UNDERSIDE_MARGIN,
            G.plane_gate(self.vigilance_, self.cos_nor) if self.params.plane_gate else np.inf,
            bool(self.params.sided_winners),
        )
        self.touched_ = touched[:n_t].copy()
        slots = self.touched_
        unknown = slots[(m.state.flags[slots] & S.UNKNOWN) != 0]
        if len(unknown):
            r = FRAME_POINTS_RADIUS * self.vigilance_
            pts = np.ascontiguousarray(points, dtype=np.float64)
            grid = build_point_grid(pts, r)
            fold_frame_points(m.state, unknown, pts, grid, r, o, FRAME_POINTS_MAX)
        t1 = time.perf_counter()
        # ids are handed out consecutively: this fit's new nodes hold the ids from here on
        self.added_ = slots[m.state.ids[slots] >= first_new_id] if n_added else slots[:0]
        self.refreshed_ = self.refresh(slots)
        t2 = time.perf_counter()
        self.n_samples_seen_ += len(idx)
        self.n_frames_seen_ += 1
        m.params[STATE_KEY] = {
            "deleted_edges": float(self._edge_stats[E_DEL_COUNT]),
            "deleted_age_sum": float(self._edge_stats[E_DEL_AGE_SUM]),
        }
        self.timings_ms_ = {"learn": 1e3 * (t1 - t0), "geometry": 1e3 * (t2 - t1)}
        return self

    def refresh(self, slots: NDArray[np.int64]) -> NDArray[np.int64]:
        """Refresh the geometry after ``slots`` changed (also after deletions: pass the
        former neighbours of the deleted nodes). Returns the slots recomputed."""
        if len(slots) == 0:
            return np.zeros(0, np.int64)
        return G.refresh_geometry(
            self.map_.state,
            np.ascontiguousarray(slots, dtype=np.int64),
            self.robot.max_slope,
            self.cos_nor,
            float(self.robot.max_step_height),
            self.contour_gap,
            float(self.params.normal_min_points),
        )
