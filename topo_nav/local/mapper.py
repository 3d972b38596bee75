"""``LocalMapper``: the local layer behind the navigator and the bridges (paper 000).

Per frame: sanitize → GNG-DT on the voxel-downsampled window (relearning on the
frame's full-density points around the information-deficient points of the attention
nodes in the near zone) → attention nodes by planar deviation (Eq. 1–6; a node is
cleared only by close, dense data) → pitch gaze::

    local = LocalMapper(robot=load_profile("diablo"), config=cfg, seed=0)
    update = local.process(frame)          # LocalUpdate, or None for a refused frame
    cmd = Command(v, w, pitch=update.pitch_command)
    local.obstacle_points()                # (O, 3) for the navigator's local veto
    local.speed_limit(x, y, path)          # m/s cap while attention nodes are on the route

With ``config.attention.enabled`` False it is plain GNG-DT (the paper's "without
attention" condition): no attention flags, no relearning, no gaze.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from topo_nav.core.config import Config
from topo_nav.core.frame import Frame
from topo_nav.core.robots import RobotProfile
from topo_nav.local.attention import (
    AttentionResult,
    Streaks,
    attention_positions,
    update_attention,
)
from topo_nav.local.gaze import GazeController
from topo_nav.local.gng.dt import GNGDT
from topo_nav.local.gng.embodiment import apply_embodiment
from topo_nav.local.resolved import ResolvedObstacles
from topo_nav.local.viewpoint import regions_in_view
from topo_nav.maps import TopoMap, geometry

log = logging.getLogger(__name__)

# Non-traversable nodes lower than this under the robot base (m) are not reported as
# obstacles (a drop far below is the global map's business, not a small obstacle).
_OBSTACLE_BELOW = 0.5
# slope limit (deg) for the nodes relearning created (see ``_reclassify_fine``)
_FINE_SLOPE_DEG = 45.0


def wants_local_layer(robot: RobotProfile, config: Config) -> bool:
    """Whether a node runs the local layer for ``robot`` (``navigator.local_layer``)."""
    mode = config.navigator.local_layer
    return mode == "always" or (mode == "auto" and robot.pitch.controllable)


@dataclass(frozen=True, eq=False)
class LocalUpdate:
    """What one frame changed in the local layer.

    Attributes:
        stamp: frame stamp, s.
        n_nodes: nodes in the local map.
        attention: (A, 3) attention-node positions, metres.
        obstacles: (O, 3) non-traversable node positions near the ground (the veto set).
        pitch_command: body pitch set-point (rad, positive looks down), ``None`` when
            the gaze is off (no pitch control, or attention disabled).
        gazing: the gaze controller is looking down at an attention node.
    """

    stamp: float
    n_nodes: int
    attention: NDArray[np.float64]
    obstacles: NDArray[np.float64]
    pitch_command: float | None
    gazing: bool


class LocalMapper:
    """GNG-DT local map with attention nodes, relearning and the pitch gaze.

    Args:
        robot: the embodiment (traversability, sensor range, pitch control).
        config: ``gng_dt``, ``attention`` and ``gaze`` sections are used (defaults when
            ``None``).
        seed: seeds GNG-DT's sample stream.
        robot_id: stored in the map's nodes.
        frame_id: the world frame of the map.

    Attributes:
        map_: the local ``TopoMap`` (TRAVERSABLE and ATTENTION per node).
        learner: the ``GNGDT`` underneath.
        gaze: the ``GazeController``.
        last_attention: the last ``AttentionResult`` (``None`` before the first frame or
            with attention disabled).
    """

    def __init__(
        self,
        *,
        robot: RobotProfile,
        config: Config | None = None,
        seed: int = 0,
        robot_id: str = "robot",
        frame_id: str = "map",
    ) -> None:
        self.config = config if config is not None else Config()
        self.robot = robot
        self.attention_enabled = self.config.attention.enabled
        self.learner = GNGDT(
            self.config.gng_dt,
            robot,
            seed=seed,
            frame_id=frame_id,
            robot_id=robot_id,
            attention=self.config.attention,
        )
        r_pos = self.config.attention.r_pos or self.config.gng_dt.r_pos
        self.gaze = GazeController(self.config.gaze, robot, disc_radius=r_pos)
        g = self.config.gaze
        near = self.config.attention.near_distance
        self.near_distance = g.trigger_distance if near is None else near
        self.last_attention: AttentionResult | None = None
        self._streaks = Streaks()
        # obstacles resolved from close data, held against far data (local/resolved.py)
        self.resolved = ResolvedObstacles(
            close_distance=self.near_distance + self.gaze.disc_radius,
            match_radius=self.config.attention.r_pos_att,
            keep_radius=self.config.gng_dt.keep_radius,
        )
        self._base_z = 0.0
        self._last_xy: tuple[float, float, float] | None = None  # x, y, stamp
        self._yaw = 0.0
        self._stopped_s = 0.0  # time stopped for the attention nodes ahead
        self._cap_stamp: float | None = None
        self.last_speed_limit: float | None = None
        self.speed = 0.0

    @property
    def map_(self) -> TopoMap:
        return self.learner.map_

    def process(self, frame: Frame) -> LocalUpdate | None:
        """Learn one frame; ``None`` when the frame was refused (bad pose, stamp going
        backwards, no usable point — counted in ``learner.sanitizer.report``)."""
        before = self.learner.n_frames_
        m = self.map_
        position = frame.position
        self.learner.partial_fit(frame, attention_points=self._relearning_centres(position))
        if self.learner.n_frames_ == before:
            return None
        self._reclassify_fine()
        self._base_z = float(frame.pose[2, 3])
        stamp = float(frame.stamp)
        yaw = math.atan2(frame.pose[1, 0], frame.pose[0, 0])
        self._track_speed(float(position[0]), float(position[1]), yaw, stamp)
        if self.attention_enabled and self.learner.grid_ is not None:
            last = self.last_attention
            previous = last.deficient if last is not None else np.zeros((0, 3))
            self.last_attention = update_attention(
                m, self.learner.grid_, self.config.attention, r_pos=self.config.gng_dt.r_pos,
                position=position, near_distance=self.near_distance + self.gaze.disc_radius,
                streaks=self._streaks, in_view=self._in_view(frame), exclude=self._fine(),
            )  # fmt: skip
            attention = attention_positions(m)
            obs = self._map_obstacles()
            rise = obs[:, 2] - float(frame.pose[2, 3]) >= 0.5 * self.learner.max_step
            self.resolved.update(
                obs[rise], position, self._in_view(frame),
                anchors=np.concatenate([previous, self.last_attention.deficient]),
            )  # fmt: skip
        else:
            attention = np.zeros((0, 3))
        pitch: float | None = None
        if self.attention_enabled and self.gaze.enabled:
            pitch = self.gaze.update(position, attention, stamp, yaw=yaw, speed=self.speed)
        return LocalUpdate(
            stamp=stamp,
            n_nodes=len(m),
            attention=attention,
            obstacles=self.obstacle_points(),
            pitch_command=pitch,
            gazing=self.gaze.gazing,
        )

    def _relearning_centres(self, position: NDArray[np.floating]) -> NDArray[np.float64] | None:
        """The last frame's information-deficient points whose attention node lies in the
        near zone of the robot now: relearning draws on what is acquired there."""
        last = self.last_attention
        if last is None or len(last.deficient) == 0:
            return None
        d = np.hypot(
            last.deficient_node[:, 0] - position[0], last.deficient_node[:, 1] - position[1]
        )
        near = d <= self.near_distance + self.gaze.disc_radius
        return last.deficient[near] if near.any() else None

    def _reclassify_fine(self) -> None:
        """The relearned nodes the frame touched, classified again with the slope limit
        relaxed to ``_FINE_SLOPE_DEG`` (the wheel-step and body-clearance rules as they
        are): the PCA plane of a ring of nodes r_pos_att (5 cm) apart is below the AC1's
        noise (±1 cm of height tilts it by 20°), so the slope test marked flat floor
        non-traversable round the robot; what makes a small obstacle non-traversable is
        its height over the ground beside it, which the step rule measures."""
        fine = self.learner.fine_ids_
        touched = self.learner.observed_slots()
        if not fine or len(touched) == 0:
            return
        st = self.map_.state
        sel = touched[np.isin(st.ids[touched], np.fromiter(fine, np.int64, len(fine)))]
        if len(sel) == 0:
            return
        geometry.classify_traversable(st, sel, math.radians(_FINE_SLOPE_DEG))
        g = self.learner
        apply_embodiment(
            st, sel, max_step=g.max_step, body_clearance=self.robot.body_clearance,
            clearance_radius=g.clearance_radius, max_slope_rad=self.robot.max_slope,
        )  # fmt: skip

    def _fine(self) -> NDArray[np.bool_] | None:
        """(N,) over the live slots: nodes relearning created. They are the refinement an
        attention node asked for, not new questions: flagging them let the refined
        region spread outwards (every fine node beside an obstacle sees it)."""
        fine = self.learner.fine_ids_
        if not fine:
            return None
        m = self.map_
        return np.isin(m.state.ids[m.live_slots()], np.fromiter(fine, np.int64, len(fine)))

    def _in_view(self, frame: Frame) -> Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None:
        """Which attention regions (discs S_i round node positions) the frame saw whole;
        ``None`` without a sensor pose (every region counts as seen)."""
        if frame.sensor_pose is None:
            return None
        spec, pose, base = self.robot.sensor, frame.sensor_pose, frame.position
        r = self.gaze.disc_radius
        return lambda centres: regions_in_view(spec, pose, base, centres, r)

    def _track_speed(self, x: float, y: float, yaw: float, stamp: float) -> None:
        """Forward speed (m/s) from the last two accepted poses (the chosen viewpoint's
        motion prediction)."""
        self._yaw = yaw
        if self._last_xy is not None and stamp > self._last_xy[2]:
            dx, dy = x - self._last_xy[0], y - self._last_xy[1]
            self.speed = (dx * math.cos(yaw) + dy * math.sin(yaw)) / (stamp - self._last_xy[2])
        self._last_xy = (x, y, stamp)

    def speed_limit(self, x: float, y: float, path: NDArray[np.floating]) -> float | None:
        """Speed cap (m/s) while an attention node lies on the route ahead — within half
        the robot's width plus r_pos of the path (P, 2+) and in front of the base at
        (x, y): 0 (stop) within ``gaze.trigger_distance``, for at most ``gaze.stop_s``
        in all until no attention node is on the route within ``gaze.slow_distance``
        any more, else ``gaze.slow_speed`` within ``gaze.slow_distance``; ``None``
        otherwise (and without attention or ``gaze.slow_speed``). The navigator's
        ``SpeedLimitSource``."""
        g = self.config.gaze
        d = self._route_attention_distance(x, y, path)
        now = self._last_xy[2] if self._last_xy is not None else 0.0
        dt = 0.0 if self._cap_stamp is None else max(0.0, now - self._cap_stamp)
        self._cap_stamp = now
        cap: float | None = None
        if d is None or d > g.slow_distance:
            self._stopped_s = 0.0  # the attention nodes are behind: a new stop is allowed
        elif g.slow_speed is not None:
            cap = float(g.slow_speed)
            if d <= g.trigger_distance and self._stopped_s < g.stop_s:
                self._stopped_s += dt
                cap = 0.0
        self.last_speed_limit = cap
        return cap

    def _route_attention_distance(
        self, x: float, y: float, path: NDArray[np.floating]
    ) -> float | None:
        """xy distance (m) from (x, y) to the nearest attention region (the disc S_i of a
        node) on the route ahead (see ``speed_limit``), ``None`` when there is none."""
        if not self.attention_enabled or len(self.map_) == 0:
            return None
        m = self.map_
        att = m.positions[m.attention][:, :2]
        route = np.asarray(path, np.float64).reshape(len(path), -1)[:, :2] if len(path) else None
        if len(att) == 0 or route is None:
            return None
        rel = att - [x, y]
        ahead = rel @ [math.cos(self._yaw), math.sin(self._yaw)] > 0.0
        corridor = self.robot.half_width + (self.config.attention.r_pos or self.config.gng_dt.r_pos)
        on = ahead & (_polyline_distance(att, np.vstack([[x, y], route])) <= corridor)
        if not on.any():
            return None
        return max(0.0, float(np.hypot(*rel[on].T).min()) - self.gaze.disc_radius)

    def unresolved_regions(self) -> tuple[NDArray[np.float64], float]:
        """(A, 3) attention-node positions (m) and the radius (m) of their regions S_i:
        what the local layer has not resolved yet. The navigator's footprint sweep keeps
        the body off them until they are (the gaze resolves them from up close)."""
        if not self.attention_enabled or len(self.map_) == 0:
            return np.zeros((0, 3)), self.gaze.disc_radius
        return attention_positions(self.map_), self.gaze.disc_radius

    def obstacle_points(self) -> NDArray[np.float64]:
        """(O, 3) positions (m) of the non-traversable local nodes the body could meet:
        from ``_OBSTACLE_BELOW`` under the robot base up to the robot's height (small
        obstacles, kerbs, the foot of walls), and with attention the obstacle points
        resolved from close data that far data has since eroded from the map
        (``resolved``). The navigator's ``LocalObstacleSource``."""
        now = self._map_obstacles()
        held = self.resolved.points
        if len(held) == 0:
            return now
        h = held[:, 2] - self._base_z
        held = held[(h >= -_OBSTACLE_BELOW) & (h <= self.robot.footprint.height)]
        return np.concatenate([now, held]) if len(held) else now

    def _map_obstacles(self) -> NDArray[np.float64]:
        """(O, 3) the map's non-traversable nodes in the obstacle band."""
        m = self.map_
        if len(m) == 0:
            return np.zeros((0, 3))
        pos = m.positions
        h = pos[:, 2] - self._base_z
        keep = (~m.traversable) & (h >= -_OBSTACLE_BELOW) & (h <= self.robot.footprint.height)
        return pos[keep]


def _polyline_distance(pts: NDArray[np.float64], line: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N,) xy distance of each of ``pts`` (N, 2) to the polyline ``line`` (L, 2)."""
    if len(line) == 1:
        return np.asarray(np.hypot(*(pts - line[0]).T))
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.einsum("nsk,sk->ns", pts[:, None, :] - a[None], ab) / np.maximum((ab**2).sum(1), 1e-12)
    foot = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    return np.asarray(np.linalg.norm(pts[:, None, :] - foot, axis=2).min(axis=1))
