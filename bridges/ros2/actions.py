"""Nav2's ``navigate_to_pose`` and ``compute_path_to_pose`` actions and the
``nav_msgs/srv/GetPlan`` service, served on top of ``BridgeCore``.

Error codes: a planning failure carries its ``PlanningError.nav2_code`` (Nav2's
ComputePathToPose codes 200–208); NavigateToPose has only ``NONE`` of its own in jazzy,
and bt_navigator reports the failing node's code, so a failed navigation reports the
planning code that stopped it, or 200 (UNKNOWN) with the navigator's reason in
``error_msg``. ``number_of_recoveries`` counts replans (topo-nav's only recovery).

Goals are refused unless the node is active (as Nav2's servers do). A new
``navigate_to_pose`` goal preempts the one running (which ends ABORTED "preempted", as
Nav2's SimpleActionServer does); the same goal re-sent keeps the robot driving it.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

from topo_nav.bridges.ros2 import conversions as C
from topo_nav.planners.errors import PlanningError

if TYPE_CHECKING:
    from topo_nav.bridges.ros2.node import NavNode

UNKNOWN = 200
FEEDBACK_PERIOD_S = 0.2
DONE = ("SUCCEEDED", "ABORTED", "CANCELED", "REJECTED")


def status_name(handle: Any) -> str:
    status = handle.status
    return str(getattr(status, "name", status)).upper()


def failure_of(handle: Any) -> tuple[int, str]:
    """(Nav2 error code, message) of a goal that did not succeed."""
    result = getattr(handle, "result", None)
    error = getattr(result, "error", None)
    reason = str(getattr(result, "reason", "") or status_name(handle).lower())
    code = getattr(error, "nav2_code", None) if error is not None else None
    if code is None:
        code = getattr(result, "nav2_code", None)
    return int(code if code is not None else UNKNOWN), reason


class NavigationServers:
    """Creates the action servers (when nav2_msgs exists) and the GetPlan service."""

    def __init__(self, node: NavNode, *, callback_group: Any, with_actions: bool) -> None:
        from nav_msgs.srv import GetPlan

        self.node = node
        self.servers: list[Any] = []
        self._running: Any = None  # the navigate_to_pose goal being served
        self._service = node.create_service(
            GetPlan, "~/get_plan", self._get_plan, callback_group=callback_group
        )
        if not with_actions:
            return
        from nav2_msgs.action import ComputePathToPose, NavigateToPose
        from rclpy.action import ActionServer, CancelResponse, GoalResponse

        self._accept = GoalResponse.ACCEPT
        self._reject = GoalResponse.REJECT
        accept_cancel = CancelResponse.ACCEPT

        self.servers.append(
            ActionServer(
                node,
                NavigateToPose,
                "navigate_to_pose",
                execute_callback=self._navigate,
                goal_callback=lambda g: self._check_goal(g.pose, "navigate_to_pose"),
                cancel_callback=lambda _h: accept_cancel,
                callback_group=callback_group,
            )
        )
        self.servers.append(
            ActionServer(
                node,
                ComputePathToPose,
                "compute_path_to_pose",
                execute_callback=self._compute_path,
                goal_callback=lambda g: self._check_goal(g.goal, "compute_path_to_pose"),
                cancel_callback=lambda _h: accept_cancel,
                callback_group=callback_group,
            )
        )

    @property
    def core(self) -> Any:
        return self.node.core

    # ------------------------------------------------------------------ goals
    def _check_goal(self, pose_stamped: Any, what: str) -> Any:
        if not self.node.active or self.core is None:
            self.node.get_logger().warning(f"{what}: goal refused, the node is not active")
            return self._reject
        try:
            self.node.goal_matrix(pose_stamped, what)
        except C.MessageError:
            return self._reject
        return self._accept

    def _navigate(self, goal_handle: Any) -> Any:
        from nav2_msgs.action import NavigateToPose

        result = NavigateToPose.Result()
        core = self.core
        try:
            goal = self.node.goal_matrix(goal_handle.request.pose, "navigate_to_pose")
        except C.MessageError as exc:  # the transform went away since the goal check
            result.error_code, result.error_msg = UNKNOWN, str(exc)
            goal_handle.abort()
            return result
        handle = core.go_to(goal)
        self._running = goal_handle
        self.node.note_goal(handle)
        self.node.publish_new_plan()
        started = time.monotonic()
        while status_name(handle) not in DONE:
            if goal_handle.is_cancel_requested:
                handle.cancel()
                handle.wait(1.0)
                goal_handle.canceled()
                result.error_msg = "canceled"
                return result
            if self._running is not goal_handle or not self.node.active:
                # preempted by a newer goal (the navigator follows that one), or the node
                # was deactivated (which stopped the goal)
                if self.node.active and self.node._goal is not handle:
                    handle.cancel()
                result.error_code = UNKNOWN
                result.error_msg = "preempted" if self.node.active else "node deactivated"
                goal_handle.abort()
                return result
            goal_handle.publish_feedback(self._feedback(handle, started))
            handle.wait(FEEDBACK_PERIOD_S)
        name = status_name(handle)
        if name == "SUCCEEDED":
            goal_handle.succeed()
            return result
        result.error_code, result.error_msg = failure_of(handle)
        goal_handle.abort()
        return result

    def _feedback(self, handle: Any, started: float) -> Any:
        from nav2_msgs.action import NavigateToPose

        fb = NavigateToPose.Feedback()
        values = getattr(handle, "feedback", None)
        pose = self.core.pose
        if pose is not None:
            fb.current_pose = C.pose_stamped_from_matrix(
                pose, frame_id=self.node.global_frame, stamp=self.node.now_seconds()
            )
        fb.navigation_time = C.duration_msg(time.monotonic() - started)
        if values is not None:
            remaining = float(getattr(values, "distance_remaining", math.nan))
            eta = float(getattr(values, "eta", math.nan))
            fb.distance_remaining = remaining if math.isfinite(remaining) else 0.0
            fb.estimated_time_remaining = C.duration_msg(eta if math.isfinite(eta) else 0.0)
            fb.number_of_recoveries = int(min(getattr(values, "replans", 0), 2**15 - 1))
        return fb

    # ------------------------------------------------------------------ planning
    def _plan(self, goal_ps: Any, start_ps: Any | None, planner_id: str) -> tuple[Any, int, str]:
        """(plan or None, error code, message) for a goal (and optional start)."""
        goal = self.node.goal_matrix(goal_ps, "goal")
        start = None
        if start_ps is not None:
            start = self.node.goal_matrix(start_ps, "start")
        try:
            plan = self.core.compute_path(goal, start=start, planner_id=planner_id)
        except PlanningError as exc:
            return None, int(exc.nav2_code), str(exc)
        self.node.publish_plan(plan, stamp=self.node.now_seconds())
        return plan, 0, ""

    def _compute_path(self, goal_handle: Any) -> Any:
        from nav2_msgs.action import ComputePathToPose

        req = goal_handle.request
        result = ComputePathToPose.Result()
        t0 = time.perf_counter()
        try:
            plan, code, msg = self._plan(
                req.goal, req.start if req.use_start else None, req.planner_id
            )
        except C.MessageError as exc:
            plan, code, msg = None, ComputePathToPose.Result.GOAL_OUTSIDE_MAP, str(exc)
        result.planning_time = C.duration_msg(time.perf_counter() - t0)
        if plan is None:
            result.error_code, result.error_msg = code, msg
            goal_handle.abort()
            return result
        result.path = self.node.path_message(plan, stamp=self.node.now_seconds())
        goal_handle.succeed()
        return result

    def _get_plan(self, request: Any, response: Any) -> Any:
        if self.core is None or not self.node.active:
            response.plan.header.frame_id = self.node.global_frame
            return response
        try:
            # an empty start frame means "from where the robot is" (as move_base did)
            start = request.start if request.start.header.frame_id else None
            plan, _code, msg = self._plan(request.goal, start, "")
        except C.MessageError as exc:
            plan, msg = None, str(exc)
        if plan is None:
            self.node.get_logger().warning(f"get_plan: no plan: {msg}")
            response.plan.header.frame_id = self.node.global_frame
            return response
        response.plan = self.node.path_message(plan, stamp=self.node.now_seconds())
        return response
