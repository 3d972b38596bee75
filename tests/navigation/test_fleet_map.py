"""The navigator's fleet map (``FleetMapProvider``): own ids and own view kept, other
robots' nodes moved into this robot's frame and re-judged with its profile, plans that
reach places only another robot has seen."""

from __future__ import annotations

import math

import numpy as np

from topo_nav.core.params.fleet import FleetParams
from topo_nav.core.robots import load_profile
from topo_nav.maps import TopoMap
from topo_nav.maps.align import transform_xyyaw
from topo_nav.maps.nodeset import NodeSet
from topo_nav.navigation.fleet_map import FleetMapProvider
from topo_nav.navigation.source import MapSource
from topo_nav.planners import PlannerParams, get_planner


def strip(
    x0: float, x1: float, robot: str, *, frame: str, tilt: dict[int, float] | None = None
) -> TopoMap:
    """A 1 m wide floor strip of nodes every 0.4 m along x, edges between neighbours."""
    m = TopoMap(cell_size=0.5, max_degree=8, frame_id=frame)
    xs = np.arange(x0, x1 + 1e-9, 0.4)
    ids = {}
    for i, x in enumerate(xs):
        for j, y in enumerate((-0.4, 0.0, 0.4)):
            deg = (tilt or {}).get(i, 0.0)
            n = (math.sin(math.radians(deg)), 0.0, math.cos(math.radians(deg)))
            ids[i, j] = m.add_node((x, y, 0.0), normal=n, traversable=True, robot=robot)
    for (i, j), a in ids.items():
        for di, dj in ((1, 0), (0, 1), (1, 1)):
            b = ids.get((i + di, j + dj))
            if b is not None:
                m.add_edge(a, b, ("pos", "nor", "tra"))
    return m


def provider(own: TopoMap, peers: list[NodeSet], tf: dict[str, np.ndarray]) -> FleetMapProvider:
    src = MapSource(own)
    p = FleetMapProvider(
        own=src, robot_id="b", robot=load_profile("crawler"), params=FleetParams(plan_on="fleet"),
        cos_nor=math.cos(math.radians(20.0)), contour_gap=math.radians(135.0),
    )  # fmt: skip
    version = [0]
    p.connect(lambda: (peers, tf), lambda: version[0])
    return p


def test_the_fleet_map_keeps_own_ids_and_view_and_rejudges_the_others() -> None:
    own = strip(0.0, 2.0, "b", frame="b/odom")
    # robot a saw the strip continue to x = 6 (in b's frame); its frame is b's turned
    # 180° about (3, 0): a's x' = 6 - x; a's node 8 (x' = 2.8, b's x = 3.2) is tilted
    # 30°, which a's profile took as traversable and b's (20°) does not
    a = strip(0.0, 4.4, "a", frame="a/odom", tilt={8: 30.0})
    t_b_a = transform_xyyaw(6.0, 0.0, 0.0, math.pi)
    p = provider(own, [NodeSet.from_topomap(a, "a")], {"a": t_b_a})
    assert p.map_ is own, "before the first refresh the own map is used as it is"
    assert p.refresh(0.0, force=True)
    m = p.map_
    assert set(own.ids.tolist()) <= set(m.ids.tolist()), "own node ids must survive the merge"
    rows = m.rows_of(own.ids)
    np.testing.assert_allclose(m.positions[rows], own.positions, err_msg="own view must win")
    steep = np.abs(m.normals[:, 2]) < math.cos(math.radians(20.0))
    assert steep.any() and not m.traversable[steep].any(), "a's 30° node must be re-judged"
    assert m.positions[:, 0].max() > 5.5, "a's part must lie in b's frame (up to x = 6)"
    m.check()


def test_a_goal_only_the_other_robot_has_seen_is_planned_to() -> None:
    own = strip(0.0, 2.0, "b", frame="b/odom")
    a = strip(0.0, 4.4, "a", frame="a/odom")
    p = provider(
        own, [NodeSet.from_topomap(a, "a")], {"a": transform_xyyaw(6.0, 0.0, 0.0, math.pi)}
    )
    planner = get_planner("astar", PlannerParams(clearance=0.1))
    p.refresh(0.0, force=True)
    plan = planner.plan(p.map_, (0.0, 0.0), (5.6, 0.0))
    assert not plan.subgoal and plan.length >= 5.4, (
        f"plan {plan.length:.2f} m, subgoal {plan.subgoal}"
    )
    assert np.isin(own.ids, plan.node_ids).any(), "the plan starts on own nodes (own ids)"


