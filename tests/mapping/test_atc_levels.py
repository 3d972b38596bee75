"""Two levels in one map: a deck thinner than V_thv, learned from above and from below,
keeps a traversable top and a non-traversable underside, and no node between them."""

from __future__ import annotations

import numpy as np
import pytest

from tests.mapping.atc_scenes import deck_frames
from topo_nav.core.params.atc_dt import ATCDTParams
from topo_nav.core.robots import load_profile
from topo_nav.mapping.atc.dt import ATCDT
from topo_nav.mapping.deletion.common import facing
from topo_nav.maps import geometry as G
from topo_nav.maps import state as S


def _learn(sided: bool) -> ATCDT:
    atc = ATCDT(ATCDTParams(sided_winners=sided), load_profile("crawler"), seed=0)
    for frame in deck_frames(0, n_frames=16, n_points=20_000):
        atc.partial_fit(frame)
    return atc


@pytest.fixture(scope="module")
def sided() -> ATCDT:
    return _learn(True)


def test_the_deck_top_stays_traversable_after_the_robot_mapped_its_underside(
    sided: ATCDT,
) -> None:
    m = sided.map_
    z = m.positions[:, 2]
    top = z > 1.1
    under = (z > 0.7) & (z < 0.9)
    assert top.sum() > 15 and under.sum() > 15, (top.sum(), under.sum())
    assert m.traversable[top].all(), f"{(~m.traversable[top]).sum()} deck-top nodes not traversable"
    assert not m.traversable[under].any(), "an underside node reads traversable"
    assert m.underside[under].all() and not m.underside[top].any()


def test_no_node_is_learned_between_the_underside_and_the_top(sided: ATCDT) -> None:
    z = sided.map_.positions[:, 2]
    between = (z > 0.9) & (z < 1.1)
    assert between.sum() == 0, f"{between.sum()} nodes between the two surfaces"


def test_without_sided_winners_the_two_surfaces_mix() -> None:
    """The paper's Step 2 (nearest node, whatever side): top nodes win the underside's
    inputs, learn that they were seen from below and stop being traversable, and
    underside nodes read traversable — what the sided rule prevents. (The level normals,
    ``geometry._rim_normal``, leave fewer of them than before: 1 top and 1 underside
    node on this scene, seed 0, against 3 or more top nodes.)"""
    m = _learn(False).map_
    z = m.positions[:, 2]
    top, under = z > 1.1, (z > 0.7) & (z < 0.9)
    wrong_top, wrong_under = (~m.traversable[top]).sum(), m.traversable[under].sum()
    assert wrong_top >= 1 and wrong_under >= 1, (
        f"the mixing this test guards against is gone: {wrong_top} top nodes not "
        f"traversable, {wrong_under} underside nodes traversable"
    )


def test_deletion_judges_each_level_only_from_its_own_side(sided: ATCDT) -> None:
    """``deletion.common.facing``: a sensor under the deck does not see its top (what it
    sees or misses there says nothing about the top's nodes), one on the deck does."""
    m = sided.map_
    st = m.state
    live = m.live_slots()
    z = st.pos[live, 2]
    sided_nodes = (st.flags[live] & S.SIDED) != 0  # undecided nodes are judged as before
    top = live[(z > 1.1) & sided_nodes]
    under = live[(z > 0.7) & (z < 0.9) & sided_nodes]
    assert len(top) > 15 and len(under) > 15
    below, above = np.array([4.0, 0.0, 0.65]), np.array([4.0, 0.0, 1.85])
    assert not facing(st, top, below).any(), "the deck top judged from the floor under it"
    assert facing(st, top, above).all()
    assert facing(st, under, below).all() and not facing(st, under, above).any()


