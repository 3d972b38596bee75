"""The splice of a graph patch (``graph_patch.IncrementalGraph``): compiled passes that
build the new CSR from the old one and the window's edges, gather the new nodes, and
recompute costs and contour only where they can have changed."""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from topo_nav.maps import state as S

CLEAN, DIRTY, CHANGED = 0, 1, 2  # a slot's state in a patch (CHANGED: its inputs changed)


@nb.njit(cache=True, inline="always")
def _copy_run(
    indices: NDArray[np.int32],
    weights: NDArray[np.float64],
    old_indices: NDArray[np.int32],
    old_weights: NDArray[np.float64],
    clean_new: NDArray[np.int64],
    lo: int,
    hi: int,
    off: int,
) -> None:
    """Old entries lo..hi to new entries lo+off..hi+off: indices renumbered, costs kept.
    At 10⁵ nodes this is most of a patch, bound by memory bandwidth: the costs go as
    one slice (a memmove) and the indices through views in a loop LLVM vectorises
    (measured ~10 % faster than one fused loop over both)."""
    weights[lo + off : hi + off] = old_weights[lo:hi]
    dst = indices[lo + off : hi + off]
    src = old_indices[lo:hi]
    for e in range(hi - lo):
        dst[e] = clean_new[src[e]]


@nb.njit(cache=True)
def splice_csr(
    old_indptr: NDArray[np.int64],
    old_indices: NDArray[np.int32],
    old_weights: NDArray[np.float64],
    old_slots: NDArray[np.int64],
    old_s2g: NDArray[np.int64],
    new_slots: NDArray[np.int64],
    new_s2g: NDArray[np.int64],
    state: NDArray[np.uint8],
    wpairs: NDArray[np.int64],
) -> tuple[
    NDArray[np.int64],
    NDArray[np.int32],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.bool_],
]:
    """The new CSR: the old rows of clean nodes without their edges to dirty ones, plus
    the window's edges ``wpairs`` (W, 2) (slots) touching dirty nodes; ``state`` (slot):
    CLEAN, DIRTY or CHANGED; ``old_s2g``: slot → old index, -1 where the slot's node is
    not the old one. Returns (indptr, indices, weights (the old cost on every row whose
    neighbour set is unchanged; the others are left to compute), old index of each new
    node (-1: a new node), new index of each old node (-1: gone), fresh (a new or
    changed node, or one whose neighbour set changed)). One pass over the old entries;
    the rows next to dirty nodes are found from the dirty nodes' own rows (the CSR is
    symmetric)."""
    n = len(new_slots)
    n_old = len(old_slots)
    surv = np.empty(n_old, np.int64)  # new index of each old node still in the graph
    clean_new = np.empty(n_old, np.int64)  # new index of each clean old node, else -1
    for go in range(n_old):
        s = old_slots[go]
        surv[go] = new_s2g[s] if old_s2g[s] == go else -1
        clean_new[go] = surv[go] if state[s] == CLEAN else -1
    drop = np.zeros(n, np.int64)  # entries of a clean row that go to dirty nodes
    touched = np.zeros(n, np.bool_)
    for go in range(n_old):
        if clean_new[go] >= 0:
            continue
        for e in range(old_indptr[go], old_indptr[go + 1]):
            t = clean_new[old_indices[e]]
            if t >= 0:
                drop[t] += 1
                touched[t] = True
    old_of = np.empty(n, np.int64)
    indptr = np.zeros(n + 1, np.int64)
    for g in range(n):
        s = new_slots[g]
        go = old_s2g[s]
        old_of[g] = go
        if state[s] == CLEAN:
            indptr[g + 1] = old_indptr[go + 1] - old_indptr[go] - drop[g]
    for e in range(wpairs.shape[0]):
        ga, gb = new_s2g[wpairs[e, 0]], new_s2g[wpairs[e, 1]]
        indptr[ga + 1] += 1
        indptr[gb + 1] += 1
        touched[ga] = True
        touched[gb] = True
    for g in range(n):
        indptr[g + 1] += indptr[g]
    indices = np.empty(indptr[n], np.int32)
    weights = np.empty(indptr[n])
    fill = np.empty(n, np.int64)
    # untouched clean rows are copied renumbered with their costs, in runs of rows whose
    # entries keep one offset (long: the offset moves only at a changed row)
    run_lo = run_hi = 0  # old entries of the current run
    off = 0  # new entry - old entry within it
    for g in range(n):
        f = indptr[g]
        if state[new_slots[g]] == CLEAN:
            go = old_of[g]
            lo, hi = old_indptr[go], old_indptr[go + 1]
            if touched[g]:
                for e in range(lo, hi):
                    t = clean_new[old_indices[e]]
                    if t >= 0:
                        indices[f] = t
                        f += 1
            else:
                if lo != run_hi or f - lo != off:
                    _copy_run(
                        indices, weights, old_indices, old_weights, clean_new, run_lo, run_hi, off
                    )
                    run_lo, off = lo, f - lo
                run_hi = hi
                f += hi - lo
        fill[g] = f
    _copy_run(indices, weights, old_indices, old_weights, clean_new, run_lo, run_hi, off)
    for e in range(wpairs.shape[0]):
        ga, gb = new_s2g[wpairs[e, 0]], new_s2g[wpairs[e, 1]]
        indices[fill[ga]] = gb
        fill[ga] += 1
        indices[fill[gb]] = ga
        fill[gb] += 1
    fresh = np.zeros(n, np.bool_)
    for g in range(n):
        s = new_slots[g]
        if not (touched[g] or state[s] != CLEAN):
            continue
        lo, hi = indptr[g], indptr[g + 1]
        indices[lo:hi].sort()
        go = old_of[g]
        if go < 0 or state[s] == CHANGED or hi - lo != old_indptr[go + 1] - old_indptr[go]:
            fresh[g] = True
            continue
        olo = old_indptr[go]
        for j in range(hi - lo):
            if new_slots[indices[lo + j]] != old_slots[old_indices[olo + j]]:
                fresh[g] = True
                break
        if not fresh[g]:  # the same neighbours as before, in the same order
            for j in range(hi - lo):
                weights[lo + j] = old_weights[olo + j]
    return indptr, indices, weights, old_of, surv, fresh


