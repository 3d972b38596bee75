"""Replanning driven by map-change events: a deletion, a removed edge or a new obstacle
under the path replans within that one map update; a better route is adopted; a goal
that becomes unreachable aborts with its reason; local obstacles veto global edges."""

from __future__ import annotations

import numpy as np
import pytest

from tests.navigation.rig import Rig, make_rig
from topo_nav.core.params.navigation import NavigatorParams
from topo_nav.core.robots import RobotProfile
from topo_nav.maps import TopoMap
from topo_nav.navigation.navigator import GoalStatus
from topo_nav.planners import PlannerParams
from topo_nav.planners.synthetic import lattice_map

STRICT = PlannerParams(clearance=0.3, link_radius_cells=0.0, ground_link_cells=0.0, shortcut=False)


def _ahead(rig: Rig, k: int = 4) -> int:
    """Id of the plan node k places ahead of the robot's progress."""
    plan = rig.nav.plan
    assert plan is not None
    return int(plan.node_ids[min(rig.nav._progress + k, len(plan) - 2)])


def test_a_deleted_node_under_the_path_replans_within_one_update(lattice_rig: Rig) -> None:
    h = lattice_rig.nav.go_to((5.0, 1.0))
    for _ in range(5):
        lattice_rig.step()
    before = lattice_rig.nav.plan
    assert before is not None
    victim = _ahead(lattice_rig)
    lattice_rig.map_.remove_node(victim)
    lattice_rig.source.publish()  # one map update, no step in between
    after = lattice_rig.nav.plan
    assert after is not None
    assert after is not before and victim not in after.node_ids.tolist()
    assert lattice_rig.nav.counts["replans_forced"] == 1
    # its time is recorded (how fast it is, is topo-nav bench's navigator.replan_ms)
    assert 0.0 < lattice_rig.nav.last_replan_ms < float("inf"), lattice_rig.nav.last_replan_ms
    lattice_rig.step()
    assert h.feedback.replans == 1
    lattice_rig.drive(h, max_s=30.0)
    assert h.status is GoalStatus.SUCCEEDED
    assert h.result is not None and h.result.replans >= 1


def test_a_removed_edge_under_the_path_replans(crawler: RobotProfile) -> None:
    rig = make_rig(lattice_map(11, 5, spacing=0.5), crawler, start=(0.0, 1.0, 0.0), planner=STRICT)
    rig.nav.go_to((5.0, 1.0))
    plan = rig.nav.plan
    assert plan is not None
    a, b = (int(v) for v in plan.node_ids[5:7])
    rig.map_.remove_edge(a, b)
    rig.source.publish()
    new = rig.nav.plan
    assert new is not plan and new is not None
    pairs = set(zip(new.node_ids[:-1].tolist(), new.node_ids[1:].tolist(), strict=True))
    assert (a, b) not in pairs and (b, a) not in pairs


def test_a_new_obstacle_next_to_the_path_replans_around_it(lattice_rig: Rig) -> None:
    h = lattice_rig.nav.go_to((5.0, 1.0))
    plan = lattice_rig.nav.plan
    assert plan is not None and np.allclose(plan.positions[:, 1], 1.0)  # straight along y=1
    lattice_rig.map_.add_node((2.5, 1.1, 0.3), traversable=False)  # a box on the line
    lattice_rig.source.publish()
    new = lattice_rig.nav.plan
    assert new is not plan and new is not None
    gap = np.hypot(new.positions[:, 0] - 2.5, new.positions[:, 1] - 1.1)
    assert gap.min() >= 0.3
    lattice_rig.drive(h, max_s=30.0)
    assert h.status is GoalStatus.SUCCEEDED
    trail = np.array(lattice_rig.robot.trail)
    assert np.min(np.hypot(trail[:, 0] - 2.5, trail[:, 1] - 1.1)) > 0.2


def test_an_unchanged_path_is_not_replanned(lattice_rig: Rig) -> None:
    lattice_rig.nav.go_to((5.0, 1.0))
    plan = lattice_rig.nav.plan
    lattice_rig.map_.add_node((4.0, -3.0, 0.5), traversable=False)  # far from the path
    lattice_rig.source.publish()
    assert lattice_rig.nav.plan is plan
    assert lattice_rig.nav.counts["map_events"] == 1