def _rim_scene(gate: bool) -> tuple[ATCDT, np.ndarray]:
    """A platform top at z 1.0 (x 0.25..1.75: its rim nodes 0.25 m in from the west
    edge at x 0), learned from above: 16 SIDED, traversable nodes and no node of the
    face under the edge."""
    atc = ATCDT(ATCDTParams(plane_gate=gate), load_profile("crawler"), seed=0)
    m = atc.map_
    ids = np.array(
        [[m.add_node([0.25 + 0.5 * j, 0.5 * i, 1.0]) for j in range(4)] for i in range(4)]
    )
    for i in range(4):
        for j in range(4):
            for di, dj in ((0, 1), (1, 0), (1, 1), (1, -1)):
                if 0 <= i + di < 4 and 0 <= j + dj < 4:
                    m.add_edge(int(ids[i, j]), int(ids[i + di, j + dj]), ("pos",))
    rng = np.random.default_rng(0)
    eye = np.array([1.0, 0.75, 1.65])  # the robot on the top
    top = np.column_stack([rng.uniform(0.0, 2.0, 800), rng.uniform(-0.25, 1.75, 800), np.ones(800)])
    atc.fit_samples(top, np.arange(800), origin=eye)
    assert m.sided[m.rows_of(ids.ravel())].all() and m.traversable.all()
    return atc, ids


def _face_inputs(atc: ATCDT, n: int) -> None:
    """``n`` inputs on the west face under the rim (x 0, z 0.65..1.0: a deck's edge),
    seen from 4 m west by a sensor at the top's height: edge-on to the top, so its
    inputs read as seen from above the top (the sensor is above them) or, within 5 cm
    of the rim, decide nothing; the sided rule lets them all in."""
    rng = np.random.default_rng(1)
    face = np.column_stack(
        [rng.normal(0.0, 0.01, n), rng.uniform(-0.25, 1.75, n), rng.uniform(0.65, 1.0, n)]
    )
    for k in range(0, n, 100):
        atc.fit_samples(face, np.arange(k, min(k + 100, n)), origin=np.array([-4.0, 0.75, 1.0]))


def test_a_rim_node_does_not_win_the_face_under_its_edge_seen_edge_on() -> None:
    """Issue 17, bridge world: nodes 0.3 m in from block B's rim won ~200 inputs of the
    face below (their mean 0.25 m under the node), seen edge-on from the corridor where
    ``sensor_side`` decides nothing; their own inputs became the face and their label
    followed. A SIDED node does not win an input more than V_thv/2 · sin θ_nor behind its
    surface (``plane_gate``, ``geometry.plane_gate``): the face gets nodes of its own."""
    atc, ids = _rim_scene(gate=True)
    _face_inputs(atc, 2000)
    m = atc.map_
    rows = m.rows_of(ids.ravel())
    mean_z = m.evidence[rows, S.EV_MEAN + 2]
    gate = G.plane_gate(atc.vigilance_, atc.cos_nor)
    assert (mean_z > 1.0 - gate).all(), f"top nodes learned the face: inputs' mean z {mean_z}"
    assert m.traversable[rows].all(), (
        f"{(~m.traversable[rows]).sum()} top nodes not traversable after the face was seen"
    )
    slope = np.degrees(np.arccos(m.normals[rows, 2]))
    assert (slope < 15.0).all(), f"top slopes {slope.round(1)} (max slope 20°)"
    face = (m.positions[:, 0] < 0.1) & (m.positions[:, 2] < 0.95)
    assert face.sum() >= 2, f"the face has {face.sum()} nodes of its own"


def test_without_the_plane_gate_the_rim_learns_the_face() -> None:
    """The same scene with the gate off (the default; the sided rule alone): the rim
    nodes win the face's inputs and stop being traversable — the failure the gate
    prevents."""
    atc, ids = _rim_scene(gate=False)
    _face_inputs(atc, 2000)
    m = atc.map_
    rim = m.rows_of(ids[:, 0])
    assert (~m.traversable[rim]).sum() >= 2, (
        f"the failure this test guards against is gone: rim traversable {m.traversable[rim]}"
    )
