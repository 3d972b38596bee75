"""The planning graph: the map's ``tra`` topology as compact CSR arrays with edge costs.

Built from the raw ``MapState`` arrays in compiled kernels and cached by the planners per
map revision. Nodes are *graph indices* 0..N-1 (``slots``/``ids`` map them back); the
CSR lists every undirected edge once per direction.

Edge cost (Toda & Masuyama, IEEE Access 2024, Eq. 15–18; docs/PAPERS.md §3)::

    c_ij = d_ij + α·(R_i + R_j + r_env),   R_i = deg_i / deg_max,
    r_env = mean R_k over k ∈ (N(i) ∪ N(j)) \\ {i, j}

with d_ij the 3-D distance, deg_i = acos(n_i·z) and N the ``tra`` neighbours. A node
steeper than deg_max has R = ∞ and is left out of the graph, as is a node closer than
the clearance (in xy) to an obstacle node and an edge whose segment passes closer than
the clearance to one. Nearby traversable nodes the map does not join are linked when
the step between them is small (``link_radius_cells``; ``graph_rules.proximity_links``)
and, farther, when the ground between them supports the robot (``ground_link_cells``;
``graph_rules.ground_support_links``). UNKNOWN nodes (no normal estimate yet) are
neither graph nodes nor obstacles (``graph_rules.obstacle_nodes``).
Every cost is ≥ d_ij, so the Euclidean distance is an admissible, consistent A*
heuristic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numba as nb
import numpy as np
from numpy.typing import NDArray

from topo_nav.core.params.planner import PlannerParams
from topo_nav.maps import TopoMap
from topo_nav.maps import state as S
from topo_nav.planners.graph_rules import (
    GraphStructure,
    KnownLinks,
    clearance_of,
    csr_from_pairs,
    graph_structure,
    sort_segment,
    support_over,
    support_points,
)
from topo_nav.planners.node_index import NodeIndex
from topo_nav.planners.plan import Embodiment
from topo_nav.planners.support import GroundSupport, ground_support, register_support, support_of


def map_fingerprint(m: TopoMap) -> tuple[int, int, int, int]:
    """Changes whenever the map may have changed (revision, ids issued, deletions, slots)."""
    c = m.state.ctr
    return (int(c[S.C_REV]), int(c[S.C_NEXT_ID]), int(c[S.C_DELS]), int(c[S.C_SLOTS]))


@nb.njit(cache=True)
def edge_pairs(
    st: S.MapState, slots: NDArray[np.int64], local: NDArray[np.int64], bits: int
) -> NDArray[np.int64]:
    """(E, 2) int64 edges u < v (indices into ``slots``) of topology ``bits`` between the
    ``slots`` (K,); ``local`` maps a slot to its index in ``slots`` (-1 elsewhere)."""
    n = 0
    for a in slots:
        for k in range(st.nbr.shape[1]):
            b = st.nbr[a, k]
            if b >= 0 and (st.emask[a, k] & bits) != 0 and local[b] > local[a]:
                n += 1
    out = np.empty((n, 2), np.int64)
    n = 0
    for a in slots:
        for k in range(st.nbr.shape[1]):
            b = st.nbr[a, k]
            if b >= 0 and (st.emask[a, k] & bits) != 0 and local[b] > local[a]:
                out[n, 0] = local[a]
                out[n, 1] = local[b]
                n += 1
    return out


@nb.njit(cache=True)
def row_costs(
    indptr: NDArray[np.int64],
    indices: NDArray[np.int32],
    pos: NDArray[np.float64],
    risk: NDArray[np.float64],
    alpha: float,
    u: int,
    mark: NDArray[np.int64],
    w: NDArray[np.float64],
) -> None:
    """Set ``w`` (cost of every CSR entry, Eq. 15–18) on row ``u``; ``mark`` (N,) is
    scratch holding no CSR entry index of row ``u`` (e.g. all -1)."""
    for e in range(indptr[u], indptr[u + 1]):
        v = indices[e]
        # r_env: mean risk over the union of both neighbourhoods, without u and v
        total = 0.0
        count = 0
        mark[u] = e
        mark[v] = e
        for f in range(indptr[u], indptr[u + 1]):
            k = indices[f]
            if mark[k] != e:
                mark[k] = e
                total += risk[k]
                count += 1
        for f in range(indptr[v], indptr[v + 1]):
            k = indices[f]
            if mark[k] != e:
                mark[k] = e
                total += risk[k]
                count += 1
        r_env = total / count if count > 0 else 0.0
        dx = pos[u, 0] - pos[v, 0]
        dy = pos[u, 1] - pos[v, 1]
        dz = pos[u, 2] - pos[v, 2]
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        w[e] = d + alpha * (risk[u] + risk[v] + r_env)


@nb.njit(cache=True)
def _edge_costs(
    indptr: NDArray[np.int64],
    indices: NDArray[np.int32],
    pos: NDArray[np.float64],
    risk: NDArray[np.float64],
    alpha: float,
) -> NDArray[np.float64]:
    """Cost of every CSR entry (Eq. 15–18, see the module docstring)."""
    n = len(indptr) - 1
    w = np.empty(len(indices), np.float64)
    mark = np.full(n, -1, np.int64)
    for u in range(n):
        row_costs(indptr, indices, pos, risk, alpha, u, mark, w)
    return w


@nb.njit(cache=True)
def row_contour(
    indptr: NDArray[np.int64],
    indices: NDArray[np.int32],
    pos: NDArray[np.float64],
    gap: float,
    u: int,
    scratch: NDArray[np.float64],
) -> bool:
    """True when node ``u``'s sorted xy angles to its neighbours leave a gap ≥ ``gap``
    (rad), or it has fewer than two neighbours; ``scratch`` holds at least its degree
    (one buffer for all rows: an allocation per row is most of the cost)."""
    k = indptr[u + 1] - indptr[u]
    if k < 2:
        return True
    ang = scratch
    for j in range(k):
        v = indices[indptr[u] + j]
        ang[j] = math.atan2(pos[v, 1] - pos[u, 1], pos[v, 0] - pos[u, 0])
    sort_segment(ang, 0, k)
    largest = ang[0] + 2.0 * math.pi - ang[k - 1]
    for j in range(1, k):
        largest = max(largest, ang[j] - ang[j - 1])
    return largest >= gap


@nb.njit(cache=True)
def max_degree(indptr: NDArray[np.int64]) -> int:
    """The largest row length of a CSR."""
    best = 0
    for u in range(len(indptr) - 1):
        best = max(best, indptr[u + 1] - indptr[u])
    return best


@nb.njit(cache=True)
def _angular_contour(
    indptr: NDArray[np.int64], indices: NDArray[np.int32], pos: NDArray[np.float64], gap: float
) -> NDArray[np.bool_]:
    """Nodes whose sorted xy angles to their neighbours leave a gap ≥ ``gap`` (rad)."""
    n = len(indptr) - 1
    out = np.zeros(n, np.bool_)
    scratch = np.empty(max_degree(indptr))
    for u in range(n):
        out[u] = row_contour(indptr, indices, pos, gap, u, scratch)
    return out


@nb.njit(cache=True)
def patch_rows(
    indptr: NDArray[np.int64],
    indices: NDArray[np.int32],
    weights: NDArray[np.float64],
    pos: NDArray[np.float64],
    risk: NDArray[np.float64],
    flagged: NDArray[np.bool_],
    alpha: float,
    redo: NDArray[np.bool_],
    old_of: NDArray[np.int64],
    old_contour: NDArray[np.bool_],
) -> NDArray[np.bool_]:
    """A graph patch's costs and contour: recompute the costs (in ``weights``) and the
    contour of the ``redo`` rows with the build's row kernels, copy the contour of the
    others from the old row ``old_of``; ``flagged``: the map's contour flag per node.
    Returns the contour. (Here, beside the row kernels, so that numba's per-file cache
    recompiles it whenever they change.)"""
    n = len(indptr) - 1
    contour = np.empty(n, np.bool_)
    mark = np.full(n, -1, np.int64)
    scratch = np.empty(max_degree(indptr))
    for g in range(n):
        if redo[g]:
            row_costs(indptr, indices, pos, risk, alpha, g, mark, weights)
            contour[g] = flagged[g] or row_contour(indptr, indices, pos, CONTOUR_GAP, g, scratch)
        else:
            contour[g] = old_contour[old_of[g]]
    return contour


@nb.njit(cache=True)
def component_labels(indptr: NDArray[np.int64], indices: NDArray[np.int32]) -> NDArray[np.int32]:
    """(N,) connected-component label of every node of a symmetric CSR, numbered in the
    order of each component's lowest node (scipy's ``connected_components`` numbering)."""
    n = len(indptr) - 1
    labels = np.full(n, -1, np.int32)
    stack = np.empty(n, np.int64)
    label = 0
    for root in range(n):
        if labels[root] >= 0:
            continue
        labels[root] = label
        top = 1
        stack[0] = root
        while top > 0:
            top -= 1
            u = stack[top]
            for e in range(indptr[u], indptr[u + 1]):
                v = indices[e]
                if labels[v] < 0:
                    labels[v] = label
                    stack[top] = v
                    top += 1
        label += 1
    return labels


CONTOUR_GAP = math.radians(135.0)  # the angular-gap contour rule on the planning graph


@dataclass(eq=False)
class TraversableGraph:
    """CSR planning graph of one map revision.

    Attributes:
        slots, ids: (N,) map slot and node id of each graph node.
        pos: (N, 3) node positions (m).
        risk: (N,) R_i = deg_i / deg_max.
        indptr, indices, weights: CSR of the ``tra`` edges; weights are the edge costs.
        contour: (N,) contour nodes (the map's flag, or the 135° angular-gap rule on
            this graph), the sub-goal candidates.
        component: (N,) connected-component label.
        obstacle_pos: (O, 3) positions of the non-graph nodes that are not traversable
            (or too steep): walls, box sides, clutter, but also ceilings.
        body: the embodiment the graph was built for.
        fingerprint: ``map_fingerprint`` of the map it was built from.
    """

    slots: NDArray[np.int64]
    ids: NDArray[np.int64]
    pos: NDArray[np.float64]
    risk: NDArray[np.float64]
    indptr: NDArray[np.int64]
    indices: NDArray[np.int32]
    weights: NDArray[np.float64]
    contour: NDArray[np.bool_]
    component: NDArray[np.int32]
    obstacle_pos: NDArray[np.float64]
    body: Embodiment
    fingerprint: tuple[int, int, int, int]
    _tree: object = None
    _obstacle_xy: NDArray[np.float64] | None = None
    _id_order: NDArray[np.int64] | None = None

    @property
    def n_nodes(self) -> int:
        return len(self.ids)

    def tree(self) -> object:
        """``NodeIndex`` over the graph nodes' xy (built on first use; ``None`` without
        nodes): ``cKDTree``'s ``query`` and ``query_ball_point``, built in O(N)."""
        if self._tree is None:
            self._tree = NodeIndex(self.pos) if self.n_nodes else None
        return self._tree

    @property
    def obstacle_xy(self) -> NDArray[np.float64]:
        """(O', 2) xy of the obstacle nodes in the robot's body band: between a step
        below and the body height above the nearest graph node (a ceiling is not an
        obstacle, a wall is). With no graph nodes every obstacle node counts."""
        if self._obstacle_xy is None:
            op = self.obstacle_pos
            tree = self.tree()
            if tree is None or len(op) == 0:
                self._obstacle_xy = np.ascontiguousarray(op[:, :2])
            else:
                _, near = tree.query(op[:, :2])  # type: ignore[attr-defined]
                dz = op[:, 2] - self.pos[near, 2]
                band = (dz >= -self.body.max_step_height) & (dz <= self.body.height)
                self._obstacle_xy = np.ascontiguousarray(op[band, :2])
        return self._obstacle_xy

    def index_of_ids(self, ids: NDArray[np.int64]) -> NDArray[np.int64]:
        """Graph index of each id (-1 where the id is not a graph node)."""
        order = self.id_order()
        sorted_ids = self.ids[order]
        at = np.searchsorted(sorted_ids, ids)
        at_c = np.minimum(at, max(len(sorted_ids) - 1, 0))
        ok = (len(sorted_ids) > 0) & (sorted_ids[at_c] == ids) if len(sorted_ids) else at < 0
        return np.where(ok, order[at_c], -1).astype(np.int64)

    def id_order(self) -> NDArray[np.int64]:
        """(N,) graph indices sorted by node id (computed on first use)."""
        if self._id_order is None:
            self._id_order = np.argsort(self.ids, kind="stable").astype(np.int64)
        return self._id_order

    def edge_entries(self, u: int, v: int) -> list[int]:
        """CSR entries of u→v and v→u (empty when there is no such edge)."""
        out = []
        for a, b in ((u, v), (v, u)):
            lo, hi = self.indptr[a], self.indptr[a + 1]
            at = lo + int(np.searchsorted(self.indices[lo:hi], b))
            if at < hi and self.indices[at] == b:
                out.append(at)
        return out