def test_a_shorter_route_that_opens_is_adopted(crawler: RobotProfile) -> None:
    # a U: from (0, 0) to (0, 2) the only route goes round x = 3; then a bridge of nodes
    # appears at x = 0.5 and the navigator switches to the short way
    m = TopoMap(cell_size=0.5)
    ids: dict[tuple[int, int], int] = {}
    for i in range(7):
        for j in range(5):
            if j in (1, 2, 3) and i < 6:
                continue  # the U's hole
            ids[i, j] = m.add_node((i * 0.5, j * 0.5, 0.0), traversable=True)
    for (i, j), a in ids.items():
        for di, dj in ((1, 0), (0, 1)):
            if (i + di, j + dj) in ids:
                m.add_edge(a, ids[i + di, j + dj], ("pos", "tra"))
    rig = make_rig(m, crawler, start=(0.0, 0.0, 0.0), planner=STRICT)
    h = rig.nav.go_to((0.0, 2.0))
    long = rig.nav.plan
    assert long is not None and long.cost == pytest.approx(3.0 + 3.0 + 2.0)
    bridge = [m.add_node((0.5, y, 0.0), traversable=True) for y in (0.5, 1.0, 1.5)]
    for u, v in zip([ids[1, 0], *bridge], [*bridge, ids[1, 4]], strict=True):
        m.add_edge(u, v, ("pos", "tra"))
    rig.source.publish()
    short = rig.nav.plan
    assert short is not long and short is not None and short.cost < 3.5
    assert rig.nav.counts["replans_better"] == 1
    rig.drive(h, max_s=30.0)
    assert h.status is GoalStatus.SUCCEEDED
    assert h.result is not None and h.result.driven_length < 3.5


def test_a_goal_cut_off_by_a_map_change_aborts_with_its_reason(crawler: RobotProfile) -> None:
    m = lattice_map(11, 5, spacing=0.5)
    rig = make_rig(m, crawler, start=(0.0, 1.0, 0.0), planner=STRICT)
    h = rig.nav.go_to((5.0, 1.0))
    # a wall across the corridor at x = 3: the column of nodes goes, obstacle nodes come
    for j in range(5):
        rig.map_.remove_node(j * 11 + 6)
        rig.map_.add_node((3.0, j * 0.5, 0.4), traversable=False)
    rig.source.publish()
    assert h.status is GoalStatus.ACTIVE and rig.nav.plan is not None
    assert rig.nav.plan.subgoal  # heads for the frontier nearest the goal
    # visits max_frontiers frontiers, then gives up
    assert rig.drive(h, max_s=120.0) is GoalStatus.ABORTED
    assert h.result is not None and "no frontier" in h.result.reason
    assert rig.robot.x < 3.0 - 0.3  # it never crossed the wall


def test_the_fallback_timer_replans_without_events(crawler: RobotProfile) -> None:
    m = lattice_map(11, 5, spacing=0.5)
    rig = make_rig(m, crawler, start=(0.0, 1.0, 0.0), params=NavigatorParams(replan_fallback_s=0.5))
    h = rig.nav.go_to((5.0, 1.0))
    victim = _ahead(rig, 6)
    rig.map_.remove_node(victim)  # edited without publishing
    for _ in range(8):
        rig.step()
    assert rig.nav.plan is not None and victim not in rig.nav.plan.node_ids.tolist()
    rig.drive(h, max_s=30.0)
    assert h.status is GoalStatus.SUCCEEDED


class _Pebbles:
    """A local obstacle source: a fixed set of small obstacle points."""

    def __init__(self, points: list[tuple[float, float, float]]) -> None:
        self.points = np.array(points, float).reshape(-1, 3)

    def obstacle_points(self) -> np.ndarray:
        return self.points


def test_a_local_obstacle_on_the_path_vetoes_the_global_edges(crawler: RobotProfile) -> None:
    pebble = _Pebbles([(1.75, 1.0, 0.06)])  # 60 mm protrusion the global map misses
    rig = make_rig(lattice_map(11, 5, spacing=0.5), crawler, start=(0.0, 1.0, 0.0), local=pebble)
    h = rig.nav.go_to((5.0, 1.0))
    assert rig.nav.plan is not None and np.allclose(rig.nav.plan.positions[:, 1], 1.0)
    rig.step()
    assert rig.nav.counts["vetoes"] == 1
    plan = rig.nav.plan
    assert plan is not None
    seg_a, seg_b = plan.positions[:-1, :2], plan.positions[1:, :2]
    ab = seg_b - seg_a
    t = np.clip(((np.array([1.75, 1.0]) - seg_a) * ab).sum(1) / (ab**2).sum(1), 0, 1)
    d = np.hypot(*(seg_a + t[:, None] * ab - [1.75, 1.0]).T)
    assert d.min() >= rig.nav.clearance - 1e-9
    rig.drive(h, max_s=30.0)
    assert h.status is GoalStatus.SUCCEEDED