def test_deletions_of_any_robot_clear_the_others_stale_nodes_but_never_own_ones() -> None:
    """b's planning map: a saw (2.0, 0) and (0.8, 0) free at t = 5; c's older nodes
    there leave the map, b's own node at (0.8, 0) stays (what b sees now wins); b's own
    deletion at (1.6, 0.4) clears c's stale node there too."""
    own = strip(0.0, 2.0, "b", frame="map")
    b_gone = int(own.within((1.6, 0.4, 0.0), 0.05)[0])
    own.clock = 5.0
    own.remove_node(b_gone)
    a = TopoMap(cell_size=0.5, max_degree=8)
    for x in (0.8, 2.0):
        a.clock = 5.0
        a.remove_node(a.add_node((x, 0.0, 0.0), traversable=True, stamp=1.0))
    c = TopoMap(cell_size=0.5, max_degree=8)
    for xy in ((0.85, 0.0), (2.05, 0.0), (1.65, 0.4), (2.8, 0.0)):
        c.add_node((*xy, 0.0), traversable=True, stamp=2.0)  # older than the deletions
    peers = [NodeSet.from_topomap(a, "a"), NodeSet.from_topomap(c, "c")]
    p = provider(own, peers, {"a": np.eye(4), "c": np.eye(4)})
    assert p.refresh(0.0, force=True)
    m = p.map_
    assert set(own.ids.tolist()) <= set(m.ids.tolist()), "no own node may be dropped"
    np.testing.assert_allclose(m.positions[m.rows_of(own.ids)], own.positions)
    # (0.8, 0) and (2.0, 0) are b's own nodes: c's members there are gone (a fused
    # member would add its winner count), b's view stays
    at_own = m.rows_of(np.concatenate([own.within((x, 0.0, 0.0), 0.05) for x in (0.8, 2.0)]))
    assert m.wins[at_own].tolist() == [1.0, 1.0], f"c's stale members fused: {m.wins[at_own]}"
    assert len(m.within((1.65, 0.4, 0.0), 0.1)) == 0, "b's own deletion clears c's node"
    assert len(m.within((2.8, 0.0, 0.0), 0.02)) == 1, "c's node no deletion covers stays"
    assert len(m) == len(own) + 1, f"own nodes + c's far node, got {len(m)}"
    m.check()


def test_a_refresh_edits_the_fused_map_in_place_and_announces_the_change_set() -> None:
    """The second fusion keeps the map object (the planner patches its graph) and equals
    a fusion made from scratch; its update names what changed, not every node."""
    own = strip(0.0, 2.0, "b", frame="map")
    a = strip(2.4, 4.4, "a", frame="map")
    peers = [NodeSet.from_topomap(a, "a")]
    p = provider(own, peers, {"a": np.eye(4)})
    updates: list = []
    p.subscribe(updates.append)
    assert p.refresh(0.0, force=True)
    first = p.map_
    a.add_node((4.8, 0.0, 0.0), traversable=True, robot="a")  # a saw a little further
    a.remove_node(int(a.within((4.0, 0.4, 0.0), 0.05)[0]))  # (2.4 fused with b's 2.0)
    peers[0] = NodeSet.from_topomap(a, "a")
    assert p.refresh(2.0, force=True)
    assert p.map_ is first, "the fused map must be edited in place"
    scratch = provider(own, peers, {"a": np.eye(4)})
    scratch.refresh(0.0, force=True)
    assert p.map_ == scratch.map_, "in place must equal a fusion from scratch"
    last = updates[-1]
    assert len(last.added) == 1 and len(last.deleted) == 1, (last.added, last.deleted)
    assert 0 < len(last.changed) < len(first) // 2, f"changed {len(last.changed)} of {len(first)}"


