"""Visibility deletion: ray evidence and clamped log-odds on ray-cast scenes."""

from __future__ import annotations

import numpy as np
import pytest

from tests.mapping.deletion.scenes import CRAWLER, crate, node_map, scan, wall
from topo_nav.core.frame import Frame
from topo_nav.core.params.deletion import DeletionParams
from topo_nav.mapping.deletion.visibility import HIT, MISS, NONE, VisibilityDeleter
from topo_nav.maps import TopoMap
from topo_nav.sim.primitives import Wall

UP = (0.0, 0.0, 1.0)
FACING_ROBOT = (-1.0, 0.0, 0.0)
P = DeletionParams(mode="visibility")


def _evidence(m: TopoMap, frame: Frame, deleter: VisibilityDeleter | None = None) -> list[int]:
    """NONE / HIT / MISS for every node of ``m``, in ``m.ids`` order."""
    deleter = deleter or VisibilityDeleter(P, CRAWLER)
    slots, ev = deleter.evidence(m, frame)
    by_id = dict(zip(m.state.ids[slots].tolist(), ev.tolist(), strict=True))
    return [by_id.get(i, NONE) for i in m.ids.tolist()]


def test_evidence_kinds_on_a_known_scene() -> None:
    m, _ids = node_map(
        [
            ((3.5, 0.0, 0.5), FACING_ROBOT),  # on the crate face: hit
            ((6.0, 0.0, 0.5), FACING_ROBOT),  # behind the crate: occluded, no evidence
            ((3.5, 3.0, 0.5), FACING_ROBOT),  # in the air beside the crate: rays pass it
            ((8.0, 3.0, 0.0), UP),  # floor at a grazing angle: never a miss
            ((2.0, -2.0, 0.0), UP),  # floor in the blind ring below the FOV: nothing
        ]
    )
    ev = _evidence(m, scan([crate(4.0), wall(12.0)], n_rays=60_000, seed=3))
    assert ev[0] == HIT
    assert ev[1] == NONE
    assert ev[2] == MISS
    assert ev[3] in (HIT, NONE)
    assert ev[4] == NONE


def test_removed_obstacle_is_deleted_after_repeated_misses() -> None:
    m, ids = node_map([((3.5, 0.0, 0.5), FACING_ROBOT), ((3.5, 0.5, 0.7), FACING_ROBOT)])
    deleter = VisibilityDeleter(P, CRAWLER)
    # log-odds: 0 → −0.4 → −0.8 → −1.2 < delete_below (−1.0): deleted by the third miss
    for k in range(2):
        assert len(deleter.apply(m, scan([wall(12.0)], seed=10 + k, stamp=k)).deleted_ids) == 0
    np.testing.assert_allclose(deleter.log_odds_of(m), [-0.8, -0.8], atol=1e-9)
    result = deleter.apply(m, scan([wall(12.0)], seed=20, stamp=3))
    assert sorted(result.deleted_ids.tolist()) == ids
    assert len(m) == 0
    m.check()


def test_a_well_seen_node_needs_many_misses() -> None:
    m, ids = node_map([((3.5, 0.0, 0.5), FACING_ROBOT)])
    deleter = VisibilityDeleter(P, CRAWLER)
    for k in range(8):  # seen on the crate: clamps at log_odds_max
        deleter.apply(m, scan([crate(4.0), wall(12.0)], seed=k, stamp=k))
    assert deleter.log_odds_of(m)[0] == pytest.approx(P.log_odds_max)
    need = int(np.floor((P.log_odds_max - P.delete_below) / -P.log_odds_miss)) + 1
    for k in range(need - 1):
        deleter.apply(m, scan([wall(12.0)], seed=100 + k, stamp=10 + k))
        assert ids[0] in m, k
    deleter.apply(m, scan([wall(12.0)], seed=200, stamp=30))
    assert ids[0] not in m


def test_surfaces_seen_at_grazing_angles_are_never_deleted() -> None:
    side = Wall(id="side", start=(-5.0, 2.0), end=(25.0, 2.0), height=1.0, thickness=0.2)
    nodes = [((x, 1.9, z), (0.0, -1.0, 0.0)) for x in (6.0, 9.0, 12.0) for z in (0.3, 0.7)]
    nodes += [((x, y, 0.0), UP) for x in (6.0, 8.0, 10.0, 14.0) for y in (-1.0, 0.5)]
    m, ids = node_map(nodes)
    deleter = VisibilityDeleter(P, CRAWLER)
    for k in range(25):
        result = deleter.apply(m, scan([side, wall(20.0)], seed=k, stamp=k))
        assert len(result.deleted_ids) == 0, k
    assert sorted(m.ids.tolist()) == ids
    assert (deleter.log_odds_of(m) >= 0.0).all()


def test_occluded_nodes_keep_their_log_odds() -> None:
    m, ids = node_map([((6.0, 0.0, 0.5), FACING_ROBOT)])
    deleter = VisibilityDeleter(P, CRAWLER)
    for k in range(10):
        deleter.apply(m, scan([crate(4.0), wall(12.0)], seed=k, stamp=k))
    assert ids[0] in m and deleter.log_odds_of(m)[0] == 0.0


def test_a_reused_slot_starts_from_zero() -> None:
    m, ids = node_map([((3.5, 0.0, 0.5), FACING_ROBOT)])
    deleter = VisibilityDeleter(P, CRAWLER)
    for k in range(3):
        deleter.apply(m, scan([wall(12.0)], seed=k, stamp=k))
    assert ids[0] not in m
    new = m.add_node([3.5, 0.0, 0.5], normal=FACING_ROBOT)  # takes the freed slot
    assert int(m.slots_of(new)[0]) == 0
    assert deleter.log_odds_of(m)[0] == 0.0
    deleter.apply(m, scan([wall(12.0)], seed=9, stamp=9))
    assert new in m and deleter.log_odds_of(m)[0] == pytest.approx(P.log_odds_miss)