def build_graph(m: TopoMap, params: PlannerParams, body: Embodiment) -> TraversableGraph:
    """The planning graph of ``m`` now (see the module docstring for the rules)."""
    live = m.live_slots()
    return assemble_graph(m, live, slot_structure(m, live, params, body), params, body)


RULE_EDGES = int(S.TRA)  # the map topologies the rules read (``slot_structure``)


def slot_structure(
    m: TopoMap,
    slots: NDArray[np.int64],
    params: PlannerParams,
    body: Embodiment,
    *,
    focus: NDArray[np.bool_] | None = None,
    known_links: KnownLinks | None = None,
) -> GraphStructure:
    """``graph_rules.graph_structure`` of the live nodes at ``slots`` (K,), with the
    map's ``tra`` edges among them (``focus``, ``known_links``: as there, over the K)."""
    st = m.state
    local = np.full(int(st.ctr[S.C_SLOTS]) + 1, -1, np.int64)
    local[slots] = np.arange(len(slots))
    tra = edge_pairs(st, slots, local, RULE_EDGES)
    return graph_structure(
        st.pos[slots],
        st.nor[slots],
        st.flags[slots],
        tra,
        params,
        body,
        m.cell_size,
        focus=focus,
        known_links=known_links,
    )


def assemble_graph(
    m: TopoMap,
    live: NDArray[np.int64],
    s: GraphStructure,
    params: PlannerParams,
    body: Embodiment,
) -> TraversableGraph:
    """The ``TraversableGraph`` of structure ``s`` of the live slots ``live`` (N,):
    CSR, costs, contour, components, obstacles."""
    st = m.state
    slots = live[s.keep]
    n = len(slots)
    g_of = np.full(len(live), -1, np.int64)
    g_of[s.keep] = np.arange(n)
    indptr, indices = csr_from_pairs(n, np.ascontiguousarray(g_of[s.pairs]))
    gpos = np.ascontiguousarray(st.pos[slots])
    risk = s.deg[s.keep] / params.max_slope_deg
    weights = _edge_costs(indptr, indices, gpos, risk, params.alpha)
    contour = ((st.flags[slots] & S.CONTOUR) != 0) | _angular_contour(
        indptr, indices, gpos, CONTOUR_GAP
    )
    graph = TraversableGraph(
        slots=slots,
        ids=st.ids[slots].astype(np.int64),
        pos=gpos,
        risk=risk,
        indptr=indptr,
        indices=indices,
        weights=weights,
        contour=contour,
        component=component_labels(indptr, indices),
        obstacle_pos=np.ascontiguousarray(st.pos[live[s.obstacle]]),
        body=body,
        fingerprint=map_fingerprint(m),
    )
    sup = s.support
    if sup is not None:  # the rules built it over every live node
        register_support(graph, lambda: sup)
    else:  # verdicts indexed by slot, as register_map_support reads them

        def by_slot(v: NDArray[np.bool_]) -> NDArray[np.bool_]:
            out = np.zeros(len(st.flags), np.bool_)
            out[live] = v
            return out

        verdicts = GraphStructure(
            deg=np.zeros(0),
            candidate=by_slot(s.candidate),
            obstacle=by_slot(s.obstacle),
            drop=by_slot(s.drop),
            at_edge=by_slot(s.at_edge),
            keep=np.zeros(0, np.bool_),
            pairs=np.zeros((0, 2), np.int64),
        )
        register_map_support(graph, m, live, verdicts, params, body)
    return graph


