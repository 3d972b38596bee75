"""The fleet as one peer sees it: a replica per robot, stream bookkeeping, the fleet map.

Transport-free (no Zenoh here), so the gap, restart and liveliness logic is tested on
its own. ``MapSharing`` (``sharing.py``) feeds it from Zenoh callbacks; every method
takes the lock, so callbacks on Zenoh's threads and the node's main loop may interleave.

Stream rules per robot (``PeerStatus``):

- a delta of a *later epoch* means the robot restarted: its seq count starts over and a
  snapshot is fetched (its new run may have been restored from an older saved map);
- ``seq == last + 1`` is the normal case; ``seq <= last`` is a duplicate (applied anyway:
  applying is idempotent); ``seq > last + 1`` is a gap: the delta is applied and a
  snapshot re-sync is requested, which fills whatever was lost;
- liveliness DELETE marks the robot gone but keeps its replica (its last map stays in
  the fleet map); a PUT after that marks it back and asks for a snapshot.
"""

from __future__ import annotations

import threading
import time
from dataclasses import asdict, dataclass
from typing import Any

from topo_nav.maps.delta import MapDelta, check_robot_id
from topo_nav.maps.merge import Fleet, merge
from topo_nav.maps.replica import Replica


@dataclass
class PeerStatus:
    """Bookkeeping of one robot's stream (counts since this peer started)."""

    robot: str
    alive: bool = False
    epoch: int = -1
    last_seq: int = 0
    resync_pending: bool = False
    deltas: int = 0
    duplicates: int = 0
    gaps: int = 0
    snapshots: int = 0
    restarts: int = 0
    gone_events: int = 0
    last_heard: float = 0.0


class FleetState:
    """Replicas of every robot heard of (this one's own included) and the fleet map.

    Args:
        robot: this peer's robot id.
        epoch: this peer's run id (grows across restarts).
        vigilance: fusion radius of the fleet merge (m); ``None``: the maps' cell size.
    """

    def __init__(self, *, robot: str, epoch: int, vigilance: float | None = None) -> None:
        self.robot = check_robot_id(robot)
        self.epoch = int(epoch)
        self.vigilance = vigilance
        self._lock = threading.RLock()
        self.replicas: dict[str, Replica] = {robot: Replica(robot=robot)}
        self.peers: dict[str, PeerStatus] = {}
        self.bad_payloads = 0
        self.foreign_frames: set[str] = set()
        self._fleet_key: tuple[tuple[str, int], ...] | None = None
        self._fleet: Fleet | None = None
        self.own_seq = 0
        self.own_revision = -1
        self.publish_failures = 0
        self.published_nodes = 0

    # ------------------------------------------------------------------ own stream
    def apply_own(self, d: MapDelta) -> None:
        """Record a delta this peer publishes (its own replica follows its map)."""
        with self._lock:
            self.replicas[self.robot].apply(d)
            self.own_seq = d.seq
            self.own_revision = d.revision

    def own_snapshot(self, stamp: float = 0.0) -> MapDelta:
        """This robot's map as published so far, as a snapshot payload."""
        with self._lock:
            return self.replicas[self.robot].to_snapshot(
                epoch=self.epoch, seq=self.own_seq, revision=max(self.own_revision, 0), stamp=stamp
            )

    # ------------------------------------------------------------------ others
    def _peer(self, robot: str) -> PeerStatus:
        if robot not in self.peers:
            self.peers[robot] = PeerStatus(robot=robot)
            self.replicas.setdefault(robot, Replica(robot=robot))
        return self.peers[robot]

    def on_delta(self, d: MapDelta) -> bool:
        """Apply another robot's delta or snapshot; True when a snapshot must be fetched."""
        if d.robot == self.robot:
            return False
        with self._lock:
            p = self._peer(d.robot)
            p.last_heard = time.monotonic()
            if d.epoch > p.epoch:
                if p.epoch >= 0:
                    p.restarts += 1
                    p.resync_pending = True
                p.epoch, p.last_seq = d.epoch, 0
                if not d.full and d.seq != 1:
                    p.resync_pending = True  # joined mid-stream
            self.replicas[d.robot].apply(d)
            if d.full:
                p.snapshots += 1
                if d.epoch == p.epoch:
                    p.last_seq = max(p.last_seq, d.seq)
                    p.resync_pending = False
                return False
            p.deltas += 1
            if d.epoch < p.epoch:
                return False  # a straggler from an earlier run: harmless, versions are older
            if d.seq <= p.last_seq:
                p.duplicates += 1
            elif d.seq > p.last_seq + 1 and p.last_seq > 0:
                p.gaps += 1
                p.resync_pending = True
            p.last_seq = max(p.last_seq, d.seq)
            return p.resync_pending

    def on_alive(self, robot: str, alive: bool) -> bool:
        """Liveliness PUT (``alive``) or DELETE; True when a snapshot must be fetched."""
        if robot == self.robot:
            return False
        with self._lock:
            p = self._peer(robot)
            was = p.alive
            p.alive = alive
            if not alive:
                p.gone_events += int(was)
                return False
            if not was:
                p.resync_pending = True  # joined, or back after a partition or restart
            return p.resync_pending

    def new_session(self) -> None:
        """A new session starts: whatever happened while there was none is unknown, so
        every robot counts as absent until liveliness says otherwise (and is re-synced)."""
        with self._lock:
            for p in self.peers.values():
                p.alive = False
                p.resync_pending = True

    def pending_resyncs(self) -> list[str]:
        with self._lock:
            # a robot never seen on liveliness (yet) is tried too; one seen leaving is not
            return sorted(
                r
                for r, p in self.peers.items()
                if p.resync_pending and (p.alive or p.gone_events == 0)
            )

    def bad_payload(self) -> None:
        with self._lock:
            self.bad_payloads += 1

    # ------------------------------------------------------------------ fleet map
    def fleet(self) -> Fleet:
        """The merge of every replica in this robot's frame (recomputed when changed)."""
        with self._lock:
            key = tuple(sorted((r, rep.changes) for r, rep in self.replicas.items()))
            if self._fleet is not None and key == self._fleet_key:
                return self._fleet
            own_frame = self.replicas[self.robot].nodes().frame_id
            parts = []
            for name, rep in sorted(self.replicas.items()):
                ns = rep.nodes()
                if name != self.robot and len(ns) and ns.frame_id != own_frame:
                    self.foreign_frames.add(name)  # another world frame: cannot be fused
                    continue
                if len(ns) or name == self.robot:
                    parts.append(ns)
            self._fleet = merge(parts, vigilance=self.vigilance)
            self._fleet_key = key
            return self._fleet

    def status(self) -> dict[str, Any]:
        """JSON-ready summary: own stream, every peer's stream, counters."""
        with self._lock:
            return {
                "robot": self.robot,
                "epoch": self.epoch,
                "seq": self.own_seq,
                "revision": self.own_revision,
                "nodes": len(self.replicas[self.robot]),
                "peers": {
                    r: asdict(p) | {"nodes": len(self.replicas[r])}
                    for r, p in sorted(self.peers.items())
                },
                "bad_payloads": self.bad_payloads,
                "publish_failures": self.publish_failures,
                "published_nodes": self.published_nodes,
                "foreign_frames": sorted(self.foreign_frames),
            }


__all__ = ["FleetState", "PeerStatus"]
