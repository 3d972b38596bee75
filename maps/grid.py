"""The spatial hash grid of a ``TopoMap``: exact nearest / second-nearest / radius queries.

An open-addressing table of cell keys (cell edge ``MapState.cell``) whose entries head a
doubly linked list of the slots in that cell. It stays exact under insert, move and
delete; ``nearest2`` and ``radius`` search rings of cells, falling back to a linear scan
only when the ring would be larger than the map.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from topo_nav.maps.layout import (
    _OFF,
    ALIVE,
    C_ALIVE,
    C_CELLS,
    C_SLOTS,
    EMPTY_KEY,
    MapState,
)


def grow_table(st: MapState, table_size: int) -> MapState:
    """Copy of ``st`` with the hash table rebuilt at ``table_size`` entries (power of 2)."""
    t = 1 << int(np.ceil(np.log2(max(table_size, 16))))
    keys = np.full(t, EMPTY_KEY, np.int64)
    head = np.full(t, -1, np.int32)
    new = st._replace(g_keys=keys, g_head=head)
    _rehash(new, st.g_keys, st.g_head)
    return new


@nb.njit(cache=True, inline="always")
def _mix(key: np.int64) -> np.uint64:
    z = np.uint64(key) + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@nb.njit(cache=True, inline="always")
def cell_of(cell: float, x: float, y: float, z: float) -> tuple[int, int, int]:
    return (int(np.floor(x / cell)), int(np.floor(y / cell)), int(np.floor(z / cell)))


@nb.njit(cache=True, inline="always")
def pack(ix: int, iy: int, iz: int) -> np.int64:
    return np.int64(((ix + _OFF) << 42) | ((iy + _OFF) << 21) | (iz + _OFF))


@nb.njit(cache=True)
def table_find(keys: NDArray[np.int64], key: np.int64) -> int:
    """Table entry holding ``key``, or -1."""
    mask = np.int64(keys.shape[0] - 1)
    i = np.int64(_mix(key) & np.uint64(mask))
    while True:
        k = keys[i]
        if k == key:
            return int(i)
        if k == EMPTY_KEY:
            return -1
        i = (i + np.int64(1)) & mask


@nb.njit(cache=True)
def _table_slot(keys: NDArray[np.int64], key: np.int64) -> int:
    """Entry holding ``key`` or the empty entry where it would go."""
    mask = np.int64(keys.shape[0] - 1)
    i = np.int64(_mix(key) & np.uint64(mask))
    while True:
        k = keys[i]
        if k == key or k == EMPTY_KEY:  # noqa: PLR1714, SIM109 (numba)
            return int(i)
        i = (i + np.int64(1)) & mask


@nb.njit(cache=True)
def _rehash(st: MapState, old_keys: NDArray[np.int64], old_head: NDArray[np.int32]) -> None:
    for i in range(old_keys.shape[0]):
        key = old_keys[i]
        if key == EMPTY_KEY:
            continue
        j = _table_slot(st.g_keys, key)
        st.g_keys[j] = key
        st.g_head[j] = old_head[i]
        s = old_head[i]
        while s >= 0:
            st.g_cell[s] = j
            s = st.g_next[s]


@nb.njit(cache=True)
def grid_insert(st: MapState, s: int) -> None:
    """Put slot ``s`` into the cell of ``pos[s]`` (the table must have a free entry)."""
    ix, iy, iz = cell_of(st.cell[0], st.pos[s, 0], st.pos[s, 1], st.pos[s, 2])
    key = pack(ix, iy, iz)
    j = _table_slot(st.g_keys, key)
    if st.g_keys[j] == EMPTY_KEY:
        st.g_keys[j] = key
        st.g_head[j] = -1
        st.ctr[C_CELLS] += 1
    h = st.g_head[j]
    st.g_next[s] = h
    st.g_prev[s] = -1
    if h >= 0:
        st.g_prev[h] = s
    st.g_head[j] = s
    st.g_cell[s] = j


@nb.njit(cache=True)
def grid_remove(st: MapState, s: int) -> None:
    j = st.g_cell[s]
    if j < 0:
        return
    p = st.g_prev[s]
    n = st.g_next[s]
    if p >= 0:
        st.g_next[p] = n
    else:
        st.g_head[j] = n
    if n >= 0:
        st.g_prev[n] = p
    st.g_next[s] = -1
    st.g_prev[s] = -1
    st.g_cell[s] = -1


@nb.njit(cache=True, inline="always")
def filed_at(
    g_cell: NDArray[np.int32],
    g_keys: NDArray[np.int64],
    pos: NDArray[np.float64],
    cell: float,
    s: int,
) -> bool:
    """Whether slot ``s`` is filed in the cell of its position ``pos[s]``. The per-sample
    loops call it with the arrays and call ``grid_update`` only when it is False: a
    helper taking the whole ``MapState`` costs more in those loops under numba >= 0.62."""
    j = g_cell[s]
    ix, iy, iz = cell_of(cell, pos[s, 0], pos[s, 1], pos[s, 2])
    return j >= 0 and g_keys[j] == pack(ix, iy, iz)


@nb.njit(cache=True)
def grid_update(st: MapState, s: int) -> None:
    """Re-file slot ``s`` after its position changed (no-op when it stayed in its cell)."""
    if filed_at(st.g_cell, st.g_keys, st.pos, st.cell[0], s):
        return
    grid_remove(st, s)
    grid_insert(st, s)


@nb.njit(cache=True, inline="always")
def offer(
    d1: float, s1: int, d2: float, s2: int, d: float, s: int
) -> tuple[float, int, float, int]:
    """Fold slot ``s`` at squared distance ``d`` into the two best (d1, s1, d2, s2);
    ties go to the lower slot. Scalars in and out, not (2,) arrays: under numba >= 0.62
    (LLVM 20) stores to small arrays in these loops are no longer kept in registers,
    which made ATC-DT's winner search 3-7x slower."""
    if d < d1 or (d == d1 and s < s1):
        return d, s, d1, s1
    if d < d2 or (d == d2 and s < s2):
        return d1, s1, d, s
    return d1, s1, d2, s2


