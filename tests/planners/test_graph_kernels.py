"""The compiled kernels of the planning graph and its patch against plain references on
seeded random inputs: ``NodeIndex`` (vs brute force and scipy's ``cKDTree``),
``near_points``, ``segments_near``, ``component_labels`` (vs scipy), ``csr_from_pairs``,
``has_edges`` and the counting sort of ``support.Buckets``."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from topo_nav.maps import TopoMap
from topo_nav.maps import state as S
from topo_nav.planners.graph import component_labels
from topo_nav.planners.graph_changes import near_points, segments_near
from topo_nav.planners.graph_rules import csr_from_pairs, support_points
from topo_nav.planners.graph_splice import has_edges
from topo_nav.planners.node_index import NodeIndex
from topo_nav.planners.support import Buckets


def _points(rng: np.random.Generator, kind: int) -> np.ndarray:
    n = int(rng.integers(1, 200))
    xy = rng.uniform(-5.0, 5.0, (n, 2))
    if kind == 1:
        xy[:, 1] = 0.3  # on a line: the grid degenerates to one row
    elif kind == 2:
        xy = np.round(xy)  # on integer points: many ties
    elif kind == 3:
        xy[:] = xy[0]  # all at one point
    return xy


def _brute_knn(xy: np.ndarray, q: np.ndarray, k: int, upper: float) -> tuple[np.ndarray, ...]:
    """k nearest by (distance, index), distance < upper; missing: inf and N."""
    d = np.hypot(*(xy - q).T)
    order = np.lexsort((np.arange(len(xy)), d))
    order = order[d[order] < upper][:k]
    dist = np.full(k, np.inf)
    idx = np.full(k, len(xy))
    dist[: len(order)], idx[: len(order)] = d[order], order
    return dist, idx


@pytest.mark.parametrize("kind", range(4))
def test_node_index_answers_like_brute_force_and_ckdtree(kind: int) -> None:
    rng = np.random.default_rng(kind)
    for trial in range(40):
        xy = _points(rng, kind)
        index, tree = NodeIndex(xy), cKDTree(xy)
        queries = rng.uniform(-12.0, 12.0, (20, 2))
        if kind == 2:
            queries = np.round(queries * 2.0) / 2.0
        for k in (1, 3, 8):
            for upper in (np.inf, 1.0, 4.0):
                d, i = index.query(queries, k=k, distance_upper_bound=upper)
                d, i = d.reshape(len(queries), -1), i.reshape(len(queries), -1)
                td, _ = tree.query(queries, k=k, distance_upper_bound=upper)
                np.testing.assert_allclose(
                    d, td.reshape(d.shape), rtol=0, atol=1e-12, err_msg=f"trial {trial} k {k}"
                )
                for q, row_d, row_i in zip(queries, d, i, strict=True):
                    bd, bi = _brute_knn(xy, q, k, upper)
                    np.testing.assert_allclose(row_d, bd, rtol=0, atol=1e-12)
                    assert row_i.tolist() == bi.tolist(), (
                        f"trial {trial}: ties go to the lower index"
                    )
        for q in queries[:8]:
            for r in (0.5, 2.0, 30.0):
                want = np.flatnonzero(np.hypot(*(xy - q).T) <= r).tolist()
                assert index.query_ball_point(q, r) == want
                assert sorted(tree.query_ball_point(q, r)) == want


def test_node_index_returns_scalars_for_one_point_and_k_1() -> None:
    index = NodeIndex(np.array([[0.0, 0.0, 9.0], [3.0, 4.0, 9.0]]))  # the z column is ignored
    d, i = index.query(np.array([3.0, 3.0]))
    assert isinstance(d, float) and isinstance(i, int)
    assert (d, i) == (1.0, 1)
    d2, i2 = index.query(np.array([0.0, 0.0]), k=3, distance_upper_bound=5.5)
    assert d2.tolist() == [0.0, 5.0, np.inf] and i2.tolist() == [0, 1, 2]
    assert index.query(np.array([1e300, -1e300]))[1] == 2, "nothing is that near"


def test_near_points_finds_every_live_slot_within_the_radius() -> None:
    rng = np.random.default_rng(7)
    for trial in range(30):
        m = TopoMap(cell_size=0.5)
        ids = [m.add_node((*rng.uniform(0, 20, 2), rng.uniform(-1, 1))) for _ in range(300)]
        m.remove_nodes(rng.choice(ids, 40, replace=False).tolist())
        pts = rng.uniform(-2.0, 22.0, (int(rng.integers(0, 30)), 2))
        r = float(rng.uniform(0.1, 4.0))
        n_slots = int(m.state.ctr[S.C_SLOTS])
        slots, dist = near_points(m.state, n_slots, np.ascontiguousarray(pts), r)
        live = m.live_slots()
        xy = m.state.pos[live, :2]
        if len(pts):
            d = cKDTree(pts).query(xy)[0]
            want = live[d <= r]
            np.testing.assert_allclose(dist, d[d <= r], rtol=0, atol=1e-12)
        else:
            want = live[:0]
        assert slots.tolist() == want.tolist(), f"trial {trial}"


def test_component_labels_number_components_like_scipy() -> None:
    rng = np.random.default_rng(11)
    for trial in range(100):
        n = int(rng.integers(1, 300))
        e = int(rng.integers(0, 2 * n))
        pairs = rng.integers(0, n, (e, 2))
        pairs = np.unique(np.sort(pairs[pairs[:, 0] != pairs[:, 1]], axis=1), axis=0)
        indptr, indices = csr_from_pairs(n, pairs.astype(np.int64))
        adj = csr_matrix((np.ones(len(indices)), indices, indptr), shape=(n, n))
        _, want = connected_components(adj, directed=False)
        assert component_labels(indptr, indices).tolist() == want.tolist(), f"trial {trial}"


def test_csr_from_pairs_lists_both_directions_sorted() -> None:
    rng = np.random.default_rng(5)
    for _ in range(50):
        n = int(rng.integers(1, 100))
        pairs = rng.integers(0, n, (int(rng.integers(0, 4 * n)), 2))
        pairs = np.unique(np.sort(pairs[pairs[:, 0] != pairs[:, 1]], axis=1), axis=0)
        indptr, indices = csr_from_pairs(n, pairs.astype(np.int64))
        u = np.concatenate([pairs[:, 0], pairs[:, 1]])
        v = np.concatenate([pairs[:, 1], pairs[:, 0]])
        order = np.lexsort((v, u))
        assert indices.tolist() == v[order].tolist()
        assert indptr.tolist() == [0, *np.cumsum(np.bincount(u, minlength=n)).tolist()]


def test_segments_near_finds_every_segment_within_the_radius_of_a_point() -> None:
    # plain numpy: the exact distance of every point to every segment (t clamped)
    rng = np.random.default_rng(5)
    for trial in range(40):
        n, m = int(rng.integers(1, 120)), int(rng.integers(1, 30))
        a = rng.uniform(-4.0, 4.0, (n, 3))
        b = a + rng.uniform(-2.0, 2.0, (n, 3)) * (trial % 4 != 0)  # some zero-length
        pts = rng.uniform(-5.0, 5.0, (m, 2))
        r = float(rng.uniform(0.05, 1.5))
        ab = (b - a)[:, None, :2]
        q = pts[None, :, :] - a[:, None, :2]
        ab2 = np.maximum((ab * ab).sum(-1), 1e-300)
        t = np.clip((q * ab).sum(-1) / ab2, 0.0, 1.0)
        d = np.hypot(*(q - t[..., None] * ab).transpose(2, 0, 1))
        want = (d <= r).any(axis=1)
        got = segments_near(a, b, pts, r)
        assert np.array_equal(got, want), f"trial {trial}: {np.flatnonzero(got != want)} differ"
    assert not segments_near(a, b, pts[:0], 1.0).any(), "no points: no segment is near"


def test_has_edges_finds_the_csr_entries() -> None:
    rng = np.random.default_rng(6)
    n = 60
    pairs = np.unique(np.sort(rng.integers(0, n, (300, 2)), axis=1), axis=0)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    indptr, indices = csr_from_pairs(n, pairs)
    u, v = rng.integers(-1, n, 2000), rng.integers(-1, n, 2000)
    edge = {(int(x), int(y)) for x, y in pairs} | {(int(y), int(x)) for x, y in pairs}
    want = np.array([(int(x), int(y)) in edge for x, y in zip(u, v, strict=True)])
    assert np.array_equal(has_edges(indptr, indices, u, v), want), "has_edges differs from a set"
    assert want.sum() > 50, "the sample holds edges"


def test_buckets_file_points_as_a_stable_argsort_by_cell() -> None:
    # the plain-numpy reference: cells by floor, a stable argsort, counts by bincount
    rng = np.random.default_rng(8)
    for kind in range(4):
        xy = _points(rng, kind)
        pos = np.column_stack([xy, rng.uniform(-1.0, 1.0, len(xy))])
        cell = float(rng.uniform(0.2, 1.5))
        ij = np.floor(pos[:, :2] / cell).astype(np.int64)
        lo = ij.min(axis=0)
        shape = ij.max(axis=0) - lo + 1
        c = (ij[:, 0] - lo[0]) * shape[1] + (ij[:, 1] - lo[1])
        starts = np.concatenate([[0], np.cumsum(np.bincount(c, minlength=int(np.prod(shape))))])
        b = Buckets.of(pos, cell)
        assert np.array_equal(b.order, np.argsort(c, kind="stable")), f"kind {kind}: order"
        assert np.array_equal(b.starts, starts), f"kind {kind}: cell starts"
        assert np.array_equal(b.origin, lo) and np.array_equal(b.shape, shape), f"kind {kind}"


def test_support_points_gather_as_boolean_masks_do() -> None:
    # the plain-numpy reference: masks stacked (candidates then UNKNOWN; obstacles then
    # candidates at a drop's edge), over a subset of rows given in ascending order
    rng = np.random.default_rng(9)
    n = 300
    pos, nor = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    flags = np.where(rng.random(n) < 0.2, S.UNKNOWN, 0).astype(np.uint8)
    cand, obst, drop, edge = (rng.random((4, n)) < 0.4).astype(bool)
    rows = np.flatnonzero(rng.random(n) < 0.7).astype(np.int64)
    gpos, gnor, opos, odrop = support_points(pos, nor, flags, cand, obst, drop, edge, rows)
    unk = np.zeros(n, bool)
    unk[rows] = (flags[rows] & S.UNKNOWN) != 0
    c, o, e = (np.zeros(n, bool) for _ in range(3))
    c[rows], o[rows], e[rows] = cand[rows], obst[rows], edge[rows] & cand[rows]
    up = np.tile([0.0, 0.0, 1.0], (int(unk.sum()), 1))
    assert np.array_equal(gpos, np.vstack([pos[c], pos[unk]])), "ground positions"
    assert np.array_equal(gnor, np.vstack([nor[c], up])), "ground normals"
    assert np.array_equal(opos, np.vstack([pos[o], pos[e]])), "obstacle positions"
    assert np.array_equal(odrop, np.concatenate([drop[o], np.zeros(int(e.sum()), bool)]))


def _grazing_brute(pos, pairs, obstacle_pos, clearance, body) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Every edge against every obstacle point: the segment's xy distance and the band."""
    out = np.zeros(len(pairs), bool)
    for k, (u, v) in enumerate(pairs):
        a, b = pos[u], pos[v]
        ab = b[:2] - a[:2]
        for q in obstacle_pos:
            t = np.clip(np.dot(q[:2] - a[:2], ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0)
            d = np.hypot(*(q[:2] - (a[:2] + t * ab)))
            dz = q[2] - min(a[2], b[2])
            if d < clearance and -body.max_step_height <= dz <= body.height:
                out[k] = True
                break
    return out


@pytest.mark.parametrize("seed", range(4))
def test_grazing_pairs_equals_every_edge_against_every_point(seed: int) -> None:
    """``grazing_pairs`` searches edges in classes of half length; short lattice edges,
    long shortcut-like links and points at every height give the brute force's answer."""
    from topo_nav.planners import Embodiment
    from topo_nav.planners.graph_rules import grazing_pairs

    rng = np.random.default_rng(seed)
    n = 400
    pos = np.column_stack([rng.uniform(0.0, 8.0, (n, 2)), rng.uniform(-0.1, 0.1, n)])
    tree = cKDTree(pos[:, :2])
    short = np.array(sorted(tree.query_pairs(0.45)), dtype=np.int64).reshape(-1, 2)
    long = np.sort(rng.integers(0, n, (60, 2)), axis=1)
    pairs = np.unique(np.vstack([short, long[long[:, 0] != long[:, 1]]]), axis=0)
    obstacles = np.column_stack([rng.uniform(0.0, 8.0, (80, 2)), rng.uniform(-0.3, 1.5, 80)])
    body = Embodiment(half_width=0.25, max_step_height=0.05, height=0.8)
    got = grazing_pairs(pos, pairs, obstacles, 0.3, body)
    want = _grazing_brute(pos, pairs, obstacles, 0.3, body)
    assert np.array_equal(got, want), (
        f"seed {seed}: {np.count_nonzero(got != want)} of {len(pairs)} edges differ "
        f"(brute force {np.count_nonzero(want)} grazing)"
    )
