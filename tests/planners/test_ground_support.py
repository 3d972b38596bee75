"""Ground support: the compiled walk against a plain-Python twin, hand-built cases with
known answers, the ground-support links, the shortcut, unknown nodes and level goals."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np
import pytest

from topo_nav.maps import TopoMap
from topo_nav.maps import state as S
from topo_nav.planners import NoPathFound, PlannerParams, PoseRequest, get_planner
from topo_nav.planners.graph import build_graph, graph_support
from topo_nav.planners.graph_planners import GraphPlanner
from topo_nav.planners.plan import Embodiment, polyline_length
from topo_nav.planners.support import GroundSupport, ground_support

BODY = Embodiment(half_width=0.23, max_step_height=0.05, height=0.6)
SLOPE = math.radians(20.0)


def walk_reference(sup: GroundSupport, a: np.ndarray, b: np.ndarray) -> bool:
    """The walk of ``planners.support`` in plain Python over every node and obstacle."""
    pos, nor = sup.nodes.pos, sup.normals
    opos = sup.obstacles.pos
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    k = max(1, math.ceil(length / sup.step))
    ds = length / k
    allow = sup.body.max_step_height + ds * math.tan(sup.max_slope)
    c = sup.clearance

    def blocked(x: float, y: float, z: float) -> bool:
        if c <= 0.0 or len(opos) == 0:
            return False
        reach = math.sqrt(c * c + 0.25 * ds * ds)
        ab = b[:2] - a[:2]
        for o, depth in zip(opos, sup.depth, strict=True):
            if (o[0] - x) ** 2 + (o[1] - y) ** 2 > reach * reach:
                continue
            dz = o[2] - z
            if dz < -depth or dz > sup.body.height:
                continue
            t = min(1.0, max(0.0, float((o[:2] - a[:2]) @ ab) / max(float(ab @ ab), 1e-12)))
            if float(np.sum((a[:2] + t * ab - o[:2]) ** 2)) < c * c:
                return True
        return False

    z = float(a[2])
    for i in range(1, k):
        t = i / k
        x, y = a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])
        best, best_d2, raised = math.nan, math.inf, -math.inf
        for q, n in zip(pos, nor, strict=True):
            ex, ey = x - q[0], y - q[1]
            d2 = ex * ex + ey * ey
            if n[2] < 1e-3:
                continue
            zq = q[2] - (n[0] * ex + n[1] * ey) / n[2]
            if abs(zq - z) > sup.body.height:  # another level
                continue
            if d2 <= c * c:
                raised = max(raised, zq)  # a surface beside the way
            if d2 <= sup.radius**2 and d2 < best_d2:
                best, best_d2 = zq, d2  # the nearest node's plane is the ground
        if math.isnan(best) or abs(best - z) > allow or raised - best > allow:
            return False
        z = best
        if blocked(x, y, z):
            return False
    if abs(b[2] - z) > allow:
        return False
    return not (blocked(*a) or blocked(*b))


def _lattice(
    nx: int,
    ny: int,
    spacing: float = 0.5,
    z: Callable[[float, float], float] = lambda x, y: 0.0,
    skip: Callable[[float, float], bool] = lambda x, y: False,
) -> tuple[np.ndarray, np.ndarray]:
    pts, nors = [], []
    for i in range(nx):
        for j in range(ny):
            x, y = i * spacing, j * spacing
            if skip(x, y):
                continue
            pts.append((x, y, z(x, y)))
            h = 1e-4
            gx = (z(x + h, y) - z(x - h, y)) / (2 * h)
            gy = (z(x, y + h) - z(x, y - h)) / (2 * h)
            n = np.array([-gx, -gy, 1.0])
            nors.append(n / np.linalg.norm(n))
    return np.array(pts), np.array(nors)


def _support(
    pos: np.ndarray, nor: np.ndarray, obst: np.ndarray | None = None, clearance: float = 0.3
) -> GroundSupport:
    obst = np.zeros((0, 3)) if obst is None else obst
    return ground_support(
        pos, nor, obst, radius=0.5, body=BODY, max_slope=SLOPE, clearance=clearance
    )


def test_the_compiled_walk_matches_the_plain_reference_on_random_segments() -> None:
    rng = np.random.default_rng(0)
    # floor with a hole, a ramp, a deck over part of it, some obstacle nodes
    floor, fn = _lattice(14, 10, skip=lambda x, y: 2.0 < x < 3.1 and 1.0 < y < 2.6)
    ramp, rn = _lattice(6, 4, z=lambda x, y: 0.17 * x)
    ramp[:, 1] += 5.5
    deck, dn = _lattice(6, 4, z=lambda x, y: 1.0)
    deck[:, 0] += 3.0
    pos, nor = np.vstack([floor, ramp, deck]), np.vstack([fn, rn, dn])
    pos += rng.normal(0.0, 0.005, pos.shape)
    obst = np.column_stack([rng.uniform(0, 7, 25), rng.uniform(0, 5, 25), rng.uniform(0, 1.5, 25)])
    sup = _support(pos, nor, obst)
    supported = 0
    for _ in range(400):
        a, b = pos[rng.choice(len(pos), 2, replace=False)]
        got, want = sup.supported(a, b), walk_reference(sup, a, b)
        assert got == want, f"walk {a} -> {b}: compiled {got}, reference {want}"
        supported += got
    assert 40 < supported < 360, "the segments exercised both answers"


def pull_reference(sup: GroundSupport, pts: np.ndarray, nor: np.ndarray, fixed: int) -> list[int]:
    """The string pulling of ``GroundSupport.shortcut`` in plain Python: from each kept
    point the farthest later point on the same surface that it walks to (the walk as
    tested above)."""
    n = len(pts)
    keep = list(range(min(max(fixed, 1), n)))
    i = keep[-1]
    while i < n - 1:
        nxt = i + 1
        for j in range(n - 1, i + 1, -1):
            d = pts[j] - pts[i]
            tol = sup.body.max_step_height + 0.02 * float(np.linalg.norm(d))
            if abs(float(nor[i] @ d)) > tol or abs(float(nor[j] @ d)) > tol:
                continue  # another surface
            if sup.supported(pts[i], pts[j]):
                nxt = j
                break
        keep.append(nxt)
        i = nxt
    return keep


def test_the_shortcut_pulls_the_string_as_the_plain_reference_across_holes() -> None:
    # a floor with clusters of holes wider than the support radius (gaps the pulling's
    # tries cross again and again: it looks near the last gap first) and a ramp
    rng = np.random.default_rng(3)
    holes = rng.uniform(1.0, 14.0, (12, 2))

    def skip(x: float, y: float) -> bool:
        return bool(np.any(np.hypot(holes[:, 0] - x, holes[:, 1] - y) < 0.8))

    pos, nor = _lattice(31, 31, skip=skip, z=lambda x, y: 0.1 * max(0.0, x - 12.0))
    sup = _support(pos, nor)
    pulled = 0
    for trial in range(40):
        # a wandering path of nearby nodes (as a plan is): steps of up to 1.5 m
        at = [int(rng.integers(len(pos)))]
        for _ in range(int(rng.integers(5, 60))):
            near = np.flatnonzero(np.hypot(*(pos[:, :2] - pos[at[-1], :2]).T) < 1.5)
            at.append(int(rng.choice(near)))
        pts, pn = pos[at], nor[at]
        fixed = int(rng.integers(0, 3))
        got = sup.shortcut(pts, pn, fixed)
        want = pts[pull_reference(sup, pts, pn, fixed)]
        assert np.array_equal(got, want), f"trial {trial}: {len(got)} points, reference {len(want)}"
        pulled += len(want) < len(pts)
    assert pulled > 30, "the paths were pulled"


def test_known_answers_floor_gap_step_ramp_obstacle_and_deck() -> None:
    floor, fn = _lattice(12, 6, skip=lambda x, y: 2.4 < x < 3.6)  # a 1.5 m wide hole
    sup = _support(floor, fn)
    assert sup.supported(np.array([0.0, 1.0, 0.0]), np.array([2.0, 1.5, 0.0]))
    assert not sup.supported(np.array([1.0, 1.0, 0.0]), np.array([5.0, 1.0, 0.0])), "the hole"
    # a box top 0.2 m up next to the floor: a step, not supported
    box, bn = _lattice(3, 3, z=lambda x, y: 0.2)
    box[:, 0] += 6.0
    sup = _support(np.vstack([floor, box]), np.vstack([fn, bn]))
    assert not sup.supported(np.array([5.0, 0.5, 0.0]), np.array([6.5, 0.5, 0.2]))
    # a 10° ramp is walked up
    ramp, rn = _lattice(8, 3, z=lambda x, y: math.tan(math.radians(10.0)) * x)
    sup = _support(ramp, rn)
    top = ramp[np.argmax(ramp[:, 0])]
    assert sup.supported(ramp[0], top)
    # an obstacle node in the body band blocks; one above the body (a deck) does not
    open_floor, on = _lattice(10, 6)
    a, b = np.array([0.0, 1.25, 0.0]), np.array([4.5, 1.25, 0.0])
    assert not _support(open_floor, on, np.array([[2.0, 1.4, 0.3]])).supported(a, b)
    assert _support(open_floor, on, np.array([[2.0, 1.4, 0.9]])).supported(a, b)
    assert _support(open_floor, on, np.array([[2.0, 2.0, 0.3]])).supported(a, b)  # 0.75 m off


def test_under_a_deck_the_walk_stays_on_the_floor_and_on_it_on_the_deck() -> None:
    floor, fn = _lattice(12, 6)
    deck, dn = _lattice(5, 6, z=lambda x, y: 1.2)
    deck[:, 0] += 2.0
    sup = _support(np.vstack([floor, deck]), np.vstack([fn, dn]))
    assert sup.supported(np.array([0.0, 1.0, 0.0]), np.array([5.5, 1.0, 0.0]))
    assert sup.supported(np.array([2.0, 0.5, 1.2]), np.array([4.0, 2.0, 1.2]))
    # off the deck's edge onto the floor: no ground within reach at the edge
    assert not sup.supported(np.array([3.0, 1.0, 1.2]), np.array([5.5, 1.0, 0.0]))


def _strips_map(gap: float) -> tuple[TopoMap, list[int], list[int]]:
    """Two rows of traversable floor nodes, each chained by tra edges, ``gap`` apart in y
    and never joined by the learner, with a third row between them to stand on."""
    m = TopoMap(cell_size=0.5)
    rows = []
    for y in (0.0, gap / 2.0, gap):
        row = [m.add_node((x * 0.5, y, 0.0), traversable=True) for x in range(8)]
        rows.append(row)
    for row in (rows[0], rows[2]):
        for u, v in itertools.pairwise(row):
            m.add_edge(u, v, ("pos", "tra"))
    return m, rows[0], rows[2]


def test_ground_support_links_join_what_the_learner_did_not() -> None:
    m, _, _ = _strips_map(1.2)
    strict = PlannerParams(
        clearance=0.0, snap_radius=0.3, link_radius_cells=0.0, ground_link_cells=0.0
    )
    with pytest.raises(NoPathFound):
        get_planner("astar", strict).plan(m, (0.0, 0.0), (3.5, 1.2))
    linked = get_planner(
        "astar", PlannerParams(clearance=0.0, snap_radius=0.3, link_radius_cells=0.0)
    )
    plan = linked.plan(m, (0.0, 0.0), (3.5, 1.2))
    assert plan.length == pytest.approx(math.hypot(3.5, 1.2), abs=1e-6), "shortcut: straight"
    # an obstacle row between the strips stops every link (they would graze it)
    for x in np.arange(-1.0, 5.0, 0.25):
        m.add_node((x, 0.6, 0.3), traversable=False)
    walled = get_planner(
        "astar", PlannerParams(clearance=0.2, snap_radius=0.3, link_radius_cells=0.0)
    )
    with pytest.raises(NoPathFound):
        walled.plan(m, (0.0, 0.0), (3.5, 1.2))


def test_the_shortcut_is_straight_on_open_ground_and_keeps_clear_of_a_box() -> None:
    m = TopoMap(cell_size=0.5)
    ids = {}
    for i in range(17):
        for j in range(13):
            x, y = 0.5 * i, 0.5 * j
            if 3.2 < x < 4.8 and 2.2 < y < 3.8:  # a box: its rim nodes are obstacles
                continue
            ids[i, j] = m.add_node((x, y, 0.0), traversable=True)
    for (i, j), u in ids.items():
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
            v = ids.get((i + di, j + dj))
            if v is not None:
                m.add_edge(u, v, ("pos", "tra"))
    for x in np.arange(3.3, 4.8, 0.25):
        for y in (2.3, 3.7):
            m.add_node((x, y, 0.3), traversable=False)
    for y in np.arange(2.3, 3.8, 0.25):
        for x in (3.3, 4.7):
            m.add_node((x, y, 0.3), traversable=False)
    p = get_planner("astar", PlannerParams(snap_radius=0.4))
    assert isinstance(p, GraphPlanner)
    open_plan = p.plan(m, (0.0, 0.0), (8.0, 1.0))
    assert open_plan.length == pytest.approx(math.hypot(8.0, 1.0), abs=1e-6)
    node_len = polyline_length(open_plan.positions)
    assert open_plan.length <= node_len + 1e-9
    # across the box: round it, never closer than the clearance to its rim nodes
    plan = p.plan(m, (1.0, 3.0), (7.5, 3.0))
    dense = np.vstack(
        [
            np.linspace(a, b, 50)
            for a, b in zip(plan.poses[:-1, :2], plan.poses[1:, :2], strict=True)
        ]
    )
    rim = m.positions[~m.traversable][:, :2]
    d = np.min(np.linalg.norm(dense[:, None] - rim[None], axis=2))
    assert d >= p.clearance - 1e-6, f"the shortcut passes {d:.3f} m from the box"
    assert plan.length <= polyline_length(plan.positions) + 1e-9
    # on the learned 8-connected edges alone the node path is a staircase: the shortcut
    # takes it straight
    learned = get_planner("astar", PlannerParams(snap_radius=0.4, ground_link_cells=0.0))
    stair = learned.plan(m, (0.0, 0.0), (8.0, 1.0))
    assert polyline_length(stair.positions) > math.hypot(8.0, 1.0) + 0.1
    assert stair.length == pytest.approx(math.hypot(8.0, 1.0), abs=1e-6)


def test_unknown_nodes_are_neither_planning_nodes_nor_obstacles() -> None:
    m, _, _ = _strips_map(1.0)
    mid = m.add_node((1.75, 0.5, 0.0), traversable=False)
    m.state.flags[m.slots_of([mid])] |= S.UNKNOWN
    params = PlannerParams(clearance=0.3, snap_radius=0.3)
    g = build_graph(m, params, BODY)
    assert mid not in g.ids.tolist() and len(g.obstacle_pos) == 0
    # the same node, known and not traversable, is an obstacle
    m.state.flags[m.slots_of([mid])] &= np.uint8(~S.UNKNOWN & 0xFF)
    m.bump_revision()
    g2 = build_graph(m, params, BODY)
    assert len(g2.obstacle_pos) == 1


def _two_levels() -> TopoMap:
    """Floor 0 ≤ x ≤ 8, -7 ≤ y ≤ 4; a deck 1.2 m up over 3 ≤ x ≤ 6, 0 ≤ y ≤ 2 (floor
    under it too); a 12° ramp from the floor at y ≈ -5.6 up to the deck's edge at y = 0."""
    m = TopoMap(cell_size=0.5)
    t = math.tan(math.radians(12.0))
    for i in range(17):
        for j in range(-14, 9):
            x, y = 0.5 * i, 0.5 * j
            if 3.25 < x < 4.75 and -5.7 < y < 0.0:  # under the solid ramp: no floor
                continue
            m.add_node((x, y, 0.0), normal=(0, 0, 1), traversable=True)
    for i in range(7):
        for j in range(5):
            m.add_node((3.0 + 0.5 * i, 0.5 * j, 1.2), normal=(0, 0, 1), traversable=True)
    n = np.array([0.0, -t, 1.0]) / math.hypot(1.0, t)
    k = round(1.2 / t / 0.5)
    for i in range(3):  # the ramp rises towards -y onto the deck's edge at y = 0
        for j in range(1, k):
            y = -0.5 * j
            m.add_node((3.5 + 0.5 * i, y, 1.2 + t * y), normal=n, traversable=True)
    return m


