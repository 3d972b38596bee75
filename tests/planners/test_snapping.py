"""Start/goal snapping, the sub-goal for goals in unknown space, and bad requests."""

from __future__ import annotations

import itertools
import math
import threading

import numpy as np
import pytest

from topo_nav.maps import TopoMap
from topo_nav.planners import (
    CancelToken,
    GoalNotOnMap,
    GoalOccupied,
    PlannerParams,
    PlanningCancelled,
    PlanningTimedOut,
    StartNotOnMap,
    get_planner,
)
from topo_nav.planners.graph_planners import GraphPlanner
from topo_nav.planners.plan import PoseRequest
from topo_nav.planners.synthetic import lattice_map

# plans strictly on the map's tra edges (no proximity links)
STRICT = PlannerParams(link_radius_cells=0.0, ground_link_cells=0.0, shortcut=False)


def _astar() -> GraphPlanner:
    """The A* planner as its class (``graph`` is not part of the Planner protocol)."""
    p = get_planner("astar", STRICT)
    assert isinstance(p, GraphPlanner)
    return p


def _floor_patch(m: TopoMap, origin: tuple[float, float], nx: int, ny: int) -> None:
    """An nx × ny lattice of traversable floor nodes 0.25 m apart from ``origin`` (m),
    joined in ``pos`` and ``tra`` to its 4-neighbours."""
    ids = {}
    for i in range(nx):
        for j in range(ny):
            xy = (origin[0] + 0.25 * i, origin[1] + 0.25 * j, 0.0)
            ids[i, j] = m.add_node(xy, traversable=True)
    for (i, j), a in ids.items():
        for di, dj in ((1, 0), (0, 1)):
            if (i + di, j + dj) in ids:
                m.add_edge(a, ids[i + di, j + dj], ("pos", "tra"))


def test_start_and_goal_snap_to_the_nearest_traversable_node(lattice4: TopoMap) -> None:
    plan = get_planner("astar", STRICT).plan(lattice4, (0.3, -0.2), (2.8, 3.4))
    assert plan.node_ids[0] == 0  # (0, 0)
    assert plan.node_ids[-1] == 15  # (3, 3)
    assert not plan.subgoal
    np.testing.assert_allclose(plan.goal, [2.8, 3.4])


def test_a_4x4_pose_snaps_in_3d_and_gives_the_yaw() -> None:
    # two floors at z=0 and z=2 over the same xy; a 4×4 start at z=2 picks the upper one
    m = TopoMap(cell_size=1.0)
    low = [m.add_node((float(x), 0.0, 0.0), traversable=True) for x in range(3)]
    high = [m.add_node((float(x), 0.0, 2.0), traversable=True) for x in range(3)]
    for row in (low, high):
        for u, v in itertools.pairwise(row):
            m.add_edge(u, v, ("pos", "tra"))
    start = np.eye(4)
    start[:3, 3] = [0.1, 0.0, 2.0]
    goal = np.eye(4)
    goal[:3, 3] = [2.0, 0.0, 2.0]
    c, s = np.cos(0.5), np.sin(0.5)
    goal[:2, :2] = [[c, -s], [s, c]]
    plan = get_planner(
        "astar",
        PlannerParams(link_radius_cells=0.0, ground_link_cells=0.0, shortcut=False, clearance=0.0),
    ).plan(m, start, goal)
    assert plan.node_ids.tolist() == high
    assert plan.poses[-1, 2] == pytest.approx(0.5)


def test_start_off_the_map_raises_start_not_on_map(lattice4: TopoMap) -> None:
    with pytest.raises(StartNotOnMap, match=r"start \(10.00, 10.00\) is .* m from"):
        get_planner("astar", STRICT).plan(lattice4, (10.0, 10.0), (0.0, 0.0))


def test_goal_in_unknown_space_goes_to_the_nearest_contour_node(lattice4: TopoMap) -> None:
    # (7, 1.2) is 4 m right of the lattice: the sub-goal is the contour node (3, 1)
    plan = get_planner("astar", STRICT).plan(lattice4, (0.0, 1.0), (7.0, 1.2))
    assert plan.subgoal
    np.testing.assert_allclose(plan.positions[-1], [3.0, 1.0, 0.0])
    assert plan.cost == pytest.approx(3.0)