@nb.njit(cache=True)
def gather(
    st: S.MapState, keep: NDArray[np.bool_], obstacle: NDArray[np.bool_], n_slots: int
) -> tuple[
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.bool_],
    NDArray[np.float64],
]:
    """One pass over the slots: the graph's slots (ascending, ``keep``), slot → graph
    index (-1 elsewhere), their positions, ids and contour flags, and the positions of
    the ``obstacle`` nodes (live) in slot order."""
    s2g = np.full(n_slots, -1, np.int64)
    n = 0
    n_obst = 0
    for s in range(n_slots):
        if keep[s]:
            s2g[s] = n
            n += 1
        elif obstacle[s] and (st.flags[s] & S.ALIVE) != 0:
            n_obst += 1
    slots = np.empty(n, np.int64)
    pos = np.empty((n, 3))
    ids = np.empty(n, np.int64)
    flagged = np.empty(n, np.bool_)
    obstacles = np.empty((n_obst, 3))
    g = 0
    o = 0
    for s in range(n_slots):
        if keep[s]:
            slots[g] = s
            for d in range(3):  # element by element: a row slice costs ~20 ns in numba
                pos[g, d] = st.pos[s, d]
            ids[g] = st.ids[s]
            flagged[g] = (st.flags[s] & S.CONTOUR) != 0
            g += 1
        elif obstacle[s] and (st.flags[s] & S.ALIVE) != 0:
            for d in range(3):
                obstacles[o, d] = st.pos[s, d]
            o += 1
    return slots, s2g, pos, ids, flagged, obstacles


@nb.njit(cache=True)
def merge_id_order(
    old_order: NDArray[np.int64],
    old_of: NDArray[np.int64],
    ids: NDArray[np.int64],
    joined: NDArray[np.int64],
) -> NDArray[np.int64]:
    """New graph indices sorted by id: the old order (``old_order``, old indices sorted
    by id) renumbered through ``old_of`` (new → old, -1 new), merged with the new nodes
    ``joined`` (sorted by id)."""
    n = len(old_of)
    new_of_old = np.full(len(old_order), -1, np.int64)
    for g in range(n):
        if old_of[g] >= 0:
            new_of_old[old_of[g]] = g
    out = np.empty(n, np.int64)
    c = 0
    j = 0
    for go in old_order:
        g = new_of_old[go]
        if g < 0:
            continue
        while j < len(joined) and ids[joined[j]] < ids[g]:
            out[c] = joined[j]
            c += 1
            j += 1
        out[c] = g
        c += 1
    while j < len(joined):
        out[c] = joined[j]
        c += 1
        j += 1
    return out


@nb.njit(cache=True)
def rings(
    indptr: NDArray[np.int64], indices: NDArray[np.int32], seeds: NDArray[np.bool_], depth: int
) -> NDArray[np.bool_]:
    """The seeds and every node within ``depth`` edges of one."""
    out = seeds.copy()
    front = np.flatnonzero(seeds)
    for _ in range(depth):
        size = 0
        for u in front:
            size += indptr[u + 1] - indptr[u]
        nxt = np.empty(size, np.int64)
        c = 0
        for u in front:
            for e in range(indptr[u], indptr[u + 1]):
                v = indices[e]
                if not out[v]:
                    out[v] = True
                    nxt[c] = v
                    c += 1
        front = nxt[:c]
    return out


@nb.njit(cache=True)
def has_edges(
    indptr: NDArray[np.int64],
    indices: NDArray[np.int32],
    u: NDArray[np.int64],
    v: NDArray[np.int64],
) -> NDArray[np.bool_]:
    """(E,) whether the CSR (rows sorted) holds the edge u[i] → v[i] (False where an end
    is -1)."""
    out = np.zeros(len(u), np.bool_)
    for e in range(len(u)):
        a, b = u[e], v[e]
        if a < 0 or b < 0:
            continue
        lo, hi = indptr[a], indptr[a + 1]
        while lo < hi:  # binary search of row a
            mid = (lo + hi) // 2
            if indices[mid] < b:
                lo = mid + 1
            else:
                hi = mid
        out[e] = lo < indptr[a + 1] and indices[lo] == b
    return out