def test_a_goal_height_picks_the_level_and_a_2d_goal_the_robots() -> None:
    m = _two_levels()
    p = get_planner("astar", PlannerParams(clearance=0.0, snap_radius=0.4))
    start = np.eye(4)
    start[:3, 3] = (0.0, 1.0, 0.0)
    top = p.plan(m, start, PoseRequest(np.array([4.5, 1.0]), z=1.2, yaw=None))
    assert abs(top.positions[-1, 2] - 1.2) < 0.05, "the goal height names the deck"
    assert top.positions[:, 1].min() < -3.0, "it goes round by the ramp"
    assert top.positions[:, 2].max() < 1.25
    under = p.plan(m, start, (4.5, 1.0))
    assert abs(under.positions[-1, 2]) < 0.05, "a 2-D goal takes the robot's level"
    assert np.all(np.abs(under.positions[:, 2]) < 0.05)
    on_deck = np.eye(4)
    on_deck[:3, 3] = (3.5, 1.5, 1.2)
    stay = p.plan(m, on_deck, (5.0, 1.0))
    assert abs(stay.positions[-1, 2] - 1.2) < 0.05, "from the deck a 2-D goal stays on it"


def test_a_goal_on_an_unmapped_level_goes_to_the_frontier_nearest_that_level() -> None:
    m = _two_levels()
    deck = m.ids[m.positions[:, 2] > 1.15]
    m.remove_nodes(deck.tolist())  # the deck top not seen yet: the ramp ends at its edge
    p = get_planner("astar", PlannerParams(clearance=0.0, snap_radius=0.4))
    start = np.eye(4)
    start[:3, 3] = (0.0, 1.0, 0.0)
    plan = p.plan(m, start, PoseRequest(np.array([4.5, 1.0]), z=1.2, yaw=None), explore=True)
    assert plan.subgoal
    assert plan.positions[-1, 2] > 0.8, "the sub-goal is up the ramp, not on the floor below"
    g = build_graph(m, PlannerParams(clearance=0.0), BODY)
    assert graph_support(m, g, PlannerParams(clearance=0.0)) is graph_support(
        m, g, PlannerParams(clearance=0.0)
    )


