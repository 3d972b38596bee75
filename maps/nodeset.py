"""``NodeSet``: one robot's map content as plain arrays keyed by node id.

The common currency of map sharing: a ``Replica`` materialises to one, a ``TopoMap``
converts to one (``NodeSet.from_topomap``) and back (``to_topomap``, ids preserved), and
the fleet merge (``topo_nav.maps.merge``) takes a list of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import NDArray

from topo_nav.maps import state as S
from topo_nav.maps.topomap import TopoMap


@nb.njit(cache=True)
def file_nodes_and_edges(
    st: S.MapState,
    n: int,
    edges: NDArray[np.int64],
    mask: NDArray[np.uint8],
    age: NDArray[np.int32],
) -> None:
    """File slots 0..n-1 in the hash grid and set the (E, 2) slot ``edges`` with their
    topology ``mask`` and ``age`` (E,): rebuilding a state from arrays."""
    for s in range(n):
        S.grid_insert(st, s)
    for e in range(edges.shape[0]):
        S.set_edge(st, int(edges[e, 0]), int(edges[e, 1]), int(mask[e]), int(age[e]))


@dataclass(frozen=True, eq=False)
class NodeSet:
    """Live nodes of one robot's map, sorted by id, and its edges once each.

    Nodes (N): ``ids`` int64, ``positions``/``normals`` (N, 3) float64 (m, unit),
    ``flags`` uint8, ``wins``/``stamps`` float64, ``revs`` int64. Edges (E): ``edges``
    (E, 2) int64 node *ids* with ``edges[:, 0] < edges[:, 1]``, sorted; ``edge_mask``
    uint8 topology bits, ``edge_age`` int32.
    """

    robot: str
    ids: NDArray[np.int64]
    positions: NDArray[np.float64]
    normals: NDArray[np.float64]
    flags: NDArray[np.uint8]
    wins: NDArray[np.float64]
    stamps: NDArray[np.float64]
    revs: NDArray[np.int64]
    edges: NDArray[np.int64]
    edge_mask: NDArray[np.uint8]
    edge_age: NDArray[np.int32]
    frame_id: str = "map"
    profile: str = ""
    cell_size: float = 0.5
    max_degree: int = 16
    next_id: int = 0

    def __len__(self) -> int:
        return int(self.ids.shape[0])

    @classmethod
    def from_topomap(cls, m: TopoMap, robot: str) -> NodeSet:
        """The content of ``m`` as robot ``robot``'s node set."""
        ids = m.ids
        order = np.argsort(ids, kind="stable")
        rows, mask, age = m.edge_table()
        a, b = ids[rows[:, 0]], ids[rows[:, 1]]
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        eo = np.lexsort((hi, lo))
        return cls(
            robot=robot,
            ids=ids[order],
            positions=m.positions[order],
            normals=m.normals[order],
            flags=m.state.flags[m.live_slots()][order],
            wins=m.wins[order],
            stamps=m.stamps[order],
            revs=m.revs[order],
            edges=np.stack([lo[eo], hi[eo]], axis=1).reshape(-1, 2).astype(np.int64),
            edge_mask=mask[eo].astype(np.uint8),
            edge_age=age[eo].astype(np.int32),
            frame_id=m.frame_id,
            profile=m.profile,
            cell_size=m.cell_size,
            max_degree=m.max_degree,
            next_id=m.next_id,
        )

    def to_topomap(self) -> TopoMap:
        """A ``TopoMap`` holding these nodes under their own ids (robot ``self.robot``).

        Edges beyond ``max_degree`` at a node evict its oldest, as ``TopoMap`` does.
        """
        n = len(self)
        m = TopoMap(
            cell_size=self.cell_size,
            max_degree=self.max_degree,
            frame_id=self.frame_id,
            profile=self.profile,
            capacity=max(2 * n, 16),
        )
        m.robot_names = [self.robot]
        m.reserve(n + 1)
        st = m.state
        st.pos[:n] = self.positions
        st.nor[:n] = self.normals
        st.flags[:n] = self.flags
        st.wins[:n] = self.wins
        st.ids[:n] = self.ids
        st.robot[:n] = 0
        st.stamp[:n] = self.stamps
        st.rev[:n] = self.revs
        st.ctr[S.C_SLOTS] = n
        st.ctr[S.C_ALIVE] = n
        st.ctr[S.C_NEXT_ID] = max(self.next_id, int(self.ids[-1]) + 1 if n else 0)
        st.ctr[S.C_REV] = int(self.revs.max()) if n else 0
        slots = np.searchsorted(self.ids, self.edges.reshape(-1)).reshape(-1, 2)
        file_nodes_and_edges(st, n, slots.astype(np.int64), self.edge_mask, self.edge_age)
        st.rev[:n] = self.revs  # filing edges must not look like a change
        return m

    def same_content(self, other: NodeSet) -> bool:
        """True when both hold the same nodes, attributes and edges (revs ignored)."""
        pairs = (
            (self.ids, other.ids),
            (self.positions, other.positions),
            (self.normals, other.normals),
            (self.flags, other.flags),
            (self.wins, other.wins),
            (self.stamps, other.stamps),
            (self.edges, other.edges),
            (self.edge_mask, other.edge_mask),
            (self.edge_age, other.edge_age),
        )
        return all(a.shape == b.shape and np.array_equal(a, b) for a, b in pairs)


__all__ = ["NodeSet"]
