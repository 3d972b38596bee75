"""The navigation session behind the ROS 2 node, free of rclpy.

``BridgeCore`` owns a ``NavStack`` (mapper, local layer, planner, navigator), the
transform buffer the node fills from ``/tf``, ``/tf_static`` (and odometry), and the
glue a middleware needs: placing each cloud in ``global_frame`` with the transforms at
its stamp (a cloud whose transforms are late waits, bounded), the robot pose from TF,
goals from any frame, the same goal re-sent kept as one goal, relocalization jumps,
parameter changes applied at run time, serialised access (sensor and action/service
callbacks run on different executor threads) and a JSON-ready status. The node only
converts messages and calls these methods; everything here takes numpy arrays.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from topo_nav.bridges.ros2.frames import FrameResolver
from topo_nav.bridges.ros2.health import DropCounter
from topo_nav.bridges.ros2.params import Change, NodeSettings
from topo_nav.core.command import Command
from topo_nav.core.config import Config
from topo_nav.core.frame import Frame
from topo_nav.core.robots import RobotProfile
from topo_nav.io.transforms import TransformBuffer, TransformRefused, TransformUnavailable
from topo_nav.navigation.navigator import embodiment_of
from topo_nav.planners.plan import Plan

#: Fewest clouds held while their transforms are late (the executor may deliver two
#: clouds before the TF of the first); the limit grows with ``transform_tolerance``
#: so that late TF within the tolerance loses no cloud (``pending_limit``).
PENDING_CLOUDS = 3
#: Lookup costs kept for the status median (one per cloud).
COST_HISTORY = 200


@dataclass(frozen=True)
class CloudOutcome:
    """What one cloud did: ``processed`` (reached the mapper), ``map_changed``,
    ``pitch_command`` (rad, from the local layer), ``waiting`` (held for its transform),
    ``received`` (monotonic s when the node got it)."""

    processed: bool = False
    map_changed: bool = False
    pitch_command: float | None = None
    waiting: bool = False
    received: float = math.nan
    stamp: float = math.nan


@dataclass(frozen=True)
class Jump:
    """A relocalization: the ``global -> odom`` link moved by ``distance`` m
    (``angle`` rad) between two samples at ``stamp``."""

    distance: float
    angle: float
    stamp: float


def euler_matrix(values: tuple[float, ...]) -> NDArray[np.float64]:
    """(4, 4) of x, y, z, roll, pitch, yaw (REP-103: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    x, y, z, roll, pitch, yaw = values
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    out = np.eye(4)
    out[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    out[:3, 3] = x, y, z
    return out


class BridgeCore:
    """Stack + transforms for one robot, thread safe.

    Args:
        robot: the robot profile.
        config: the run's parameters (planner, navigator, learners).
        settings: the node's parameters.
        drops: where refused input is counted.
        log: called with one line for what the operator should know (mount source,
            jumps, map loaded).
    """

    def __init__(
        self,
        *,
        robot: RobotProfile,
        config: Config,
        settings: NodeSettings,
        drops: DropCounter,
        log: Any = print,
    ) -> None:
        from topo_nav.navigation.stack import NavStack

        self.robot = robot
        self.config = config
        self.settings = settings
        self.drops = drops
        self._log = log
        self.lock = threading.RLock()
        self.loaded_map = self._load_map()
        self.stack = NavStack.from_config(
            robot,
            config,
            seed=settings.seed,
            robot_id=settings.robot_id,
            frame_id=settings.global_frame,
            map_=self.loaded_map,
        )
        self.buffer = TransformBuffer(cache_s=10.0)
        self.frames_of = FrameResolver(
            buffer=self.buffer,
            global_frame=settings.global_frame,
            robot_base_frame=settings.robot_base_frame,
            sensor_frame=settings.sensor_frame,
            profile_mount=robot.sensor.mount_matrix(),
        )
        # clouds waiting for their transforms: (points, frame, stamp, received)
        self._pending: deque[tuple[NDArray[np.float32], str, float, float]] = deque()
        # why waiting clouds were lost, and the longest wait of a mapped one (s): a
        # queue that overflows (superseded) is a slow node, a timeout is a late TF
        self.lost_waiting = {"superseded": 0, "timed_out": 0}
        self.longest_wait = 0.0
        self._drain_lock = threading.Lock()
        self._mount_source = ""
        self._pose: tuple[NDArray[np.float64], float] | None = None
        self._stepped_stamp = -math.inf
        self._lookup_ms: deque[float] = deque(maxlen=COST_HISTORY)
        self.jumps: list[Jump] = []
        self._replan_due = False
        self.frames = 0
        self.last_update_stamp = math.nan
        self.last_cloud_seconds = math.nan
        self.last_cloud_received = math.nan
        self.clouds_received = 0
        self.plan_failures = 0
        self.started = time.monotonic()

    @property
    def mapper(self) -> Any:
        return self.stack.mapper

    @property
    def local(self) -> Any:
        return self.stack.local

    @property
    def planner(self) -> Any:
        return self.stack.planner

    @property
    def navigator(self) -> Any:
        return self.stack.navigator

    def _load_map(self) -> Any:
        if not self.settings.map_path or not Path(self.settings.map_path).is_file():
            return None
        from topo_nav.maps import TopoMap

        m = TopoMap.load(self.settings.map_path)  # MapError on a bad file: configure fails
        self._log(f"map loaded from {self.settings.map_path}: {len(m)} nodes")
        return m

    def close(self) -> None:
        self.stack.close()

    # ------------------------------------------------------------------ transforms
    def on_transform(
        self, parent: str, child: str, stamp: float, matrix: NDArray[np.float64], *, static: bool
    ) -> Jump | None:
        """Store one transform; a refused one is counted under its reason. Returns the
        relocalization jump it made, if it is the ``global -> odom`` link and jumped."""
        s = self.settings
        watched = (parent, child) == (s.global_frame, s.odom_frame)
        before = self.buffer.newest(parent, child) if watched else None
        try:
            self.buffer.set_transform(parent, child, stamp, matrix, static=static)
        except TransformRefused as exc:
            self.drops.drop(exc.reason, str(exc))
            return None
        if before is None:
            return None
        delta = np.linalg.inv(before[1]) @ np.asarray(matrix)
        dist = float(np.linalg.norm(delta[:3, 3]))
        angle = float(math.acos(max(-1.0, min(1.0, (np.trace(delta[:3, :3]) - 1.0) / 2.0))))
        if dist <= s.jump_threshold:
            return None
        jump = Jump(dist, angle, stamp)
        self.jumps.append(jump)
        self.drops.drop("relocalization_jump", f"{parent} -> {child} moved {dist:.2f} m")
        self._replan_due = True  # at the next step, from the pose after the jump
        return jump

    def to_global(self, matrix: NDArray[np.float64], frame: str) -> NDArray[np.float64]:
        """A pose in ``frame`` in the global frame (with the latest transform).

        Raises:
            TransformUnavailable: no transform between the frames.
        """
        if frame in ("", self.settings.global_frame):
            return matrix
        return self.buffer.latest(self.settings.global_frame, frame)[0] @ matrix

    # ------------------------------------------------------------------ poses
    @property
    def pose(self) -> NDArray[np.float64] | None:
        """Latest base pose (4, 4) in the global frame, or None before TF has one."""
        latest = self._latest_pose()
        return None if latest is None else latest[0]

    @property
    def last_pose_stamp(self) -> float:
        latest = self._latest_pose()
        return math.nan if latest is None else latest[1]

    def _latest_pose(self) -> tuple[NDArray[np.float64], float] | None:
        try:
            return self.frames_of.latest_base_pose()
        except TransformUnavailable:
            return None

    # ------------------------------------------------------------------ clouds
    def on_cloud(
        self, points: NDArray[np.float32], frame: str, stamp: float, received: float
    ) -> CloudOutcome:
        """Map one cloud ((N, 3) in ``frame``) taken at ``stamp``, received at
        ``received`` (monotonic s); held when its transforms are late, or when older
        clouds are held (clouds reach the mapper in the order they came: a cloud placed
        by a fresh transform must not overtake one still waiting for a late one)."""
        self.clouds_received += 1
        self.last_cloud_received = received
        if self.pending == 0:
            outcome = self._place_and_map(points, frame, stamp, received)
            if outcome is not None:
                return outcome
        with self.lock:
            if len(self._pending) >= self.pending_limit:
                old = self._pending.popleft()
                self.lost_waiting["superseded"] += 1
                self.drops.drop("no_transform", f"cloud at {old[2]:.3f} superseded while waiting")
            self._pending.append((points, frame, stamp, received))
        return CloudOutcome(waiting=True, received=received, stamp=stamp)

    def retry_pending(self, now: float) -> list[CloudOutcome]:
        """Map the waiting clouds, oldest first, until one still waits for its
        transforms; a cloud waiting longer than ``transform_tolerance`` is dropped
        (counted ``no_transform``)."""
        out: list[CloudOutcome] = []
        # one drain at a time (the retry timer and a TF arrival both drain), so a cloud
        # is mapped once; the head leaves the queue only once mapped, so a cloud that
        # comes meanwhile sees a queue and waits behind it
        with self._drain_lock:
            while True:
                with self.lock:
                    if not self._pending:
                        return out
                    head = self._pending[0]
                points, frame, stamp, received = head
                outcome = self._place_and_map(points, frame, stamp, received)
                if outcome is None and now - received <= self.settings.transform_tolerance:
                    return out  # the oldest still waits: the newer ones wait behind it
                with self.lock:  # (unless a full queue superseded it meanwhile)
                    if self._pending and self._pending[0] is head:
                        self._pending.popleft()
                if outcome is not None:
                    out.append(outcome)
                    self.longest_wait = max(self.longest_wait, now - received)
                else:
                    self.lost_waiting["timed_out"] += 1
                    self.drops.drop(
                        "no_transform",
                        f"no transform {self.settings.global_frame} <- {frame!r} at "
                        f"{stamp:.3f} within {self.settings.transform_tolerance} s",
                    )

    @property
    def pending_limit(self) -> int:
        """Clouds held at most: those the sensor sends within ``transform_tolerance``,
        plus one (at least ``PENDING_CLOUDS``)."""
        rate = self.robot.sensor.rate_hz
        return max(PENDING_CLOUDS, math.ceil(self.settings.transform_tolerance * rate) + 1)

    @property
    def pending(self) -> int:
        with self.lock:
            return len(self._pending)

    def _place_and_map(
        self, points: NDArray[np.float32], frame: str, stamp: float, received: float
    ) -> CloudOutcome | None:
        t0 = time.perf_counter()
        try:
            place = self.frames_of.place_cloud(frame, stamp)
        except TransformUnavailable:
            return None
        self._lookup_ms.append(1e3 * (time.perf_counter() - t0))
        if place.mount_source != self._mount_source:
            self._mount_source = place.mount_source
            where = (
                f"TF {self.settings.robot_base_frame} -> sensor"
                if place.mount_source == "tf"
                else f"the robot profile ({self.robot.name})"
            )
            self._log(f"sensor mount from {where}")
        r, t = place.to_global[:3, :3], place.to_global[:3, 3]
        world = (points.astype(np.float64) @ r.T + t).astype(np.float32)
        with self.lock:
            t1 = time.perf_counter()
            update = self.stack.observe(
                Frame(
                    points=world,
                    pose=place.base,
                    sensor_pose=place.sensor,
                    stamp=stamp,
                    robot_id=self.settings.robot_id,
                    frame_id=self.settings.global_frame,
                )
            )
            local = self.stack.last_local
            pitch = local.pitch_command if local is not None else None
            self.frames += 1
            self.last_cloud_seconds = time.perf_counter() - t1
            if update is None:
                return CloudOutcome(pitch_command=pitch, received=received, stamp=stamp)
            self.last_update_stamp = stamp
        return CloudOutcome(True, True, pitch, received=received, stamp=stamp)

    # ------------------------------------------------------------------ navigation
    def step(self) -> tuple[Command, float] | None:
        """The navigator's command for the newest robot pose, once per new pose stamp
        (None when there is no new pose); returns (command, pose stamp)."""
        latest = self._latest_pose()
        if latest is None:
            return None
        pose, stamp = latest
        with self.lock:
            if stamp <= self._stepped_stamp and math.isfinite(stamp):
                return None
            self._stepped_stamp = stamp
            cmd = self.stack.step(pose, stamp if math.isfinite(stamp) else 0.0)
            if self._replan_due:
                self._replan_due = False
                self.navigator.replan("relocalization")
            return cmd, stamp

    def go_to(self, goal: NDArray[np.float64]) -> Any:
        """Start a goal (4×4 in the global frame, or x, y, yaw); returns the navigator's
        GoalHandle. The active goal re-sent (within ``goal_resend_tolerance`` and 0.1
        rad) is kept, not restarted: its handle comes back."""
        with self.lock:
            active = self.navigator.goal
            if active is not None and not active.done and self._same_goal(active.goal, goal):
                return active
            return self.stack.go_to(goal)

    def _same_goal(self, current: NDArray[np.float64], goal: NDArray[np.float64]) -> bool:
        g = np.asarray(goal, dtype=np.float64)
        yaw: float | None
        if g.shape == (4, 4):
            xy, yaw = g[:2, 3], math.atan2(g[1, 0], g[0, 0])
        else:
            xy, yaw = g[:2], (float(g[2]) if len(g) > 2 else None)
        if not np.all(np.isfinite(xy)) or len(current) < 2:
            return False
        if float(np.hypot(*(xy - current[:2]))) > self.settings.goal_resend_tolerance:
            return False
        if (yaw is None) != (len(current) < 3):
            return False
        if yaw is None:
            return True
        return abs(math.remainder(yaw - float(current[2]), math.tau)) <= 0.1

    def compute_path(
        self,
        goal: NDArray[np.float64],
        *,
        start: NDArray[np.float64] | None = None,
        planner_id: str = "",
    ) -> Plan:
        """Plan from ``start`` (4×4 or x, y; default the current pose) to ``goal``.

        Raises:
            PlanningError subclasses (their ``nav2_code`` is the Nav2 error code);
            StartNotOnMap when there is no pose yet.
        """
        from topo_nav.planners import get_planner
        from topo_nav.planners.errors import PlanningError, StartNotOnMap

        planner = self.planner
        if planner_id and planner_id != getattr(planner, "name", ""):
            planner = get_planner(planner_id, self.config.planner, embodiment=self.embodiment)
        if start is None:
            start = self.pose
            if start is None:
                raise StartNotOnMap("no robot pose in TF yet: the robot pose is unknown")
        with self.lock:
            try:
                return planner.plan(self.mapper.map_, np.asarray(start), goal)
            except PlanningError:
                self.plan_failures += 1
                raise

    @property
    def embodiment(self) -> Any:
        return embodiment_of(self.robot)

    def current_plan(self) -> Plan | None:
        """The plan the navigator is following, if it exposes one."""
        with self.lock:
            plan = getattr(self.navigator, "plan", None)
            return plan if isinstance(plan, Plan) else None

    def stop_goal(self) -> None:
        with self.lock:
            self.stack.cancel()

    # ------------------------------------------------------------------ parameters
    def apply(self, change: Change) -> None:
        """Apply a validated live change: the planner rebuilt, the navigator's
        parameters swapped, the deletion rules rebuilt."""
        from topo_nav.mapping.deletion import make_deleters
        from topo_nav.navigation.navigator import make_planner

        with self.lock:
            new = change.config
            if "planner" in change.sections:
                planner = make_planner(self.robot, new.planner)
                self.stack.planner = planner
                self.navigator.planner = planner
            if "navigator" in change.sections:
                self.navigator.set_params(new.navigator)
            if "deletion" in change.sections:
                mapper = self.mapper
                with mapper.lock:
                    mapper.config = mapper.config.replace(deletion=new.deletion)
                    mapper.deleters = make_deleters(
                        new.deletion, self.robot, vigilance=mapper.atc.vigilance_
                    )
            self.config = new
            self.stack.config = new
            self.settings = change.settings

    def save_map(self) -> Path:
        path = Path(self.settings.save_path).resolve()
        with self.lock:
            self.mapper.map_.save(path)  # atomic (topo_nav.core.atomic)
        return path

    # ------------------------------------------------------------------ status
    def lookup_ms(self) -> float | None:
        with self.lock:
            return float(np.median(self._lookup_ms)) if self._lookup_ms else None

    def transform_age(self, now: float) -> float | None:
        """Seconds between ``now`` and the newest robot pose in TF."""
        stamp = self.last_pose_stamp
        return None if not math.isfinite(stamp) else max(0.0, now - stamp)

    def status(self) -> dict[str, Any]:
        latest = self._latest_pose()
        lookup = self.lookup_ms()
        with self.lock:
            m = self.mapper.map_
            return {
                "robot_id": self.settings.robot_id,
                "profile": self.robot.name,
                "frame_id": self.settings.global_frame,
                "frames": self.frames,
                "clouds": self.clouds_received,
                "pending_clouds": len(self._pending),
                "clouds_lost_waiting": dict(self.lost_waiting),
                "longest_wait_s": round(self.longest_wait, 3),
                "nodes": len(m),
                "traversable": int(np.count_nonzero(m.traversable)) if len(m) else 0,
                "revision": int(m.revision),
                "pose": None if latest is None else [float(v) for v in latest[0][:3, 3]],
                "pose_source": self.settings.pose_source,
                "mount": self._mount_source or None,
                "last_cloud_ms": round(1e3 * self.last_cloud_seconds, 2),
                "tf_lookup_ms": None if lookup is None else round(lookup, 3),
                "jumps": [dataclasses.asdict(j) for j in self.jumps[-5:]],
                "plan_failures": self.plan_failures,
                "map_loaded": self.loaded_map is not None,
                "uptime_s": round(time.monotonic() - self.started, 1),
            }
