"""The planning graph kept up to date by patching it where the map changed.

A learner changes a few hundred nodes a frame (moves, normals, flags, edges, additions,
deletions) of a map of 10⁴–10⁵; rebuilding the graph runs every rule over every node
(33–50 ms at 10⁴ nodes). ``IncrementalGraph.update`` instead:

1. **finds the changed slots C** in one compiled pass: a slot stamped at or after the
   last update's revision (``st.rev``, which every map kernel stamps) or whose flags or
   id differ from the snapshot (a deletion) is compared input by input (flags, id,
   position, normal, edge row) with the snapshot taken at the last update; a slot whose
   inputs are all equal (only edge ages changed) is not a change.
2. **bounds what can differ** with the rules' reach (``graph_rules.RuleReach``) and the
   longest edge L the rules can see (a ``tra`` edge of the map, or a proximity link): a
   node's membership and its edges can change only within R_d = max(node, edge + L/2)
   of an old or new position of a node of C (the *dirty* nodes D), and deciding them
   needs the nodes within R_w = L + max(node, edge) of D.
3. **re-applies the rules** (``graph_rules.graph_structure``, the very function the full
   build runs) to the window of live nodes within R_d + R_w of the changes, and keeps
   its verdict on D: which of them are graph nodes, and every edge touching one (the
   only edges it seeks, ``focus``). A ground-support walk is re-done only where
   something it reads can have changed (``_old_links``): a pair of old graph nodes
   whose segment passes farther than the walk's read radius (max(support radius,
   clearance)) from every changed node and every dirty node whose verdict changed
   keeps the old graph's answer.
4. **splices** the graph in compiled passes (``graph_splice``): the CSR rows of the
   other nodes are copied (renumbered) with their edges to D replaced; an edge cost
   depends on its ends and their neighbourhoods, so only the rows within two rings of
   the changed rows are re-costed (with the build's own row kernel, bit for bit), the
   contour only there; the component labels are patched from the old ones
   (``graph_components``); obstacles and positions are O(N) gathers; the nodes'
   xy index is the old one renumbered (``NodeIndex.patched``). The points of
   the ground-support walk the any-angle shortcut uses (from the per-slot verdicts
   ``candidate``, ``obstacle``, ``drop``, ``at_edge``) are kept filed by cell across
   patches and refiled only at the changed and dirty slots (``support_file``).

A change whose window holds more than ``PlannerParams.patch_max_share`` of the nodes is
rebuilt in full (the patch would cost more). ``tests/planners/test_graph_patch.py``
checks the patched graph equals a full rebuild after 1 000 seeded random change
sequences.
"""

from __future__ import annotations

import dataclasses
import weakref

import numpy as np
from numpy.typing import NDArray

from topo_nav.core.params.planner import PlannerParams
from topo_nav.maps import TopoMap
from topo_nav.maps import state as S
from topo_nav.planners.graph import (
    RULE_EDGES,
    TraversableGraph,
    assemble_graph,
    component_labels,
    map_fingerprint,
    patch_rows,
    slot_structure,
)
from topo_nav.planners.graph_changes import (
    Snapshot,
    changed_slots,
    edge_reach,
    near_points,
    segments_near,
    with_neighbours,
)
from topo_nav.planners.graph_components import patch_components
from topo_nav.planners.graph_rules import GraphStructure, KnownLinks, rule_reach
from topo_nav.planners.graph_splice import (
    CHANGED,
    DIRTY,
    gather,
    has_edges,
    merge_id_order,
    rings,
    splice_csr,
)
from topo_nav.planners.node_index import NodeIndex
from topo_nav.planners.plan import Embodiment
from topo_nav.planners.support import register_support, share_support
from topo_nav.planners.support_file import SupportFile


