"""Faults over real DDS between processes (``ros2-sim`` -> ``ros2`` node -> this test as
a Nav2 user): each fault is injected by the simulator node's live parameters
(``topo_nav.bridges.ros2.faults``), goals are ``NavigateToPose`` in ``map``.

- 30 % of the clouds dropped: goals reached, the node reports the cloud rate (WARN);
- ``/tf`` and odometry 200 ms late: clouds wait for their transforms, goals reached;
- ``/tf`` missing: clouds dropped as ``no_transform``, one throttled warning, the node
  serves again when TF is back;
- SIGKILL mid-goal, restart with ``map_path``: the saved map is loaded at configure, the
  old goal's client gets no success, a new goal works;
- a relocalization jump of ``map -> odom`` by 1 m mid-goal: logged, counted, replanned,
  the goal reached;
- the same goal re-sent on ``goal_pose`` at 5 Hz, 10 m away behind a partition: arrives.

One simulator + node pair serves the first five (the simulator is the localizer:
``localizer_frame:=map``, the node's own static link off), in the first room of the
``partition`` world (walls only: a collision with low terrain is not what these tests
are about); another pair the re-sent goal, from the start of that world.
"""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="the ros2 extra is not installed")

from topo_nav.bridges.ros2 import interfaces

IFACES = interfaces.status()
pytestmark = [
    pytest.mark.slow,  # ROS 2 node processes and DDS
    pytest.mark.timeout(900),
    pytest.mark.skipif(not (IFACES.nav2 and IFACES.tf), reason=f"interfaces: {IFACES.reason}"),
]


from topo_nav.bridges.ros2 import qos  # noqa: E402
from topo_nav.bridges.ros2.harness import wait_until  # noqa: E402
from topo_nav.bridges.ros2.rig import GoalRun, Rig  # noqa: E402
from topo_nav.maps import TopoMap  # noqa: E402

GOAL_S = 150.0  # a 1.5-3.5 m goal takes ~10 s alone; the budget is for a loaded machine
THROTTLE_S = 5.0  # the node's log_throttle: one warning per drop reason per 5 s


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Rig]:
    r = Rig(
        tmp_path_factory.mktemp("faults"),
        world="partition",  # its first room: walls only (terrain is not what is tested)
        sim_params=("localizer_frame:=map",),
        nav_params=("publish_odom_link:=false", f"log_throttle:={THROTTLE_S}"),
    )
    try:
        r.ready()
        yield r
        assert r.nav.alive(), r.logs()
    finally:
        codes = r.close()
        print(r.logs())  # shown on failure
    assert codes[1] == 0, f"simulator exit code {codes[1]}"


def _reach(rig: Rig, run: GoalRun | None = None, lo: float = 1.5, hi: float = 3.5) -> GoalRun:
    """Send a goal lo..hi m away on the learned map (unless ``run`` is given) and wait
    for its end; fails unless it succeeded with the robot (TF) at the goal."""
    if run is None:
        run = rig.send_goal(rig.plannable_goal(lo, hi))
    reached, what = rig.finish(run, GOAL_S)
    assert reached, f"goal {run.goal}: {what} {run.error_msg()}" + rig.logs()
    return run


def _log_lines(rig: Rig, pattern: str) -> list[str]:
    return [line for line in rig.nav.text().splitlines() if re.search(pattern, line)]


def _log_times(rig: Rig, pattern: str) -> list[float]:
    """Wall-clock stamps (s) of the node's log lines matching ``pattern``."""
    out = []
    for line in _log_lines(rig, pattern):
        m = re.match(r"\[\w+\] \[(\d+\.\d+)\]", line)
        if m:
            out.append(float(m.group(1)))
    return out


def test_thirty_percent_of_clouds_dropped(rig: Rig) -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    diags = rig.client.topic("/diagnostics", DiagnosticArray, qos.COMMAND)
    before = rig.sim_status()["faults"].get("clouds_dropped", 0), rig.sim_status()["steps"]
    rig.set_sim(fault_cloud_drop=0.3)
    try:
        _reach(rig)

        def warned() -> Any:
            for _, arr in diags[-5:]:
                for st in arr.status:
                    if st.name == "topo_nav: inputs" and st.level == DiagnosticStatus.WARN:
                        return st.message
            return None

        message = wait_until(warned, 30, "an inputs WARN on /diagnostics for the cloud rate")
        assert "Hz" in message, message
        sim = rig.sim_status()
        dropped = sim["faults"]["clouds_dropped"] - before[0]
        steps = sim["steps"] - before[1]
        share = dropped / max(steps, 1)
        band = 4.0 * (0.3 * 0.7 / max(steps, 1)) ** 0.5  # 4 binomial standard deviations
        assert steps > 50 and abs(share - 0.3) < band, f"{dropped} of {steps} clouds dropped"
    finally:
        rig.set_sim(fault_cloud_drop=0.0)


def test_tf_and_odometry_200_ms_late(rig: Rig) -> None:
    lost_before = rig.drops().get("no_transform", 0)
    frames_before = rig.status()["frames"]
    rig.set_sim(fault_tf_delay=0.2)
    try:
        ages: list[float] = []
        run = rig.send_goal(rig.plannable_goal(1.5, 3.5))

        def sample() -> bool:
            age = rig.status().get("transform_age_s")
            if age is not None:
                ages.append(float(age))
            return run.done()

        wait_until(sample, GOAL_S, "the goal with late TF", poll=0.2)
        _reach(rig, run)
        assert max(ages) >= 0.2, f"the node's transform age never showed the delay: {ages}"
        frames = rig.status()["frames"] - frames_before
        lost = rig.drops().get("no_transform", 0) - lost_before
        st = rig.status()
        assert frames > 30 and lost <= 0.05 * frames, (
            f"{lost} of {frames} clouds lost ({st.get('clouds_lost_waiting')}, longest wait "
            f"{st.get('longest_wait_s')} s, last cloud {st.get('last_cloud_ms')} ms)"
        )
    finally:
        rig.set_sim(fault_tf_delay=0.0)