@nb.njit(cache=True, inline="always")
def scan_cell(
    g_head: NDArray[np.int32],
    g_next: NDArray[np.int32],
    pos: NDArray[np.float64],
    j: int,
    qx: float,
    qy: float,
    qz: float,
    exclude: int,
    d1: float,
    s1: int,
    d2: float,
    s2: int,
) -> tuple[float, int, float, int]:
    """Fold the nodes filed in hash-table slot ``j`` into the two best squared distances
    from (qx, qy, qz) and their slots (d1, s1, d2, s2), skipping slot ``exclude`` (-1:
    none); ties go to the lower slot. Inlined into the per-sample loops (ATC-DT's winner
    search calls it directly). It takes the three arrays it reads, not the whole
    ``MapState``: inlined with the state it cost ~100 ns more a call under LLVM 20."""
    s = g_head[j]
    while s >= 0:
        if s != exclude:
            dx = pos[s, 0] - qx
            dy = pos[s, 1] - qy
            dz = pos[s, 2] - qz
            d1, s1, d2, s2 = offer(d1, s1, d2, s2, dx * dx + dy * dy + dz * dz, s)
        s = g_next[s]
    return d1, s1, d2, s2


@nb.njit(cache=True)
def nearest2(
    st: MapState, qx: float, qy: float, qz: float, max_r: float, exclude: int
) -> tuple[int, float, int, float]:
    """The two nearest live slots to q within ``max_r`` (m): (s1, d1², s2, d2²).

    Missing winners are -1 with distance ``inf``. Ties go to the lower slot. Exact:
    rings of cells are searched until no unvisited cell can hold a closer node.
    """
    d1 = d2 = np.inf
    s1 = s2 = -1
    n_alive = st.ctr[C_ALIVE] - (1 if exclude >= 0 else 0)
    if n_alive <= 0:
        return -1, np.inf, -1, np.inf
    cell = st.cell[0]
    cx, cy, cz = cell_of(cell, qx, qy, qz)
    max_r2 = max_r * max_r
    ring = 0
    while True:
        # cells of the cube shell at Chebyshev distance ``ring``
        if (2 * ring + 1) ** 3 > 4 * st.ctr[C_CELLS] + 27:
            # the shell would visit more cells than the table holds: scan linearly
            d1 = d2 = np.inf
            s1 = s2 = -1
            for s in range(st.ctr[C_SLOTS]):
                if (st.flags[s] & ALIVE) == 0 or s == exclude:
                    continue
                dx = st.pos[s, 0] - qx
                dy = st.pos[s, 1] - qy
                dz = st.pos[s, 2] - qz
                d1, s1, d2, s2 = offer(d1, s1, d2, s2, dx * dx + dy * dy + dz * dz, s)
            break
        for dx in range(-ring, ring + 1):
            for dy in range(-ring, ring + 1):
                edge_xy = abs(dx) == ring or abs(dy) == ring
                if edge_xy:
                    for dz in range(-ring, ring + 1):
                        j = table_find(st.g_keys, pack(cx + dx, cy + dy, cz + dz))
                        if j >= 0:
                            d1, s1, d2, s2 = scan_cell(
                                st.g_head, st.g_next, st.pos, j, qx, qy, qz, exclude,
                                d1, s1, d2, s2,
                            )  # fmt: skip
                else:
                    for dz in (-ring, ring):
                        j = table_find(st.g_keys, pack(cx + dx, cy + dy, cz + dz))
                        if j >= 0:
                            d1, s1, d2, s2 = scan_cell(
                                st.g_head, st.g_next, st.pos, j, qx, qy, qz, exclude,
                                d1, s1, d2, s2,
                            )  # fmt: skip
                        if ring == 0:
                            break
        # every unvisited cell is at least ``ring * cell`` away from q
        bound = ring * cell
        bound2 = bound * bound
        if d2 <= bound2 or bound2 >= max_r2:
            break
        ring += 1
    if d1 > max_r2:
        s1 = -1
        d1 = np.inf
    if d2 > max_r2:
        s2 = -1
        d2 = np.inf
    return s1, d1, s2, d2