def test_nodes_at_a_drop_are_left_out_but_not_those_over_an_underside() -> None:
    """A ramp 0.3 m above the floor beside it: its edge nodes (a lower traversable level
    within the clearance + half a cell) are left out, its middle ones stay; a deck's
    underside right under its top is no drop."""
    from topo_nav.planners.graph_rules import drop_blocked, drop_nodes

    pos = np.array(
        [
            [0.0, 0.0, 0.3],  # raised strip, middle
            [0.0, 0.9, 0.3],  # raised strip, its edge
            [0.0, 1.5, 0.0],  # the floor beside it
            [3.0, 0.0, 1.2],  # a deck's top ...
            [3.0, 0.0, 0.9],  # ... and its underside under it
        ]
    )
    normals = np.tile([0.0, 0.0, 1.0], (5, 1))
    flags = np.full(5, S.ALIVE | S.TRAVERSABLE, np.uint8)
    flags[4] = S.ALIVE | S.UNDERSIDE
    candidate = (flags & S.TRAVERSABLE) != 0
    drops = drop_nodes(pos, normals, flags, candidate, 1.0, 1.2)
    assert drops.tolist() == [True, True, True, True, False], "an underside marks no drop"
    blocked = drop_blocked(pos, normals, candidate, drops, 0.68, BODY)
    assert blocked.tolist() == [False, True, False, False, False]


def test_a_face_under_a_level_is_no_drop_an_edge_face_is() -> None:
    from topo_nav.planners.graph_rules import drop_nodes

    top = np.array([[x, 0.0, 1.0] for x in (-0.4, 0.4)])  # the level on both sides of it
    pos = np.vstack([top, [[0.0, 0.0, 0.6]], [[2.0, 0.0, 1.0]], [[2.3, 0.0, 0.6]]])
    normals = np.array([[0, 0, 1.0], [0, 0, 1.0], [1.0, 0, 0], [0, 0, 1.0], [1.0, 0, 0]])
    flags = np.array(
        [S.ALIVE | S.TRAVERSABLE] * 2 + [S.ALIVE] + [S.ALIVE | S.TRAVERSABLE] + [S.ALIVE], np.uint8
    )
    candidate = (flags & S.TRAVERSABLE) != 0
    drops = drop_nodes(pos, normals, flags, candidate, 1.0, 1.2)
    assert not drops[2], "a face with the level on both sides lies under it"
    assert drops[4], "a face with the level on one side is an edge"
