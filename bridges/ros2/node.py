"""The ``topo_nav`` ROS 2 node (``topo-nav ros2``): a lifecycle node that maps, plans
and navigates in REP-105 frames.

Topics (names relative, so ``--ros-args -r cloud_registered:=/my/cloud`` remaps them):

==========================  ====  ==============================  =========================
name                        dir   type                            QoS
==========================  ====  ==============================  =========================
cloud_registered            in    sensor_msgs/PointCloud2         best effort, depth 5 [1]
/tf, /tf_static             in    tf2_msgs/TFMessage              tf2_ros listener
Odometry (pose_source odom) in    nav_msgs/Odometry               best effort, depth 5 [1]
goal_pose                   in    geometry_msgs/PoseStamped       reliable, depth 10 [1]
plan                        out   nav_msgs/Path                   reliable, transient local
topo_map/markers            out   visualization_msgs/MarkerArray  reliable, transient local
cmd_vel                     out   geometry_msgs/Twist             reliable, depth 10
/tf_static (odom link)      out   tf2_msgs/TFMessage              tf2_ros static broadcaster
/diagnostics                out   diagnostic_msgs/DiagnosticArray reliable, depth 10
~/status                    out   std_msgs/String (JSON)          reliable, transient local
diablo/MotionCmd (DIABLO)   out   motion_msgs/MotionCtrl          reliable, depth 10
==========================  ====  ==============================  =========================

[1] overridable: ``qos_overrides./cloud_registered.subscription.reliability`` etc.
(rclpy's ``QoSOverridingOptions``).

Lifecycle (``~/change_state``, ``~/get_state``, ``~/get_available_transitions``, as
``nav2_lifecycle_manager`` calls them): configure reads the parameters and loads the map
from ``map_path``, creates the publishers, services, action servers and the TF
listener; activate starts the inputs and timers and publishes the odom link; deactivate
stops the base, saves the map (``map_path`` set) and keeps it; cleanup drops it all but
the action servers and ``~/get_plan``, made at the first configure and kept until the
node is destroyed (destroying them while the executor builds its wait set stopped it).
Services ``~/save_map``, ``~/cancel_goal`` (std_srvs/Trigger), ``~/get_plan``
(nav_msgs/GetPlan); actions ``navigate_to_pose``, ``compute_path_to_pose`` (nav2_msgs,
goals refused unless active). Bad input is counted, logged (throttled) and dropped.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections import deque
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry, Path
from numpy.typing import NDArray
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos_overriding_options import QoSOverridingOptions
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from topo_nav.bridges.ros2 import conversions as C
from topo_nav.bridges.ros2 import diablo, interfaces, qos
from topo_nav.bridges.ros2.actions import DONE, NavigationServers, status_name
from topo_nav.bridges.ros2.core import BridgeCore, CloudOutcome, euler_matrix
from topo_nav.bridges.ros2.diagnostics import diagnostic_array, finite_or_none
from topo_nav.bridges.ros2.health import DropCounter
from topo_nav.bridges.ros2.markers import map_markers
from topo_nav.bridges.ros2.params import apply_changes, declare
from topo_nav.core.command import STOP, Command
from topo_nav.core.errors import ConfigError, TopoNavError
from topo_nav.core.robots import RobotProfile
from topo_nav.io.transforms import TransformUnavailable
from topo_nav.navigation.warmup import warm_up
from topo_nav.planners.plan import Plan

NODE_NAME = "topo_nav"
RETRY_PERIOD_S = 0.02  # clouds waiting for their transforms are retried this often
SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE


class NavNode(LifecycleNode):
    """The navigation lifecycle node; ``core`` (configured) holds the session."""

    def __init__(self, *, robot: RobotProfile, context: Any = None, **node_kw: Any) -> None:
        super().__init__(NODE_NAME, context=context, **node_kw)
        self.robot = robot
        # declared now (``ros2 param list`` works unconfigured), read again at configure
        self.settings, self.config = declare(self)
        log = self.get_logger()
        self.drops = DropCounter(warn=log.warning, throttle_s=self.settings.log_throttle)
        self.ifaces = interfaces.status()
        if self.ifaces.reason:
            log.warning(f"interfaces: {self.ifaces.reason}")
        self.core: BridgeCore | None = None
        self.active = False
        self._configured: list[Any] = []  # publishers, services, TF subscriptions
        self._drain: Any = None  # guard condition: TF came for waiting clouds (sensors group)
        self._activated: list[Any] = []  # input subscriptions and timers
        self.servers: NavigationServers | None = None
        self._goal: Any = None
        self._goal_started = math.nan
        self._last_plan: Plan | None = None
        self._plan_lock = threading.Lock()  # goals and sensors both publish plans
        self._markers_revision = -1
        self._mode_sent = False
        self._motion_subs = 0
        self._last_pitch: float | None = None
        self._plan_latency_ms = math.nan
        self._last_cmd = STOP
        self._cloud_times: deque[float] = deque(maxlen=50)
        # a mapped cloud's age (ms, node clock − cloud stamp): transport, queueing, TF
        # waits and mapping; the last minute at 10 Hz
        self._cloud_lag_ms: deque[float] = deque(maxlen=600)
        self.transition_ms: dict[str, float] = {}
        self.add_on_set_parameters_callback(self._on_set_parameters)

    # ------------------------------------------------------------------ lifecycle
    def _timed(self, name: str, t0: float) -> None:
        self.transition_ms[name] = round(1e3 * (time.perf_counter() - t0), 2)
        self.get_logger().info(f"{name}: {self.transition_ms[name]:.1f} ms")

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        t0 = time.perf_counter()
        log = self.get_logger()
        try:
            self.core = BridgeCore(
                robot=self.robot,
                config=self.config,
                settings=self.settings,
                drops=self.drops,
                log=log.info,
            )
        except (TopoNavError, OSError, ValueError) as exc:
            log.error(f"configure failed: {type(exc).__name__}: {exc}")
            return FAILURE
        # every compiled kernel loaded now (or compiled, from a cold cache): ``active``
        # then means ready, and the first cloud does not stall the node behind numba
        warm_s = warm_up(self.robot, self.config)
        if warm_s > 0.0:
            log.info(f"compiled kernels loaded in {warm_s:.1f} s")
        sensors = MutuallyExclusiveCallbackGroup()
        self._tf_group = MutuallyExclusiveCallbackGroup()
        self._sensors = sensors
        self._reports = MutuallyExclusiveCallbackGroup()
        # goals get a group of their own: in the sensors group a loaded node kept picking
        # the cloud callbacks that were always ready, and a goal_pose waited there for
        # tens of seconds (the core is thread safe, as the actions already rely on)
        self._goals = MutuallyExclusiveCallbackGroup()
        requests = ReentrantCallbackGroup()
        pub = self.create_lifecycle_publisher
        self.plan_pub = pub(Path, "plan", qos.LATCHED)
        self.markers_pub = pub(MarkerArray, "topo_map/markers", qos.LATCHED)
        self.cmd_pub = pub(Twist, "cmd_vel", qos.COMMAND)
        self.status_pub = pub(String, "~/status", qos.LATCHED)
        self._configured = [self.plan_pub, self.markers_pub, self.cmd_pub, self.status_pub]
        from diagnostic_msgs.msg import DiagnosticArray

        self.diag_pub = pub(DiagnosticArray, "/diagnostics", qos.COMMAND)
        self._configured.append(self.diag_pub)
        self.motion_pub = None
        if self.robot.pitch.controllable and self.ifaces.motion:
            from motion_msgs.msg import MotionCtrl

            self.motion_pub = pub(MotionCtrl, "diablo/MotionCmd", qos.COMMAND)
            self._configured.append(self.motion_pub)
        self.static_pub = None
        if self.ifaces.tf:
            from tf2_msgs.msg import TFMessage

            self.static_pub = pub(TFMessage, "/tf_static", qos.TF_STATIC_BROADCASTER)
            self._configured += [
                self.static_pub,
                self.create_subscription(
                    TFMessage, "/tf", lambda m: self._on_tf(m, False), qos.TF,
                    callback_group=self._tf_group,
                ),
                self.create_subscription(
                    TFMessage, "/tf_static", lambda m: self._on_tf(m, True),
                    qos.TF_STATIC_LISTENER, callback_group=self._tf_group,
                ),
            ]  # fmt: skip
        elif self.settings.pose_source == "tf":
            log.error("pose_source is tf but tf2_msgs is missing: use pose_source odometry")
            return FAILURE
        self._configured += [
            self.create_service(Trigger, "~/save_map", self._save_map, callback_group=requests),
            self.create_service(Trigger, "~/cancel_goal", self._cancel, callback_group=requests),
        ]
        if self.servers is None:
            # made once and kept through cleanup (goals are refused unless active):
            # destroying an action server while the executor gathers its wait set made
            # rclpy add the freed server and stopped the node (3 of 8 lifecycle rounds)
            self.servers = NavigationServers(
                self, callback_group=requests, with_actions=self.ifaces.nav2
            )
        s = self.settings
        log.info(
            f"configured: robot {self.robot.name}, frames {s.global_frame} -> {s.odom_frame} "
            f"-> {s.robot_base_frame}, pose from {s.pose_source}, nav2 actions "
            f"{'on' if self.ifaces.nav2 else 'OFF'}, MotionCtrl "
            f"{'on' if self.motion_pub else 'off'}"
        )
        self._timed("configure", t0)
        return SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        t0 = time.perf_counter()
        ret = super().on_activate(state)  # the lifecycle publishers
        if ret != SUCCESS:
            return ret
        s = self.settings
        overrides = QoSOverridingOptions.with_default_policies()
        sub = self.create_subscription
        self._activated = [
            sub(PointCloud2, "cloud_registered", self._on_cloud, qos.SENSOR,
                callback_group=self._sensors, qos_overriding_options=overrides),
            sub(PoseStamped, "goal_pose", self._on_goal_pose, qos.COMMAND,
                callback_group=self._goals, qos_overriding_options=overrides),
        ]  # fmt: skip
        if s.pose_source == "odometry":
            self._activated.append(
                sub(Odometry, "Odometry", self._on_odometry, qos.SENSOR,
                    callback_group=self._tf_group, qos_overriding_options=overrides)
            )  # fmt: skip
        self._drain = self.create_guard_condition(self._retry_clouds, callback_group=self._sensors)
        self._activated.append(self._drain)
        self._start_timers()
        self.active = True
        self._publish_odom_link()
        self._timed("activate", t0)
        return SUCCESS

    def _start_timers(self) -> None:
        for t in [e for e in self._activated if hasattr(e, "timer_period_ns")]:
            self.destroy_timer(t)
            self._activated.remove(t)
        s, g, r = self.settings, self._sensors, self._reports
        periods = [
            (RETRY_PERIOD_S, self._retry_clouds, g),
            (s.control_period, self._control, g),
            # reports in a group of their own: status and diagnostics keep coming while
            # the sensors group is busy (a slow cloud is when an operator looks)
            (s.markers_period, self._publish_markers, r),
            (s.status_period, self._publish_status, r),
            (s.diagnostics_period, self._publish_diagnostics, r),
        ]
        if s.autosave_period > 0.0:
            periods.append((s.autosave_period, self._autosave, r))
        self._activated += [
            self.create_timer(p, fn, callback_group=group) for p, fn, group in periods
        ]

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        t0 = time.perf_counter()
        self.active = False
        self._teardown_inputs()
        if self.core is not None:
            self.core.stop_goal()
            if self.settings.map_path:
                self._try_save()
        self.cmd_pub.publish(C.command_to_twist(STOP))  # still active: the base stops
        self._goal = None
        ret = super().on_deactivate(state)
        self._timed("deactivate", t0)
        return ret

    def _teardown_inputs(self) -> None:
        self._drain = None
        for entity in self._activated:
            if hasattr(entity, "timer_period_ns"):
                self.destroy_timer(entity)
            elif hasattr(entity, "trigger"):
                self.destroy_guard_condition(entity)
            else:
                self.destroy_subscription(entity)
        self._activated = []

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        t0 = time.perf_counter()
        self._teardown_configured()
        self._timed("cleanup", t0)
        return SUCCESS

    def _teardown_configured(self) -> None:
        for entity in self._configured:
            kind = type(entity).__name__
            if "Publisher" in kind:
                self.destroy_lifecycle_publisher(entity)
            elif "Subscription" in kind:
                self.destroy_subscription(entity)
            else:
                self.destroy_service(entity)
        self._configured = []
        if self.core is not None:
            self.core.close()
            self.core = None
        self._last_plan, self._markers_revision = None, -1

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.active:
            self.on_deactivate(state)
        if self.core is not None:
            self._teardown_configured()
        return SUCCESS

    def lifecycle_state(self) -> str:
        return str(self._state_machine.current_state[1])

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params: list[Any]) -> Any:
        from rcl_interfaces.msg import SetParametersResult

        if self.core is None:  # unconfigured: values are read at configure
            return SetParametersResult(successful=True)
        changes = [(p.name, p.value) for p in params if not p.name.startswith("qos_overrides.")]
        if not changes:
            return SetParametersResult(successful=True)
        try:
            change = apply_changes(self.settings, self.config, changes)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.core.apply(change)
        self.drops.throttle_s = change.settings.log_throttle
        self.settings, self.config = change.settings, change.config
        if (
            change.node_keys
            & {
                "markers_period",
                "status_period",
                "diagnostics_period",
                "control_period",
                "autosave_period",
            }
            and self.active
        ):
            self._start_timers()  # fmt: skip
        self.get_logger().info("parameters set: " + ", ".join(f"{n}={v}" for n, v in changes))
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ helpers
    def now_seconds(self) -> float:
        return float(self.get_clock().now().nanoseconds) * 1e-9

    @property
    def global_frame(self) -> str:
        return self.settings.global_frame

    def goal_matrix(self, pose_stamped: Any, what: str) -> NDArray[np.float64]:
        """4×4 of a goal PoseStamped in the global frame (full pose: its height picks
        the map level); MessageError (counted) if unusable or not transformable."""
        assert self.core is not None
        frame = str(pose_stamped.header.frame_id)
        try:
            pose = C.pose_to_matrix(pose_stamped.pose)
        except C.MessageError as exc:
            self.drops.drop("bad_goal", f"{what}: {exc}")
            raise
        try:
            return self.core.to_global(pose, frame)
        except TransformUnavailable as exc:
            self.drops.drop("goal_no_transform", f"{what} in {frame!r}: {exc}")
            raise C.MessageError(f"{what}: no transform {self.global_frame} <- {frame}") from None

    def path_message(self, plan: Plan, *, stamp: float) -> Path:
        poses = plan.poses
        z = np.zeros(len(poses))
        if len(plan.positions):  # height of the nearest plan node (smoothed paths too)
            d = np.linalg.norm(poses[:, None, :2] - plan.positions[None, :, :2], axis=2)
            z = plan.positions[np.argmin(d, axis=1), 2]
        xyz = np.column_stack([poses[:, :2], z])
        goal = np.asarray(plan.goal, dtype=np.float64)[:2]
        if (
            not plan.subgoal
            and np.all(np.isfinite(goal))
            and np.hypot(*(xyz[-1, :2] - goal)) > 1e-6
        ):
            # the exact goal after the last node, as the navigator drives it (Nav2 paths
            # end at the goal)
            xyz = np.vstack([xyz, [goal[0], goal[1], xyz[-1, 2]]])
        return C.path_from_positions(
            xyz, frame_id=self.global_frame, stamp=stamp, final_yaw=float(poses[-1, 2])
        )

    def publish_plan(self, plan: Plan, *, stamp: float) -> None:
        self.plan_pub.publish(self.path_message(plan, stamp=stamp))

    def note_goal(self, handle: Any) -> None:
        if handle is not self._goal:
            self._goal, self._goal_started = handle, time.monotonic()

    def _publish_odom_link(self) -> None:
        s, core = self.settings, self.core
        if not s.publish_odom_link or core is None:
            return
        matrix = euler_matrix(s.odom_link)
        core.on_transform(s.global_frame, s.odom_frame, 0.0, matrix, static=True)
        if self.static_pub is not None:
            from topo_nav.bridges.ros2.tf_messages import tf_message, transform_stamped

            link = transform_stamped(s.global_frame, s.odom_frame, self.now_seconds(), matrix)
            self.static_pub.publish(tf_message([link]))

    # ------------------------------------------------------------------ inputs
    def _on_tf(self, msg: Any, static: bool) -> None:
        from topo_nav.bridges.ros2.tf_messages import transform_to_record

        core = self.core
        if core is None:
            return
        for ts in msg.transforms:
            try:
                rec = transform_to_record(ts)
            except C.MessageError as exc:
                self.drops.drop("bad_transform", str(exc))
                continue
            jump = core.on_transform(rec.parent, rec.child, rec.stamp, rec.matrix, static=static)
            if jump is not None:
                self.get_logger().warning(
                    f"relocalization: {rec.parent} -> {rec.child} jumped {jump.distance:.2f} m "
                    f"({math.degrees(jump.angle):.1f} deg) at {jump.stamp:.3f}: replanning"
                )
        if self.active and core.pending and self._drain is not None:
            # a cloud that came before its transform is mapped now, not at the next
            # retry tick, but in the sensors group: mapping here held up the next TF
            # messages behind the clouds, and under load waiting clouds timed out
            # with their transforms already received, unread
            self._drain.trigger()

    def _on_odometry(self, msg: Odometry) -> None:
        if self.core is None:
            return
        try:
            pose, stamp, frame, child = C.odometry_to_matrix(msg)
        except C.MessageError as exc:
            self.drops.drop("bad_odometry", str(exc))
            return
        self.core.on_transform(frame, child, stamp, pose, static=False)

    def _on_cloud(self, msg: PointCloud2) -> None:
        core = self.core
        if core is None or not self.active:
            return
        received = time.monotonic()
        self._cloud_times.append(received)
        try:
            points = C.cloud_to_points(msg)
            stamp = C.stamp_seconds(msg.header.stamp)
        except (C.PointCloudError, C.MessageError) as exc:
            self.drops.drop("bad_cloud", str(exc))
            return
        if len(points) == 0:
            self.drops.drop("empty_cloud", "no finite point")
            return
        frame = str(msg.header.frame_id) or self.global_frame
        outcome = self._guard("cloud", lambda: core.on_cloud(points, frame, stamp, received))
        if outcome is not None and outcome.waiting:
            self._retry_clouds()  # behind older clouds, which may be placeable now
            return
        self._after_cloud(outcome)

    def _retry_clouds(self) -> None:
        core = self.core
        if core is None or core.pending == 0:
            return
        for outcome in self._guard("cloud", lambda: core.retry_pending(time.monotonic())) or ():
            self._after_cloud(outcome)

    def _guard(self, what: str, fn: Any) -> Any:
        """Run one core call; a typed error of the core drops the input, the node goes on."""
        try:
            return fn()
        except (TopoNavError, ValueError) as exc:
            self.drops.drop(f"{what}_refused", f"{type(exc).__name__}: {exc}")
            return None

    def _after_cloud(self, outcome: CloudOutcome | None) -> None:
        if outcome is None or outcome.waiting:
            return
        self._cloud_lag_ms.append(1e3 * (self.now_seconds() - outcome.stamp))
        if outcome.pitch_command is not None:
            self._publish_pitch(outcome.pitch_command)
        if outcome.map_changed:
            self.publish_new_plan(outcome.stamp, outcome.received)

    def _on_goal_pose(self, msg: PoseStamped) -> None:
        core = self.core
        if core is None or not self.active:
            return
        try:
            goal = self.goal_matrix(msg, "goal_pose")
        except C.MessageError:
            return
        previous = self._goal
        handle = self._guard("goal_pose", lambda: core.go_to(goal))
        if handle is None:
            return
        if handle is previous and handle is not None:
            self.drops.drop("goal_resent", "the active goal re-sent on goal_pose: kept")
            return
        self.note_goal(handle)
        self.publish_new_plan()
        name = status_name(handle)
        reason = getattr(handle.result, "reason", "") if name in DONE else ""
        log = self.get_logger().warning if reason else self.get_logger().info
        log(f"goal_pose ({goal[0, 3]:.2f}, {goal[1, 3]:.2f}): {name} {reason}".rstrip())

    # ------------------------------------------------------------------ outputs
    def _control(self) -> None:
        core = self.core
        if core is None:
            return
        self._check_motion_subscribers()
        out = self._guard("step", core.step)
        goal = self._goal
        if out is None:
            if goal is not None and not self._pose_fresh():
                self.cmd_pub.publish(C.command_to_twist(STOP))
                if time.monotonic() - self._goal_started > self.settings.pose_timeout:
                    self.drops.drop("pose_timeout", "goal active but no fresh pose: stopping")
            return
        cmd = out[0] if isinstance(out[0], Command) else STOP
        if goal is not None or cmd != self._last_cmd:
            self.cmd_pub.publish(C.command_to_twist(cmd))
        self._last_cmd = cmd
        if cmd.pitch is not None:
            self._publish_pitch(cmd.pitch)
        if goal is not None and status_name(goal) in DONE:
            self.cmd_pub.publish(C.command_to_twist(STOP))
            reason = getattr(goal.result, "reason", "")
            self.get_logger().info(f"goal ended {status_name(goal)} {reason}".rstrip())
            if self._goal is goal:
                self._goal = None
        self.publish_new_plan()

    def _pose_fresh(self) -> bool:
        assert self.core is not None
        last = self.core.last_pose_stamp
        if math.isinf(last):
            return True  # an all-static path to the base: always current
        return math.isfinite(last) and self.now_seconds() - last <= self.settings.pose_timeout

    def publish_new_plan(
        self, cloud_stamp: float | None = None, received: float | None = None
    ) -> None:
        """Publish the navigator's plan if it changed. A replan caused by a cloud's map
        update carries that cloud's stamp (and updates ``plan_latency_ms``); one caused
        by a goal or a timer carries ``now``."""
        if self.core is None:
            return
        plan = self.core.current_plan()
        with self._plan_lock:
            if plan is None or plan is self._last_plan:
                return
            self._last_plan = plan
        self.publish_plan(plan, stamp=self.now_seconds() if cloud_stamp is None else cloud_stamp)
        if received is not None:
            self._plan_latency_ms = 1e3 * (time.monotonic() - received)

    def _publish_pitch(self, pitch: float, *, force: bool = False) -> None:
        if self.motion_pub is None or (pitch == self._last_pitch and not force):
            return
        scale = self.settings.motion_pitch_scale
        if not self._mode_sent and self.motion_pub.get_subscription_count() > 0:
            # DIABLO's controller needs the pitch-control mode before pitch values
            self.motion_pub.publish(diablo.pitch_mode_message())
            self._mode_sent = True
        self.motion_pub.publish(diablo.pitch_message(pitch, scale=scale))
        self._last_pitch = pitch

    def _check_motion_subscribers(self) -> None:
        """A controller that (re)appears has missed the mode message: send it again."""
        if self.motion_pub is None:
            return
        n = self.motion_pub.get_subscription_count()
        if n > self._motion_subs:
            self._mode_sent = False
            if self._last_pitch is not None:
                self._publish_pitch(self._last_pitch, force=True)
        self._motion_subs = n

    def _publish_markers(self) -> None:
        core = self.core
        if core is None:
            return
        m = core.mapper.map_
        if m.revision == self._markers_revision:
            return
        with core.lock:
            arr = map_markers(m, frame_id=self.global_frame, stamp=self.now_seconds())
            self._markers_revision = m.revision
        self.markers_pub.publish(arr)

    def status_dict(self) -> dict[str, Any]:
        core = self.core
        out: dict[str, Any] = core.status() if core is not None else {}
        goal = self._goal
        now = time.monotonic()
        times = list(self._cloud_times)
        out["lifecycle"] = self.lifecycle_state()
        out["goal"] = None if goal is None else status_name(goal).lower()
        out["drops"] = self.drops.as_dict()
        out["interfaces"] = self.ifaces.as_dict()
        out["pitch_command"] = self._last_pitch
        out["plan_latency_ms"] = finite_or_none(self._plan_latency_ms, 2)
        out["transition_ms"] = dict(self.transition_ms)
        out["cloud_rate_hz"] = (
            round((len(times) - 1) / (times[-1] - times[0]), 2)
            if len(times) > 1 and times[-1] > times[0]
            else None
        )
        out["cloud_age_s"] = round(now - times[-1], 3) if times else None
        lags = np.asarray(self._cloud_lag_ms)
        out["cloud_lag_ms"] = (
            {
                "median": round(float(np.median(lags)), 2),
                "p90": round(float(np.percentile(lags, 90)), 2),
                "max": round(float(lags.max()), 2),
                "clouds": int(lags.size),
            }
            if lags.size
            else None
        )
        out["sensor_rate_hz"] = self.robot.sensor.rate_hz
        if core is not None:
            age = core.transform_age(self.now_seconds())
            out["transform_age_s"] = None if age is None else finite_or_none(age)
            out["planner"] = getattr(core.planner, "name", type(core.planner).__name__)
            out["last_plan_ms"] = finite_or_none(core.navigator.last_replan_ms, 2)
        return out

    def _publish_status(self) -> None:
        self.status_pub.publish(String(data=json.dumps(self.status_dict())))

    def _publish_diagnostics(self) -> None:
        self.diag_pub.publish(diagnostic_array(self.status_dict(), stamp=self.now_seconds()))

    # ------------------------------------------------------------------ services
    def _try_save(self) -> str | None:
        assert self.core is not None
        try:
            return str(self.core.save_map())
        except OSError as exc:
            self.get_logger().error(f"cannot save map: {exc}")
            return None

    def _autosave(self) -> None:
        if self.core is not None and self.settings.map_path:
            self._try_save()

    def _save_map(self, _req: Any, res: Any) -> Any:
        if self.core is None:
            res.success, res.message = False, "not configured"
            return res
        try:
            path = self.core.save_map()
        except OSError as exc:
            res.success, res.message = False, f"cannot save map: {exc}"
            return res
        res.success, res.message = True, str(path)
        return res

    def _cancel(self, _req: Any, res: Any) -> Any:
        goal = self._goal
        if goal is None or status_name(goal) not in ("PENDING", "ACTIVE"):
            res.success, res.message = False, "no active goal"
            return res
        goal.cancel()
        self.cmd_pub.publish(C.command_to_twist(STOP))
        res.success, res.message = True, "goal canceled"
        return res


def start_node(*, robot: RobotProfile, context: Any = None, **node_kw: Any) -> NavNode:
    """A ``NavNode``, walked to active when its ``autostart`` parameter is true.

    Raises:
        ConfigError: configure or activate failed (the node logged why).
    """
    node = NavNode(robot=robot, context=context, **node_kw)
    if node.settings.autostart:
        for name, step in (
            ("configure", node.trigger_configure),
            ("activate", node.trigger_activate),
        ):
            if step() != SUCCESS:
                node.destroy_node()
                raise ConfigError(f"autostart: {name} failed (see the log above)")
    return node