@nb.njit(cache=True)
def radius(st: MapState, qx: float, qy: float, qz: float, r: float, out: NDArray[np.int64]) -> int:
    """Slots within ``r`` (m) of q, written to ``out``; returns how many (may exceed
    ``len(out)``: then only the first ``len(out)`` were written and the caller retries)."""
    cell = st.cell[0]
    r2 = r * r
    n = 0
    lo = cell_of(cell, qx - r, qy - r, qz - r)
    hi = cell_of(cell, qx + r, qy + r, qz + r)
    n_cells = (hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1)
    if n_cells > 4 * st.ctr[C_CELLS] + 27:
        for s in range(st.ctr[C_SLOTS]):
            if (st.flags[s] & ALIVE) == 0:
                continue
            dx = st.pos[s, 0] - qx
            dy = st.pos[s, 1] - qy
            dz = st.pos[s, 2] - qz
            if dx * dx + dy * dy + dz * dz <= r2:
                if n < out.shape[0]:
                    out[n] = s
                n += 1
        return n
    for ix in range(lo[0], hi[0] + 1):
        for iy in range(lo[1], hi[1] + 1):
            for iz in range(lo[2], hi[2] + 1):
                j = table_find(st.g_keys, pack(ix, iy, iz))
                if j < 0:
                    continue
                s = st.g_head[j]
                while s >= 0:
                    dx = st.pos[s, 0] - qx
                    dy = st.pos[s, 1] - qy
                    dz = st.pos[s, 2] - qz
                    if dx * dx + dy * dy + dz * dz <= r2:
                        if n < out.shape[0]:
                            out[n] = s
                        n += 1
                    s = st.g_next[s]
    return n
