"""Start and goal: parsing the request, snapping to graph nodes, the sub-goal rule."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from topo_nav.core.pose import yaw_of
from topo_nav.planners.errors import GoalOccupied, NoPathFound, StartNotOnMap
from topo_nav.planners.frontier import optimistic_cost
from topo_nav.planners.graph import TraversableGraph
from topo_nav.planners.plan import PoseRequest

__all__ = [
    "PoseRequest",
    "StartNodes",
    "at_start_level",
    "parse_pose",
    "points_clear",
    "segment_clear",
    "segments_clear",
    "snap_goal",
    "snap_start",
]

# k nearest graph nodes inspected when a z is known or an isolated node is nearest
_K = 8
#: a frontier is on a goal's level when within this height (m) of it: the lower half of
#: a ramp is within the goal tolerance of the floor but leads up, not under the deck
FRONTIER_LEVEL = 0.2


def parse_pose(value: ArrayLike | PoseRequest, what: str, error: type[Exception]) -> PoseRequest:
    """Accept (x, y), (x, y, yaw), a 4×4 pose (its z is the height) or a
    ``PoseRequest``; ``error`` is raised for anything else."""
    if isinstance(value, PoseRequest):
        vals = [*value.xy.tolist(), *(v for v in (value.z, value.yaw) if v is not None)]
        if value.xy.shape != (2,) or not all(math.isfinite(v) for v in vals):
            raise error(f"{what} must be finite, got {value}")
        return value
    if isinstance(value, np.ndarray) and value.ndim == 1 and value.shape[0] in (2, 3):
        value = value.tolist()
    if isinstance(value, (tuple, list)) and len(value) in (2, 3):
        try:  # fast path for plain numbers (the common call)
            vals = [float(v) for v in value]
        except (TypeError, ValueError):
            vals = []
        if len(vals) == len(value):
            if not all(math.isfinite(v) for v in vals):
                raise error(f"{what} must be finite, got {vals}")
            return PoseRequest(np.array(vals[:2]), None, vals[2] if len(vals) == 3 else None)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise error(f"{what} must be (x, y), (x, y, yaw) or a 4x4 pose, got {value!r}") from None
    if arr.shape == (4, 4):
        if not np.all(np.isfinite(arr)):
            raise error(f"{what} pose must be finite, got NaN or infinity")
        return PoseRequest(arr[:2, 3].copy(), float(arr[2, 3]), yaw_of(arr), arr[:3, 2].copy())
    flat = arr.reshape(-1)
    if arr.ndim > 1 or flat.shape not in ((2,), (3,)):
        raise error(f"{what} must be (x, y), (x, y, yaw) or a 4x4 pose, got shape {arr.shape}")
    if not np.all(np.isfinite(flat)):
        raise error(f"{what} must be finite, got {flat.tolist()}")
    return PoseRequest(flat[:2].copy(), None, float(flat[2]) if len(flat) == 3 else None)


def _candidates(
    g: TraversableGraph,
    req: PoseRequest,
    radius: float,
    k_max: int = _K,
    level: float | None = None,
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Graph nodes within ``radius`` (xy) of the request, nearest first (at most k_max);
    with ``level`` (m) and a request height, only nodes within ``level`` of it (the
    level it names: a platform's top, not the floor under it)."""
    tree = g.tree()
    if tree is None:
        return np.zeros(0, np.int64), np.zeros(0)
    k = min(k_max, g.n_nodes)
    d, i = tree.query(req.xy, k=k, distance_upper_bound=radius)  # type: ignore[attr-defined]
    d, i = np.atleast_1d(d), np.atleast_1d(i)
    ok = np.isfinite(d)
    i, d = i[ok].astype(np.int64), d[ok]
    if level is not None and req.z is not None and len(i):
        on = np.abs(g.pos[i, 2] - req.z) <= level
        i, d = i[on], d[on]
    return i, d


