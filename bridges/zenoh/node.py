"""The navigation service over Zenoh (``topo-nav zenoh``): mapper, navigator, goal API,
status/pose/plan publishing and map sharing for one robot.

With a simulator (``--sim``) the node runs the closed loop in-process — scan, map,
navigate, drive — at ``params.rate`` simulated seconds per wall second. Without one it
is a map-sharing peer serving its loaded map (goals are refused with the reason: there
is no sensor stream in the Zenoh key space).

Key space (docs/ZENOH.md): ``topo_nav/<robot>/pose``, ``plan``, ``status`` (JSON puts),
``goal`` and ``goal/cancel`` (JSON queryables), plus what ``MapSharing`` declares.
"""

from __future__ import annotations

import json
import logging
import math
import os
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from topo_nav.bridges.zenoh import keys
from topo_nav.bridges.zenoh.fleet import FleetState
from topo_nav.bridges.zenoh.goal_service import GoalService
from topo_nav.bridges.zenoh.params import ZenohNodeParams
from topo_nav.bridges.zenoh.sharing import MapSharing, RateLimitedLog
from topo_nav.command import STOP, Command
from topo_nav.config import Config
from topo_nav.robots import RobotProfile

if TYPE_CHECKING:
    import zenoh

    from topo_nav.maps import TopoMap
    from topo_nav.nav_goal import GoalHandle
    from topo_nav.sim.world import World

log = logging.getLogger("topo_nav.zenoh")