class IncrementalGraph:
    """The planning graph of one map, patched where the map changed since the last
    ``update`` (see the module docstring). Not thread safe: the caller serialises
    ``update`` (``GraphPlanner`` holds its cache lock); the graphs it returns are never
    modified afterwards, so other threads may keep planning on an older one.

    Args:
        params, body: the planner's parameters and embodiment (fixed).
        max_share: a change whose window holds more than this share of the live nodes
            is rebuilt in full (0: every change); default ``params.patch_max_share``.

    Attributes:
        counts: ``builds``, ``patches``, ``unchanged`` (revision bumped, no input
            changed), ``relabels`` (patches whose components were labelled from scratch).
        walks: ``walked`` and ``reused``, the ground-support walks of the patches done
            and answered by the old graph (nothing they read changed).
        last_window: nodes the last patch re-applied the rules to.
    """

    def __init__(
        self, params: PlannerParams, body: Embodiment, *, max_share: float | None = None
    ) -> None:
        self.params = params
        self.body = body
        self.max_share = params.patch_max_share if max_share is None else float(max_share)
        self.graph: TraversableGraph | None = None
        self._map: weakref.ref[TopoMap] | None = None
        self._snap: Snapshot | None = None
        self._rev = 0
        self._s2g = np.zeros(0, np.int64)  # slot -> index in ``graph`` (-1: not in it)
        self._support: SupportFile | None = None  # the walk's points, refiled per patch
        self.counts = {"builds": 0, "patches": 0, "unchanged": 0, "relabels": 0}
        self.walks = {"walked": 0, "reused": 0}
        self.last_window = 0

    def update(self, m: TopoMap) -> TraversableGraph:
        """The planning graph of ``m`` now."""
        g = self.graph
        if g is None or self._map is None or self._map() is not m:
            return self._build(m)
        if g.fingerprint == map_fingerprint(m):
            return g
        try:
            return self._patch(m, g)
        except BaseException:
            self.graph = None  # the snapshot may be half updated: rebuild next time
            raise

    def _build(self, m: TopoMap) -> TraversableGraph:
        st = m.state
        live = m.live_slots()
        s = slot_structure(m, live, self.params, self.body)
        g = assemble_graph(m, live, s, self.params, self.body)
        n_slots = int(st.ctr[S.C_SLOTS])
        snap = Snapshot(st, n_slots, max(n_slots, 16))
        for name in Snapshot.VERDICTS:
            getattr(snap, name)[live] = getattr(s, name)
        self._snap = snap
        self._map = weakref.ref(m)
        self._rev = m.revision
        edge_reach(st, live, RULE_EDGES, snap.reach)
        self._s2g = np.full(n_slots, -1, np.int64)
        self._s2g[g.slots] = np.arange(g.n_nodes)
        self._support = None  # filed anew from the snapshot at the next patch
        self.graph = g
        self.counts["builds"] += 1
        return g

    def _patch(self, m: TopoMap, old: TraversableGraph) -> TraversableGraph:
        st = m.state
        n_slots = int(st.ctr[S.C_SLOTS])
        assert self._snap is not None
        if self._snap.nbr.shape[1] != st.nbr.shape[1]:
            return self._build(m)
        snap = self._snap = self._snap.grow(st, n_slots)
        changed = changed_slots(
            st, self._rev, n_slots, snap.pos, snap.nor, snap.flags, snap.ids, snap.nbr, snap.emask
        )
        self._rev = m.revision
        if len(changed) == 0:
            self.counts["unchanged"] += 1
            self.graph = dataclasses.replace(old, fingerprint=map_fingerprint(m))
            share_support(self.graph, old)
            return self.graph
        was_alive = (snap.flags[changed] & S.ALIVE) != 0
        alive = (st.flags[changed] & S.ALIVE) != 0
        pts = np.ascontiguousarray(
            np.vstack([snap.pos[changed[was_alive], :2], st.pos[changed[alive], :2]])
        )
        renewed = changed[snap.ids[changed] != st.ids[changed]]  # a slot reused by a new node
        # the longest edge the rules can see: a map edge (kept per slot, refreshed where
        # an edge or an end changed) or a proximity link
        edge_reach(st, with_neighbours(st.nbr, snap.nbr, changed), RULE_EDGES, snap.reach)
        reach = rule_reach(self.params, self.body, m.cell_size)
        span = max(reach.link, float(snap.reach[:n_slots].max()))
        r_d = max(reach.node, reach.edge + 0.5 * span)
        r_win = r_d + span + max(reach.node, reach.edge)
        # a margin so that rounding never puts a node that matters just outside
        window, dist = near_points(st, n_slots, pts, r_win * (1.0 + 1e-9) + 1e-9)
        if self.max_share <= 0.0 or len(window) > self.max_share * max(len(m), 1):
            return self._build(m)
        snap.take(st, changed)
        old_s2g = self._s2g
        if len(old_s2g) < n_slots:
            old_s2g = np.concatenate([old_s2g, np.full(n_slots - len(old_s2g), -1, np.int64)])
        old_s2g[renewed] = -1
        near = dist <= r_d * (1.0 + 1e-9) + 1e-9
        # only the edges touching D are kept: the rules seek no others, and a ground
        # walk is re-done only where something it reads can have changed
        known = _old_links(st, old, snap, old_s2g, window, near, pts, self.walks)
        s = slot_structure(m, window, self.params, self.body, focus=near, known_links=known)
        dslots = window[near]
        for name in Snapshot.VERDICTS:
            verdict = getattr(snap, name)
            verdict[changed] = False
            verdict[dslots] = getattr(s, name)[near]
        state = np.zeros(n_slots, np.uint8)
        state[dslots] = DIRTY
        state[changed] = CHANGED
        wpairs = np.ascontiguousarray(window[s.pairs])  # every one touches D (``focus``)
        g = self._splice(m, old, snap, state, old_s2g, wpairs, window, s.deg)
        if self._support is None:
            self._support = SupportFile(self.params, self.body, m.cell_size)
        # the walk reads verdicts, flags, positions and normals: they changed only there
        sup = self._support.update(
            snap, snap.flags, snap.pos, snap.nor, np.union1d(changed, dslots), n_slots
        )
        register_support(g, lambda: sup)
        self.graph = g
        self.counts["patches"] += 1
        self.last_window = len(window)
        return g

    def _components(
        self,
        old: TraversableGraph,
        surv: NDArray[np.int64],
        indptr: NDArray[np.int64],
        indices: NDArray[np.int32],
        old_of: NDArray[np.int64],
        fresh: NDArray[np.bool_],
    ) -> NDArray[np.int32]:
        """Component labels patched from the old ones, or from scratch when a lost piece
        is not reconnected within a few thousand BFS visits (a split, or far apart)."""
        labels, ok = patch_components(
            old.indptr, old.indices, old.component, surv, indptr, indices, old_of, fresh, 4096
        )
        if ok:
            return labels
        self.counts["relabels"] += 1
        return component_labels(indptr, indices)

    def _splice(
        self,
        m: TopoMap,
        old: TraversableGraph,
        snap: Snapshot,
        state: NDArray[np.uint8],
        old_s2g: NDArray[np.int64],
        wpairs: NDArray[np.int64],
        window: NDArray[np.int64],
        window_deg: NDArray[np.float64],
    ) -> TraversableGraph:
        st = m.state
        n_slots = len(state)
        slots, new_s2g, pos, ids, flagged, obstacles = gather(st, snap.keep, snap.obstacle, n_slots)
        n = len(slots)
        indptr, indices, weights, old_of, surv, fresh = splice_csr(
            old.indptr,
            old.indices,
            old.weights,
            old.slots,
            old_s2g,
            slots,
            new_s2g,
            state,
            wpairs,
        )
        self._s2g = new_s2g
        # risk: from the window for new and changed nodes (dirty, so in it), else copied
        risk = old.risk[np.maximum(old_of, 0)] if old.n_nodes else np.zeros(n)
        at = np.flatnonzero(fresh)
        at = at[(old_of[at] < 0) | (state[slots[at]] == CHANGED)]
        risk[at] = window_deg[np.searchsorted(window, slots[at])] / self.params.max_slope_deg
        # a cost depends on both ends' positions, risks and neighbourhoods (and the risks
        # there): two rings round the fresh rows hold every cost that can have changed
        redo = rings(indptr, indices, fresh, 2)
        contour = patch_rows(
            indptr,
            indices,
            weights,
            pos,
            risk,
            flagged,
            self.params.alpha,
            redo,
            old_of,
            old.contour,
        )
        order = None
        if old._id_order is not None:
            joined = np.flatnonzero(old_of < 0)
            joined = joined[np.argsort(ids[joined], kind="stable")]
            order = merge_id_order(old._id_order, old_of, ids, joined)
        tree = None  # the old nodes' index renumbered, where the old graph had built one
        if isinstance(old._tree, NodeIndex):
            tree = old._tree.patched(pos, surv, (old_of < 0) | (state[slots] == CHANGED))
        return TraversableGraph(
            slots=slots,
            ids=ids,
            pos=pos,
            risk=risk,
            indptr=indptr,
            indices=indices,
            weights=weights,
            contour=contour,
            component=self._components(old, surv, indptr, indices, old_of, fresh),
            obstacle_pos=obstacles,
            body=self.body,
            fingerprint=map_fingerprint(m),
            _id_order=order,
            _tree=tree,
        )