def test_the_sub_goal_is_reachable_from_the_start(two_islands: TopoMap) -> None:
    # the goal is nearest to island B, but only island A is reachable: its contour node
    # nearest to the goal is chosen
    plan = get_planner("astar", STRICT).plan(two_islands, (0.0, 0.0), (4.0, 7.0))
    assert plan.subgoal
    np.testing.assert_allclose(plan.positions[-1], [2.0, 0.0, 0.0])


def test_contour_candidates_are_the_maps_flags_and_the_angular_gap_rule() -> None:
    # 5×5 lattice: the 16 border nodes leave a gap ≥ 135° (corners 270°, sides 180°);
    # the 9 interior nodes have neighbours every 90°. The learner's flag on the centre
    # node (id 12) adds it to the sub-goal candidates.
    m = lattice_map(5)
    graph = _astar().graph(m)
    border = {i for i in range(25) if i % 5 in (0, 4) or i // 5 in (0, 4)}
    assert set(graph.ids[graph.contour].tolist()) == border
    m.set_flags([12], contour=True)
    graph = _astar().graph(m)
    assert set(graph.ids[graph.contour].tolist()) == border | {12}


def test_goal_next_to_an_obstacle_is_occupied() -> None:
    m = TopoMap(cell_size=1.0)
    row = [m.add_node((float(x), 0.0, 0.0), traversable=True) for x in range(3)]
    for u, v in itertools.pairwise(row):
        m.add_edge(u, v, ("pos", "tra"))
    m.add_node((5.0, 0.0, 0.4), traversable=False)  # a post in unknown surroundings
    with pytest.raises(GoalOccupied, match="obstacle"):
        get_planner(
            "astar",
            PlannerParams(
                link_radius_cells=0.0, ground_link_cells=0.0, shortcut=False, clearance=0.3
            ),
        ).plan(m, (0, 0), (5.1, 0.0))
    # a ceiling node 3 m above is not an obstacle to the goal below it
    m2 = TopoMap(cell_size=1.0)
    ids = [m2.add_node((float(x), 0.0, 0.0), traversable=True) for x in range(3)]
    for u, v in itertools.pairwise(ids):
        m2.add_edge(u, v, ("pos", "tra"))
    m2.add_node((2.0, 0.1, 3.0), traversable=False)
    plan = get_planner(
        "astar",
        PlannerParams(link_radius_cells=0.0, ground_link_cells=0.0, shortcut=False, clearance=0.3),
    ).plan(m2, (0, 0), (2.0, 0.1))
    assert plan.node_ids[-1] == ids[2]


@pytest.mark.parametrize(
    "goal", [(np.nan, 0.0), (0.0, np.inf), (1.0,), (1.0, 2.0, 3.0, 4.0), "here", np.eye(3)]
)
def test_bad_goals_raise_goal_not_on_map(lattice4: TopoMap, goal: object) -> None:
    with pytest.raises(GoalNotOnMap):
        # wrong types on purpose ("here", a 3x3 matrix): any goal must be refused cleanly
        get_planner("astar", STRICT).plan(lattice4, (0.0, 0.0), goal)  # type: ignore[arg-type]


def test_an_empty_map_raises_start_not_on_map() -> None:
    with pytest.raises(StartNotOnMap, match="no traversable nodes"):
        get_planner("dijkstra", STRICT).plan(TopoMap(), (0.0, 0.0), (1.0, 0.0))


def test_the_plan_follows_map_changes(lattice4: TopoMap) -> None:
    p = get_planner("astar", STRICT)
    first = p.plan(lattice4, (0, 0), (3, 0))
    assert first.node_ids.tolist() == [0, 1, 2, 3]
    lattice4.remove_node(2)  # the graph cache notices the new revision
    second = p.plan(lattice4, (0, 0), (3, 0))
    assert 2 not in second.node_ids.tolist()
    assert second.cost == pytest.approx(5.0)
    assert second.revision > first.revision


class _CancelAfterPolls(CancelToken):
    """Reports cancelled from its ``n``-th poll on (polls happen between search slices)."""

    def __init__(self, n: int) -> None:
        super().__init__()
        self.polls = 0
        self.n = n

    @property
    def cancelled(self) -> bool:
        self.polls += 1
        return self.polls >= self.n or super().cancelled


def test_cancel_before_and_during_the_search() -> None:
    m = lattice_map(400)  # 160 000 nodes: a corner-to-corner search spans many slices
    p = get_planner("dijkstra", STRICT)
    token = CancelToken()
    token.cancel()
    with pytest.raises(PlanningCancelled):
        p.plan(m, (0, 0), (399, 399), cancel=token)
    during = _CancelAfterPolls(2)  # poll 1 before the search, poll 2 after slice one
    with pytest.raises(PlanningCancelled):
        p.plan(m, (0, 0), (399, 399), cancel=during)
    assert during.polls == 2
    # the workspace is fine after an interrupted search
    assert p.plan(m, (0, 0), (3, 0)).cost == pytest.approx(3.0)


def test_a_search_past_its_budget_times_out() -> None:
    m = lattice_map(400)
    p = get_planner(
        "dijkstra",
        PlannerParams(link_radius_cells=0.0, ground_link_cells=0.0, shortcut=False, timeout_s=1e-9),
    )
    with pytest.raises(PlanningTimedOut):
        p.plan(m, (0, 0), (399, 399))


def test_planning_from_two_threads_gives_the_same_answers(lattice4: TopoMap) -> None:
    p = get_planner("astar", STRICT)
    results: list[float] = []

    def work() -> None:
        for _ in range(50):
            results.append(p.plan(lattice4, (0, 0), (3, 3)).cost)

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [6.0] * 100


def test_a_start_off_the_graph_is_joined_by_a_clear_first_mile() -> None:
    # the robot at (0, 0) stands 3 m from a dense island A (136 nodes, x 3–4.75) and
    # 5.5 m from island B (y = -5.5) that holds the goal: every one of the 64 nearest
    # nodes is A's, yet B must be reachable; a wall node sits on the line to A
    m = TopoMap(cell_size=0.5)
    _floor_patch(m, (3.0, -2.0), 8, 17)
    b = [m.add_node((x, -5.5, 0.0), traversable=True) for x in (0.0, 0.5, 1.0)]
    for u, v in itertools.pairwise(b):
        m.add_edge(u, v, ("pos", "tra"))
    m.add_node((1.5, 0.0, 0.5), traversable=False)  # on the line (0,0) → (3,0)
    p = get_planner("astar", STRICT)
    to_b = p.plan(m, (0.0, 0.0), (1.0, -5.5))
    assert to_b.node_ids[-1] == b[2] and not to_b.subgoal
    np.testing.assert_allclose(to_b.poses[0, :2], [0.0, 0.0])  # the first mile is driven
    to_a = p.plan(m, (0.0, 0.0), (5.0, 0.0))
    first = to_a.positions[0, :2]
    t = np.clip(np.dot([1.5, 0.0], first) / np.dot(first, first), 0.0, 1.0)
    assert np.hypot(*(t * first - [1.5, 0.0])) >= 0.3  # the first mile avoids the wall node
    no_mile = get_planner(
        "astar",
        PlannerParams(
            link_radius_cells=0.0, ground_link_cells=0.0, shortcut=False, first_mile_radius=0.0
        ),
    )
    with pytest.raises(StartNotOnMap):
        no_mile.plan(m, (0.0, 0.0), (1.0, -5.5))


def test_an_elevated_box_top_is_never_where_a_start_is_joined() -> None:
    # floor strip y = 0 (x 3–6 m, z 0) and, nearer the robot, the flat top of a crate
    # 0.55 m high (x 1.5–2.25, z 0.55): both traversable and flat, both with edges, no
    # edge between them (the rim is a step). The robot stands at (0, 0, 0) off the graph.
    m = TopoMap(cell_size=0.5)
    floor = [m.add_node((3.0 + 0.5 * i, 0.0, 0.0), traversable=True) for i in range(7)]
    top = [m.add_node((1.5 + 0.25 * i, 0.0, 0.55), traversable=True) for i in range(4)]
    for chain in (floor, top):
        for u, v in itertools.pairwise(chain):
            m.add_edge(u, v, ("pos", "tra"))
    p = get_planner("astar", PlannerParams(link_radius_cells=0.0, clearance=0.0))
    robot = np.eye(4)
    plan = p.plan(m, robot, (6.0, 0.0))
    assert not set(plan.node_ids.tolist()) & set(top), (
        f"the plan {plan.node_ids.tolist()} runs over the crate top {top}"
    )
    assert plan.positions[0, 2] == 0.0, "the first mile should end on the floor"
    # a goal on the crate top is not reachable from the floor: a sub-goal on the floor
    onto = p.plan(m, robot, (2.0, 0.0), explore=True)
    assert not set(onto.node_ids.tolist()) & set(top), "a plan went onto the crate top"
    # the robot standing on the crate top (z 0.55) is joined to the top, not the floor
    on_top = np.eye(4)
    on_top[:3, 3] = (1.0, 0.0, 0.55)
    assert p.plan(m, on_top, (2.25, 0.0)).node_ids[0] in top, "a start on the top left it"
    # a robot whose level has no node at all is refused with its level in the message
    high = np.eye(4)
    high[2, 3] = 2.0
    with pytest.raises(StartNotOnMap, match="no traversable node at its level"):
        p.plan(m, high, (6.0, 0.0))


def test_a_subgoal_on_a_goal_level_is_not_half_way_up_a_ramp() -> None:
    # a floor strip (z 0) ending in an 18° ramp towards a goal in unknown space on the
    # floor's level beyond it: the ramp's side nodes up to 0.49 m are within the goal
    # tolerance (0.5 m) of z 0 and nearer the goal, but they lead up, not along the
    # floor: a frontier counts as on the goal's level only within FRONTIER_LEVEL
    from topo_nav.planners.snapping import FRONTIER_LEVEL

    m = TopoMap(cell_size=0.5)
    t = math.tan(math.radians(18.0))
    n = np.array([-t, 0.0, 1.0]) / math.hypot(1.0, t)
    for i in range(13):
        x = 0.5 * i
        for y in (-0.5, 0.0, 0.5):
            if x <= 3.0:
                m.add_node((x, y, 0.0), normal=(0, 0, 1), traversable=True)
            else:
                m.add_node((x, y, (x - 3.0) * t), normal=n, traversable=True)
    p = get_planner("astar", PlannerParams(clearance=0.0, snap_radius=0.4))
    plan = p.plan(m, (0.0, 0.0), PoseRequest(np.array([9.0, 0.0]), z=0.0, yaw=None))
    assert plan.subgoal, "the goal is in unknown space"
    end = plan.positions[-1]
    assert end[2] <= FRONTIER_LEVEL + 1e-9, f"the sub-goal {end} is up the ramp"


def test_a_robot_beside_a_blocked_point_leaves_by_a_first_mile_away_from_it() -> None:
    # a local obstacle point 0.15 m from the robot blocks every edge of the node it
    # stands on (all within the 0.45 m clearance); the plan starts from a neighbour it
    # can reach without getting nearer to the point, entered from the robot's position
    m = lattice_map(9, 5, spacing=0.5)
    p = get_planner("astar", PlannerParams())
    point = np.array([[2.1, 1.0, 0.0]])
    plan = p.plan(m, (1.95, 1.0), (0.0, 1.0), blocked_points=point)
    assert np.allclose(plan.poses[0, :2], (1.95, 1.0)), "the drive starts at the robot"
    assert plan.node_ids[0] != 2 * 9 + 4, "not from the node whose edges are all blocked"
    assert np.allclose(plan.poses[-1, :2], (0.0, 1.0))
    d = np.hypot(*(plan.poses[1:, :2] - point[0, :2]).T)
    assert d.min() >= 0.15 - 1e-9, "it never gets nearer to the point than it was"
    assert p.plan(m, (1.95, 1.0), (0.0, 1.0)).node_ids[0] == 2 * 9 + 4, "unblocked: its node"


def test_a_first_mile_keeps_clear_of_a_walls_end_past_its_last_node() -> None:
    # replayed random-layout-change-0-15: a block's face nodes (normals facing the
    # robot) end 0.28 m short of its corner; the straight first mile to the floor
    # beyond passed 0.46 m from the last node (clear of every node) but 0.19 m from
    # the corner, and the crawler hit it. A face node stands for up to a cell of face
    # past it: the first mile must keep the clearance from that stretch too.
    m = TopoMap(cell_size=0.5)
    _floor_patch(m, (3.0, -1.5), 5, 13)
    p = _astar()
    c = p.clearance
    last = c + 0.02  # the face's lowest node: just clear of the line y = 0
    wall = [m.add_node((2.0, last + 0.5 * k, 0.5), normal=(-1.0, 0.0, 0.0)) for k in range(4)]
    for u, v in itertools.pairwise(wall):
        m.add_edge(u, v, ("pos",))
    plan = p.plan(m, (0.0, 0.0), (4.0, 0.0))
    first = plan.positions[0, :2]  # the node the first mile joins
    np.testing.assert_allclose(plan.poses[0, :2], [0.0, 0.0], err_msg="no first mile driven")
    # distance of the first mile (0,0)→first to the face stretch a cell below its last node
    lo, hi = np.array([2.0, last - 0.5]), np.array([2.0, last])
    ts = np.linspace(0.0, 1.0, 201)
    mile = ts[:, None] * first
    face = lo + ts[:, None] * (hi - lo)
    gap = float(np.min(np.hypot(*(mile[:, None, :] - face[None, :, :]).T)))
    assert gap >= c - 0.01, (
        f"the first mile to {first} passes {gap:.2f} m from the wall's stretch past its "
        f"last node (clearance {c:.2f} m)"
    )


def test_a_first_mile_from_the_floor_keeps_clear_of_a_low_crates_sides() -> None:
    # replayed random-layout-change-0-12: a crate 0.5 m high (below the 0.65 m sensor)
    # fills a doorway; its flat top is traversable (an island the graph never links to
    # the floor, its nodes 0.3-0.4 m inside the rim) and its side nodes (normals leaning
    # 30-60 deg off vertical, blending side and top) have their nearest graph nodes on
    # that top, so they lie below the top's body band and were no obstacle: the robot on
    # the floor took a first mile straight through the crate and hit it.
    m = TopoMap(cell_size=0.5)
    _floor_patch(m, (0.0, -1.0), 9, 9)  # west floor, x 0-2
    _floor_patch(m, (4.5, -1.0), 9, 9)  # east floor, x 4.5-6.5
    top = {}
    for i in range(2):
        for j in range(4):
            top[i, j] = m.add_node((2.85 + 0.3 * i, -0.75 + 0.5 * j, 0.5), traversable=True)
    for (i, j), a in top.items():
        for di, dj in ((1, 0), (0, 1)):
            if (i + di, j + dj) in top:
                m.add_edge(a, top[i + di, j + dj], ("pos", "tra"))
    for x, nx in ((2.5, -0.5), (3.5, 0.5)):  # the crate's west and east sides
        n = (nx, 0.0, 0.87)
        side = [m.add_node((x, y, 0.35), normal=n) for y in (-0.75, 0.0, 0.75)]
        for u, v in itertools.pairwise(side):
            m.add_edge(u, v, ("pos",))
    p = _astar()
    assert p.graph(m).n_nodes == 2 * 81 + 8, "the crate's top is not all graph nodes"
    start = PoseRequest(np.array([1.5, 0.0]), 0.0, None)
    plan = p.plan(m, start, (5.5, 0.0), explore=True)
    pts = np.vstack([[1.5, 0.0], plan.poses[:, :2]])
    ts = np.linspace(0.0, 1.0, 101)[:, None]
    drive = np.vstack([a + ts * (b - a) for a, b in itertools.pairwise(pts)])
    inside = (np.abs(drive[:, 0] - 3.0) < 0.5) & (np.abs(drive[:, 1]) < 1.0)
    assert not inside.any(), (
        f"the plan from the floor crosses the crate at {drive[inside][0]} (plan {pts.tolist()})"
    )


def test_a_first_mile_never_climbs_onto_an_island_above_the_start() -> None:
    # replayed random-layout-change-0-12 (after the sides were obstacles): the top of a
    # 0.5 m crate 1.5 m from the robot is within the first mile's slope allowance
    # (0.05 m + 1.5 m · tan 20° capped at the 0.5 m level tolerance), so a first mile
    # ended on it and the crawler drove into the crate's side. A climbing first mile
    # may end only on a component that reaches down to the start's level (a ramp).
    m = TopoMap(cell_size=0.5)
    _floor_patch(m, (0.0, -1.0), 5, 9)  # the robot's floor, x 0-1
    top = [m.add_node((2.5 + 0.5 * i, 0.0, 0.48), traversable=True) for i in range(3)]
    for u, v in itertools.pairwise(top):
        m.add_edge(u, v, ("pos", "tra"))
    p = _astar()
    start = PoseRequest(np.array([1.0, 0.0]), 0.0, None)
    to_top = p.plan(m, start, (3.5, 0.0), explore=True)
    assert to_top.node_ids[-1] not in top, f"a first mile climbed onto the crate: {to_top.node_ids}"
