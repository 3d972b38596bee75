"""The patched planning graph (``graph_patch.IncrementalGraph``) equals a full rebuild
(``graph.build_graph``): after 1 000 seeded random change sequences, on hand-built maps
with known answers, and through the planner's cache."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from topo_nav.maps import TopoMap
from topo_nav.maps import state as S
from topo_nav.planners import PlannerParams, PlanningError, get_planner
from topo_nav.planners.graph import TraversableGraph, build_graph, graph_support
from topo_nav.planners.graph_patch import IncrementalGraph
from topo_nav.planners.plan import Embodiment
from topo_nav.planners.support import Buckets
from topo_nav.planners.synthetic import lattice_map, random_map

FIELDS = (
    "slots",
    "ids",
    "pos",
    "risk",
    "indptr",
    "indices",
    "weights",
    "contour",
    "component",
    "obstacle_pos",
)
BODY = Embodiment()
# default rules (clearance 0.45 m, proximity and ground-support links), only the map's
# tra edges, no clearance
PARAMS = (
    PlannerParams(),
    PlannerParams(link_radius_cells=0.0, ground_link_cells=0.0),
    PlannerParams(clearance=0.0, link_radius_cells=2.5),
)


def differences(a: TraversableGraph, b: TraversableGraph) -> list[str]:
    """Names of the arrays in which two graphs differ (bit for bit)."""
    out = [f for f in FIELDS if not np.array_equal(getattr(a, f), getattr(b, f))]
    if not np.array_equal(a.id_order(), b.id_order()):
        out.append("id_order")
    return out


def _normal(rng: np.random.Generator, max_deg: float) -> tuple[float, float, float]:
    tilt, az = math.radians(rng.uniform(0.0, max_deg)), rng.uniform(-math.pi, math.pi)
    return (math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), math.cos(tilt))


def random_changes(m: TopoMap, rng: np.random.Generator, size: float) -> None:
    """1–6 random edits: add (with edges), move (small or a jump), delete 1–3, flip the
    traversable or contour flag, tilt a normal, add or remove an edge (or only its tra
    topology), or bump the revision without a change."""
    for _ in range(int(rng.integers(1, 7))):
        ids = m.ids
        op = int(rng.integers(0, 9)) if len(ids) >= 5 else 0
        node = int(rng.choice(ids)) if len(ids) else -1
        if op == 0:
            p = (*rng.uniform(0.0, size, 2), rng.uniform(-0.05, 0.05))
            new = m.add_node(p, normal=_normal(rng, 30.0), traversable=bool(rng.random() < 0.85))
            for j in rng.permutation(m.within(p, 1.6))[:3].tolist():
                if j != new:
                    m.add_edge(new, j, ("pos", "tra") if rng.random() < 0.8 else ("pos",))
        elif op == 1:
            p = m.positions[m.rows_of(node)[0]]
            step = (
                rng.normal(0.0, 0.3, 3) if rng.random() < 0.8 else np.r_[rng.uniform(-3, 3, 2), 0]
            )
            step[2] *= 0.1
            m.move_node(node, np.clip(p + step, -1.0, size + 1.0))
        elif op == 2:
            m.remove_nodes(rng.choice(ids, size=int(rng.integers(1, 4)), replace=False).tolist())
        elif op == 3:
            m.set_flags([node], traversable=bool(rng.random() < 0.5))
        elif op == 4:
            m.set_flags([node], contour=bool(rng.random() < 0.5))
        elif op == 5:
            m.set_normal(node, _normal(rng, 30.0))
        elif op == 6:
            near = m.within(m.positions[m.rows_of(node)[0]], 2.0)
            near = near[near != node]
            if len(near):
                m.add_edge(node, int(rng.choice(near)), ("pos", "tra"))
        elif op == 7:
            nbrs = m.neighbours(node, "pos")
            if len(nbrs):
                only_tra = rng.random() < 0.5
                m.remove_edge(node, int(rng.choice(nbrs)), ("tra",) if only_tra else None)
        else:
            m.bump_revision()


@pytest.mark.parametrize("chunk", range(5))
def test_patched_graph_equals_a_rebuild_after_1000_random_change_sequences(chunk: int) -> None:
    # 5 chunks × 10 maps × 20 sequences; each sequence patches the graph the previous
    # one left, so errors would accumulate
    patches = 0
    for seed in range(chunk * 10, chunk * 10 + 10):
        rng = np.random.default_rng(seed)
        m = random_map(rng, n_nodes=int(rng.integers(30, 150)))
        params = PARAMS[seed % len(PARAMS)]
        inc = IncrementalGraph(params, BODY, max_share=1.0)  # always patch
        inc.update(m).id_order()
        for step in range(20):
            random_changes(m, rng, 8.0)
            got = inc.update(m)
            want = build_graph(m, params, BODY)
            diff = differences(got, want) + support_differences(m, got, want)
            assert not diff, f"seed {seed}, sequence {step}: patched graph differs in {diff}"
        assert inc.counts["builds"] == 1, f"seed {seed}: rebuilt {inc.counts}"
        patches += inc.counts["patches"]
    assert patches >= 150, f"only {patches} of 200 sequences were patches"


def strip(n: int, spacing: float = 1.0) -> tuple[TopoMap, list[int]]:
    """n flat traversable nodes along x joined in pos and tra."""
    m = TopoMap(cell_size=1.0)
    ids = [m.add_node((i * spacing, 0.0, 0.0), traversable=True) for i in range(n)]
    for a, b in itertools.pairwise(ids):
        m.add_edge(a, b, ("pos", "tra"))
    return m, ids


# clearance 0.45 m, only the map's tra edges
STRICT = PlannerParams(link_radius_cells=0.0, ground_link_cells=0.0)


def test_an_obstacle_beside_the_corridor_cuts_it_and_its_removal_joins_it_again() -> None:
    m, ids = strip(6)
    inc = IncrementalGraph(STRICT, BODY, max_share=1.0)
    g = inc.update(m)
    assert g.component.tolist() == [0] * 6
    wall = m.add_node((2.0, 0.3, 0.2))  # not traversable: 0.3 m from node 2 < 0.45
    g = inc.update(m)
    assert g.ids.tolist() == [0, 1, 3, 4, 5], "node 2 is within the clearance of the wall"
    assert g.indices.tolist() == [1, 0, 3, 2, 4, 3], "edges 1–2 and 2–3 are gone"
    assert g.component.tolist() == [0, 0, 1, 1, 1]
    np.testing.assert_array_equal(g.obstacle_pos, [[2.0, 0.3, 0.2]])
    np.testing.assert_array_equal(g.weights, 1.0)  # flat: every cost is the distance
    m.remove_node(wall)
    g = inc.update(m)
    assert g.ids.tolist() == ids and g.component.tolist() == [0] * 6
    assert len(g.obstacle_pos) == 0
    assert not differences(g, build_graph(m, STRICT, BODY))
    assert inc.counts == {"builds": 1, "patches": 2, "unchanged": 0, "relabels": 1}


def test_an_edge_grazing_an_obstacle_is_dropped_and_comes_back_when_it_moves() -> None:
    m = TopoMap(cell_size=1.0)
    a = m.add_node((0.0, 0.0, 0.0), traversable=True)
    b = m.add_node((2.0, 0.0, 0.0), traversable=True)
    m.add_edge(a, b, ("pos", "tra"))
    post = m.add_node((1.0, 0.3, 0.3))  # 1 m from both ends, 0.3 m from the segment
    inc = IncrementalGraph(STRICT, BODY, max_share=1.0)
    assert len(inc.update(m).indices) == 0
    m.move_node(post, (1.0, 1.0, 0.3))
    g = inc.update(m)
    assert g.indices.tolist() == [1, 0]
    np.testing.assert_array_equal(g.weights, [2.0, 2.0])
    assert inc.counts["patches"] == 1


def test_a_slope_change_two_hops_away_changes_the_cost_through_r_env() -> None:
    # 0–1–2 along x; r_env of edge 0–1 is node 2's risk: c = 1 + α·R_2 (R_0 = R_1 = 0)
    m, ids = strip(3)
    params = PlannerParams(link_radius_cells=0.0, clearance=0.0)
    inc = IncrementalGraph(params, BODY, max_share=1.0)
    inc.update(m)
    for deg in (10.0, 19.0, 5.0):
        t = math.radians(deg)
        m.set_normal(ids[2], (math.sin(t), 0.0, math.cos(t)))
        g = inc.update(m)
        e01 = g.edge_entries(0, 1)
        r2 = deg / params.max_slope_deg
        np.testing.assert_allclose(g.weights[e01], 1.0 + params.alpha * r2, rtol=1e-12)
        assert not differences(g, build_graph(m, params, BODY))
    assert inc.counts["patches"] == 3


def test_a_change_of_nothing_the_rules_read_keeps_the_arrays() -> None:
    m, ids = strip(4)
    inc = IncrementalGraph(STRICT, BODY, max_share=1.0)
    g0 = inc.update(m)
    m.bump_revision()
    m.add_edge(ids[0], ids[1], ("pos", "tra"), age=7)  # only the age changes
    g1 = inc.update(m)
    assert inc.counts == {"builds": 1, "patches": 0, "unchanged": 1, "relabels": 0}
    assert g1.indices is g0.indices and g1.weights is g0.weights
    assert g1.fingerprint != g0.fingerprint
    assert inc.update(m) is g1, "same fingerprint: the cached graph"


def test_a_change_touching_most_of_the_map_is_rebuilt_in_full() -> None:
    m = lattice_map(12)
    inc = IncrementalGraph(STRICT, BODY)  # patch_max_share 0.3
    inc.update(m)
    for node in m.ids.tolist():
        m.move_node(node, m.positions[m.rows_of(node)[0]] + (0.05, 0.0, 0.0))
    g = inc.update(m)
    assert inc.counts["builds"] == 2 and inc.counts["patches"] == 0
    m.move_node(0, (0.1, 0.1, 0.0))
    g = inc.update(m)
    assert inc.counts["patches"] == 1
    assert not differences(g, build_graph(m, STRICT, BODY))


def test_the_snapshot_follows_the_map_as_its_capacity_grows() -> None:
    m = TopoMap(cell_size=1.0, capacity=4)
    inc = IncrementalGraph(PlannerParams(), BODY, max_share=1.0)
    prev = None
    for i in range(40):
        new = m.add_node((0.5 * (i % 8), 0.5 * (i // 8), 0.0), traversable=i % 7 != 3)
        if prev is not None:
            m.add_edge(prev, new, ("pos", "tra"))
        prev = new
        assert not differences(inc.update(m), build_graph(m, PlannerParams(), BODY)), i
    assert m.capacity >= 40 and inc.counts["builds"] == 1


def test_a_returned_graph_is_never_modified_by_later_patches() -> None:
    m = random_map(np.random.default_rng(3), n_nodes=80)
    inc = IncrementalGraph(PlannerParams(), BODY, max_share=1.0)
    g0 = inc.update(m)
    before = {f: getattr(g0, f).copy() for f in FIELDS}
    rng = np.random.default_rng(4)
    for _ in range(10):
        random_changes(m, rng, 8.0)
        inc.update(m)
    for f in FIELDS:
        assert np.array_equal(getattr(g0, f), before[f]), f"{f} of an older graph changed"


def test_another_map_is_built_in_full() -> None:
    inc = IncrementalGraph(STRICT, BODY)
    a, b = lattice_map(3), lattice_map(4)
    inc.update(a)
    assert inc.update(b).n_nodes == 16 and inc.counts["builds"] == 2


@pytest.mark.parametrize("name", ("astar", "dijkstra"))
def test_the_planner_plans_on_the_patched_graph_as_on_a_rebuilt_one(name: str) -> None:
    # the cached planner patches; a fresh planner builds: same plans, also to nodes added
    # after the first plan (the search workspace grows with the graph)
    m = lattice_map(30, spacing=0.5)
    params = PlannerParams(clearance=0.2, patch_max_share=1.0)
    cached: Any = get_planner(name, params)
    cached.plan(m, (0.0, 0.0), (14.5, 7.0))
    rng = np.random.default_rng(0)
    for _ in range(15):
        random_changes(m, rng, 14.5)
        far = m.add_node((15.0 + rng.uniform(0.0, 0.4), 7.0, 0.0), traversable=True)
        m.add_edge(far, int(m.nearest((14.5, 7.0, 0.0))[0][0]), ("pos", "tra"))
        fresh: Any = get_planner(name, params)
        got, want = _plan_or_error(cached, m), _plan_or_error(fresh, m)
        assert got == want
        if isinstance(got[0], list):
            path = np.array(got[0], np.int64)
            assert cached.path_cost(m, path) == fresh.path_cost(m, path) == got[1]
    assert cached.graphs.counts["patches"] >= 10


def _plan_or_error(planner: Any, m: TopoMap) -> tuple[object, float]:
    """(node ids, cost) of the plan (0, 0) → (15.2, 7), or (error type, nan)."""
    try:
        plan = planner.plan(m, (0.0, 0.0), (15.2, 7.0))
    except PlanningError as exc:
        return type(exc).__name__, math.nan
    return plan.node_ids.tolist(), plan.cost


def two_level_map(rng: np.random.Generator) -> TopoMap:
    """A seeded two-level map (0.5 m cells): a jittered floor over 8 × 6 m with holes, a
    1 m high deck over x ∈ [4, 6.5] (traversable top, UNDERSIDE-flagged underside 0.3 m
    below it, faces at its edges), a ramp up to it along x ∈ [1.5, 4], a few UNKNOWN
    nodes; only sparse ``tra`` edges (each node to one or two nearest at its level), so
    the ground-support links, the drop rules and the unknown nodes all decide."""
    m = TopoMap(cell_size=0.5, max_degree=16)

    def add(p: tuple[float, float, float], n: tuple[float, float, float], trav: bool) -> int:
        return m.add_node(p, normal=n, traversable=trav)

    nodes: list[int] = []
    for x in np.arange(0.0, 8.0, 0.5):
        for y in np.arange(0.0, 6.0, 0.5):
            if rng.random() < 0.15:
                continue
            jx, jy = rng.normal(0.0, 0.08, 2)
            under_ramp = 1.5 <= x < 4.0 and 2.0 <= y <= 4.0
            if under_ramp:  # the ramp: rising 1 m over 2.5 m along x
                t = math.atan2(1.0, 2.5)
                z = (x + jx - 1.5) * math.tan(t)
                nodes.append(add((x + jx, y + jy, z), (-math.sin(t), 0.0, math.cos(t)), True))
                continue
            nodes.append(add((x + jx, y + jy, 0.0), (0.0, 0.0, 1.0), True))
            if 4.0 <= x <= 6.5 and 1.0 <= y <= 5.0:  # the deck over the floor
                nodes.append(add((x + jx, y + jy, 1.0), (0.0, 0.0, 1.0), True))
                under = add((x + jx, y + jy, 0.7), (0.0, 0.0, -1.0), False)
                m.state.flags[m.slots_of([under])] |= S.UNDERSIDE
                if x in (4.0, 6.5) or y in (1.0, 5.0):  # a face at the deck's edge
                    nx_ = 1.0 if x == 6.5 else -1.0 if x == 4.0 else 0.0
                    ny_ = 0.0 if nx_ else (1.0 if y == 5.0 else -1.0)
                    nodes.append(add((x + jx, y + jy, 0.85), (nx_, ny_, 0.0), False))
    for node in rng.choice(nodes, size=len(nodes) // 12, replace=False).tolist():
        set_unknown(m, node, True)
    pos = m.positions
    ids = m.ids
    for row, a in enumerate(ids.tolist()):
        d = np.linalg.norm(pos - pos[row], axis=1)
        d[np.abs(pos[:, 2] - pos[row, 2]) > 0.4] = np.inf
        for j in np.argsort(d)[1 : 1 + int(rng.integers(1, 3))].tolist():
            if math.isfinite(d[j]) and d[j] < 1.2:
                m.add_edge(a, int(ids[j]), ("pos", "tra"))
    return m


def set_unknown(m: TopoMap, node: int, unknown: bool) -> None:
    """Set or clear a node's UNKNOWN flag (what ATC-DT does while its normal has no
    estimate yet: an unknown node is not traversable; known again, it is), stamped as
    a map kernel stamps it."""
    slot = m.slots_of([node])
    m.bump_revision()
    if unknown:
        m.state.flags[slot] |= S.UNKNOWN
        m.state.flags[slot] &= np.uint8(~S.TRAVERSABLE & 0xFF)
    else:
        m.state.flags[slot] &= np.uint8(~S.UNKNOWN & 0xFF)
        m.state.flags[slot] |= S.TRAVERSABLE
    m.state.rev[slot] = m.revision


def level_changes(m: TopoMap, rng: np.random.Generator) -> None:
    """``random_changes`` plus the multi-level edits: a node flips UNKNOWN, jumps a
    level (±1 m), or a face appears under the deck's edge."""
    random_changes(m, rng, 8.0)
    ids = m.ids
    if len(ids) < 5:
        return
    node = int(rng.choice(ids))
    op = int(rng.integers(0, 3))
    if op == 0:
        set_unknown(m, node, bool(rng.random() < 0.5))
    elif op == 1:
        p = m.positions[m.rows_of(node)[0]]
        m.move_node(node, p + np.array([0.0, 0.0, 1.0 if p[2] < 0.5 else -1.0]))
    else:
        x, y = rng.uniform(3.5, 7.0), rng.uniform(0.5, 5.5)
        m.add_node((x, y, 0.85), normal=(1.0, 0.0, 0.0))