def at_start_level(
    g: TraversableGraph, req: PoseRequest, idx: NDArray[np.int64]
) -> NDArray[np.int64]:
    """The nodes of ``idx`` a robot standing at ``req`` can drive onto without climbing:
    at most ``max_step_height`` above or below its ground, measured along the pose's up
    axis (z when it came without one). All of ``idx`` when ``req`` has no z.

    Why: a start is joined to graph nodes it has no edge to (the nearest node within
    the snap radius). The top of a crate lower than the sensor is scanned as flat
    traversable ground, an island the graph never links to the floor (its rim is a
    step, not a slope); joined to the start, it became a place the plan drove onto,
    through the crate's side. First miles farther out keep their own climb rule
    (``_first_mile_candidates``), which lets a start reach up a ramp.
    """
    if req.z is None or len(idx) == 0:
        return idx
    up = np.array([0.0, 0.0, 1.0]) if req.up is None else req.up
    rel = g.pos[idx] - np.array([req.xy[0], req.xy[1], req.z])
    return idx[np.abs(rel @ up) <= g.body.max_step_height]


def _pick(g: TraversableGraph, req: PoseRequest, idx: NDArray[np.int64]) -> int:
    """The candidate nearest in 3-D when z is known, else the first (nearest in xy)."""
    if req.z is None or len(idx) == 1:
        return int(idx[0])
    d3 = np.hypot(np.hypot(*(g.pos[idx, :2] - req.xy).T), g.pos[idx, 2] - req.z)
    return int(idx[int(np.argmin(d3))])


def segment_clear(
    g: TraversableGraph,
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    clearance: float,
    walls: NDArray[np.float64] | None = None,
) -> bool:
    """True when the xy segment a→b keeps ``clearance`` from every obstacle node and
    from every wall segment of ``walls`` (S, 4) x0, y0, x1, y1 (``clearance.
    wall_segments``: the faces the nodes stand for, so a first mile does not graze a
    wall's end or a block's corner past its last node). An obstacle already closer than
    that to the start a (the robot stands there, next to a wall) only has to be kept no
    nearer than it is."""
    if not points_clear(g.obstacle_xy, a, b, clearance):
        return False
    return walls is None or segments_clear(walls, a, b, clearance)


def segments_clear(
    seg: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64], clearance: float
) -> bool:
    """``points_clear`` against the xy segments ``seg`` (S, 4) x0, y0, x1, y1: their
    exact distance to a→b (0 where they cross), each kept no nearer than it is to a."""
    if len(seg) == 0 or clearance <= 0.0:
        return True
    p, q = seg[:, :2], seg[:, 2:]
    a = np.asarray(a, np.float64)[:2]
    b = np.asarray(b, np.float64)[:2]
    d = np.minimum(
        np.minimum(_point_segment(p, a, b), _point_segment(q, a, b)),
        np.minimum(_point_segment(a[None], p, q), _point_segment(b[None], p, q)),
    )
    d[_crossing(p, q, a, b)] = 0.0
    need = np.minimum(clearance, _point_segment(a[None], p, q) - 1e-6)
    return bool(np.all(d >= need))