def resident_mb() -> float:
    """Resident set size of this process (MiB), from /proc (NaN where unavailable)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as fh:
            pages = int(fh.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        return math.nan


@dataclass(frozen=True)
class NodeSetup:
    """What one node runs: robot id and profile, run config, optional world and map files."""

    robot_id: str
    profile: RobotProfile
    config: Config
    world: World | None = None
    start: tuple[float, float, float] | None = None
    map_path: Path | None = None
    save_path: Path | None = None
    fleet_save_path: Path | None = None
    seed: int = 0
    tasks: bool = False
    params: ZenohNodeParams = field(default_factory=ZenohNodeParams)


class ZenohNode:
    """One robot's navigation service on an open Zenoh session (see module docstring)."""

    def __init__(self, session: zenoh.Session, setup: NodeSetup) -> None:
        from topo_nav.local import wants_local_layer
        from topo_nav.mapping import GlobalMapper
        from topo_nav.maps import TopoMap
        from topo_nav.navigator import Navigator, embodiment_of
        from topo_nav.planners import get_planner

        keys.robot_key(setup.robot_id, "alive")  # refuse a bad robot id before anything
        self.setup, self.params, self.session = setup, setup.params, session
        self.robot_id, profile, cfg = setup.robot_id, setup.profile, setup.config
        loaded = TopoMap.load(setup.map_path) if setup.map_path is not None else None
        self.mapper = GlobalMapper(
            robot=profile, config=cfg, seed=setup.seed, robot_id=self.robot_id, map_=loaded
        )
        self.local: Any = None
        if wants_local_layer(profile, cfg) and setup.world is not None:
            from topo_nav.local import LocalMapper

            self.local = LocalMapper(
                robot=profile, config=cfg, seed=setup.seed, robot_id=self.robot_id
            )
        emb = embodiment_of(profile)
        self.navigator = Navigator(
            mapper=self.mapper, robot=profile, params=cfg.navigator,
            planner=get_planner(None, cfg.planner, embodiment=emb), local=self.local,
        )  # fmt: skip
        self.sim: Any = None
        if setup.world is not None:
            from topo_nav.sim.simulator import Simulator

            world = setup.world
            if setup.start is not None:
                world = replace(world, robot=replace(world.robot, start=setup.start))
            self.sim = Simulator(world, profile=profile, seed=setup.seed, robot_id=self.robot_id)
        self.fleet = FleetState(
            robot=self.robot_id, epoch=time.time_ns(), vigilance=self.params.vigilance
        )
        self.sharing = MapSharing(
            session, self.fleet, resync_period=self.params.resync_period,
            snapshot_timeout=self.params.snapshot_timeout,
        )  # fmt: skip
        self._pub: dict[str, Any] = {
            leaf: session.declare_publisher(keys.robot_key(self.robot_id, leaf))
            for leaf in ("pose", "plan", "status")
        }
        goal_key = keys.robot_key(self.robot_id, "goal")
        self.goals = GoalService(
            navigator=self.navigator, frame_id=self.mapper.frame_id, can_drive=self.sim is not None
        )
        self._queryables: list[Any] = [
            session.declare_queryable(goal_key, self.goals.on_goal),
            session.declare_queryable(f"{goal_key}/cancel", self.goals.on_cancel),
        ]
        self._log = RateLimitedLog(log)
        self._stop = threading.Event()
        self._plan_sent: Any = None
        self._task = 0
        self._task_handle: GoalHandle | None = None
        self._task_wait_until = -math.inf
        self.tasks_reached = 0
        self.rss_first_minute = math.nan
        self.rss_by_minute: list[float] = []
        self.started = time.monotonic()

    # ------------------------------------------------------------------ outputs
    def _put_json(self, leaf: str, obj: dict[str, Any]) -> None:
        try:
            self._pub[leaf].put(json.dumps(obj, allow_nan=False).encode())
        except Exception as exc:  # a closed session must not stop the loop
            self._log.warning("publish", f"{leaf} not sent: {exc}")

    def _publish_pose(self, pose: np.ndarray, stamp: float) -> None:
        yaw = math.atan2(pose[1, 0], pose[0, 0])
        x, y, z = (float(v) for v in pose[:3, 3])
        self._put_json("pose", {"x": x, "y": y, "z": z, "yaw": yaw, "stamp": stamp,
                                "frame": self.mapper.frame_id})  # fmt: skip

    def _publish_plan_if_new(self) -> None:
        plan = self.navigator.plan
        if plan is None or plan is self._plan_sent:
            return
        gid = self.goals.id_of(self.navigator.goal)
        if gid is None:
            return  # go_to returned but its id is not registered yet: next frame
        self._plan_sent = plan
        doc = plan.to_dict() | {"goal_id": gid, "frame": self.mapper.frame_id}
        self._put_json("plan", json.loads(json.dumps(doc, default=float)))

    def status(self) -> dict[str, Any]:
        """The JSON status document (also put on ``topo_nav/<robot>/status``)."""
        handle = self.navigator.goal
        goal: dict[str, Any] | None = None
        if handle is not None:
            fb, res = handle.feedback, handle.result
            gid = self.goals.id_of(handle)
            goal = {
                "id": gid,
                "status": handle.status.value,
                "reason": res.reason if res is not None else "",
                "distance_remaining": _finite(fb.distance_remaining),
                "eta": _finite(fb.eta),
                "replans": int(fb.replans),
            }
        with self.mapper.lock:
            m: TopoMap = self.mapper.map_
            nodes, revision = len(m), m.revision
        sim = self.sim
        return {
            "robot": self.robot_id,
            "profile": self.setup.profile.name,
            "frame": self.mapper.frame_id,
            "sim_time": round(float(sim.time), 3) if sim is not None else None,
            "pose": list(sim.xy_yaw) if sim is not None else None,
            "collided": bool(sim.collided) if sim is not None else False,
            "nodes": nodes,
            "revision": revision,
            "fleet_nodes": len(self.fleet.fleet().map),
            "goal": goal,
            "tasks_reached": self.tasks_reached,
            "counts": dict(self.goals.counts),
            "sharing": self.sharing.status(),
            "rss_mb": round(resident_mb(), 2),
            "rss_first_minute_mb": _finite(self.rss_first_minute),
            "rss_by_sim_minute_mb": list(self.rss_by_minute),
            "uptime_s": round(time.monotonic() - self.started, 2),
        }

    # ------------------------------------------------------------------ loop
    def stop(self) -> None:
        self._stop.set()

    def _share(self, stamp: float) -> None:
        with self.mapper.lock:
            self.sharing.publish(self.mapper.map_, stamp=stamp)

    def _save(self) -> None:
        if self.setup.save_path is not None:
            with self.mapper.lock:
                self.mapper.map_.save(self.setup.save_path)

    def _run_tasks(self, now: float) -> None:
        """Drive the world's tasks in a loop, pausing while an external goal runs."""
        from topo_nav.nav_goal import GoalStatus

        tasks = self.sim.world.tasks
        ext = self.goals.external
        if not tasks or (ext is not None and not ext.done):
            return
        h = self._task_handle
        if h is not None and h.done:
            if h.status is GoalStatus.SUCCEEDED:
                self.sim.goal_reached(self._task)
                self.tasks_reached += 1
            else:
                self._task_wait_until = now + self.params.task_retry
            self._task = (self._task + 1) % len(tasks)
            self._task_handle = h = None
        if h is None and now >= self._task_wait_until:
            self._task_handle = self.navigator.go_to(tasks[self._task].goal)
            self.goals.remember(self._task_handle)

    def run(self) -> dict[str, Any]:
        """Run until ``stop()`` or ``params.duration``; returns the final status."""
        p = self.params
        if len(self.mapper.map_):
            self._share(0.0)  # a restored map is announced at once
        if self.sim is None:
            while not self._stop.wait(1.0 / p.status_hz):
                self._share(time.time())
                self._put_json("status", self.status())
            return self._finish()
        sim, cmd = self.sim, STOP
        t0, wall0 = float(sim.time), time.monotonic()
        last_pub = last_status = last_save = -math.inf
        while not self._stop.is_set():
            now = float(sim.time)
            if p.duration is not None and now - t0 >= p.duration - 1e-9:
                break
            frame = sim.step(cmd)
            self.mapper.process(frame)
            pitch = None
            if self.local is not None:
                lu = self.local.process(frame)
                pitch = lu.pitch_command if lu is not None else None
            if self.setup.tasks:
                self._run_tasks(frame.stamp)
            cmd = self.navigator.step(frame.pose, frame.stamp)
            if pitch is not None:
                cmd = Command(cmd.linear, cmd.angular, pitch)
            self._publish_pose(frame.pose, frame.stamp)
            self._publish_plan_if_new()
            now = float(sim.time)
            if now - last_pub >= 1.0 / p.publish_hz - 1e-9:
                self._share(frame.stamp)
                last_pub = now
            if now - t0 >= 60.0 * (len(self.rss_by_minute) + 1):
                self.rss_by_minute.append(round(resident_mb(), 2))  # end of each sim minute
                if math.isnan(self.rss_first_minute):
                    self.rss_first_minute = self.rss_by_minute[0]
            if now - last_status >= 1.0 / p.status_hz - 1e-9:
                self._put_json("status", self.status())
                last_status = now
            if now - last_save >= p.save_every:
                self._save()
                last_save = now
            if p.rate > 0.0:
                ahead = (now - t0) / p.rate - (time.monotonic() - wall0)
                if ahead > 0.0:
                    self._stop.wait(ahead)
        return self._finish()

    def _finish(self) -> dict[str, Any]:
        if self.sim is not None:
            self._share(float(self.sim.time))
        self._save()
        if self.setup.fleet_save_path is not None:
            self.fleet.fleet().map.save(self.setup.fleet_save_path)
        final = self.status()
        self._put_json("status", final)
        return final

    def close(self) -> None:
        """Undeclare everything this node declared (the session stays open)."""
        self.navigator.close()
        self.sharing.close(flush=True)  # the last deltas must reach the peers
        for entity in (*self._queryables, *self._pub.values()):
            try:
                entity.undeclare()
            except Exception as exc:
                log.debug("undeclare: %s", exc)


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


__all__ = ["NodeSetup", "ZenohNode", "resident_mb"]
