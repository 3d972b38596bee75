"""Graph planners on the ``tra`` topology: ``dijkstra``, ``astar`` (compiled) and
``networkx`` (the same graph and costs through networkx, for users and as a reference)."""

from __future__ import annotations

import dataclasses
import itertools
import math
import threading
import time
import weakref
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

from topo_nav.core.params.planner import PlannerParams
from topo_nav.maps import TopoMap
from topo_nav.planners.clearance import wall_segments
from topo_nav.planners.errors import GoalNotOnMap, PlanningCancelled, StartNotOnMap
from topo_nav.planners.graph import TraversableGraph, build_graph, graph_support, map_fingerprint
from topo_nav.planners.graph_patch import IncrementalGraph
from topo_nav.planners.plan import CancelToken, Embodiment, Plan, polyline_length, poses_along
from topo_nav.planners.search import SearchWorkspace
from topo_nav.planners.snapping import (
    PoseRequest,
    StartNodes,
    parse_pose,
    points_clear,
    segment_clear,
    snap_goal,
    snap_start,
)
from topo_nav.planners.support import GroundSupport

_WARM: list[bool] = []  # non-empty once the compiled kernels are loaded in this process
# the shortcut's support (the graph's, its clearance widened by the smoothing margin),
# made once per graph support and margin: not on every query
_WIDENED: weakref.WeakKeyDictionary[GroundSupport, tuple[float, GroundSupport]] = (
    weakref.WeakKeyDictionary()
)


def _warm_up() -> None:
    """Compile (or load from numba's cache) the graph and search kernels once, so that
    no plan's time budget pays for compilation (a timeout must not depend on whether
    this is the process's first plan)."""
    if _WARM:
        return
    from topo_nav.planners.synthetic import lattice_map

    m = lattice_map(3)
    ws = SearchWorkspace(build_graph(m, PlannerParams(), Embodiment()))
    for heuristic in (False, True):
        ws.run(np.array([0], np.int64), np.zeros(1), 8, heuristic=heuristic)
    inc = IncrementalGraph(PlannerParams(), Embodiment())
    inc.update(m).id_order()  # a patch then merges the id order
    m.move_node(4, (1.1, 1.0, 0.0))
    g = inc.update(m)
    _path_cost(g.indptr, g.indices, g.weights, np.arange(2, dtype=np.int64))
    tree = g.tree()
    tree.query(np.zeros(2), k=2)  # type: ignore[attr-defined]
    tree.query_ball_point(np.zeros(2), 1.0)  # type: ignore[attr-defined]
    _WARM.append(True)


@nb.njit(cache=True)
def _path_cost(
    indptr: NDArray[np.int64],
    indices: NDArray[np.int32],
    weights: NDArray[np.float64],
    path: NDArray[np.int64],
) -> float:
    """Sum of the edge costs along ``path`` (graph indices), NaN when a hop is no edge."""
    total = 0.0
    for k in range(len(path) - 1):
        u, v = path[k], path[k + 1]
        lo, hi = indptr[u], indptr[u + 1]
        at = lo + np.searchsorted(indices[lo:hi], v)
        if at >= hi or indices[at] != v:
            return np.nan
        total += weights[at]
    return total