def _old_links(
    st: S.MapState,
    old: TraversableGraph,
    snap: Snapshot,
    old_s2g: NDArray[np.int64],
    window: NDArray[np.int64],
    near: NDArray[np.bool_],
    pts: NDArray[np.float64],
    counts: dict[str, int],
) -> KnownLinks:
    """The ground-support walks of a patch that the old graph already answers.

    A walk reads the ground and obstacle nodes within r = max(support radius,
    clearance) of its segment: their positions, normals, UNKNOWN flags and verdicts
    (candidate, obstacle, drop, at_edge; ``graph_rules.structure_support``). Those
    differ from the last update only at the changed nodes (old and new positions
    ``pts`` (M, 2)) and at the dirty nodes (``near`` over ``window``) whose verdicts
    the window changed (``snap`` still holds the old ones). A pair of old graph nodes
    whose segment passes farther than r from all of them has the verdict it had, which
    the old graph holds: an edge there, as the pair is unjoined now and was then (its
    ``tra`` edge, proximity link and grazing read only its ends and the obstacles
    within the clearance). Pairs are of indices into ``window`` (slots); ``counts``
    gets the pairs walked (``walked``) and answered from the old graph (``reused``)."""

    def known(
        cand: NDArray[np.int64], s: GraphStructure
    ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        assert s.support is not None
        sw = window[near]
        moved = np.zeros(int(near.sum()), bool)
        for name in ("candidate", "obstacle", "drop", "at_edge"):
            moved |= getattr(s, name)[near] != getattr(snap, name)[sw]
        at = np.ascontiguousarray(np.vstack([pts, st.pos[sw[moved], :2]]))
        r = max(s.support.radius, s.support.clearance)
        a, b = window[cand[:, 0]], window[cand[:, 1]]
        ga, gb = old_s2g[a], old_s2g[b]
        walk = segments_near(st.pos[a], st.pos[b], at, r * (1.0 + 1e-9) + 1e-9)
        walk |= (ga < 0) | (gb < 0)
        n_walk = int(walk.sum())
        counts["walked"] += n_walk
        counts["reused"] += len(walk) - n_walk
        return walk, has_edges(old.indptr, old.indices, ga, gb)

    return known
