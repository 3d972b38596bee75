"""The ``ompl`` planner: never longer than the node path, never invalid, and a last
stretch to the exact goal. Validity is checked against the *true* obstacle geometry
(boxes) with plain numpy, independently of the planner's clearance grid."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from topo_nav.maps import TopoMap
from topo_nav.planners import PlannerParams, get_planner
from topo_nav.planners.graph_planners import AStarPlanner
from topo_nav.planners.plan import polyline_length
from topo_nav.planners.smoothing import OmplPlanner

SPACING = 0.5
CLEARANCE = 0.25
SUPPORT = 0.35
RES = 0.05


def boxes_map(
    rng: np.random.Generator, n_boxes: int = 3, size: float = 10.0
) -> tuple[TopoMap, np.ndarray]:
    """A 0.5 m floor lattice with ``n_boxes`` random boxes: box perimeters sampled by
    non-traversable nodes 0.25 m apart joined in ``pos``; floor nodes within 0.3 m of a
    box removed. Returns the map and the (B, 4) boxes x0, y0, x1, y1."""
    boxes = []
    for _ in range(n_boxes):
        c = rng.uniform(2.0, size - 2.0, 2)
        half = rng.uniform(0.5, 1.2, 2)
        boxes.append([*(c - half), *(c + half)])
    b = np.array(boxes).reshape(-1, 4)
    m = TopoMap(cell_size=SPACING)
    n = int(size / SPACING) + 1
    grid: dict[tuple[int, int], int] = {}
    for i in range(n):
        for j in range(n):
            p = np.array([i * SPACING, j * SPACING])
            if np.any(_box_distance(p[None], b) < 0.3):
                continue
            grid[i, j] = m.add_node((p[0], p[1], 0.0), traversable=True)
    for (i, j), a in grid.items():
        for di, dj in ((1, 0), (0, 1)):
            if (i + di, j + dj) in grid:
                m.add_edge(a, grid[i + di, j + dj], ("pos", "tra"))
    for x0, y0, x1, y1 in b:
        corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])
        ring: list[int] = []
        for p, q in itertools.pairwise(corners):
            k = max(int(np.ceil(np.linalg.norm(q - p) / 0.25)), 1)
            for t in np.arange(k) / k:
                xy = p + t * (q - p)
                ring.append(m.add_node((xy[0], xy[1], 0.25), normal=(1.0, 0.0, 0.0)))
        for u, v in zip(ring, ring[1:] + ring[:1], strict=True):
            m.add_edge(u, v, ("pos",))
    return m, b


def _box_distance(pts: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(N,) distance from each point to the nearest box (0 inside)."""
    if len(boxes) == 0:
        return np.full(len(pts), np.inf)
    dx = np.maximum(
        np.maximum(boxes[None, :, 0] - pts[:, None, 0], 0.0), pts[:, None, 0] - boxes[None, :, 2]
    )
    dy = np.maximum(
        np.maximum(boxes[None, :, 1] - pts[:, None, 1], 0.0), pts[:, None, 1] - boxes[None, :, 3]
    )
    return np.min(np.hypot(dx, dy), axis=1)


def _densify(xy: np.ndarray, step: float = 0.01) -> np.ndarray:
    out = [xy[:1]]
    for p, q in itertools.pairwise(xy):
        k = max(int(np.ceil(np.linalg.norm(q - p) / step)), 1)
        out.append(p + (np.arange(1, k + 1) / k)[:, None] * (q - p))
    return np.vstack(out)


