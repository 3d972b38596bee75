"""Geometry kernels on hand-built maps with known answers."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np
import pytest

from topo_nav.maps import TopoMap
from topo_nav.maps import geometry as G
from topo_nav.maps import state as S

MAX_SLOPE = math.radians(20.0)
COS_NOR = math.cos(math.radians(20.0))
MAX_STEP = 0.05
GAP = math.radians(135.0)
MIN_POINTS = 5.0


def _grid(m: TopoMap, n: int, spacing: float, z_of: Callable[[float, float], float]) -> np.ndarray:
    """Add an n×n 8-connected patch (ids returned as an (n, n) array)."""
    ids = np.empty((n, n), np.int64)
    for i in range(n):
        for j in range(n):
            x, y = j * spacing, i * spacing
            ids[i, j] = m.add_node([x, y, z_of(x, y)])
    for i in range(n):
        for j in range(n):
            for di, dj in ((0, 1), (1, 0), (1, 1), (1, -1)):
                a, b = i + di, j + dj
                if 0 <= a < n and 0 <= b < n:
                    m.add_edge(int(ids[i, j]), int(ids[a, b]), ("pos",))
    return ids


def _refresh(m: TopoMap) -> None:
    st = m.state
    G.refresh_geometry(st, G.live_slots(st), MAX_SLOPE, COS_NOR, MAX_STEP, GAP, MIN_POINTS)
    m.check()


def test_plane_normals_point_up_and_are_traversable() -> None:
    m = TopoMap(cell_size=0.5)
    _grid(m, 5, 0.5, lambda x, y: 0.0)
    _refresh(m)
    assert np.allclose(m.normals, [0.0, 0.0, 1.0], atol=1e-9)
    assert m.traversable.all()
    # every pos edge is nor and tra on a plane
    assert len(m.edges("tra")) == len(m.edges("pos")) == len(m.edges("nor"))


@pytest.mark.parametrize(("slope_deg", "traversable"), [(15.0, True), (25.0, False)])
def test_ramp_slope_decides_traversability(slope_deg: float, traversable: bool) -> None:
    t = math.tan(math.radians(slope_deg))
    m = TopoMap(cell_size=0.5)
    _grid(m, 4, 0.5, lambda x, y: t * x)
    _refresh(m)
    expected = np.array(
        [-math.sin(math.radians(slope_deg)), 0.0, math.cos(math.radians(slope_deg))]
    )
    assert np.allclose(m.normals, expected, atol=1e-9)
    slopes = G.slope_deg(m.state, m.live_slots())
    assert np.allclose(slopes, slope_deg, atol=1e-6)
    assert (m.traversable == traversable).all()
    # along a ramp the step height is zero: tra edges exactly when traversable
    assert (len(m.edges("tra")) > 0) == traversable


def test_box_top_is_never_joined_to_the_floor_in_tra() -> None:
    m = TopoMap(cell_size=0.5)
    floor = _grid(m, 3, 0.5, lambda x, y: 0.0)
    top = [m.add_node([x, 0.5, 0.3]) for x in (2.0, 2.5, 3.0)]
    top += [m.add_node([x, 1.0, 0.3]) for x in (2.0, 2.5, 3.0)]
    for a, b in ((0, 1), (1, 2), (3, 4), (4, 5), (0, 3), (1, 4), (2, 5)):
        m.add_edge(top[a], top[b], ("pos",))
    m.add_edge(int(floor[1, 2]), top[0], ("pos",))  # a pos edge over the 0.3 m step
    _refresh(m)
    tra = {tuple(sorted(e)) for e in m.ids[m.edges("tra")].tolist()}
    assert tuple(sorted((int(floor[1, 2]), top[0]))) not in tra
    assert m.has_edge(int(floor[1, 2]), top[0], "pos")


def test_small_step_is_joined_in_tra() -> None:
    m = TopoMap(cell_size=0.5)
    ids = _grid(m, 4, 0.5, lambda x, y: 0.03 if x > 0.7 else 0.0)
    _refresh(m)
    st = m.state
    a, b = m.slots_of([int(ids[0, 1]), int(ids[0, 2])])
    assert 0.0 < G.step_height(st, int(a), int(b)) <= MAX_STEP
    assert m.has_edge(int(ids[0, 1]), int(ids[0, 2]), "tra")


def test_wall_normal_is_horizontal_and_not_traversable() -> None:
    m = TopoMap(cell_size=0.5)
    ids = np.empty((3, 3), np.int64)
    for i in range(3):
        for j in range(3):
            ids[i, j] = m.add_node([j * 0.5, 2.0, i * 0.5])
    for i in range(3):
        for j in range(3):
            if j + 1 < 3:
                m.add_edge(int(ids[i, j]), int(ids[i, j + 1]), ("pos",))
            if i + 1 < 3:
                m.add_edge(int(ids[i, j]), int(ids[i + 1, j]), ("pos",))
    _refresh(m)
    assert np.allclose(np.abs(m.normals[:, 1]), 1.0, atol=1e-9)
    assert not m.traversable.any()
    assert len(m.edges("nor")) == len(m.edges("pos"))
    assert len(m.edges("tra")) == 0


def test_low_degree_nodes_keep_a_sensible_normal() -> None:
    m = TopoMap(cell_size=0.5)
    lone = m.add_node([0.0, 0.0, 0.0], normal=[0.0, 0.6, 0.8])
    a = m.add_node([5.0, 0.0, 0.0], normal=[0.6, 0.0, 0.8])
    b = m.add_node([5.0, 0.0, 0.5])  # vertical pair
    m.add_edge(a, b, ("pos",))
    c = m.add_node([8.0, 0.0, 0.0], normal=[0.6, 0.0, 0.8])
    d = m.add_node([8.5, 0.0, 0.0])  # horizontal pair along x
    m.add_edge(c, d, ("pos",))
    _refresh(m)
    nor = dict(zip(m.ids.tolist(), m.normals, strict=True))
    assert np.allclose(nor[lone], [0.0, 0.6, 0.8])  # no neighbour: unchanged
    # two nodes: previous normal made perpendicular to the line between them
    assert abs(nor[a] @ [0.0, 0.0, 1.0]) < 1e-9 and np.allclose(nor[a], [1.0, 0.0, 0.0])
    assert np.allclose(nor[c], [0.0, 0.0, 1.0])
    assert np.allclose(np.linalg.norm(m.normals, axis=1), 1.0)


def test_collinear_neighbours_fall_back_to_the_line_rule() -> None:
    m = TopoMap(cell_size=0.5)
    ids = [m.add_node([x, 0.0, 0.0], normal=[0.0, 0.0, 1.0]) for x in (0.0, 0.5, 1.0)]
    m.add_edge(ids[0], ids[1], ("pos",))
    m.add_edge(ids[1], ids[2], ("pos",))
    _refresh(m)
    assert np.allclose(m.normals, [0.0, 0.0, 1.0])
    assert np.isfinite(m.normals).all()


def test_contour_marks_the_border_of_a_patch() -> None:
    m = TopoMap(cell_size=0.5)
    ids = _grid(m, 5, 0.5, lambda x, y: 0.0)
    _refresh(m)
    contour = dict(zip(m.ids.tolist(), m.contour.tolist(), strict=True))
    for i in range(5):
        for j in range(5):
            border = i in (0, 4) or j in (0, 4)
            assert contour[int(ids[i, j])] == border, (i, j)


def test_contour_needs_traversable() -> None:
    m = TopoMap(cell_size=0.5)
    _grid(m, 3, 0.5, lambda x, y: math.tan(math.radians(40.0)) * x)
    _refresh(m)
    assert not m.contour.any()


def test_max_angular_gap_known_values() -> None:
    m = TopoMap(cell_size=0.5)
    c = m.add_node([0.0, 0.0, 0.0], traversable=True)
    east = m.add_node([1.0, 0.0, 0.0], traversable=True)
    north = m.add_node([0.0, 1.0, 0.0], traversable=True)
    m.add_edge(c, east, ("pos", "tra"))
    st = m.state
    s = int(m.slots_of(c)[0])
    assert G.max_angular_gap(st, s, int(S.TRA)) == pytest.approx(2 * math.pi)
    m.add_edge(c, north, ("pos", "tra"))
    assert G.max_angular_gap(m.state, s, int(S.TRA)) == pytest.approx(1.5 * math.pi)


def test_refresh_only_touches_the_two_ring() -> None:
    m = TopoMap(cell_size=0.5)
    ids = [m.add_node([x, 0.0, 0.0]) for x in np.arange(8) * 0.5]
    for a, b in itertools.pairwise(ids):
        m.add_edge(a, b, ("pos",))
    st = m.state
    got = G.refresh_geometry(
        st, m.slots_of([ids[0]]), MAX_SLOPE, COS_NOR, MAX_STEP, GAP, MIN_POINTS
    )
    assert sorted(st.ids[got].tolist()) == ids[:3]


def _see(m: TopoMap, origin: np.ndarray, n_inputs: int = 8) -> None:
    """Feed every node ``n_inputs`` inputs at its own position seen from ``origin``, as
    the learner does on a win."""
    st = m.state
    for s in G.live_slots(st):
        for _ in range(n_inputs):
            G.add_evidence(st.evidence, int(s), *st.pos[s], *origin)


@pytest.mark.parametrize(
    ("sensor_z", "traversable"),
    [(0.8, False), (3.0, True), (1.98, True)],
    ids=["ceiling-seen-from-below", "mezzanine-seen-from-above", "edge-on-within-margin"],
)
def test_a_flat_slab_is_traversable_only_when_learned_from_above(
    sensor_z: float, traversable: bool
) -> None:
    m = TopoMap(cell_size=0.5)
    _grid(m, 5, 0.5, lambda x, y: 2.0)  # a flat slab 2 m up
    _see(m, np.array([4.0, 1.0, sensor_z]))
    _refresh(m)
    assert np.allclose(m.normals[:, 2], 1.0)
    assert m.traversable.all() == traversable and m.traversable.any() == traversable
    assert len(m.edges("tra")) == (len(m.edges("pos")) if traversable else 0)
    assert m.underside.all() == (not traversable)
    assert m.sided.all() == (sensor_z != 1.98), "an edge-on view decides no side"


def test_a_deck_top_learned_from_above_stays_traversable_when_refreshed_from_below() -> None:
    """The side is the nodes' own inputs', not the sensor of the frame that refreshes
    them: the old rule turned a platform top non-traversable on every refresh from the
    floor below."""
    m = TopoMap(cell_size=0.5)
    _grid(m, 5, 0.5, lambda x, y: 1.2)
    _see(m, np.array([1.0, 1.0, 1.85]))  # the robot on the deck
    _refresh(m)
    assert m.traversable.all()
    _refresh(m)  # a later frame from below refreshes the nodes, with no new input of theirs
    assert m.traversable.all() and not m.underside.any()


def test_a_ramp_rising_above_the_sensor_stays_traversable() -> None:
    m = TopoMap(cell_size=0.5)
    t = math.tan(math.radians(15.0))
    _grid(m, 8, 0.5, lambda x, y: x * t)  # rises to 0.94 m, above a 0.5 m sensor
    _refresh(m)  # the graph gives the ramp's normal first
    _see(m, np.array([-1.0, 1.5, 0.5]))  # before the ramp's foot
    _refresh(m)
    assert (m.positions[:, 2] > 0.6).sum() > 5
    assert m.traversable.all()


def test_a_node_the_graph_cannot_place_is_unknown_until_its_inputs_span_a_surface() -> None:
    m = TopoMap(cell_size=0.5)
    a = m.add_node([0.0, 0.0, 0.0])
    b = m.add_node([0.5, 0.0, 0.0])
    m.add_edge(a, b, ("pos",))  # one neighbour: the plane is undetermined
    st = m.state
    _refresh(m)
    assert m.unknown.all() and not m.traversable.any() and not len(m.edges("nor"))
    s = int(m.slots_of([a])[0])
    rng = np.random.default_rng(0)
    tilt = math.tan(math.radians(10.0))
    eye = (0.0, -3.0, 1.0)  # the sensor that saw the inputs
    for x in rng.uniform(-0.2, 0.2, 5):  # points on one line (one scan ring): still unknown
        G.add_evidence(st.evidence, s, float(x), 0.0, float(tilt * x), *eye)
    _refresh(m)
    i = int(np.flatnonzero(m.ids == a)[0])
    assert m.unknown[i], "collinear inputs do not give a plane"
    for x, y in rng.uniform(-0.2, 0.2, (6, 2)):  # a 10° plane through the node
        G.add_evidence(st.evidence, s, float(x), float(y), float(tilt * x), *eye)
    _refresh(m)
    assert not m.unknown[i] and m.traversable[i]
    slope = math.degrees(math.acos(m.normals[i, 2]))
    assert 9.0 < slope < 11.0, f"the inputs' plane gives the normal, got {slope:.1f}°"


def test_a_rim_node_joined_to_the_face_below_keeps_the_level_of_its_top() -> None:
    """Issue 17, bridge world: a node on a platform's rim joined by a ``pos`` edge to a
    node of the face under the edge, whose own inputs straddle the top and the face (no
    plane, or a tilted one), had a graph normal 25-40° off vertical and read
    non-traversable. Its neighbours on its level give the top's normal; the face nodes
    stay faces."""
    m = TopoMap(cell_size=0.5)
    top = _grid(m, 4, 0.5, lambda x, y: 1.0)  # x, y in 0..1.5, the rim at x = 0
    face = [m.add_node([-0.1, 0.5 * i, 0.55]) for i in range(4)]  # under the rim
    low = [m.add_node([-0.1, 0.5 * i, 0.1]) for i in range(4)]
    for i in range(4):
        m.add_edge(int(top[i, 0]), face[i], ("pos",))
        m.add_edge(face[i], low[i], ("pos",))
        if i + 1 < 4:
            m.add_edge(face[i], face[i + 1], ("pos",))
            m.add_edge(low[i], low[i + 1], ("pos",))
    st = m.state
    eye = (1.0, 0.75, 1.65)  # the robot on the top
    rng = np.random.default_rng(0)
    for i in range(4):  # the rim's inputs: half on the top, half on the face below it
        s = int(m.slots_of([int(top[i, 0])])[0])
        y0 = 0.5 * i
        for k in range(40):
            if k % 2:
                x, y, z = rng.uniform(0.0, 0.25), y0 + rng.uniform(-0.25, 0.25), 1.0
            else:
                x, y, z = -0.02, y0 + rng.uniform(-0.25, 0.25), rng.uniform(0.75, 1.0)
            G.add_evidence(st.evidence, s, x, y, z, *eye)
        own = np.zeros(3)
        G._point_normal(st.evidence, s, G.BLEND_MIN_POINTS, own)
        assert own[2] < COS_NOR, f"the rim's own inputs straddle the edge: {own.round(2)}"
    _see(m, np.array(eye))
    _refresh(m)
    rows = m.rows_of(top[:, 0])
    slope = np.degrees(np.arccos(m.normals[rows, 2]))
    assert (slope < 5.0).all(), f"rim nodes take the top's level, slopes {slope.round(1)}"
    assert m.traversable[rows].all(), "the rim of a platform top is traversable"
    assert m.traversable[m.rows_of(top[:, 1:].ravel())].all()
    faces = m.rows_of(face)
    assert not m.traversable[faces].any(), "the face under the rim is no ground"
    assert (np.abs(m.normals[faces, 2]) < 0.5).all(), (
        f"face normals stay near horizontal: {m.normals[faces].round(2)}"
    )


def test_a_thin_deck_underside_joined_to_its_top_stays_an_underside() -> None:
    """Issue 17, bridge world: the underside of a 0.25 m deck shares ``pos`` edges with
    the top (thinner than V_thv); seen from the corridor floor at a grazing angle, the
    blended graph normal tilted 8-12° towards the sensor and its side read above 0,
    so underside nodes became traversable under the top, the drop rule took every top
    node for an edge and the top fell out of the planning graph. Seen from below, a
    node's level leaves out the neighbours steeply above it."""
    m = TopoMap(cell_size=0.5)
    top = _grid(m, 4, 0.5, lambda x, y: 1.0)
    under = _grid(m, 4, 0.5, lambda x, y: 0.75)
    st = m.state
    for i in range(4):  # the deck is thinner than V_thv: its surfaces share edges
        for j in range(3):
            m.add_edge(int(under[i, j]), int(top[i, j + 1]), ("pos",))
    for s in G.live_slots(st):  # top: seen from above; underside: from far along the floor
        low = st.pos[s, 2] < 0.9
        eye = (-1.5, st.pos[s, 1] + 1.0, 0.65) if low else (0.75, 0.75, 1.65)
        for _ in range(20):
            G.add_evidence(st.evidence, int(s), *st.pos[s], *eye)
    _refresh(m)
    u, t = m.rows_of(under.ravel()), m.rows_of(top.ravel())
    assert m.underside[u].all() and not m.traversable[u].any(), (
        f"underside nodes: underside {m.underside[u].sum()}/16, "
        f"traversable {m.traversable[u].sum()}, normals {m.normals[u].round(2)}"
    )
    assert m.traversable[t].all() and not m.underside[t].any(), "the top stays ground"