class SupportVerdicts(Protocol):
    """The rule verdicts the ground-support walk reads, (S,) per map slot."""

    @property
    def candidate(self) -> NDArray[np.bool_]: ...
    @property
    def obstacle(self) -> NDArray[np.bool_]: ...
    @property
    def drop(self) -> NDArray[np.bool_]: ...
    @property
    def at_edge(self) -> NDArray[np.bool_]: ...


def register_map_support(
    graph: TraversableGraph,
    m: TopoMap,
    slots: NDArray[np.int64],
    verdicts: SupportVerdicts,
    params: PlannerParams,
    body: Embodiment,
) -> None:
    """Register the ground ``graph`` supports (the any-angle shortcut's), from the rule
    verdicts of all live slots ``slots`` (N,) (indexed by slot: a patch's snapshot) and
    the map's nodes now: gathered here (the map moves on), filed when first asked for."""
    st = m.state
    points = support_points(
        st.pos,
        st.nor,
        st.flags,
        verdicts.candidate,
        verdicts.obstacle,
        verdicts.drop,
        verdicts.at_edge,
        np.ascontiguousarray(slots, dtype=np.int64),
    )
    cell = m.cell_size
    register_support(graph, lambda: support_over(points, params, body, cell))


def graph_support(m: TopoMap, g: TraversableGraph, params: PlannerParams) -> GroundSupport:
    """The ground ``g`` (a planning graph of ``m`` now) supports: the one registered
    when it was built or patched, else one built from the graph's own nodes and
    obstacles and the map's normals (a graph made otherwise)."""
    return support_of(
        g,
        lambda: ground_support(
            g.pos,
            m.state.nor[g.slots],
            g.obstacle_pos,
            radius=params.ground_support_cells * m.cell_size,
            body=g.body,
            max_slope=math.radians(params.max_slope_deg),
            clearance=clearance_of(params, g.body),
        ),
    )
