"""Map deltas and the per-robot replica: hand-built cases with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from tests.maps.sharing_mapgen import random_history
from topo_nav.maps import TopoMap
from topo_nav.maps.delta import DeltaError, check_robot_id, make_delta, make_snapshot
from topo_nav.maps.nodeset import NodeSet
from topo_nav.maps.replica import Replica


def _line_map() -> tuple[TopoMap, list[int]]:
    m = TopoMap(cell_size=0.5, max_degree=4, frame_id="map", profile="crawler")
    ids = [
        m.add_node([i * 0.5, 0.0, 0.0], traversable=True, stamp=1.0, robot="a") for i in range(3)
    ]
    m.add_edge(ids[0], ids[1], ("pos", "tra"), age=3)
    m.add_edge(ids[1], ids[2], ("pos",))
    return m, ids


def test_delta_holds_changed_nodes_with_whole_adjacency_and_deletions() -> None:
    m, ids = _line_map()
    rev = m.revision
    m.move_node(ids[2], [1.0, 0.2, 0.0])  # only node 2 changes
    d = make_delta(m, robot="a", epoch=7, seq=2, since_revision=rev)
    assert d.ids.tolist() == [ids[2]]
    assert d.positions.tolist() == [[1.0, 0.2, 0.0]]
    assert list(zip(d.adj_src.tolist(), d.adj_dst.tolist(), strict=True)) == [(ids[2], ids[1])]
    assert d.adj_mask.tolist() == [1]
    assert (d.epoch, d.seq, d.base_revision, d.revision) == (7, 2, rev, m.revision)
    rev = m.revision
    m.remove_node(ids[0])  # node 1 loses its edge, so it changes too
    d = make_delta(m, robot="a", epoch=7, seq=3, since_revision=rev)
    assert d.ids.tolist() == [ids[1]]
    assert d.dead_ids.tolist() == [ids[0]]
    assert d.adj_dst.tolist() == [ids[2]]
    d.validate()


def test_snapshot_replica_equals_the_map() -> None:
    m, _ = _line_map()
    r = Replica(robot="a")
    r.apply(make_snapshot(m, robot="a", epoch=1, seq=0).validate())
    assert r.nodes().same_content(NodeSet.from_topomap(m, "a"))
    back = r.nodes().to_topomap()
    back.check()
    assert NodeSet.from_topomap(back, "a").same_content(NodeSet.from_topomap(m, "a"))


def test_applying_twice_changes_nothing() -> None:
    h = random_history(3, n_batches=10)
    r = Replica(robot="r1")
    for d in h.deltas:
        r.apply(d)
    before = r.nodes()
    assert sum(r.apply(d) for d in h.deltas) == 0
    assert r.nodes().same_content(before)


def test_snapshot_removes_a_node_whose_deletion_was_missed() -> None:
    m, ids = _line_map()
    r = Replica(robot="a")
    r.apply(make_snapshot(m, robot="a", epoch=1, seq=0))
    m.remove_node(ids[2])
    m.forget_tombstones(m.revision)  # the robot no longer remembers the deletion
    r.apply(make_snapshot(m, robot="a", epoch=1, seq=1))
    assert ids[2] not in r
    assert r.nodes().same_content(NodeSet.from_topomap(m, "a"))


def test_stale_upsert_after_a_snapshot_is_dropped() -> None:
    m, ids = _line_map()
    rev0 = m.revision
    m.move_node(ids[2], [1.0, 1.0, 0.0])
    stale = make_delta(m, robot="a", epoch=1, seq=1, since_revision=rev0)
    m.remove_node(ids[2])
    m.forget_tombstones(m.revision)
    snap = make_snapshot(m, robot="a", epoch=1, seq=2)
    for order in ((stale, snap), (snap, stale)):
        r = Replica(robot="a")
        for d in order:
            r.apply(d)
        assert ids[2] not in r, order


def test_new_epoch_overrides_a_newer_revision_of_the_previous_run() -> None:
    m, ids = _line_map()
    saved = m.copy()  # saved to disk at this point
    m.move_node(ids[0], [0.0, 3.0, 0.0])
    late = m.add_node([5.0, 0.0, 0.0], robot="a")  # published, then the robot dies
    r = Replica(robot="a")
    r.apply(make_snapshot(m, robot="a", epoch=1, seq=5))
    # restarted from the older save: same revisions and ids, a later epoch
    saved.move_node(ids[1], [0.5, -1.0, 0.0])
    r.apply(make_snapshot(saved, robot="a", epoch=2, seq=0))
    assert late not in r  # absent from the new run's snapshot
    assert r.nodes().same_content(NodeSet.from_topomap(saved, "a"))


def test_edge_follows_the_newer_endpoint() -> None:
    m, ids = _line_map()
    r = Replica(robot="a")
    r.apply(make_snapshot(m, robot="a", epoch=1, seq=0))
    rev = m.revision
    m.remove_edge(ids[1], ids[2])  # both endpoints change in one batch
    d = make_delta(m, robot="a", epoch=1, seq=1, since_revision=rev)
    # deliver only node 1's new row: it is newer than node 2's, so the edge is gone
    only1 = d.ids == ids[1]
    part = type(d)(**{**d.__dict__, "ids": d.ids[only1], "positions": d.positions[only1],
                     "normals": d.normals[only1], "flags": d.flags[only1], "wins": d.wins[only1],
                     "stamps": d.stamps[only1], "revs": d.revs[only1],
                     "adj_src": d.adj_src[d.adj_src == ids[1]],
                     "adj_dst": d.adj_dst[d.adj_src == ids[1]],
                     "adj_mask": d.adj_mask[d.adj_src == ids[1]],
                     "adj_age": d.adj_age[d.adj_src == ids[1]]})  # fmt: skip
    r.apply(part.validate())
    edges = {tuple(e) for e in r.nodes().edges.tolist()}
    assert (ids[1], ids[2]) not in edges
    assert (ids[0], ids[1]) in edges


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"positions": np.array([[np.nan, 0.0, 0.0]])}, "NaN"),
        ({"normals": np.array([[0.0, 0.0, 2.0]])}, "unit length"),
        ({"flags": np.array([0], np.uint8)}, "flags"),
        ({"revs": np.array([999], np.int64)}, "revision"),
        ({"ids": np.array([99], np.int64)}, "next_id"),
        ({"robot": "a/b"}, "robot id"),
        ({"base_revision": -1}, "snapshot"),
        ({"adj_mask": np.array([9], np.uint8)}, "topology bits"),
        ({"adj_dst": np.array([0], np.int64)}, "self-loop"),
        ({"dead_ids": np.array([0], np.int64), "dead_revs": np.array([1], np.int64)}, "both"),
    ],
)
def test_validate_names_the_fault(change: dict[str, object], message: str) -> None:
    m, ids = _line_map()
    rev = m.revision
    m.remove_edge(ids[0], ids[1])
    m.remove_node(ids[1])
    m.move_node(ids[0], [0.0, 0.1, 0.0])
    m.add_edge(ids[0], ids[2])
    d = make_delta(m, robot="a", epoch=1, seq=1, since_revision=rev)
    d = type(d)(**{**d.__dict__, "ids": d.ids[:1], "positions": d.positions[:1],
                  "normals": d.normals[:1], "flags": d.flags[:1], "wins": d.wins[:1],
                  "stamps": d.stamps[:1], "revs": d.revs[:1],
                  "adj_src": d.adj_src[:1], "adj_dst": d.adj_dst[:1], "adj_mask": d.adj_mask[:1],
                  "adj_age": d.adj_age[:1]})  # fmt: skip
    d.validate()
    bad = type(d)(**{**d.__dict__, **change})
    with pytest.raises(DeltaError, match=message):
        bad.validate("test delta")


def test_robot_ids_must_be_key_safe() -> None:
    assert check_robot_id("crawler_1-b") == "crawler_1-b"
    for bad in ("", "a*b", "a/b", "x" * 65, "a b", "$x"):
        with pytest.raises(DeltaError):
            check_robot_id(bad)


def test_replica_grows_rows_and_adjacency_columns() -> None:
    h = random_history(8, n_batches=25)
    r = Replica(robot="r1", capacity=4, max_degree=2)  # both must grow
    for d in h.deltas:
        r.apply(d)
    assert r.nodes().same_content(NodeSet.from_topomap(h.map, "r1"))