def _point_segment(
    x: NDArray[np.float64], p: NDArray[np.float64], q: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Distance of the points ``x`` (N, 2) (or one, broadcast) to the segments p→q
    ((N, 2) or one (2,))."""
    pq = q - p
    den = np.maximum(np.sum(pq * pq, axis=-1), 1e-12)
    t = np.clip(np.sum((x - p) * pq, axis=-1) / den, 0.0, 1.0)
    foot = p + t[..., None] * pq
    return np.asarray(np.hypot(*(x - foot).T))


def _crossing(
    p: NDArray[np.float64], q: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """(S,) whether segment p→q properly crosses a→b (strict orientation test)."""

    def orient(u: NDArray[np.float64], v: NDArray[np.float64], w: NDArray[np.float64]) -> Any:
        return np.sign(
            (v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1])
            - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])
        )

    return np.asarray(
        (orient(p, q, a) * orient(p, q, b) < 0) & (orient(a, b, p) * orient(a, b, q) < 0)
    )


def points_clear(
    obst: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64], clearance: float
) -> bool:
    """``segment_clear`` against the xy points ``obst`` (P, 2)."""
    if len(obst) == 0 or clearance <= 0.0:
        return True
    ab = b - a
    t = np.clip((obst - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    d = np.hypot(*(obst - (a + t[:, None] * ab)).T)
    need = np.minimum(clearance, np.hypot(*(obst - a).T) - 1e-6)
    return bool(np.all(d >= need))


@dataclass(frozen=True)
class StartNodes:
    """Where a search starts: graph ``nodes`` entered at ``costs`` (a first mile's
    length, 0 for a start on the map); ``first_mile`` when the start was off the graph;
    ``miles`` (per node, default all ``first_mile``) which nodes are entered by a first
    mile (a start on a small island of the map may also leave it by one)."""

    nodes: NDArray[np.int64]
    costs: NDArray[np.float64]
    first_mile: bool
    miles: NDArray[np.bool_] | None = None

    def by_mile(self, node: int) -> bool:
        """Whether a path starting at graph node ``node`` starts with a first mile."""
        if self.miles is None:
            return self.first_mile
        at = np.flatnonzero(self.nodes == node)
        return bool(self.miles[at[0]]) if len(at) else self.first_mile


def _first_mile_candidates(
    g: TraversableGraph,
    req: PoseRequest,
    first_mile: float,
    clearance: float,
    per_component: int = 4,
    tries: int = 24,
    skip_component: int | None = None,
    climb: tuple[float, float, float] | None = None,
    walls: Callable[[], NDArray[np.float64]] | None = None,
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Graph nodes with an edge within ``first_mile`` of the start whose straight segment
    from it is clear: up to ``per_component`` of every component (the nearest clear ones,
    looking at its ``tries`` nearest), so a farther island of the map is not crowded out
    by a nearer one; none of ``skip_component``. With a start height and ``climb``
    (max step m, tan max slope, level tolerance m), only nodes the robot could climb to
    over the distance and on its level (a first mile crosses unseen ground, never a
    platform's edge). With ``walls`` (made on first need: ``clearance.wall_segments``)
    the segment also keeps the clearance from the faces the obstacle nodes stand for.
    Nearest first."""
    tree = g.tree()
    idx = np.asarray(tree.query_ball_point(req.xy, first_mile), np.int64)  # type: ignore[attr-defined]
    idx = idx[g.indptr[idx + 1] > g.indptr[idx]]
    if skip_component is not None:
        idx = idx[g.component[idx] != skip_component]
    if len(idx) == 0:
        return idx, np.zeros(0)
    d = np.hypot(*(g.pos[idx, :2] - req.xy).T)
    if climb is not None and req.z is not None:
        dz = np.abs(g.pos[idx, 2] - req.z)
        ok = dz <= np.minimum(climb[0] + d * climb[1], climb[2])
        # a climb ends only on a surface that comes down to the start's level (a ramp),
        # not on an island above it: a crate lower than the sensor has a flat top 1.5 m
        # away that the slope allowance reaches (random-layout-change-0-12 drove into it)
        level = np.unique(g.component[np.abs(g.pos[:, 2] - req.z) <= climb[0]])
        ok &= (dz <= climb[0]) | np.isin(g.component[idx], level)
        idx, d = idx[ok], d[ok]
    order = np.lexsort((d, g.component[idx]))
    picked: list[int] = []
    seen: dict[int, list[int]] = {}  # component -> [tried, kept]
    wall_seg = None if walls is None else walls()
    obst = _obstacles_at_level(g, req)
    for k in order.tolist():
        c = int(g.component[idx[k]])
        tried, kept = seen.setdefault(c, [0, 0])
        if kept >= per_component or tried >= tries:
            continue
        seen[c][0] += 1
        end = g.pos[idx[k], :2]
        if points_clear(obst, req.xy, end, clearance) and (
            wall_seg is None or segments_clear(wall_seg, req.xy, end, clearance)
        ):
            seen[c][1] += 1
            picked.append(k)
    sel = np.array(sorted(picked, key=lambda k: d[k]), np.int64)
    return idx[sel], d[sel]


def _obstacles_at_level(g: TraversableGraph, req: PoseRequest) -> NDArray[np.float64]:
    """(O', 2) the obstacle nodes a first mile from ``req`` keeps clear of: those in the
    body band of their nearest graph node (``g.obstacle_xy``) and, with a start height,
    those in the band of the start's own ground too.

    Why: the side of a crate lower than the sensor has its nearest graph nodes on the
    crate's flat, traversable top, so it lies below their band and was no obstacle; a
    robot on the floor beside it took a 5.6 m first mile straight through the crate
    (random-layout-change-0-12, `visibility`, `free_area` and `free_area_paper`)."""
    if req.z is None or len(g.obstacle_pos) == 0:
        return g.obstacle_xy
    dz = g.obstacle_pos[:, 2] - req.z
    mine = g.obstacle_pos[(dz >= -g.body.max_step_height) & (dz <= g.body.height), :2]
    return np.ascontiguousarray(np.unique(np.vstack([g.obstacle_xy, mine]), axis=0))


def _nearest_level(
    g: TraversableGraph, pool: NDArray[np.int64], z: float, level: float
) -> NDArray[np.int64]:
    """The nodes of ``pool`` on the level of height ``z`` (within ``level`` m), or else
    those within ``level`` of the pool's nearest height to it."""
    dz = np.abs(g.pos[pool, 2] - z)
    on = pool[dz <= level]
    if len(on) or len(pool) == 0:
        return on if len(on) else pool
    return pool[dz <= float(dz.min()) + level]


def snap_start(
    g: TraversableGraph,
    req: PoseRequest,
    radius: float,
    *,
    first_mile: float = 0.0,
    clearance: float = 0.0,
    nearest: tuple[float, int] | None = None,
    climb: tuple[float, float, float] | None = None,
    walls: Callable[[], NDArray[np.float64]] | None = None,
) -> StartNodes:
    """The start node: the nearest graph node within ``radius``, preferring nodes with at
    least one edge (a lone node next to the start is usually a box top). With none
    there, every node within ``first_mile`` whose straight segment from the start keeps
    ``clearance`` from all obstacle nodes, each entered at the segment's length (the
    search picks the first mile that gives the cheapest path). With a start height, a
    start on the map may also leave its component by such a first mile (the robot's
    own footprint is an island of the map until the floor it drives onto joins it), and
    first miles stay on the robot's level (``climb``: max step m, tan max slope, level
    tolerance m).
    ``nearest`` is the (distance, index) of the nearest graph node when the caller
    already has it; ``walls`` makes the wall segments first miles keep clear of too
    (called once, only when a first mile is looked for).
    """
    if g.n_nodes == 0:
        raise StartNotOnMap("the map has no traversable nodes yet")
    if req.z is None:  # fast path: the nearest node, when it has an edge
        d1, i1 = nearest if nearest is not None else g.tree().query(req.xy)  # type: ignore[attr-defined]
        if d1 <= radius and g.indptr[i1 + 1] > g.indptr[i1]:
            return StartNodes(np.array([i1], np.int64), np.zeros(1), False)
    idx = at_start_level(g, req, _candidates(g, req, radius)[0])
    if len(idx):
        connected = idx[(g.indptr[idx + 1] - g.indptr[idx]) > 0]
        node = _pick(g, req, connected if len(connected) else idx)
        one = StartNodes(np.array([node], np.int64), np.zeros(1), False)
        if req.z is None or first_mile <= radius:
            return one
        far, d = _first_mile_candidates(
            g,
            req,
            first_mile,
            clearance,
            skip_component=int(g.component[node]),
            climb=climb,
            walls=walls,
        )
        if len(far) == 0:
            return one
        miles = np.concatenate([[False], np.ones(len(far), bool)])
        return StartNodes(np.concatenate([[node], far]), np.concatenate([[0.0], d]), False, miles)
    if first_mile > radius:
        far, d = _first_mile_candidates(g, req, first_mile, clearance, climb=climb, walls=walls)
        if len(far):
            return StartNodes(far, d, True)
    where = f"start ({req.xy[0]:.2f}, {req.xy[1]:.2f})"
    level = at_start_level(g, req, np.arange(g.n_nodes, dtype=np.int64))
    if len(level) == 0:
        raise StartNotOnMap(
            f"{where}: no traversable node at its level z = {req.z:.2f} m "
            f"(within a {g.body.max_step_height:.2f} m step)"
        )
    dmin = float(np.min(np.hypot(*(g.pos[level, :2] - req.xy).T)))
    at = "" if req.z is None else " at its level"
    raise StartNotOnMap(
        f"{where} is {dmin:.2f} m from the nearest traversable node{at} "
        f"(snap radius {radius:.2f} m"
        + (f", no clear first mile within {first_mile:.2f} m)" if first_mile > radius else ")")
    )


def snap_goal(
    g: TraversableGraph,
    req: PoseRequest,
    start: StartNodes,
    radius: float,
    clearance: float,
    *,
    explore: bool = False,
    exclude: NDArray[np.bool_] | None = None,
    open_frontier: float = 0.0,
    nearest: tuple[float, int] | None = None,
    subgoal_rule: str = "nearest",
    origin_xy: NDArray[np.float64] | None = None,
    subgoal_cell: float = 0.2,
    subgoal_min_distance: float = 0.0,
    level: float | None = None,
) -> tuple[int, bool]:
    """(graph index, is_subgoal) of the goal.

    With ``level`` (m) a goal height names a level: only nodes within ``level`` of it
    are the goal (else it is in unknown space at that level), and a sub-goal is a
    frontier on that level (within ``FRONTIER_LEVEL``), or else one as near to it in
    height as any (the top of a ramp seen from the floor below the platform it climbs
    to). Without ``level`` a
    height only prefers the nearest of the candidates in 3-D.

    1. A node of a start component within ``radius``: the goal node.
    2. Else an obstacle node within ``clearance``: ``GoalOccupied``.
    3. Else a node of another component within ``radius``: ``NoPathFound`` (with
       ``explore``, the sub-goal of 4: the map may just have a gap).
    4. Else the goal is in unknown space: the sub-goal, a contour node of a start
       component. ``subgoal_rule="nearest"`` (IEEE Access 2024): the one nearest to the
       goal in xy; with ``open_frontier`` > 0, candidates at least that far (m) from
       every obstacle node are preferred when there are any. ``"optimistic"``: the one
       with the least ``frontier.optimistic_cost`` from ``origin_xy`` (the robot, (2,)
       m), on a grid of ``subgoal_cell`` m, among those at least
       ``subgoal_min_distance`` (m) from the robot when there are any; the nearest rule
       when no candidate reaches the goal through known-free or unknown space.

    Nodes flagged in ``exclude`` (graph-index mask: blocked, visited frontiers) are
    never chosen.
    """
    if req.z is None and exclude is None:  # fast path: the nearest node, when reachable
        d1, i1 = nearest if nearest is not None else g.tree().query(req.xy)  # type: ignore[attr-defined]
        if d1 <= radius:
            c1 = g.component[i1]
            if len(start.nodes) == 1:
                if c1 == g.component[start.nodes[0]]:
                    return int(i1), False
            elif np.any(g.component[start.nodes] == c1):
                return int(i1), False
    comps = np.unique(g.component[start.nodes])
    idx, _ = _candidates(g, req, radius, level=level)
    if exclude is not None:
        idx = idx[~exclude[idx]]
    same = idx[np.isin(g.component[idx], comps)]
    if len(same):
        return _pick(g, req, same), False
    where = f"goal ({req.xy[0]:.2f}, {req.xy[1]:.2f})"
    if len(g.obstacle_xy) and clearance > 0.0:
        d_obst = np.min(np.hypot(*(g.obstacle_xy - req.xy).T))
        if d_obst < clearance:
            raise GoalOccupied(
                f"{where} is {d_obst:.2f} m from an obstacle node (clearance {clearance:.2f} m)"
            )
    if len(idx) and not explore:
        raise NoPathFound(f"{where} is on the map but not reachable from the start")
    member_mask = np.isin(g.component, comps)
    if exclude is not None:
        member_mask &= ~exclude
    members = np.flatnonzero(member_mask)
    if len(members) == 0:
        raise NoPathFound(f"{where}: every reachable frontier node is excluded")
    frontier = members[g.contour[members]]
    pool = frontier if len(frontier) else members
    if level is not None and req.z is not None:
        pool = _nearest_level(g, pool, req.z, min(level, FRONTIER_LEVEL))
    if subgoal_rule == "optimistic" and len(pool) > 1:
        robot = g.pos[start.nodes[0], :2] if origin_xy is None else origin_xy
        # a contour node beside the robot borders floor the sensor cannot see from here
        # (its blind zone); driving there reveals nothing, so it is a last resort
        away = pool[np.hypot(*(g.pos[pool, :2] - robot).T) >= subgoal_min_distance]
        cands = away if len(away) else pool
        cost = optimistic_cost(
            robot, g.pos[cands, :2], req.xy, g.obstacle_xy, clearance, subgoal_cell
        )
        if np.isfinite(cost).any():
            return int(cands[int(np.argmin(cost))]), True
    if open_frontier > 0.0 and len(pool) and len(g.obstacle_xy):
        # prefer contour nodes that border unknown space over those that border an
        # obstacle (the face of a box is a contour, not a way on)
        from scipy.spatial import cKDTree

        d_obst, _ = cKDTree(g.obstacle_xy).query(g.pos[pool, :2])
        far = pool[d_obst >= open_frontier]
        pool = far if len(far) else pool
    d = np.hypot(*(g.pos[pool, :2] - req.xy).T)
    return int(pool[int(np.argmin(d))]), True
