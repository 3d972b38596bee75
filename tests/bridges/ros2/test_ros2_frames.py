"""REP-105 frames in the bridge core, without DDS: the simulator is the truth.

Clouds registered in the LIO frame, raw clouds in the sensor frame and FAST-LIO's own
tree (``camera_init -> body``, no base frame) all give the mapper the simulator's
points and poses; a cloud whose transform is late waits and is mapped when it comes, or
is dropped as ``no_transform``; a relocalization jump is counted; the same goal re-sent
is one goal.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pytest

from topo_nav.bridges.ros2.core import BridgeCore, euler_matrix
from topo_nav.bridges.ros2.health import DropCounter
from topo_nav.bridges.ros2.params import NodeSettings
from topo_nav.core.command import Command
from topo_nav.core.config import Config
from topo_nav.core.pose import pose_from_xyyaw
from topo_nav.sim import Simulator, load_world


def _core(**settings: Any) -> tuple[BridgeCore, Simulator, list[str]]:
    sim = Simulator(load_world("demo"), seed=0)
    lines: list[str] = []
    core = BridgeCore(
        robot=sim.profile,
        config=Config(),
        settings=NodeSettings(**settings),
        drops=DropCounter(warn=lines.append, throttle_s=0.0),
        log=lines.append,
    )
    return core, sim, lines


def _in(frame_pose: np.ndarray | None, points: np.ndarray) -> np.ndarray:
    assert frame_pose is not None
    inv = np.linalg.inv(frame_pose)
    return (points.astype(np.float64) @ inv[:3, :3].T + inv[:3, 3]).astype(np.float32)


def _observed(core: BridgeCore) -> Any:
    """The frame the mapper saw last (its sanitised copy is what it learns from)."""
    return core.stack.last_update


@pytest.mark.parametrize("cloud", ["registered", "raw"])
def test_registered_and_raw_clouds_reach_the_mapper_in_the_map_frame(cloud: str) -> None:
    map_from_odom = pose_from_xyyaw(2.0, -1.0, 0.3)
    core, sim, lines = _core(publish_odom_link=False, sensor_frame="livox_frame")
    core.on_transform("map", "odom", 0.0, map_from_odom, static=True)
    mount = sim.profile.sensor.mount_matrix()
    core.on_transform("base_link", "livox_frame", 0.0, mount, static=True)
    seen: list[Any] = []
    core.stack.mapper.subscribe(seen.append)
    for _ in range(3):
        f = sim.step(Command(linear=0.3, angular=0.1))
        core.on_transform("odom", "base_link", f.stamp, f.pose, static=False)
        pts = _in(f.sensor_pose, f.points) if cloud == "raw" else f.points
        frame_id = "livox_frame" if cloud == "raw" else "odom"
        out = core.on_cloud(pts, frame_id, f.stamp, time.monotonic())
        assert out.processed, f"cloud {cloud} not mapped: {out}, {lines}"
    pose = core.pose
    assert pose is not None
    assert np.allclose(pose, map_from_odom @ f.pose, atol=1e-9), "base pose from TF"
    placed = core.frames_of.place_cloud(frame_id, f.stamp)
    assert np.allclose(placed.base, map_from_odom @ f.pose, atol=1e-9)
    assert f.sensor_pose is not None
    assert np.allclose(placed.sensor, map_from_odom @ f.sensor_pose, atol=1e-6)
    world = (pts.astype(np.float64) @ placed.to_global[:3, :3].T) + placed.to_global[:3, 3]
    want = f.points @ map_from_odom[:3, :3].T + map_from_odom[:3, 3]
    assert np.allclose(world, want, atol=1e-4), "points not in the map frame"
    assert any("sensor mount from TF" in ln for ln in lines), lines
    assert core.drops.total == 0, core.drops.as_dict()
    cost = core.lookup_ms()
    assert cost is not None and 0.0 <= cost < float("inf"), f"lookup cost not recorded: {cost}"


def test_fastlio_tree_without_a_base_frame_uses_the_sensor_and_the_profile_mount() -> None:
    core, sim, lines = _core(odom_frame="camera_init", sensor_frame="body")
    core.on_transform("map", "camera_init", 0.0, np.eye(4), static=True)
    f = sim.step(Command(linear=0.2))
    assert f.sensor_pose is not None
    core.on_transform("camera_init", "body", f.stamp, f.sensor_pose, static=False)
    out = core.on_cloud(f.points, "camera_init", f.stamp, time.monotonic())
    assert out.processed, lines
    placed = core.frames_of.place_cloud("camera_init", f.stamp)
    assert placed.mount_source == "profile"
    assert np.allclose(placed.sensor, f.sensor_pose, atol=1e-9)
    assert np.allclose(placed.base, f.pose, atol=1e-3), "base = sensor less the mount"
    assert any("sensor mount from the robot profile" in ln for ln in lines), lines


def test_a_late_transform_holds_the_cloud_then_maps_it_or_drops_it() -> None:
    core, sim, _ = _core(transform_tolerance=0.2)
    core.on_transform("map", "odom", 0.0, np.eye(4), static=True)
    f0 = sim.step(Command())
    core.on_transform("odom", "base_link", f0.stamp, f0.pose, static=False)
    f1 = sim.step(Command(linear=0.2))
    t = time.monotonic()
    out = core.on_cloud(f1.points, "odom", f1.stamp, t)
    assert out.waiting and core.pending == 1, "a cloud newer than TF must wait"
    assert core.retry_pending(t + 0.05) == [] and core.pending == 1
    core.on_transform("odom", "base_link", f1.stamp, f1.pose, static=False)
    done = core.retry_pending(t + 0.1)
    assert len(done) == 1 and done[0].processed and core.pending == 0
    f2 = sim.step(Command(linear=0.2))
    core.on_cloud(f2.points, "odom", f2.stamp, t)
    assert core.retry_pending(t + 0.5) == [] and core.pending == 0
    assert core.drops.count("no_transform") == 1, core.drops.as_dict()
    st = core.status()
    assert st["clouds_lost_waiting"] == {"superseded": 0, "timed_out": 1}, st
    assert st["longest_wait_s"] == pytest.approx(0.1), "f1 was mapped 0.1 s after it came"


def test_a_full_queue_of_waiting_clouds_supersedes_the_oldest() -> None:
    core, sim, _ = _core(transform_tolerance=0.2)
    t = time.monotonic()
    limit = core.pending_limit
    for _ in range(limit + 2):  # no transform at all: every cloud waits
        f = sim.step(Command())
        assert core.on_cloud(f.points, "odom", f.stamp, t).waiting
    assert core.pending == limit, f"{core.pending} clouds held, limit {limit}"
    st = core.status()
    assert st["clouds_lost_waiting"] == {"superseded": 2, "timed_out": 0}, st
    assert core.drops.count("no_transform") == 2, core.drops.as_dict()


def test_clouds_reach_the_mapper_in_order_when_late_tf_catches_up() -> None:
    """A cloud placed by a fresh transform waits behind an older one still waiting
    for its late transform (the mapper refuses frames that go back in time)."""
    core, sim, _ = _core(transform_tolerance=1.0)
    core.on_transform("map", "odom", 0.0, np.eye(4), static=True)
    f0 = sim.step(Command())
    core.on_transform("odom", "base_link", f0.stamp, f0.pose, static=False)
    f1, f2 = sim.step(Command(linear=0.2)), sim.step(Command(linear=0.2))
    t = time.monotonic()
    assert core.on_cloud(f1.points, "odom", f1.stamp, t).waiting
    core.on_transform("odom", "base_link", f2.stamp, f2.pose, static=False)  # f1's TF lost
    out = core.on_cloud(f2.points, "odom", f2.stamp, t)
    assert out.waiting and core.pending == 2, "f2 must not overtake f1"
    done = core.retry_pending(t + 0.01)  # f1 now interpolates between f0 and f2's TF
    assert [o.stamp for o in done] == [f1.stamp, f2.stamp]
    assert core.frames == 2 and core.pending == 0
    assert core.stack.mapper.stats["frames_refused"] == {}, "a frame went back in time"


def test_tf_missing_entirely_drops_every_cloud_as_no_transform_and_recovers() -> None:
    core, sim, _ = _core(transform_tolerance=0.0)
    t = time.monotonic()
    for _ in range(5):
        f = sim.step(Command())
        core.on_cloud(f.points, "odom", f.stamp, t)
        core.retry_pending(t + 1.0)
    assert core.drops.count("no_transform") == 5 and core.frames == 0
    core.on_transform("map", "odom", 0.0, np.eye(4), static=True)
    f = sim.step(Command())
    core.on_transform("odom", "base_link", f.stamp, f.pose, static=False)
    assert core.on_cloud(f.points, "odom", f.stamp, t).processed, "service did not come back"


def test_a_relocalization_jump_is_counted_and_small_corrections_are_not() -> None:
    core, _, _ = _core(jump_threshold=0.5)
    assert core.on_transform("map", "odom", 1.0, np.eye(4), static=False) is None
    assert core.on_transform("map", "odom", 2.0, pose_from_xyyaw(0.1, 0, 0), static=False) is None
    jump = core.on_transform("map", "odom", 3.0, pose_from_xyyaw(1.1, 0, 0.0), static=False)
    assert jump is not None and jump.distance == pytest.approx(1.0)
    assert core.drops.count("relocalization_jump") == 1


def test_the_same_goal_re_sent_is_one_goal_and_another_goal_preempts() -> None:
    core, sim, _ = _core()
    core.on_transform("map", "odom", 0.0, np.eye(4), static=True)
    for _ in range(3):
        f = sim.step(Command())
        core.on_transform("odom", "base_link", f.stamp, f.pose, static=False)
        core.on_cloud(f.points, "odom", f.stamp, time.monotonic())
    core.step()
    goal = pose_from_xyyaw(1.5, 0.0, 0.0)
    first = core.go_to(goal)
    assert not first.done, first.result
    again = core.go_to(pose_from_xyyaw(1.52, 0.01, 0.02))  # the same goal, re-sent
    assert again is first and not first.done
    other = core.go_to(pose_from_xyyaw(1.5, 1.0, 0.0))
    assert other is not first and first.status.name == "CANCELED"


def test_odom_link_parameter_is_roll_pitch_yaw() -> None:
    m = euler_matrix((1.0, 2.0, 3.0, 0.0, 0.0, math.pi / 2))
    assert np.allclose(m @ [1.0, 0.0, 0.0, 1.0], [1.0, 3.0, 3.0, 1.0])
    r = euler_matrix((0, 0, 0, 0.3, -0.2, 0.1))[:3, :3]
    assert np.allclose(r @ r.T, np.eye(3)) and np.linalg.det(r) == pytest.approx(1.0)
