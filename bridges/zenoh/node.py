"""The navigation service over Zenoh (``topo-nav zenoh``): the transport of one robot's
``NavStack``: goal API, status/pose/plan publishing and map sharing.

The node moves no robot and runs no loop over a sensor: whatever produces frames (the
simulator stand-in ``topo_nav.apps.simulated_robot``, a ROS 2 graph bridged to Zenoh)
ticks the stack and then calls ``on_tick(frame)``, which publishes what changed. Without a
frame source ``serve()`` keeps sharing the loaded map and answering queries; goals are
then refused with the reason (there is nothing to drive).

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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from topo_nav.bridges.zenoh import keys
from topo_nav.bridges.zenoh.fleet import FleetState
from topo_nav.bridges.zenoh.goal_service import GoalService
from topo_nav.bridges.zenoh.params import ZenohNodeParams
from topo_nav.bridges.zenoh.sharing import MapSharing, RateLimitedLog
from topo_nav.core.frame import Frame
from topo_nav.core.pose import yaw_of

if TYPE_CHECKING:
    import zenoh

    from topo_nav.maps import TopoMap
    from topo_nav.navigation.stack import NavStack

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
class NodeFiles:
    """Where the node saves: its map (periodically, atomically) and the fleet map (on exit)."""

    save_path: Path | None = None
    fleet_save_path: Path | None = None


class ZenohNode:
    """One robot's ``NavStack`` on an open Zenoh session (see the module docstring).

    Args:
        session: an open Zenoh session (``topo_nav.bridges.zenoh.session.open_session``).
        stack: the robot's navigation stack (``NavStack``).
        robot_id: the robot's name in the key space (``topo_nav/<robot_id>/...``).
        params: rates, fleet merge and resync settings.
        files: where to save the map and the fleet map.
        can_drive: a frame source ticks the stack (goals are accepted); False for a
            peer that only shares its map.
        source_status: extra fields for the status document from the frame source
            (the simulator's time, pose, collisions, tasks), called at every status.
    """

    def __init__(
        self,
        session: zenoh.Session,
        stack: NavStack,
        *,
        robot_id: str,
        params: ZenohNodeParams | None = None,
        files: NodeFiles | None = None,
        can_drive: bool = False,
        source_status: Callable[[], dict[str, Any]] | None = None,
    ) -> None:
        keys.robot_key(robot_id, "alive")  # refuse a bad robot id before anything
        self.session, self.stack, self.robot_id = session, stack, robot_id
        self.params = params or ZenohNodeParams()
        self.files = files or NodeFiles()
        self.mapper, self.navigator = stack.mapper, stack.navigator
        self._source_status = source_status
        fleet_params = stack.config.fleet
        self.fleet = FleetState(
            robot=robot_id, epoch=time.time_ns(), vigilance=self.params.vigilance,
            fleet_params=fleet_params,
        )  # fmt: skip
        self.sharing = MapSharing(
            session, self.fleet, resync_period=self.params.resync_period,
            snapshot_timeout=self.params.snapshot_timeout,
        )  # fmt: skip
        self._pub: dict[str, Any] = {
            leaf: session.declare_publisher(keys.robot_key(robot_id, leaf))
            for leaf in ("pose", "plan", "status")
        }
        goal_key = keys.robot_key(robot_id, "goal")
        self.goals = GoalService(
            stack=stack, frame_id=self.mapper.frame_id, can_drive=can_drive,
            fleet_frame=fleet_params.frame_id, to_own=self._own_from_fleet,
        )  # fmt: skip
        if stack.fleet_map is not None:
            stack.fleet_map.connect(self.fleet.planning_inputs, self.fleet.version)
        self._queryables: list[Any] = [
            session.declare_queryable(goal_key, self.goals.on_goal),
            session.declare_queryable(f"{goal_key}/cancel", self.goals.on_cancel),
        ]
        self._log = RateLimitedLog(log)
        self._stop = threading.Event()
        self._plan_sent: Any = None
        self._t0: float | None = None
        self._last = {"share": -math.inf, "status": -math.inf, "save": -math.inf}
        self.rss_first_minute = math.nan
        self.rss_by_minute: list[float] = []
        self.started = time.monotonic()
        self._aligner: threading.Thread | None = None
        if self.fleet.frame.estimating:
            self._aligner = threading.Thread(
                target=self._align_loop, name=f"align-{robot_id}", daemon=True
            )
            self._aligner.start()

    # ------------------------------------------------------------------ frames
    def _own_from_fleet(self) -> Any:
        t = self.fleet.frame.transform
        return None if t is None else np.linalg.inv(t)

    def align_once(self) -> bool:
        """Register this robot's map against the others' (fleet frame); True when the
        adopted transform changed. A run with nothing to register against is skipped."""
        from topo_nav.maps.align import align
        from topo_nav.maps.nodeset import NodeSet

        target = self.fleet.alignment_target()
        if target is None or len(target) == 0:
            return False
        with self.mapper.lock:
            own = NodeSet.from_topomap(self.mapper.map_, self.robot_id)
        p = self.stack.config.fleet.align
        result = align(own.positions, own.flags, target.positions, target.normals, target.flags, p)
        changed = self.fleet.offer_alignment(result)
        if changed:
            log.info("%s: fleet frame transform %s", self.robot_id, result.as_dict())
            self.sharing.publish_frame()
        elif not result.accepted:
            self._log.warning("align", f"alignment refused: {result.reason}")
        return changed

    def _align_loop(self) -> None:
        period = self.stack.config.fleet.realign_s
        while not self._stop.wait(period):
            try:
                self.align_once()
            except Exception as exc:  # a registration failure must not stop the node
                self._log.warning("align", f"registration failed: {exc}")

    # ------------------------------------------------------------------ outputs
    def _put_json(self, leaf: str, obj: dict[str, Any]) -> None:
        try:
            self._pub[leaf].put(json.dumps(obj, allow_nan=False).encode())
        except Exception as exc:  # a closed session must not stop the loop
            self._log.warning("publish", f"{leaf} not sent: {exc}")

    def _publish_pose(self, frame: Frame) -> None:
        pose = frame.pose
        x, y, z = (float(v) for v in pose[:3, 3])
        self._put_json("pose", {"x": x, "y": y, "z": z, "yaw": yaw_of(pose),
                                "stamp": frame.stamp, "frame": self.mapper.frame_id})  # fmt: skip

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
                "driven_m": round(float(res.driven_length), 3) if res is not None else None,
            }
        with self.mapper.lock:
            m: TopoMap = self.mapper.map_
            nodes, revision = len(m), m.revision
        source = self._source_status() if self._source_status is not None else {}
        return {
            "robot": self.robot_id,
            "profile": self.stack.robot.name,
            "frame": self.mapper.frame_id,
            "sim_time": source.get("sim_time"),
            "pose": source.get("pose"),
            "collided": bool(source.get("collided", False)),
            "nodes": nodes,
            "revision": revision,
            "fleet_nodes": len(self.fleet.fleet().map),
            "goal": goal,
            "tasks_reached": int(source.get("tasks_reached", 0)),
            "ros": source.get("ros"),
            "counts": dict(self.goals.counts),
            "sharing": self.sharing.status(),
            "fleet_map": self.stack.fleet_map.status() if self.stack.fleet_map else None,
            "rss_mb": round(resident_mb(), 2),
            "rss_first_minute_mb": _finite(self.rss_first_minute),
            "rss_by_sim_minute_mb": list(self.rss_by_minute),
            "uptime_s": round(time.monotonic() - self.started, 2),
        }

    # ------------------------------------------------------------------ driving
    @property
    def stopped(self) -> bool:
        return self._stop.is_set()

    def stop(self) -> None:
        self._stop.set()

    def wait(self, seconds: float) -> bool:
        """Sleep up to ``seconds`` (wall); True when ``stop()`` was called."""
        return self._stop.wait(seconds)

    def _share(self, stamp: float) -> None:
        with self.mapper.lock:
            self.sharing.publish(self.mapper.map_, stamp=stamp)

    def _save(self) -> None:
        if self.files.save_path is not None:
            with self.mapper.lock:
                self.mapper.map_.save(self.files.save_path)

    def _due(self, what: str, now: float, period: float) -> bool:
        if now - self._last[what] >= period - 1e-9:
            self._last[what] = now
            return True
        return False

    def announce(self) -> None:
        """Share a restored map at once (call before the first tick)."""
        if len(self.mapper.map_):
            self._share(0.0)

    def on_tick(self, frame: Frame) -> None:
        """Publish what the stack's last tick on ``frame`` changed; rates are kept in the
        frames' time (simulated or sensor seconds)."""
        p, now = self.params, float(frame.stamp)
        if self._t0 is None:
            self._t0 = now
        self._publish_pose(frame)
        self._publish_plan_if_new()
        if self._due("share", now, 1.0 / p.publish_hz):
            self._share(frame.stamp)
        if now - self._t0 >= 60.0 * (len(self.rss_by_minute) + 1):
            self.rss_by_minute.append(round(resident_mb(), 2))  # end of each minute
            if math.isnan(self.rss_first_minute):
                self.rss_first_minute = self.rss_by_minute[0]
        if self.stack.fleet_map is not None:
            self.stack.fleet_map.refresh(now)
        if self._due("status", now, 1.0 / p.status_hz):
            self.sharing.publish_frame()
            self._put_json("status", self.status())
        if self._due("save", now, p.save_every):
            self._save()

    def serve(self) -> None:
        """Without a frame source: share the map and publish the status on the wall
        clock until ``stop()``."""
        while not self._stop.wait(1.0 / self.params.status_hz):
            self._share(time.time())
            self.sharing.publish_frame()
            self._put_json("status", self.status())

    def finish(self, stamp: float | None = None) -> dict[str, Any]:
        """Last delta, map and fleet-map saves, last status; returns that status."""
        if stamp is not None:
            self._share(stamp)
        self._save()
        if self.files.fleet_save_path is not None:
            self.fleet.fleet().map.save(self.files.fleet_save_path)
        final = self.status()
        self._put_json("status", final)
        return final

    def close(self) -> None:
        """Undeclare everything this node declared (the session stays open)."""
        self._stop.set()
        if self._aligner is not None:
            self._aligner.join(timeout=30.0)
        self.navigator.close()
        self.sharing.close(flush=True)  # the last deltas must reach the peers
        for entity in (*self._queryables, *self._pub.values()):
            try:
                entity.undeclare()
            except Exception as exc:
                log.debug("undeclare: %s", exc)


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


__all__ = ["NodeFiles", "ZenohNode", "resident_mb"]