class GraphPlanner:
    """Shared machinery: the cached planning graph, snapping, blocking, the ``Plan``.

    Args:
        params: cost model, clearance, snap radius, time budget.
        embodiment: robot width / step / height (clearance and obstacle rules).
    """

    name = "graph"
    heuristic = False
    #: the node path is string-pulled over supported ground (``params.shortcut``);
    #: planners that smooth it their own way (``ompl``) set this False
    shortcuts = True

    def __init__(self, params: PlannerParams, *, embodiment: Embodiment | None = None) -> None:
        self.params = params
        self.embodiment = embodiment or Embodiment()
        _warm_up()
        self._graphs = IncrementalGraph(params, self.embodiment)
        self._cache: tuple[weakref.ref[TopoMap], TraversableGraph, SearchWorkspace] | None = None
        self._cache_lock = threading.Lock()

    @property
    def clearance(self) -> float:
        """Required xy distance (m) from obstacle nodes."""
        c = self.params.clearance
        return self.embodiment.half_width + self.params.clearance_margin if c is None else c

    # ------------------------------------------------------------------ graph cache
    @property
    def graphs(self) -> IncrementalGraph:
        """What keeps the planning graph up to date (``counts``, ``last_window``)."""
        return self._graphs

    def workspace(self, m: TopoMap) -> SearchWorkspace:
        """The search workspace of ``m``'s current planning graph (patched lazily where
        the map has changed since the last call, ``graph_patch.IncrementalGraph``). A
        new graph gets a new workspace (sized for it): a thread still searching the old
        one keeps its graph and arrays."""
        fp = map_fingerprint(m)
        with self._cache_lock:
            c = self._cache
            if c is not None and c[0]() is m and c[1].fingerprint == fp:
                return c[2]
            ws = SearchWorkspace(self._graphs.update(m))
            self._cache = (weakref.ref(m), ws.graph, ws)
            return ws

    def graph(self, m: TopoMap) -> TraversableGraph:
        return self.workspace(m).graph

    def path_cost(self, m: TopoMap, node_ids: ArrayLike) -> float | None:
        """Cost of the node path ``node_ids`` on ``m`` now, or ``None`` when it is no
        longer a path of the planning graph (a node deleted, made non-traversable or
        crowded by a new obstacle; an edge removed or grazing an obstacle)."""
        ids = np.asarray(node_ids, np.int64).reshape(-1)
        g = self.graph(m)
        gi = g.index_of_ids(ids)
        if len(gi) == 0 or np.any(gi < 0):
            return None
        total = float(_path_cost(g.indptr, g.indices, g.weights, gi))
        return None if math.isnan(total) else total

    # ------------------------------------------------------------------ planning
    def plan(
        self,
        m: TopoMap,
        start: ArrayLike | PoseRequest,
        goal: ArrayLike | PoseRequest,
        *,
        cancel: CancelToken | None = None,
        blocked_edges: frozenset[tuple[int, int]] | None = None,
        blocked_nodes: frozenset[int] | None = None,
        blocked_points: NDArray[np.float64] | None = None,
        explore: bool = False,
    ) -> Plan:
        """Cheapest path from ``start`` to ``goal`` ((x, y), (x, y, yaw), 4×4 poses or
        ``PoseRequest``s). A goal with a height (4×4, ``PoseRequest.z``) names a level of
        a multi-level map (``level_tolerance``); a 2-D goal takes the level nearest the
        start's.

        ``blocked_edges`` (id pairs, either order) and ``blocked_nodes`` (ids) are left
        out of this search only (unknown ids are ignored); so is every edge passing
        within the clearance of one of the ``blocked_points`` (P, 3) m (obstacles the
        map does not hold, e.g. the local layer's), which the shortcut keeps clear of
        too. With ``explore`` a goal the
        start cannot reach is treated like a goal in unknown space (the plan goes to the
        sub-goal) instead of raising ``NoPathFound``: a navigating robot closes the
        map's gaps by driving towards them.

        Raises:
            StartNotOnMap, GoalNotOnMap, GoalOccupied, NoPathFound, PlanningTimedOut,
            PlanningCancelled.
        """
        t0 = time.perf_counter()
        s_req = parse_pose(start, "start", StartNotOnMap)
        g_req = parse_pose(goal, "goal", GoalNotOnMap)
        if cancel is not None and cancel.cancelled:
            raise PlanningCancelled("planning cancelled by the caller")
        ws = self.workspace(m)
        g = ws.graph
        near_s = near_g = None
        if g.n_nodes and s_req.z is None and g_req.z is None:  # one KD-tree call for both
            both = np.empty((2, 2))
            both[0], both[1] = s_req.xy, g_req.xy
            d, i = g.tree().query(both)  # type: ignore[attr-defined]
            near_s, near_g = (float(d[0]), int(i[0])), (float(d[1]), int(i[1]))
        start_nodes = snap_start(
            g,
            s_req,
            self.params.snap_radius,
            first_mile=self.params.first_mile_radius,
            clearance=self.clearance,
            nearest=near_s,
            climb=(
                self.embodiment.max_step_height,
                math.tan(math.radians(self.params.max_slope_deg)),
                self.params.level_tolerance,
            ),
            walls=lambda: wall_segments(m, g),
        )
        node_mask, edge_mask, exclude = self._masks(
            g, blocked_edges, blocked_nodes, start_nodes.nodes
        )
        points = None if blocked_points is None else np.asarray(blocked_points, np.float64)
        if points is not None and len(points):
            points = points.reshape(-1, 3)
            near = self._point_edges(g, points)
            edge_mask = near if edge_mask is None else edge_mask | near
            start_nodes = self._away_from_points(
                g, s_req, start_nodes, points, edge_mask, node_mask
            )
        level = None
        if g_req.z is not None:  # the goal names a level
            level = self.params.level_tolerance
        elif s_req.z is not None and g.n_nodes:  # a 2-D goal takes the robot's level
            here = s_req.z if start_nodes.first_mile else g.pos[start_nodes.nodes[0], 2]
            g_req = PoseRequest(g_req.xy, float(here), g_req.yaw)
        dst, subgoal = snap_goal(
            g,
            g_req,
            start_nodes,
            self.params.snap_radius,
            self.clearance,
            explore=explore,
            exclude=exclude,
            open_frontier=self.params.open_frontier,
            nearest=near_g,
            subgoal_rule=self.params.subgoal_rule,
            origin_xy=s_req.xy,
            subgoal_cell=self.params.subgoal_cell,
            subgoal_min_distance=self.params.subgoal_min_distance,
            level=level,
        )
        hit = (
            ([0] if int(start_nodes.nodes[0]) == dst else [])
            if len(start_nodes.nodes) == 1
            else np.flatnonzero(start_nodes.nodes == dst).tolist()
        )
        if hit:
            path, cost = np.array([dst], np.int64), float(start_nodes.costs[hit[0]])
        else:
            path, cost = self._search(
                ws,
                start_nodes.nodes,
                start_nodes.costs,
                dst,
                node_mask,
                edge_mask,
                cancel,
                # the budget is the search's: building or patching the graph (the
                # first plan on a big map) is not cut short by it
                time.perf_counter() + self.params.timeout_s,
            )
        # a one-node path (start and goal snapped to the same node) still starts at the
        # robot, as a Nav2 planner's path does: two poses at least
        lone = len(path) == 1 and float(np.hypot(*(g.pos[path[0], :2] - s_req.xy))) > 1e-6
        mile = start_nodes.by_mile(int(path[0]))
        first = s_req if mile or lone else None
        if self.shortcuts and self.params.shortcut:
            xy = self._shortcut(m, g, path, s_req, None if subgoal else g_req, mile, points)
            return self._make_plan(m, g, path, cost, g_req, subgoal, t0, drive_xy=xy)
        return self._make_plan(m, g, path, cost, g_req, subgoal, t0, first)

    def _point_edges(self, g: TraversableGraph, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(CSR entries,) the edges passing within the clearance of ``points`` (P, 3)
        in the body band of their lower end (``graph_rules.grazing_pairs``)."""
        from topo_nav.planners.graph_rules import csr_pairs, grazing_pairs

        pairs = csr_pairs(g.indptr, g.indices)
        hit = pairs[grazing_pairs(g.pos, pairs, points, self.clearance, g.body)]
        mask = np.zeros(len(g.indices), np.bool_)
        for u, v in hit.tolist():
            mask[g.edge_entries(u, v)] = True
        return mask

    def _away_from_points(
        self,
        g: TraversableGraph,
        s_req: PoseRequest,
        start: StartNodes,
        points: NDArray[np.float64],
        edge_mask: NDArray[np.bool_],
        node_mask: NDArray[np.bool_] | None,
    ) -> StartNodes:
        """When the ``points`` (P, 3) block every edge of the start node (the robot stands
        beside a local obstacle, within the clearance of it), the search starts instead
        from the other nodes within the snap radius on the robot's level that keep an
        open edge, each entered by a first mile that gets no nearer to a point or an
        obstacle node than the robot already is."""
        if len(start.nodes) != 1 or start.first_mile:
            return start
        u = int(start.nodes[0])
        lo, hi = int(g.indptr[u]), int(g.indptr[u + 1])
        if hi == lo or not edge_mask[lo:hi].all():
            return start
        pts = np.ascontiguousarray(points[:, :2])
        keep = []
        for i in g.tree().query_ball_point(s_req.xy, self.params.snap_radius):  # type: ignore[attr-defined]
            a, b = int(g.indptr[i]), int(g.indptr[i + 1])
            if i == u or b == a or edge_mask[a:b].all() or (node_mask is not None and node_mask[i]):
                continue
            if abs(float(g.pos[i, 2] - g.pos[u, 2])) > self.params.level_tolerance:
                continue
            end = g.pos[i, :2]
            if points_clear(pts, s_req.xy, end, self.clearance) and segment_clear(
                g, s_req.xy, end, self.clearance
            ):
                keep.append(i)
        if not keep:
            return start
        nodes = np.array(keep, np.int64)
        d = np.hypot(*(g.pos[nodes, :2] - s_req.xy).T)
        return StartNodes(nodes, d, False, np.ones(len(nodes), bool))

    def _masks(
        self,
        g: TraversableGraph,
        blocked_edges: frozenset[tuple[int, int]] | None,
        blocked_nodes: frozenset[int] | None,
        srcs: NDArray[np.int64],
    ) -> tuple[NDArray[np.bool_] | None, NDArray[np.bool_] | None, NDArray[np.bool_] | None]:
        """(node mask of the search, edge mask of the search, goal exclusion mask): a
        blocked start node stays searchable (the robot stands on it) but is never the
        goal or sub-goal."""
        node_mask = edge_mask = exclude = None
        if blocked_nodes:
            gi = g.index_of_ids(np.fromiter(blocked_nodes, np.int64, len(blocked_nodes)))
            gi = gi[gi >= 0]
            if len(gi):
                exclude = np.zeros(g.n_nodes, np.bool_)
                exclude[gi] = True
                node_mask = exclude.copy()
                node_mask[srcs] = False
        if blocked_edges:
            pairs = np.array(sorted(blocked_edges), np.int64).reshape(-1, 2)
            gu, gv = g.index_of_ids(pairs[:, 0]), g.index_of_ids(pairs[:, 1])
            entries = [
                e
                for u, v in zip(gu, gv, strict=True)
                if u >= 0 and v >= 0
                for e in g.edge_entries(int(u), int(v))
            ]
            if entries:
                edge_mask = np.zeros(len(g.indices), np.bool_)
                edge_mask[entries] = True
        return node_mask, edge_mask, exclude

    def _search(
        self,
        ws: SearchWorkspace,
        srcs: NDArray[np.int64],
        src_cost: NDArray[np.float64],
        dst: int,
        node_mask: NDArray[np.bool_] | None,
        edge_mask: NDArray[np.bool_] | None,
        cancel: CancelToken | None,
        deadline: float,
    ) -> tuple[NDArray[np.int64], float]:
        return ws.run(
            srcs,
            src_cost,
            dst,
            heuristic=self.heuristic,
            node_blocked=node_mask,
            edge_blocked=edge_mask,
            cancel=cancel,
            deadline=deadline,
        )

    def _shortcut(
        self,
        m: TopoMap,
        g: TraversableGraph,
        path: NDArray[np.int64],
        start: PoseRequest,
        goal: PoseRequest | None,
        first_mile: bool,
        points: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """(K, 2) the node path string-pulled over supported ground
        (``support.GroundSupport.shortcut``), from the exact start and to the exact
        ``goal`` (None: a sub-goal) where the ground to them is supported too; a first
        mile is kept as it is; ``points`` (P, 3) are obstacles too. At least two points."""
        base = graph_support(m, g, self.params)
        # the shortcut runs close to corners, and an obstacle's corner lies up to
        # ~V_thv/3 outside the segment joining its nearest surface nodes: the smoothing
        # margin on top of the clearance, as for OMPL's smoothing
        margin = self.params.smoothing_margin
        got = _WIDENED.get(base)
        if got is None or got[0] != margin:
            got = (margin, dataclasses.replace(base, clearance=base.clearance + margin))
            _WIDENED[base] = got
        sup = got[1]
        if points is not None and len(points):
            sup = sup.with_obstacles(points)
        pts = g.pos[path]
        nor = m.state.nor[g.slots[path]]
        fixed = 0

        def at(req: PoseRequest, node: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.array([req.xy[0], req.xy[1], node[2] if req.z is None else req.z])

        s3 = at(start, pts[0])
        if first_mile:
            pts, nor, fixed = np.vstack([s3, pts]), np.vstack([nor[:1], nor]), 2
        elif float(np.hypot(*(s3[:2] - pts[0, :2]))) > 1e-6 and sup.supported(s3, pts[0]):
            pts, nor = np.vstack([s3, pts]), np.vstack([nor[:1], nor])
        if goal is not None:
            g3 = at(goal, pts[-1])
            if float(np.hypot(*(g3[:2] - pts[-1, :2]))) > 1e-6 and sup.supported(pts[-1], g3):
                pts, nor = np.vstack([pts, g3]), np.vstack([nor, nor[-1:]])
        xy = sup.shortcut(pts, nor, fixed)[:, :2]
        if len(xy) == 1:  # a one-node plan still starts at the robot, as a Nav2 path does
            xy = np.vstack([start.xy[None], xy])
        return np.ascontiguousarray(xy)

    def _make_plan(
        self,
        m: TopoMap,
        g: TraversableGraph,
        path: NDArray[np.int64],
        cost: float,
        goal: PoseRequest,
        subgoal: bool,
        t0: float,
        first_mile: PoseRequest | None = None,
        drive_xy: NDArray[np.float64] | None = None,
    ) -> Plan:
        """The ``Plan`` of graph path ``path``; with ``first_mile`` the drivable path
        starts at that (off-graph) start; ``drive_xy`` (K, 2) is the polyline to drive
        when the caller made it (the shortcut)."""
        positions = g.pos[path].copy()
        if drive_xy is not None:
            xy = drive_xy
        else:
            xy = self._drive_xy(m, g, positions[:, :2], None if subgoal else goal.xy)
            if first_mile is not None:
                xy = np.vstack([first_mile.xy[None], xy])
        poses = poses_along(xy, None if subgoal else goal.yaw)
        return Plan(
            node_ids=g.ids[path].copy(),
            poses=poses,
            positions=positions,
            cost=float(cost),
            length=polyline_length(poses),
            planning_time=time.perf_counter() - t0,
            planner=self.name,
            subgoal=subgoal,
            goal=goal.xy.copy(),
            revision=m.revision,
        )

    def _drive_xy(
        self,
        m: TopoMap,
        g: TraversableGraph,
        xy: NDArray[np.float64],
        target: NDArray[np.float64] | None,
    ) -> NDArray[np.float64]:
        """The (K, 2) m polyline to drive through the node path ``xy``, ending at
        ``target`` (2,) when it is the exact goal; the graph planners drive the nodes."""
        return xy


class DijkstraPlanner(GraphPlanner):
    """Compiled Dijkstra with early exit."""

    name = "dijkstra"
    heuristic = False


class AStarPlanner(GraphPlanner):
    """Compiled A* with the (admissible, consistent) Euclidean heuristic."""

    name = "astar"
    heuristic = True


def _networkx() -> Any:
    """The networkx module (the ``networkx`` extra), or ``PlannerDependencyError``."""
    try:
        import networkx
    except ModuleNotFoundError as exc:
        if exc.name != "networkx":
            raise
        from topo_nav.planners.errors import PlannerDependencyError

        raise PlannerDependencyError("networkx", "networkx") from None
    return networkx


class NetworkxPlanner(GraphPlanner):
    """The same planning graph and costs searched with ``networkx.astar_path``.

    Slow (pure Python); it exists so users can check or extend the search with their own
    graph algorithms, and as the in-process baseline of ``topo-nav bench``.
    """

    name = "networkx"
    heuristic = True

    def __init__(self, params: PlannerParams, *, embodiment: Embodiment | None = None) -> None:
        super().__init__(params, embodiment=embodiment)
        self._nx: tuple[weakref.ref[TraversableGraph], Any] | None = None

    def nx_graph(self, g: TraversableGraph) -> Any:
        """networkx.Graph over graph indices with ``weight`` = edge cost."""
        nx = _networkx()

        if self._nx is not None and self._nx[0]() is g:
            return self._nx[1]
        graph = nx.Graph()
        graph.add_nodes_from(range(g.n_nodes))
        src = np.repeat(np.arange(g.n_nodes), np.diff(g.indptr))
        graph.add_weighted_edges_from(
            zip(src.tolist(), g.indices.tolist(), g.weights.tolist(), strict=True)
        )
        self._nx = (weakref.ref(g), graph)
        return graph

    def _search(
        self,
        ws: SearchWorkspace,
        srcs: NDArray[np.int64],
        src_cost: NDArray[np.float64],
        dst: int,
        node_mask: NDArray[np.bool_] | None,
        edge_mask: NDArray[np.bool_] | None,
        cancel: CancelToken | None,
        deadline: float,
    ) -> tuple[NDArray[np.int64], float]:
        from topo_nav.planners.errors import NoPathFound, PlanningTimedOut

        nx = _networkx()

        g = ws.graph
        graph = self.nx_graph(g)
        pos = g.pos
        src = int(srcs[0])
        if len(srcs) > 1 or float(src_cost[0]) != 0.0:
            # a first mile: a virtual source joined to every entry node at its cost
            graph = graph.copy()
            src = -1
            for node, c in zip(srcs.tolist(), src_cost.tolist(), strict=True):
                graph.add_edge(-1, node, weight=c)
        blocked_pairs: set[tuple[int, int]] = set()
        if edge_mask is not None:
            src_of = np.repeat(np.arange(g.n_nodes), np.diff(g.indptr))
            for e in np.flatnonzero(edge_mask):
                blocked_pairs.add((int(src_of[e]), int(g.indices[e])))

        def weight(u: int, v: int, data: dict[str, float]) -> float | None:
            if node_mask is not None and ((u >= 0 and node_mask[u]) or node_mask[v]):
                return None
            if (u, v) in blocked_pairs or (v, u) in blocked_pairs:
                return None
            return data["weight"]

        def h(u: int, v: int) -> float:
            return 0.0 if u < 0 else float(np.linalg.norm(pos[u] - pos[v]))

        try:
            path = nx.astar_path(graph, src, dst, heuristic=h, weight=weight)
        except nx.NetworkXNoPath:
            raise NoPathFound(
                f"no traversable path from node {int(g.ids[srcs[0]])} to node {int(g.ids[dst])}"
            ) from None
        if time.perf_counter() > deadline:
            raise PlanningTimedOut("planning took longer than its time budget")
        if cancel is not None and cancel.cancelled:
            raise PlanningCancelled("planning cancelled by the caller")
        cost = float(sum(graph[u][v]["weight"] for u, v in itertools.pairwise(path)))
        return np.asarray(path, np.int64), cost