LEVEL_PARAMS = (
    PlannerParams(),  # clearance 0.45 m: drop edges, ground-support links
    PlannerParams(clearance=0.2, link_radius_cells=0.0),
    PlannerParams(clearance=0.0, ground_link_cells=4.0),
)


def support_differences(m: TopoMap, a: TraversableGraph, b: TraversableGraph) -> list[str]:
    """Names of the ground-support arrays (the shortcut's walk) in which two graphs of
    ``m`` differ, as the walk reads them: the points filed, cell by cell in the
    order it visits them (a file kept across patches also holds dropped points, and
    its grid may reach farther)."""
    sa, sb = graph_support(m, a, PlannerParams()), graph_support(m, b, PlannerParams())

    def cells(bk: Buckets) -> NDArray[np.int64]:
        return np.floor(bk.pos[bk.order, :2] / bk.cell).astype(np.int64)

    pairs = {
        "nodes": (sa.nodes.pos[sa.nodes.order], sb.nodes.pos[sb.nodes.order]),
        "node cells": (cells(sa.nodes), cells(sb.nodes)),
        "normals": (sa.normals[sa.nodes.order], sb.normals[sb.nodes.order]),
        "obstacles": (sa.obstacles.pos[sa.obstacles.order], sb.obstacles.pos[sb.obstacles.order]),
        "obstacle cells": (cells(sa.obstacles), cells(sb.obstacles)),
        "depth": (sa.depth[sa.obstacles.order], sb.depth[sb.obstacles.order]),
    }
    return [k for k, (x, y) in pairs.items() if not np.array_equal(x, y)]


