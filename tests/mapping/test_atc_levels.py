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
