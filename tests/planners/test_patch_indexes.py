"""The indexes a graph patch keeps instead of rebuilding them, against plain-numpy
references on seeded random change sequences: ``NodeIndex.patched`` (the nodes' xy
grid, vs brute force) and ``support_file.SupportFile`` (the ground-support walk's
filed points, vs masks and a lexicographic sort)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from topo_nav.maps import state as S
from topo_nav.planners import PlannerParams
from topo_nav.planners.node_index import NodeIndex
from topo_nav.planners.plan import Embodiment
from topo_nav.planners.support import Buckets
from topo_nav.planners.support_file import SupportFile


def _brute_knn(xy: NDArray[np.float64], q: NDArray[np.float64], k: int) -> NDArray[np.int64]:
    """Indices of the k nearest by (distance, index)."""
    d = np.hypot(*(xy - q).T)
    return np.lexsort((np.arange(len(xy)), d))[:k]


@pytest.mark.parametrize("seed", range(4))
def test_a_patched_node_index_answers_like_brute_force(seed: int) -> None:
    # a patch deletes, moves (some beyond the grid) and adds nodes; the new numbering
    # keeps the survivors' order, as the graph's does
    rng = np.random.default_rng(seed)
    xy = np.round(rng.uniform(-5.0, 5.0, (300, 2)) * 2.0) / 2.0  # many ties
    index = NodeIndex(xy)
    kept = 0
    for step in range(25):
        n = len(xy)
        keep = rng.random(n) > 0.03
        moved = keep & (rng.random(n) < 0.03)
        new_xy = xy.copy()
        new_xy[moved] += rng.normal(0.0, 0.5 if step % 5 else 3.0, (int(moved.sum()), 2))
        added = np.round(rng.uniform(-5.5, 5.5, (int(rng.integers(0, 8)), 2)) * 2.0) / 2.0
        # survivors in their order, the new nodes among them (as slots interleave)
        rows = np.concatenate([new_xy[keep], added])
        tag = np.concatenate([np.flatnonzero(keep), -np.ones(len(added), np.int64)])
        refile_at = np.concatenate([moved[keep], np.ones(len(added), bool)])
        perm = np.argsort(np.concatenate([np.flatnonzero(keep), rng.integers(0, n, len(added))]))
        rows, tag, refile_at = rows[perm], tag[perm], refile_at[perm]
        new_of_old = np.full(n, -1, np.int64)
        new_of_old[tag[tag >= 0]] = np.flatnonzero(tag >= 0)
        before = index
        index = index.patched(rows, new_of_old, refile_at)
        kept += index.start is not before.start and index.n_built == before.n_built
        xy = rows
        queries = np.round(rng.uniform(-7.0, 7.0, (30, 2)) * 4.0) / 4.0
        for k in (1, 4):
            _, got = index.query(queries, k=k)
            got = np.asarray(got).reshape(len(queries), -1)
            for q, row in zip(queries, got, strict=True):
                want = _brute_knn(xy, q, k)
                assert row.tolist() == want.tolist(), f"seed {seed}, step {step}, k {k}, at {q}"
        for q in queries[:10]:
            inside = np.flatnonzero(np.hypot(*(xy - q).T) <= 1.5).tolist()
            assert index.query_ball_point(q, 1.5) == inside, f"seed {seed}, step {step}: ball"
    assert 10 <= kept < 25, f"seed {seed}: grid kept {kept} of 25 times (some moves leave it)"


def _reference(
    pos: NDArray[np.float64], member: NDArray[np.bool_], size: float
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """(positions, cells) of the members (K, S) in the order the walk visits them:
    by cell (x, then y), then kind, then slot."""
    kind, slot = np.nonzero(member)
    ij = np.floor(pos[slot, :2] / size).astype(np.int64)
    order = np.lexsort((slot, kind, ij[:, 1], ij[:, 0]))
    return pos[slot[order]], ij[order]


def _filed(b: Buckets) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """(positions, absolute cells) of the points a file holds, in its cell order."""
    cells = np.repeat(np.arange(len(b.starts) - 1), np.diff(b.starts))
    ij = np.column_stack([cells // b.shape[1], cells % b.shape[1]]) + b.origin
    return b.pos[b.order], ij


class _Verdicts:
    def __init__(self, rng: np.random.Generator, n: int) -> None:
        self.candidate, self.obstacle, self.drop, self.at_edge = rng.random((4, n)) < 0.4


@pytest.mark.parametrize("seed", range(4))
def test_the_support_file_files_what_support_points_and_buckets_would(seed: int) -> None:
    # slots change verdicts, flags (dead, UNKNOWN), positions and normals; a few move
    # beyond the grid (filed anew) and new slots appear
    rng = np.random.default_rng(20 + seed)
    params, body = PlannerParams(clearance=0.3), Embodiment()
    n = 400
    pos = np.round(rng.uniform(0.0, 10.0, (n, 3)) * 4.0) / 4.0
    nor = rng.normal(size=(n, 3))
    flags = np.where(rng.random(n) < 0.9, S.ALIVE, 0).astype(np.uint8)
    v = _Verdicts(rng, n)
    sf = SupportFile(params, body, cell_size=0.5)
    slots = np.arange(n, dtype=np.int64)
    for step in range(30):
        sup = sf.update(v, flags, pos, nor, slots, n)
        alive = (flags & S.ALIVE) != 0
        cand = alive & v.candidate
        ground = np.stack([cand, alive & ((flags & S.UNKNOWN) != 0)])
        obst = np.stack([alive & v.obstacle, cand & v.at_edge])
        for name, member, b in (("ground", ground, sup.nodes), ("obstacles", obst, sup.obstacles)):
            want_p, want_ij = _reference(pos, member, b.cell)
            got_p, got_ij = _filed(b)
            assert np.array_equal(got_p, want_p), f"seed {seed}, step {step}: {name} positions"
            assert np.array_equal(got_ij, want_ij), f"seed {seed}, step {step}: {name} cells"
        kind, slot = np.nonzero(ground)
        order = np.lexsort((slot, kind, *np.floor(pos[slot, :2] / sup.nodes.cell).T[::-1]))
        want_nor = np.where(kind[order, None] == 0, nor[slot[order]], [0.0, 0.0, 1.0])
        assert np.array_equal(sup.normals[sup.nodes.order], want_nor), f"step {step}: normals"
        kind, slot = np.nonzero(obst)
        order = np.lexsort((slot, kind, *np.floor(pos[slot, :2] / sup.obstacles.cell).T[::-1]))
        deep = (kind[order] == 0) & v.drop[slot[order]]
        want_depth = np.where(deep, body.height, body.max_step_height)
        assert np.array_equal(sup.depth[sup.obstacles.order], want_depth), f"step {step}: depth"
        # the next change: a few slots (and sometimes new ones, changed as they appear)
        fresh = np.zeros(0, np.int64)
        if step % 7 == 6:
            grow = int(rng.integers(1, 20))
            pos = np.vstack([pos, rng.uniform(0.0, 10.0, (grow, 3))])
            nor = np.vstack([nor, rng.normal(size=(grow, 3))])
            flags = np.concatenate([flags, np.full(grow, S.ALIVE, np.uint8)])
            for name in ("candidate", "obstacle", "drop", "at_edge"):
                setattr(v, name, np.concatenate([getattr(v, name), rng.random(grow) < 0.4]))
            fresh = np.arange(n, n + grow)
            n += grow
        slots = np.unique(np.concatenate([rng.integers(0, n, int(rng.integers(1, 40))), fresh]))
        at = slots[rng.random(len(slots)) < 0.5]
        pos[at] = np.round(pos[at] + rng.normal(0.0, 0.6 if step % 10 else 40.0, (len(at), 3)), 2)
        nor[at] = rng.normal(size=(len(at), 3))
        flags[slots] = rng.choice(
            np.array([S.ALIVE, S.ALIVE | S.UNKNOWN, 0], np.uint8), len(slots), p=[0.7, 0.15, 0.15]
        )
        for name in ("candidate", "obstacle", "drop", "at_edge"):
            getattr(v, name)[slots] = rng.random(len(slots)) < 0.4
    assert sf.ground.n_used > len(sup.nodes.order), "some points were dropped and kept filed"
