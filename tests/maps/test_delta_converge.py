"""Any delivery order converges: shuffled, duplicated, gapped streams with snapshots.

A robot's history is cut into deltas; the test delivers them to fresh replicas in many
seeded orders (with duplicates and snapshots taken at random points mixed in) and checks
that every replica ends equal to the others *and* to the robot's own map.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.maps.sharing_mapgen import random_batch, random_history
from topo_nav.maps.delta import MapDelta, make_delta, make_snapshot
from topo_nav.maps.nodeset import NodeSet
from topo_nav.maps.replica import Replica


def _stream_with_snapshots(seed: int) -> tuple[list[MapDelta], NodeSet]:
    """Deltas of a random history plus snapshots cut after some batches."""
    h = random_history(seed, n_batches=0)
    rng = np.random.default_rng(seed + 1000)
    m = h.map
    out: list[MapDelta] = []
    rev = m.revision
    for b in range(40):
        random_batch(m, rng, robot="r1", t=float(b), origin=np.zeros(3), extent=4.0, spacing=0.5)
        out.append(make_delta(m, robot="r1", epoch=1, seq=b + 1, since_revision=rev))
        rev = m.revision
        if rng.random() < 0.15:
            if rng.random() < 0.5:  # the robot may also have forgotten old deletions
                m.forget_tombstones(rev - 5)
            out.append(make_snapshot(m, robot="r1", epoch=1, seq=b + 1))
    return out, NodeSet.from_topomap(m, "r1")


def _deliver(stream: list[MapDelta], order: np.ndarray) -> NodeSet:
    r = Replica(robot="r1")
    for k in order:
        r.apply(stream[int(k)])
    return r.nodes()


@pytest.mark.parametrize("seed", range(12))
def test_shuffled_and_duplicated_delivery_converges(seed: int) -> None:
    stream, truth = _stream_with_snapshots(seed)
    rng = np.random.default_rng(seed)
    in_order = _deliver(stream, np.arange(len(stream)))
    assert in_order.same_content(truth)
    for _ in range(6):
        order = rng.permutation(len(stream))
        dup = rng.choice(len(stream), size=len(stream) // 2)  # duplicates anywhere
        order = rng.permutation(np.concatenate([order, dup]))
        assert _deliver(stream, order).same_content(truth), f"seed {seed}: order {order}"


@pytest.mark.parametrize("seed", range(6))
def test_a_gap_is_healed_by_a_later_snapshot(seed: int) -> None:
    """Deltas lost in transit (a gap) are made good by one snapshot, whenever it arrives."""
    h = random_history(seed, n_batches=30)
    rng = np.random.default_rng(seed)
    kept = [d for d in h.deltas if rng.random() > 0.3]
    snap = h.snapshot()
    truth = NodeSet.from_topomap(h.map, "r1")
    stream = [*kept, snap]
    for _ in range(5):
        got = _deliver(stream, rng.permutation(len(stream)))
        assert got.same_content(truth)


def test_without_the_snapshot_a_gap_shows() -> None:
    """The control: losing deltas does leave the replica wrong (so the test above can fail)."""
    wrong = 0
    for seed in range(6):
        h = random_history(seed, n_batches=30)
        kept = h.deltas[:10] + h.deltas[15:]
        wrong += not _deliver(kept, np.arange(len(kept))).same_content(
            NodeSet.from_topomap(h.map, "r1")
        )
    assert wrong >= 4


def test_partial_delivery_is_a_prefix_independent_state() -> None:
    """The replica after a subset depends on the subset only, not on its order."""
    stream, _ = _stream_with_snapshots(99)
    rng = np.random.default_rng(5)
    subset = rng.choice(len(stream), size=len(stream) // 2, replace=False)
    a = _deliver(stream, subset)
    b = _deliver(stream, subset[::-1])
    c = _deliver(stream, rng.permutation(subset))
    assert a.same_content(b) and a.same_content(c)