def test_a_goal_right_after_a_new_alignment_is_planned_on_the_fleet_map() -> None:
    """Issue 15's intermittent fleet test: b aligned (the frames' version changed) less
    than ``refresh_s`` after its last fusion, and a goal that came then was planned on
    the previous planning map (here: the own map alone, before b was aligned), where the
    place only a has seen is unknown: b explored. ``catch_up`` fuses at once when the
    peers or frames changed, so the goal is planned on the fleet map."""
    from topo_nav.core.params.navigation import NavigatorParams
    from topo_nav.navigation.navigator import Navigator

    own = strip(0.0, 2.0, "b", frame="b/odom")
    a = strip(0.0, 4.4, "a", frame="a/odom")
    aligned: dict[str, np.ndarray] = {}
    version = [0]
    p = FleetMapProvider(
        own=MapSource(own), robot_id="b", robot=load_profile("crawler"),
        params=FleetParams(plan_on="fleet", refresh_s=1e6),  # no paced re-merge in the test
        cos_nor=math.cos(math.radians(20.0)), contour_gap=math.radians(135.0),
    )  # fmt: skip
    parts = [NodeSet.from_topomap(a, "a")]
    p.connect(lambda: (parts if aligned else [], dict(aligned)), lambda: version[0])
    assert p.refresh(0.0, force=True) is False and p.map_ is own, "not aligned: the own map"
    assert p.current, "the own map is the fusion of nothing while b is not aligned"
    aligned["a"] = transform_xyyaw(6.0, 0.0, 0.0, math.pi)
    version[0] += 1  # b's alignment adopted
    assert not p.current and p.refresh(0.5) is False, "paced: no re-merge within refresh_s"
    nav = Navigator(
        mapper=p, robot=load_profile("crawler"), params=NavigatorParams(),
        planner=get_planner("astar", PlannerParams(clearance=0.1)),
    )  # fmt: skip
    nav.step((0.2, 0.0, 0.0), 0.5)
    stale = nav.go_to((5.6, 0.0))
    assert nav.plan is not None and nav.plan.subgoal, (
        f"on the stale map the goal is unknown (the race this guards): {stale.status}"
    )
    assert p.catch_up() and p.current, "catch_up must fuse the new alignment at once"
    assert p.catch_up() is False, "nothing changed since: no second fusion"
    handle = nav.go_to((5.6, 0.0))
    assert nav.plan is not None and not nav.plan.subgoal, f"explored: {handle.status}"
    assert nav.plan.length >= 5.2, f"plan of {nav.plan.length:.2f} m to x = 5.6"
    nav.close()


def test_every_goal_through_the_stack_is_planned_on_the_fleet_map_as_it_is_now() -> None:
    """``NavStack.go_to`` catches the fleet map up before it plans, so a goal from any
    caller (Python, the ROS 2 node, the Zenoh goal service) right after a new alignment
    is planned on the peers' maps, not on the fusion of ``refresh_s`` before."""
    from topo_nav.core.config import Config
    from topo_nav.navigation.stack import NavStack

    own = strip(0.0, 2.0, "b", frame="b/odom")
    a = strip(0.0, 4.4, "a", frame="a/odom")
    cfg = Config(
        fleet=FleetParams(plan_on="fleet", refresh_s=1e6),  # no paced re-merge in the test
        planner=PlannerParams(planner="astar", clearance=0.1),
    )
    stack = NavStack.from_config("crawler", cfg, seed=0, robot_id="b", frame_id="b/odom", map_=own)
    assert stack.fleet_map is not None, "plan_on: fleet builds a fleet map"
    aligned: dict[str, np.ndarray] = {}
    version = [0]
    parts = [NodeSet.from_topomap(a, "a")]
    stack.fleet_map.connect(lambda: (parts if aligned else [], dict(aligned)), lambda: version[0])
    stack.fleet_map.refresh(0.0, force=True)
    aligned["a"] = transform_xyyaw(6.0, 0.0, 0.0, math.pi)
    version[0] += 1  # b's alignment adopted, within refresh_s of the last fusion
    stack.step((0.2, 0.0, 0.0), 0.5)
    handle = stack.go_to((5.6, 0.0))
    plan = stack.navigator.plan
    assert plan is not None and not plan.subgoal, (
        f"the goal only a has seen was not planned on the fleet map: {handle.status}"
    )
    assert plan.length >= 5.2, f"plan of {plan.length:.2f} m to x = 5.6"
    stack.close()
