"""``FleetMapProvider``: the navigator's map with ``fleet.plan_on: fleet`` — this robot's
map merged with the other robots' replicas, in this robot's own frame.

The navigator, the pose, the goals and the local layer all stay in the robot's frame;
the other robots' nodes are moved into it (own <- robot = (fleet <- own)⁻¹ · (fleet <-
robot), from the bridge's ``FleetState.planning_inputs``) and fused with the robot's
own nodes (``maps.merge`` with ``prefer``: a place this robot holds keeps its node id,
so a plan's ids survive every re-merge; another robot's place keeps its stable key).

What is carried from another robot and what is re-judged with *this* robot's profile:

- carried: positions, normals (the other robot's surface estimate), wins, stamps, the
  underside verdict inside TRAVERSABLE (it needs that robot's sensor position);
- re-judged: TRAVERSABLE also requires this robot's slope limit (a node the other
  robot could climb and this one cannot is not traversable; the converse cannot be
  undone, the flag does not say why it was cleared), the TRA bit of every edge (the
  step height against this robot's ``max_step_height``), CONTOUR (the sub-goal
  frontier of the fused graph); the planner then applies this robot's clearance.
- this robot's own view wins: a fused place with a node of this robot takes that
  node's position, normal and flags (what it sees now), never the other robots'.

Deletions: a robot's deletions remove its nodes from its replica, hence from here, and
every robot's deletion records (this one's own included) drop the *other* robots'
older nodes within the vigilance (``maps.merge``); a place this robot still holds stays
(its own mapper deletes it when it sees it gone).

No peers, or this robot not aligned yet: ``map_`` is the own map itself (nothing is
copied). Otherwise the fused map is recomputed at most every ``refresh_s`` of the
frames' time on own updates, and by ``refresh()`` when the peers changed (the bridge
calls it); a goal is planned on a fusion of the peers and frames as they are when it
comes (``catch_up``, which the bridge calls first). The first fusion creates the fused
``TopoMap``; every later one edits that same object into the new result
(``maps.sync.sync_map``: nodes added, moved, removed and changed by id, in one
revision), so the planner patches its graph from the change set instead of rebuilding
it; each is announced with what it added, changed and deleted.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from topo_nav.core.events import MapUpdate
from topo_nav.core.params.fleet import FleetParams
from topo_nav.core.robots import RobotProfile
from topo_nav.maps import TopoMap
from topo_nav.maps import geometry as G
from topo_nav.maps import state as S
from topo_nav.maps.merge import merge, move_slots
from topo_nav.maps.nodeset import NodeSet
from topo_nav.maps.sync import MapChanges, sync_map

log = logging.getLogger(__name__)

#: (peer parts, own <- robot transforms) and a version that changes when they do
PeerInputs = Callable[[], tuple[list[NodeSet], dict[str, NDArray[np.float64]]]]


def rejudge(
    m: TopoMap,
    own_rows: NDArray[np.bool_],
    robot: RobotProfile,
    *,
    cos_nor: float,
    contour_gap: float,
) -> None:
    """Re-judge the fused map ``m`` with ``robot``'s profile in place (see the module
    docstring): ``own_rows`` (N,) marks the live rows holding a node of this robot."""
    st = m.state
    live = m.live_slots()
    other = live[~own_rows]
    steep = np.abs(st.nor[other, 2]) < math.cos(robot.max_slope)
    st.flags[other[steep]] &= np.uint8(~S.TRAVERSABLE & 0xFF)
    G.update_topology_edges(st, live, cos_nor, float(robot.max_step_height))
    G.update_contour(st, live, contour_gap)


class FleetMapProvider:
    """A ``MapProvider`` over the fused own + peers map (see the module docstring).

    Args:
        own: this robot's mapper (``GlobalMapper``: ``map_``, ``lock``, ``subscribe``).
        robot_id: this robot's id (its members keep their node ids).
        robot: this robot's profile (re-judging).
        params: the fleet parameters (``refresh_s``).
        cos_nor, contour_gap: the mapper's NOR threshold and contour gap (rad).
    """

    def __init__(
        self,
        *,
        own: Any,
        robot_id: str,
        robot: RobotProfile,
        params: FleetParams,
        cos_nor: float,
        contour_gap: float,
    ) -> None:
        self.own = own
        self.robot_id = robot_id
        self.robot = robot
        self.params = params
        self.cos_nor, self.contour_gap = cos_nor, contour_gap
        self.lock = own.lock
        self._subs: list[Callable[[Any], None]] = []
        self._subs_lock = threading.Lock()
        self._inputs: PeerInputs | None = None
        self._version: Callable[[], Any] | None = None
        self._built_version: Any = None
        self._fused: TopoMap | None = None
        self._changes: MapChanges | None = None  # of the last in-place fusion
        self._last_build = -math.inf
        self._stamp = 0.0
        self.rebuilds = 0
        self.last_build_ms = math.nan
        self.peer_nodes = 0
        own.subscribe(self._on_own_update)

    # ------------------------------------------------------------------ MapProvider
    @property
    def map_(self) -> TopoMap:
        fused = self._fused
        return fused if fused is not None else self.own.map_

    @property
    def frame_id(self) -> str:
        return str(getattr(self.own, "frame_id", self.own.map_.frame_id))

    def subscribe(self, callback: Callable[[Any], None]) -> Callable[[], None]:
        with self._subs_lock:
            self._subs.append(callback)

        def unsubscribe() -> None:
            with self._subs_lock:
                if callback in self._subs:
                    self._subs.remove(callback)

        return unsubscribe

    def _emit(self, update: Any) -> None:
        with self._subs_lock:
            subs = list(self._subs)
        for cb in subs:
            try:
                cb(update)
            except Exception:  # one bad subscriber must not stop the others
                log.exception("fleet map subscriber failed")

    # ------------------------------------------------------------------ peers
    def connect(self, inputs: PeerInputs, version: Callable[[], Any]) -> None:
        """Attach the peers' parts (the bridge's ``FleetState``)."""
        self._inputs, self._version = inputs, version

    def refresh(self, stamp: float | None = None, *, force: bool = False) -> bool:
        """Rebuild when the peers changed (or ``force``); True when a new map was made."""
        if self._inputs is None or self._version is None:
            return False
        with self.lock:
            if stamp is not None:
                self._stamp = float(stamp)
            if not force and (
                self._version() == self._built_version
                or self._stamp - self._last_build < self.params.refresh_s
            ):
                return False
            changed = self._rebuild()
        if changed:
            self._announce()
        return changed

    @property
    def current(self) -> bool:
        """Whether the fused map is built from the peers' parts and frames as they are now
        (also when no peers are connected: the own map is then the map)."""
        return self._version is None or self._version() == self._built_version

    def catch_up(self) -> bool:
        """Fuse now when the peers or the frames changed since the last fusion, however
        recent it was; True when a new map was made.

        Why: ``refresh_s`` paces re-merges on the frames' clock, so a goal that comes
        right after a new alignment (or a peer's delta) would be planned on the fused
        map of the previous transform, or on the own map alone before the first
        fusion: a goal in a room only the others have seen then looks unknown and the
        robot explores instead of planning on the fleet map. The bridge calls this
        before it plans a goal."""
        if self.current:
            return False
        return self.refresh(force=True)

    def _announce(self) -> None:
        m = self.map_
        ch = self._changes
        none = np.zeros(0, np.int64)
        self._emit(
            MapUpdate(
                revision=m.revision,
                stamp=self._stamp,
                n_nodes=len(m),
                # a new map object: every node counts as added
                added=m.ids if ch is None else ch.added,
                deleted=none if ch is None else ch.removed,
                changed=none if ch is None else ch.changed,
                free_area=None,
            )
        )

    def _on_own_update(self, update: Any) -> None:
        self._stamp = float(getattr(update, "stamp", self._stamp))
        rebuilt = False
        if self._inputs is not None and self._stamp - self._last_build >= self.params.refresh_s:
            with self.lock:
                rebuilt = self._rebuild()
        if rebuilt:
            self._announce()
        else:
            self._emit(update)

    def _rebuild(self) -> bool:
        """Fuse own + peers now (caller holds the lock); False when there is nothing
        to fuse (the own map is used as it is)."""
        import time

        assert self._inputs is not None and self._version is not None
        t0 = time.perf_counter()
        version = self._version()
        parts, tf = self._inputs()
        self._built_version = version
        self._last_build = self._stamp
        # a peer with deletion records only still clears the others' stale nodes
        parts = [p for p in parts if (len(p) or len(p.cleared_ids)) and p.robot != self.robot_id]
        if not any(len(p) for p in parts):
            had = self._fused is not None
            self._fused = self._changes = None
            self.peer_nodes = 0
            return had
        own_map: TopoMap = self.own.map_
        own = NodeSet.from_topomap(own_map, self.robot_id)
        frame = own_map.frame_id
        fleet = merge(
            [own, *parts],
            vigilance=own_map.cell_size,
            transforms={p.robot: tf[p.robot] for p in parts},
            frame_id=frame,
            prefer=self.robot_id,
        )
        m = fleet.map
        own_k = fleet.member_robot == m.robot_names.index(self.robot_id)
        rows = m.rows_of(fleet.member_node[own_k])
        slots = m.live_slots()[rows]
        src = np.searchsorted(own.ids, fleet.member_id[own_k])
        st = m.state
        move_slots(st, slots.astype(np.int64), np.ascontiguousarray(own.positions[src]))
        st.nor[slots] = own.normals[src]
        st.flags[slots] = own.flags[src]
        own_rows = np.zeros(len(m), bool)
        own_rows[rows] = True
        m.bump_revision()
        rejudge(m, own_rows, self.robot, cos_nor=self.cos_nor, contour_gap=self.contour_gap)
        fused = self._fused
        if fused is not None and (fused.cell_size, fused.max_degree) == (
            m.cell_size,
            m.max_degree,
        ):
            self._changes = sync_map(fused, m)  # the same object: the planner patches
        else:
            self._fused, self._changes = m, None
        self.peer_nodes = int(sum(len(p) for p in parts))
        self.rebuilds += 1
        self.last_build_ms = 1e3 * (time.perf_counter() - t0)
        return True

    def status(self) -> dict[str, Any]:
        m = self.map_
        return {
            "plan_on": "fleet",
            "nodes": len(m),
            "peer_nodes": self.peer_nodes,
            "fused": self._fused is not None,
            "current": self.current,
            "rebuilds": self.rebuilds,
            "last_changes": None
            if self._changes is None
            else {
                "added": len(self._changes.added),
                "changed": len(self._changes.changed),
                "removed": len(self._changes.removed),
            },
            "last_build_ms": None
            if math.isnan(self.last_build_ms)
            else round(self.last_build_ms, 2),
        }


__all__ = ["FleetMapProvider", "PeerInputs", "rejudge"]
