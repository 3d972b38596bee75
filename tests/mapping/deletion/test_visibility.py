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


def test_a_node_floating_above_the_floor_is_deleted() -> None:
    """A level node more than a step (the robot's ``max_step_height``) above the floor
    whose returns lie beneath it is a miss, not a hit: a removed crate's foot nodes
    stayed 4-19 cm up, were counted as hits of the floor and read as a step up by the
    planner, which closed a corridor (random-obstacle-removal-0-2). A node within a step
    of the floor, and the floor itself, stay hits."""
    from tests.mapping.deletion.scenes import _SHIPPED as PITCHED  # the floor in view

    floating, low, floor = (3.5, 1.0, 0.07), (3.5, -1.0, 0.03), (3.5, 0.0, 0.0)
    m, ids = node_map([(floating, UP), (low, UP), (floor, UP)])
    deleter = VisibilityDeleter(P, PITCHED)
    ev = _evidence(m, scan([wall(12.0)], seed=5, robot=PITCHED), deleter)
    assert ev == [MISS, HIT, HIT], f"floating / within a step / floor: {ev}"
    # the robot drives up to it: from some ranges no return lands within hit_radius (no
    # evidence), from none does one land on or above its surface (no hit)
    for k, x in enumerate(np.linspace(-1.0, 1.5, 12), start=1):
        deleter.apply(m, scan([wall(12.0)], x=float(x), seed=30 + k, stamp=k, robot=PITCHED))
    assert ids[0] not in m, "the floating node survived 12 frames of the floor beneath it"
    assert ids[1] in m and ids[2] in m, "a node within a step of the floor was deleted"


def test_a_return_in_front_of_a_node_is_no_floating_miss() -> None:
    """Seen from the sensor, a return *in front of* a node's surface (something standing
    just before it) is a hit as before, whichever way its normal points; and a face node
    is never floated (behind its plane lies the other face of a corner)."""
    away = (1.0, 0.0, 0.0)
    # 0.1 m behind the crate's face (x = 3.5), normal towards the robot and away from it
    m, _ = node_map([((3.6, 0.0, 0.5), FACING_ROBOT), ((3.6, 0.3, 0.5), away)])
    ev = _evidence(m, scan([crate(4.0)], n_rays=60_000, seed=3))
    assert ev == [HIT, HIT], f"nodes just behind a seen face: {ev}"
    # on the crate's side face (y = 1), normal +y, 0.1 m in: the front face's returns lie
    # behind its plane, as at a corner: still a hit
    m, _ = node_map([((3.6, 0.9, 0.5), (0.0, 1.0, 0.0))])
    ev = _evidence(m, scan([crate(4.0)], n_rays=60_000, seed=3))
    assert ev == [HIT], f"a face node at a corner: {ev}"