def _segment_distance(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) distance from each point to the nearest of the (S,) segments a→b."""
    ab = b - a
    t = np.einsum("nsk,sk->ns", pts[:, None, :] - a[None], ab) / np.maximum((ab**2).sum(1), 1e-12)
    t = np.clip(t, 0.0, 1.0)
    proj = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(pts[:, None, :] - proj, axis=2), axis=1)


@pytest.fixture(scope="module")
def ompl_planner() -> tuple[OmplPlanner, AStarPlanner]:
    # OMPL's smoothing against the node paths of the learned edges (no ground-support
    # links, no shortcut: those are tested in test_ground_support)
    params = PlannerParams(
        clearance=CLEARANCE,
        support_radius=SUPPORT,
        grid_resolution=RES,
        snap_radius=0.6,
        ground_link_cells=0.0,
        shortcut=False,
    )
    smooth, astar = get_planner("ompl", params), get_planner("astar", params)
    assert isinstance(smooth, OmplPlanner) and isinstance(astar, AStarPlanner)
    return smooth, astar


@pytest.mark.slow
def test_smoothing_is_never_longer_and_never_invalid(
    ompl_planner: tuple[OmplPlanner, AStarPlanner],
) -> None:
    smooth, astar = ompl_planner
    shorter = 0
    tol = np.sqrt(2.0) * RES  # rasterisation error of the clearance grid
    for seed in range(12):
        rng = np.random.default_rng(seed)
        m, boxes = boxes_map(rng)
        graph = astar.graph(m)
        src = np.repeat(np.arange(graph.n_nodes), np.diff(graph.indptr))
        ea, eb = graph.pos[src, :2], graph.pos[graph.indices, :2]
        for _ in range(3):
            s, g = graph.pos[rng.choice(graph.n_nodes, 2, replace=False), :2]
            try:
                node_plan = astar.plan(m, s, g)
            except Exception:
                continue
            plan = smooth.plan(m, s, g)
            assert plan.node_ids.tolist() == node_plan.node_ids.tolist()
            assert plan.cost == pytest.approx(node_plan.cost)
            assert plan.length <= node_plan.length + 1e-9
            assert plan.length == pytest.approx(polyline_length(plan.poses))
            np.testing.assert_allclose(plan.poses[0, :2], node_plan.poses[0, :2])
            np.testing.assert_allclose(plan.poses[-1, :2], g, atol=1e-9)
            dense = _densify(plan.poses[:, :2])
            # clearance from the true boxes, and inside mapped space
            assert np.min(_box_distance(dense, boxes)) >= CLEARANCE - tol
            assert np.max(_segment_distance(dense, ea, eb)) <= SUPPORT + tol
            shorter += plan.length < node_plan.length - 0.05
    assert shorter >= 10  # smoothing does shorten the lattice's staircase paths


def test_last_stretch_reaches_the_exact_goal(
    ompl_planner: tuple[OmplPlanner, AStarPlanner],
) -> None:
    smooth, _ = ompl_planner
    m, _ = boxes_map(np.random.default_rng(3), n_boxes=0)
    plan = smooth.plan(m, (0.0, 0.0), (4.1, 3.2, 0.7))
    np.testing.assert_allclose(plan.poses[-1], [4.1, 3.2, 0.7], atol=1e-9)
    # a straight diagonal across the open lattice after smoothing
    assert plan.length == pytest.approx(np.hypot(4.1, 3.2), abs=0.05)
    # a goal in unknown space is a sub-goal: the path ends on the contour, no stretch
    far = smooth.plan(m, (0.0, 0.0), (14.0, 5.0))
    assert far.subgoal
    np.testing.assert_allclose(far.poses[-1, :2], far.positions[-1, :2])


def test_last_stretch_around_an_obstacle_goes_round_it(
    ompl_planner: tuple[OmplPlanner, AStarPlanner],
) -> None:
    from topo_nav.planners.clearance import AllowedSpace
    from topo_nav.planners.smoothing import _ompl

    smooth, _ = ompl_planner
    # a 4 m × 4 m allowed square with a wall x ∈ [1.9, 2.1], y < 3 between a and b
    allowed = np.ones((80, 80), bool)
    allowed[:60, 38:42] = False
    space = AllowedSpace(allowed, np.zeros(2), RES)
    a, b = np.array([1.0, 1.0]), np.array([3.0, 1.0])
    assert not space.polyline_valid(np.vstack([a, b]))
    ob, og, _ = _ompl()
    si = smooth._space_information(ob, space, np.vstack([a, b, [0.0, 0.0], [4.0, 4.0]]))
    out = smooth._last_stretch(ob, og, si, space, space, a, b)
    assert out is not None
    np.testing.assert_allclose(out[[0, -1]], [a, b])
    assert space.polyline_valid(out)
    assert np.max(out[:, 1]) >= 3.0  # it went round the wall's end
    again = smooth._last_stretch(ob, og, si, space, space, a, b)
    np.testing.assert_array_equal(out, again)  # deterministic
    # an unreachable goal (inside the wall) gives no stretch
    assert smooth._last_stretch(ob, og, si, space, space, a, np.array([2.0, 1.0])) is None


def test_smoothing_is_reproducible(ompl_planner: tuple[OmplPlanner, AStarPlanner]) -> None:
    smooth, _ = ompl_planner
    m, _ = boxes_map(np.random.default_rng(5))
    a = smooth.plan(m, (0.0, 0.0), (10.0, 10.0))
    b = smooth.plan(m, (0.0, 0.0), (10.0, 10.0))
    assert a.node_ids.tolist() == b.node_ids.tolist()
    np.testing.assert_array_equal(a.poses, b.poses)


def test_the_wall_end_past_its_last_node_is_kept_clear() -> None:
    # a wall along y = 0 sampled by face nodes (normal +y) every 0.5 m from x = 0 to 2;
    # its end may lie up to a cell (V_thv) past the last node (an input within V_thv of
    # a node makes no new one; replayed: 0.28 m on random-layout-change-0-15, 0.55 m on
    # 0-8). The point (2.25, 0.33) is 0.415 m from the last node: with a 0.4 m
    # clearance the node-only grid allowed it (the doorway corner the smoother cut);
    # (2.5, 0.35) is 0.35 m from a wall ending at x = 2.5, allowed by a half-cell
    # extent (0.43 m from x = 2.25). The face extent (a cell along the face) blocks both.
    from topo_nav.planners.clearance import ClearanceGrid

    m = TopoMap(cell_size=0.5)
    floor = {}
    for i in range(-2, 10):
        for j in range(2, 8):
            floor[i, j] = m.add_node((0.5 * i, 0.25 * j, 0.0), traversable=True)
    for (i, j), a in floor.items():
        for di, dj in ((1, 0), (0, 1)):
            if (i + di, j + dj) in floor:
                m.add_edge(a, floor[i + di, j + dj], ("pos", "tra"))
    wall = [m.add_node((0.5 * i, 0.0, 0.25), normal=(0.0, 1.0, 0.0)) for i in range(5)]
    for u, v in itertools.pairwise(wall):
        m.add_edge(u, v, ("pos",))
    g = get_planner("astar", PlannerParams(clearance=0.0)).graph(m)  # type: ignore[attr-defined]
    grid = ClearanceGrid(m, g, np.array([-1.0, -0.5]), np.array([4.0, 2.0]),
                         clearance=0.4, support=1.0, resolution=0.01)  # fmt: skip
    space = grid.space()
    assert not space.is_valid(2.25, 0.33), "0.33 m from the wall's end was allowed"
    assert space.is_valid(1.0, 0.42), "0.42 m off the middle of the face was blocked"
    assert not space.is_valid(2.5, 0.35), "0.35 m from a wall ending a cell past its node"
    assert space.is_valid(3.0, 0.1), "0.5 m past the face extent's end was blocked"


def test_a_shortcut_never_crosses_a_box_top_it_cannot_climb() -> None:
    # floor lattice (0.25 m) over 6 × 4 m with the flat top of a crate 0.55 m high,
    # x 2.5–3.5, y 1.5–4 (traversable, its own component: the rim is a step), and no
    # face nodes at all (a crate below the sensor shows almost none). The straight line
    # start → goal at y = 3 crosses the top; the node path goes round its south end.
    m = TopoMap(cell_size=0.5)
    floor: dict[tuple[int, int], int] = {}
    top: dict[tuple[int, int], int] = {}
    for i in range(25):
        for j in range(17):
            x, y = 0.25 * i, 0.25 * j
            if 2.5 <= x <= 3.5 and y >= 1.5:
                top[i, j] = m.add_node((x, y, 0.55), traversable=True)
            else:
                floor[i, j] = m.add_node((x, y, 0.0), traversable=True)
    for part in (floor, top):
        for (i, j), a in part.items():
            for di, dj in ((1, 0), (0, 1)):
                if (i + di, j + dj) in part:
                    m.add_edge(a, part[i + di, j + dj], ("pos", "tra"))
    params = PlannerParams(clearance=0.43, link_radius_cells=0.0)
    plan = get_planner("ompl", params).plan(m, (0.25, 3.0), (5.75, 3.0))
    top_xy = m.positions[m.rows_of(list(top.values())), :2]
    d = _segment_distance(_densify(plan.poses[:, :2]), top_xy, top_xy).min()
    assert d >= 0.43 - 1e-6, f"the smoothed path passes {d:.3f} m from the crate's top"
    assert plan.length < 9.0, f"the path round the crate is {plan.length:.2f} m (lost)"
