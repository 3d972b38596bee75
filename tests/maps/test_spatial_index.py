"""The hash-grid index equals brute force under random inserts, moves and deletes."""

from __future__ import annotations

import numpy as np

from topo_nav.maps import TopoMap


def _brute_nearest2(
    ids: np.ndarray, pos: np.ndarray, q: np.ndarray
) -> tuple[list[int], np.ndarray]:
    d = np.linalg.norm(pos - q, axis=1)
    order = np.lexsort((ids, d))[:2]
    return ids[order].tolist(), d[order]


def test_index_equals_brute_force_over_10000_random_operations() -> None:
    rng = np.random.default_rng(2024)
    m = TopoMap(cell_size=0.5, capacity=8)
    live: dict[int, np.ndarray] = {}
    for step in range(10_000):
        op = rng.random()
        if op < 0.5 or len(live) < 3:
            # clustered inserts exercise crowded cells; some far ones exercise empty space
            scale = 2.0 if rng.random() < 0.8 else 60.0
            p = rng.normal(0.0, scale, size=3)
            live[m.add_node(p)] = p
        elif op < 0.8:
            nid = int(rng.choice(list(live)))
            p = live[nid] + rng.normal(0.0, 0.4, size=3)  # often crosses a cell boundary
            m.move_node(nid, p)
            live[nid] = p
        else:
            nid = int(rng.choice(list(live)))
            m.remove_node(nid)
            del live[nid]
        if step % 50 == 0:
            ids = np.array(sorted(live))
            pos = np.array([live[i] for i in ids])
            for _ in range(5):
                q = rng.normal(0.0, 5.0, size=3)
                got_ids, got_d = m.nearest(q, k=2)
                exp_ids, exp_d = _brute_nearest2(ids, pos, q)
                assert np.allclose(got_d, exp_d, atol=1e-12)
                assert got_ids.tolist() == exp_ids
                r = float(rng.uniform(0.1, 3.0))
                within = m.within(q, r)
                exp = ids[np.linalg.norm(pos - q, axis=1) <= r]
                assert within.tolist() == exp.tolist()
    m.check()


def test_nearest_respects_max_distance_and_empty_map() -> None:
    m = TopoMap(cell_size=1.0)
    ids, d = m.nearest([0, 0, 0], k=2)
    assert len(ids) == 0 and len(d) == 0
    a = m.add_node([3.0, 0.0, 0.0])
    ids, d = m.nearest([0, 0, 0], k=2, max_distance=2.0)
    assert len(ids) == 0
    ids, d = m.nearest([0, 0, 0], k=2)
    assert ids.tolist() == [a] and np.allclose(d, [3.0])
