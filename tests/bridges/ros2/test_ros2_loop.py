"""The whole loop over real DDS between processes on loopback:
``ros2-sim`` process → ``ros2`` node process → this test as the client.

Crawler: the node maps the simulated room, a ``goal_pose`` yields a plan and the robot
drives toward the goal; Nav2's ``navigate_to_pose`` (feedback, success) and
``compute_path_to_pose`` (path, error codes) work; ``~/get_plan``, ``~/save_map`` and
``~/cancel_goal`` work; malformed clouds, NaN poses, unknown frames and NaN goals are
counted and do not stop the node; malformed TF (non-unit quaternion, NaN, a frame
cycle) is refused with its reason and counted. DIABLO: the gaze pitch arrives as MotionCtrl
(pitch-control mode first, then set-points) and the simulated body follows it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="the ros2 extra is not installed")

from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Path as PathMsg
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from topo_nav.bridges.ros2 import conversions as C
from topo_nav.bridges.ros2 import interfaces, qos
from topo_nav.bridges.ros2.harness import Client, cpu_hogs, wait_until
from topo_nav.bridges.ros2.rig import Rig, bad_transforms
from topo_nav.core.pose import pose_from_xyyaw

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]  # ROS 2 node processes and DDS
IFACES = interfaces.status()
FRAME = "map"


@pytest.fixture(scope="module", autouse=True)
def two_cpu_hogs() -> Iterator[None]:
    """Two busy-looping processes during the whole module, on a 2-core machine: the
    loop must still reach its goals (it timed out under load before)."""
    with cpu_hogs(2):
        yield


def _json(client: Client, topic: str) -> dict[str, Any]:
    msg = client.last(topic)
    return json.loads(msg.data) if msg is not None else {}


@contextmanager
def _loop(tmp_path: Path, world: str, robot: str) -> Iterator[Rig]:
    rig = Rig(tmp_path, world=world, robot=robot, nav_params=("markers_period:=0.5",))
    client = rig.client
    try:
        client.topic("plan", PathMsg, qos.LATCHED)
        client.topic("topo_map/markers", MarkerArray, qos.LATCHED)
        client.topic("cmd_vel", Twist, qos.COMMAND)
        rig.ready()
        yield rig
        assert rig.nav.alive(), rig.logs()
    finally:
        codes = rig.close()
        print(rig.logs())  # shown on failure
        assert codes == (0, 0), f"exit codes {codes}{rig.logs()}"


def _goal(x: float, y: float, frame: str = FRAME) -> PoseStamped:
    return C.pose_stamped_from_matrix(pose_from_xyyaw(x, y, 0.0), frame_id=frame, stamp=0.0)


def _sim_xy(rig: Rig) -> np.ndarray:
    st = wait_until(rig.sim_status, 20, "the simulator's status")
    return np.asarray(st["pose"][:2])


def _send_garbage(client: Client) -> None:
    from tf2_msgs.msg import TFMessage

    cloud_pub = client.node.create_publisher(PointCloud2, "cloud_registered", qos.SENSOR)
    tf_pub = client.node.create_publisher(TFMessage, "/tf", qos.TF)
    wait_until(lambda: cloud_pub.get_subscription_count() > 0, 10, "cloud subscriber")
    truncated = C.points_to_cloud(np.ones((50, 3), np.float32), frame_id="odom", stamp=1.0)
    truncated.data = truncated.data[:-7]
    step = C.points_to_cloud(np.ones((50, 3), np.float32), frame_id="odom", stamp=1.0)
    step.point_step = 12
    other = C.points_to_cloud(np.ones((50, 3), np.float32), frame_id="elsewhere", stamp=1.0)
    want = ("bad_cloud", "no_transform", "bad_transform", "tf_cycle")

    def counted() -> bool:  # best effort: resend until the node has seen each kind
        for msg in (truncated, step, other):
            cloud_pub.publish(msg)
        tf_pub.publish(bad_transforms())
        return all(k in _drops(client) for k in want)

    wait_until(counted, 30, f"drops {want}", poll=0.3)


def _drops(client: Client) -> dict[str, int]:
    return dict(_json(client, "topo_nav/status").get("drops", {}))


def test_crawler_loop_goal_plan_motion_actions_services_and_bad_input(tmp_path: Path) -> None:
    with _loop(tmp_path, "demo", "crawler") as rig:
        client = rig.client
        # --- malformed input is counted and dropped, the node keeps serving
        _send_garbage(client)
        goal_pub = client.node.create_publisher(PoseStamped, "goal_pose", qos.COMMAND)
        wait_until(lambda: goal_pub.get_subscription_count() > 0, 10, "goal_pose subscriber")
        bad_goal = _goal(1.0, 0.0)
        bad_goal.pose.orientation.w = math.nan

        def bad_goals_counted() -> bool:
            # the status is published periodically: resend until one has seen both goals
            # (the first ones may go out before the node's reader has matched the writer)
            goal_pub.publish(bad_goal)
            goal_pub.publish(_goal(1.0, 0.0, frame="nowhere"))
            d = _drops(client)
            return "bad_goal" in d and "goal_no_transform" in d

        wait_until(
            bad_goals_counted,
            20,
            "the NaN goal and the goal in the unknown frame 'nowhere' to be counted",
            poll=0.3,
        )

        # --- goals are picked on the learned map (saved through ~/save_map) and checked
        # with ~/get_plan first, so the test does not depend on how far the learner has
        # seen nor on which nodes it has connected yet
        # (a node well inside the seen area: the map's rim is still being learned and
        # pruned, and a goal cut off from the robot is planned to a sub-goal first)
        here = _sim_xy(rig)
        goal = rig.plannable_goal(1.5, 5.0)

        # --- goal_pose: a plan to the goal, and the robot moves toward it
        n_plans = len(client.messages["plan"])
        goal_pub.publish(_goal(*goal))

        def to_goal() -> Any:
            # a sub-goal plan (the map changed since ~/get_plan) is replaced by the plan
            # to the goal once the learner reconnects it: wait for that one
            for _, msg in client.messages["plan"][n_plans:]:
                if np.linalg.norm(C.path_to_matrices(msg)[-1][:2, 3] - goal) < 1e-3:
                    return msg
            return None

        try:
            plan = wait_until(to_goal, 30, f"a plan for goal_pose {goal}")
        except AssertionError as exc:  # say what did arrive
            ends = [C.path_to_matrices(m)[-1][:2, 3].round(3).tolist() for _, m in
                    client.messages["plan"][n_plans:]]  # fmt: skip
            state = _json(client, "topo_nav/status").get("goal")
            raise AssertionError(f"{exc}; plans ending at {ends}; node goal {state}") from None
        assert plan.header.frame_id == FRAME and len(plan.poses) >= 2
        d0 = np.linalg.norm(here - goal)
        wait_until(
            lambda: np.linalg.norm(_sim_xy(rig) - goal) < d0 - 0.4,
            120,  # ≈ 9 s alone; a loaded CI machine starves the three processes
            f"the robot to approach the goal {goal} from {here}",
        )
        lag = _json(client, "topo_nav/status").get("cloud_lag_ms") or {}
        assert lag.get("clouds", 0) > 0 and lag["median"] <= lag["p90"] <= lag["max"], (
            f"~/status cloud_lag_ms (a mapped cloud's age) missing or inconsistent: {lag}"
        )
        res = client.call(Trigger, "topo_nav/cancel_goal", Trigger.Request())
        if res.success:  # else the goal was reached already: nothing to cancel
            assert res.message == "goal canceled"
        wait_until(lambda: client.last("cmd_vel").linear.x == 0.0, 10, "a stop on cmd_vel")
        again = client.call(Trigger, "topo_nav/cancel_goal", Trigger.Request())
        assert not again.success and again.message == "no active goal"

        # --- markers
        markers = wait_until(lambda: client.last("topo_map/markers"), 10, "map markers")
        nodes = [m for m in markers.markers if m.ns == "topo_nav/nodes"]
        assert nodes and len(nodes[0].points) > 20

        if IFACES.nav2:
            near = rig.plannable_goal(0.5, 10.0, nearest=True)
            _nav2_actions(client, near)
        m = rig.saved_map()
        m.check()
        assert len(m) > 20 and rig.map_path.is_file()


def _nav2_actions(client: Client, near: np.ndarray) -> None:
    from nav2_msgs.action import ComputePathToPose, NavigateToPose
    from rclpy.action import ActionClient

    cp = ActionClient(client.node, ComputePathToPose, "compute_path_to_pose")
    wait_until(lambda: cp.wait_for_server(timeout_sec=0.1), 20, "compute_path_to_pose server")
    ok = _action(client, cp, ComputePathToPose.Goal(goal=_goal(*near)))
    assert ok.status == 4 and ok.result.error_code == 0  # STATUS_SUCCEEDED
    assert len(ok.result.path.poses) >= 2
    assert C.stamp_seconds(ok.result.planning_time) < 2.0
    bad = _action(client, cp, ComputePathToPose.Goal(goal=_goal(*near), planner_id="nope"))
    assert bad.status == 6 and bad.result.error_code == ComputePathToPose.Result.INVALID_PLANNER

    nav = ActionClient(client.node, NavigateToPose, "navigate_to_pose")
    wait_until(lambda: nav.wait_for_server(timeout_sec=0.1), 20, "navigate_to_pose server")
    # a goal on the map: accepted, feedback while driving, then canceled by the client
    feedback: list[Any] = []
    sent = client.in_executor(
        lambda: nav.send_goal_async(NavigateToPose.Goal(pose=_goal(*near)), feedback.append)
    )
    wait_until(sent.done, 10, "goal acceptance")
    handle = sent.result()
    assert handle.accepted
    result = client.in_executor(handle.get_result_async)

    # feedback before the first plan carries no distance (0.0): wait for one along a plan
    def planned() -> list[Any]:
        return [f.feedback for f in feedback if f.feedback.distance_remaining > 0.0]

    wait_until(lambda: planned() or result.done(), 30, "navigate_to_pose feedback with a plan")
    if not result.done():
        fb = planned()[-1]
        assert fb.current_pose.header.frame_id == FRAME
        assert C.stamp_seconds(fb.navigation_time) > 0.0
        client.in_executor(handle.cancel_goal_async)
        wait_until(result.done, 20, "the canceled result")
        assert result.result().status == 5, result.result()  # STATUS_CANCELED
    else:  # reached within one feedback period
        assert result.result().status == 4, result.result().result.error_msg
    # a goal far off the map: aborted with Nav2's GOAL_OUTSIDE_MAP code and the reason
    off = _action(client, nav, NavigateToPose.Goal(pose=_goal(100.0, 100.0)))
    assert off.status == 6 and off.result.error_code == 204, off.result
    assert "off the map" in off.result.error_msg
    nan_goal = _goal(0.0, 0.0)
    nan_goal.pose.position.x = math.nan
    rejected = client.in_executor(lambda: nav.send_goal_async(NavigateToPose.Goal(pose=nan_goal)))
    wait_until(rejected.done, 10, "the NaN goal to be answered")
    assert not rejected.result().accepted


def _action(
    harness: Any, action: Any, goal: Any, feedback: Any = None, timeout: float = 30.0
) -> Any:
    sent = harness.in_executor(lambda: action.send_goal_async(goal, feedback_callback=feedback))
    wait_until(sent.done, 10, "goal acceptance")
    handle = sent.result()
    assert handle.accepted
    fut = harness.in_executor(handle.get_result_async)
    wait_until(fut.done, timeout, "the action result")
    return fut.result()


@pytest.mark.skipif(not IFACES.motion, reason=f"topics-only: {IFACES.reason}")
def test_diablo_gaze_arrives_as_motion_ctrl(tmp_path: Path) -> None:
    from motion_msgs.msg import MotionCtrl

    with _loop(tmp_path, "attention-tiles", "diablo") as rig:
        client = rig.client
        log = client.topic("diablo/MotionCmd", MotionCtrl, qos.COMMAND)
        goal_pub = client.node.create_publisher(PoseStamped, "goal_pose", qos.COMMAND)
        wait_until(lambda: goal_pub.get_subscription_count() > 0, 10, "goal_pose subscriber")
        goal_pub.publish(_goal(3.0, 0.0))  # along the protrusions
        wait_until(lambda: any(not m.mode_mark for _, m in log), 60, "a MotionCtrl pitch")
        first_value = next(i for i, (_, m) in enumerate(log) if not m.mode_mark)
        # DIABLO's controller needs the pitch-control mode before the set-points; the
        # first message may have gone out before this subscription matched, so the mode
        # is checked on the node's side through the sim, which refuses pitch without it
        sim_status = wait_until(rig.sim_status, 20, "the sim's status")
        assert "pitch_without_mode" not in sim_status["drops"]
        pitch = log[first_value][1].value.pitch
        assert math.isfinite(pitch) and abs(pitch) <= math.radians(25)
        # the set-point is the local layer's gaze command (scale 1: radians)
        wait_until(
            lambda: (
                _json(client, "topo_nav/status").get("pitch_command")
                == client.last("diablo/MotionCmd").value.pitch
            ),
            10,
            "MotionCtrl to carry the node's gaze pitch command",
        )

        def follows() -> bool:
            commanded = client.last("diablo/MotionCmd").value.pitch
            sim_pitch = rig.sim_status().get("pitch")
            return sim_pitch is not None and abs(sim_pitch - commanded) < 1e-3

        wait_until(follows, 20, "the simulated body to follow the MotionCtrl pitch")