@pytest.mark.parametrize("seed", range(6))
def test_patched_two_level_graph_equals_a_rebuild(seed: int) -> None:
    # drops, undersides, faces, UNKNOWN nodes and ground-support links: every rule of
    # the multi-level map is patched, and so is the ground the shortcut walks on
    rng = np.random.default_rng(100 + seed)
    m = two_level_map(rng)
    params = LEVEL_PARAMS[seed % len(LEVEL_PARAMS)]
    inc = IncrementalGraph(params, BODY, max_share=1.0)
    first = inc.update(m)
    assert not differences(first, build_graph(m, params, BODY)), "the first build"
    links = 0
    for step in range(12):
        level_changes(m, rng)
        got = inc.update(m)
        want = build_graph(m, params, BODY)
        diff = differences(got, want) + support_differences(m, got, want)
        assert not diff, f"seed {seed}, sequence {step}: patched graph differs in {diff}"
        links = max(links, len(got.indices) // 2 - len(m.edges("tra")))
    assert inc.counts["patches"] >= 6, f"seed {seed}: {inc.counts}"
    if params.ground_link_cells > 0.0:
        assert links > 0, f"seed {seed}: no edge beyond the map's tra edges (no links tried)"


def test_an_unknown_node_turning_known_joins_the_graph_and_its_support() -> None:
    # a strip with one UNKNOWN node in the middle: not a graph node, not an obstacle;
    # the walk stands on it (level); known, it joins the graph
    m, ids = strip(5, spacing=0.5)
    params = PlannerParams(clearance=0.2, link_radius_cells=0.0)
    set_unknown(m, ids[2], True)
    inc = IncrementalGraph(params, BODY, max_share=1.0)
    g = inc.update(m)
    assert ids[2] not in g.ids.tolist() and len(g.obstacle_pos) == 0
    assert len(graph_support(m, g, params).nodes.pos) == 5, "the walk stands on all five"
    assert g.component[0] == g.component[-1], "a ground-support link spans the unknown node"
    set_unknown(m, ids[2], False)
    g = inc.update(m)
    assert g.ids.tolist() == ids and inc.counts["patches"] == 1
    assert not differences(g, build_graph(m, params, BODY))


def test_a_level_beyond_a_face_reaches_the_drop_edge_behind_it() -> None:
    # a face F (a deck's side, facing +x) below a top node T 0.6 m behind it: F marks a
    # drop, and T, within the clearance plus half a cell of it, is at the drop's edge.
    # A candidate A appearing 0.9 m in front of F, at the top's height, puts F under a
    # level (candidates above it on both sides): no drop, T joins the graph. A is 1.5 m
    # from T, farther than the clearance: only the drop rules' reach covers it
    m = TopoMap(cell_size=0.5)
    m.add_node((0.0, 0.0, 0.5), normal=(1.0, 0.0, 0.0))
    top = m.add_node((-0.6, 0.0, 1.0), traversable=True)
    params = PlannerParams(clearance=0.45, link_radius_cells=0.0, ground_link_cells=0.0)
    inc = IncrementalGraph(params, BODY, max_share=1.0)
    assert inc.update(m).n_nodes == 0, "T is at the drop's edge"
    a = m.add_node((0.9, 0.0, 1.0), traversable=True)
    g = inc.update(m)
    assert g.ids.tolist() == [top, a], "F is under a level now: T and A are graph nodes"
    assert not differences(g, build_graph(m, params, BODY))
    m.remove_node(a)
    g = inc.update(m)
    assert g.n_nodes == 0 and inc.counts["patches"] == 2, inc.counts


def test_a_walk_is_redone_where_a_verdict_changed_beside_it_far_from_the_change() -> None:
    # a 0.3 m platform; a ground-support link P1-P2 passes 0.14 m inside its edge node E.
    # A floor node F appears 0.4 m outside E: E is now at a drop's edge (an obstacle of
    # the walk, 0.14 m < clearance from the link), while F lies 0.54 m from the link,
    # beyond what the walk reads of F itself (0.5 m): only E's changed verdict says
    # that the old walk of P1-P2 is stale
    params = PlannerParams(clearance=0.2)
    m = TopoMap(cell_size=0.5, max_degree=8)
    for x in np.arange(0.0, 4.01, 0.5):
        for y in np.arange(0.0, 3.01, 0.5):
            m.add_node((x, y, 0.3), traversable=True)
    p1 = m.add_node((1.4, 0.14, 0.3), traversable=True)
    p2 = m.add_node((2.6, 0.14, 0.3), traversable=True)
    inc = IncrementalGraph(params, BODY, max_share=1.0)
    g = inc.update(m)
    u, v = g.index_of_ids(np.array([p1, p2]))
    assert g.edge_entries(int(u), int(v)), "the ground supports the link before the drop"
    m.add_node((2.0, -0.4, 0.0), traversable=True)
    got = inc.update(m)
    assert inc.counts["patches"] == 1 and inc.walks["reused"] > 0, f"no reuse: {inc.walks}"
    u, v = got.index_of_ids(np.array([p1, p2]))
    assert not got.edge_entries(int(u), int(v)), "the link passes the drop's edge node E"
    diff = differences(got, build_graph(m, params, BODY))
    assert not diff, f"patched graph differs from a rebuild in {diff}"


def test_walks_far_from_a_deletion_are_answered_by_the_old_graph() -> None:
    # deleting one node of a lattice re-walks only the links passing near it; the rest
    # of the window's links are the old graph's, and the graph equals a rebuild
    params = PlannerParams(clearance=0.2)
    m = lattice_map(30, spacing=0.5)
    inc = IncrementalGraph(params, BODY, max_share=1.0)
    inc.update(m)
    rng = np.random.default_rng(7)
    for _ in range(5):
        m.remove_node(int(rng.choice(m.ids)))
        diff = differences(inc.update(m), build_graph(m, params, BODY))
        assert not diff, f"patched graph differs from a rebuild in {diff}"
    w = inc.walks
    assert w["reused"] > w["walked"] > 0, f"walks done and reused: {w}"