def test_tf_missing_drops_clouds_warns_once_and_service_comes_back(rig: Rig) -> None:
    warn = r"dropped no_transform"
    lost_before = rig.drops().get("no_transform", 0)
    off = time.time()
    rig.set_sim(fault_tf_off=True)
    try:
        wait_until(
            lambda: rig.drops().get("no_transform", 0) >= lost_before + 20,
            60, "clouds dropped as no_transform",
        )  # fmt: skip
        assert rig.nav.alive(), rig.logs()
        assert rig.status()["lifecycle"] == "active"
    finally:
        rig.set_sim(fault_tf_off=False)
        on = time.time()
    # one warning per THROTTLE_S for the whole outage, not one per cloud; none at its
    # start only when the last one (an earlier, unrelated drop) was under THROTTLE_S ago
    times = _log_times(rig, warn)
    during = [t for t in times if off <= t <= on + 1.0]
    earlier = [t for t in times if t < off]
    least = 0 if earlier and off - earlier[-1] < THROTTLE_S else 1
    most = 1 + int((on - off) / THROTTLE_S)
    assert least <= len(during) <= most, f"{len(during)} warnings in {on - off:.1f} s" + rig.logs()
    assert rig.drops()["no_transform"] - lost_before >= 20
    frames = rig.status()["frames"]
    wait_until(lambda: rig.status()["frames"] > frames + 10, 60, "clouds mapped again")
    _reach(rig)


def test_sigkill_mid_goal_then_restart_loads_the_saved_map(rig: Rig) -> None:
    goal = rig.plannable_goal(2.0, 3.5)  # (saves the map on the way: ~/save_map)
    saved = len(TopoMap.load(rig.map_path))  # the last save before the kill
    run = rig.send_goal(goal)
    wait_until(run.driving, 60, "the robot driving")
    assert rig.kill_nav() == -9
    status = run.wait(10.0)
    assert status in ("", "ABORTED"), f"the killed node's goal ended {status}"
    on_disk = len(TopoMap.load(rig.map_path))
    assert on_disk == saved, "the map file changed without a save"
    rig.restart_nav()
    loaded = _log_lines(rig, r"map loaded from .*: (\d+) nodes")
    assert loaded and loaded[-1].endswith(f": {on_disk} nodes"), rig.logs()
    wait_until(lambda: rig.status().get("map_loaded") is True, 30, "map_loaded in the status")
    assert rig.status()["nodes"] >= on_disk * 0.8, "the loaded map went missing"
    _reach(rig)


# the last on this pair: the map learned before the jump is 1 m off in the new map frame
# (in the simulator the jump moves the map, not the robot), goals after it may meet
# ghosts of the walls
def test_relocalization_jump_of_one_metre_mid_goal(rig: Rig) -> None:
    jumps_before = rig.drops().get("relocalization_jump", 0)
    # 1.5 m clear of the walls: after the jump the goal is 1 m elsewhere in the world
    run = rig.send_goal(rig.plannable_goal(2.0, 3.5, clearance=1.5))
    wait_until(run.driving, 60, "the robot driving")
    rig.set_sim(localizer_offset=[1.0, 0.0, 0.0])
    try:
        _reach(rig, run)
        lines = _log_lines(rig, r"relocalization: map -> odom jumped 1\.00 m .*replanning")
        assert lines, "the jump was not logged" + rig.logs()
        assert rig.drops().get("relocalization_jump", 0) == jumps_before + 1
        jump = rig.status()["jumps"][-1]
        assert abs(jump["distance"] - 1.0) < 0.01, jump
    finally:
        rig.set_sim(localizer_offset=[0.0, 0.0, 0.0])  # jumps back (logged again)
    wait_until(
        lambda: rig.drops().get("relocalization_jump", 0) == jumps_before + 2, 20, "the jump back"
    )
    assert rig.nav.alive(), rig.logs()


# ----------------------------------------------------------------------------- partition
@pytest.fixture(scope="module")
def partition(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Rig]:
    r = Rig(tmp_path_factory.mktemp("partition"), world="partition")
    try:
        r.ready()
        yield r
    finally:
        codes = r.close()
        print(r.logs())
    assert codes == (0, 0), f"exit codes {codes}"


def test_the_same_goal_resent_at_5_hz_arrives_behind_a_partition(partition: Rig) -> None:
    """The issue's case: a client re-sends its goal several times a second while no
    plan reaches it yet (10 m away, behind a partition the LiDAR cannot see over)."""
    rig = partition
    goal = np.array([10.0, 0.0])
    start = rig.robot_xy()
    assert start is not None and np.linalg.norm(start - goal) > 9.5
    rig.resend_until_there(goal, 240.0)  # at 5 Hz
    assert rig.drops().get("goal_resent", 0) > 10, rig.drops()
    assert len(_log_lines(rig, r"goal_pose \(10\.00, 0\.00\)")) == 1, "the goal was restarted"
