"""Raw array state of a ``TopoMap`` and the compiled kernels that edit it.

The learners' per-sample loops run in numba and edit the map in place, so the map is
stored as fixed-capacity arrays (grown by doubling *between* kernel calls, never inside
one) bundled in the ``MapState`` named tuple. Storage is by *slot*; a node keeps its
integer *id* for life, slots of deleted nodes are reused through a free list.

Edges are per-node rows of ``max_degree`` slots: ``nbr[s, k]`` is the neighbour slot
(-1 = empty), ``emask[s, k]`` the set of topologies the edge belongs to (bit per
topology, see ``TOPOLOGY_BITS``) and ``age[s, k]`` its age. Every edge is stored in both
endpoint rows with identical mask and age.

The spatial index is a hash grid (cell edge ``cell_size``): an open-addressing table of
cell keys whose entries head a doubly linked list of the slots in that cell. It is
exact under insert, move and delete, and ``nearest2``/``radius`` search rings of cells
(falling back to a linear scan only when the ring would be larger than the map).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba as nb
import numpy as np
from numpy.typing import NDArray

# node flag bits
ALIVE = np.uint8(1)
TRAVERSABLE = np.uint8(2)
CONTOUR = np.uint8(4)
ATTENTION = np.uint8(8)

# edge topology bits
POS = np.uint8(1)
NOR = np.uint8(2)
TRA = np.uint8(4)
TOPOLOGY_BITS = {"pos": 1, "nor": 2, "tra": 4}

# counters (int64 array ``ctr``)
C_SLOTS = 0  # high-water mark of used slots
C_ALIVE = 1
C_NEXT_ID = 2
C_FREE = 3  # entries on the free-slot stack
C_REV = 4  # map revision
C_CELLS = 5  # used entries of the hash table
C_TOMB = 6  # entries in the tombstone buffer
C_DELS = 7  # deletions ever made (changes whenever the set of live slots shrinks)
N_COUNTERS = 8

EMPTY_KEY = np.int64(-(2**63))
_OFF = 1 << 20  # cell coordinates are packed in 21 bits each
_MAXC = (1 << 20) - 1


class MapState(NamedTuple):
    """All arrays of a map (capacity ``C`` slots, ``K`` edge slots, ``T`` table entries)."""

    pos: NDArray[np.float64]  # (C, 3) metres
    nor: NDArray[np.float64]  # (C, 3) unit normals
    flags: NDArray[np.uint8]  # (C,) ALIVE | TRAVERSABLE | CONTOUR | ATTENTION
    wins: NDArray[np.float64]  # (C,) winner count M
    ids: NDArray[np.int64]  # (C,) stable node ids
    robot: NDArray[np.int16]  # (C,) index into TopoMap.robot_names
    stamp: NDArray[np.float64]  # (C,) last update, seconds
    rev: NDArray[np.int64]  # (C,) revision of the last change
    nbr: NDArray[np.int32]  # (C, K) neighbour slots, -1 empty
    age: NDArray[np.int32]  # (C, K) edge ages
    emask: NDArray[np.uint8]  # (C, K) topology bits of each edge
    free: NDArray[np.int32]  # (C,) stack of free slots
    g_next: NDArray[np.int32]  # (C,) next slot in the same cell, -1 end
    g_prev: NDArray[np.int32]  # (C,) previous slot in the same cell, -1 = head
    g_cell: NDArray[np.int32]  # (C,) table entry of the slot's cell, -1 none
    g_keys: NDArray[np.int64]  # (T,) cell keys, EMPTY_KEY = unused
    g_head: NDArray[np.int32]  # (T,) first slot of the cell, -1 empty
    tomb_ids: NDArray[np.int64]  # (C,) ids of deleted nodes
    tomb_revs: NDArray[np.int64]  # (C,) revision of each deletion
    ctr: NDArray[np.int64]  # (N_COUNTERS,)
    cell: NDArray[np.float64]  # (1,) cell size, metres


def new_state(capacity: int, max_degree: int, cell_size: float, table_size: int = 1024) -> MapState:
    """Empty state with room for ``capacity`` nodes."""
    c = max(int(capacity), 4)
    t = 1 << max(int(np.ceil(np.log2(max(table_size, 16)))), 4)
    st = MapState(
        pos=np.zeros((c, 3)),
        nor=np.zeros((c, 3)),
        flags=np.zeros(c, np.uint8),
        wins=np.zeros(c),
        ids=np.full(c, -1, np.int64),
        robot=np.zeros(c, np.int16),
        stamp=np.zeros(c),
        rev=np.zeros(c, np.int64),
        nbr=np.full((c, max_degree), -1, np.int32),
        age=np.zeros((c, max_degree), np.int32),
        emask=np.zeros((c, max_degree), np.uint8),
        free=np.zeros(c, np.int32),
        g_next=np.full(c, -1, np.int32),
        g_prev=np.full(c, -1, np.int32),
        g_cell=np.full(c, -1, np.int32),
        g_keys=np.full(t, EMPTY_KEY, np.int64),
        g_head=np.full(t, -1, np.int32),
        tomb_ids=np.zeros(c, np.int64),
        tomb_revs=np.zeros(c, np.int64),
        ctr=np.zeros(N_COUNTERS, np.int64),
        cell=np.array([float(cell_size)]),
    )
    return st


def grow_nodes(st: MapState, capacity: int) -> MapState:
    """Copy of ``st`` with node arrays enlarged to ``capacity`` slots (table unchanged)."""
    old = st.pos.shape[0]
    if capacity <= old:
        return st

    def grow(a: NDArray[Any], fill: float) -> NDArray[Any]:
        shape = (capacity, *a.shape[1:])
        out = np.full(shape, fill, dtype=a.dtype)
        out[:old] = a
        return out

    return st._replace(
        pos=grow(st.pos, 0.0),
        nor=grow(st.nor, 0.0),
        flags=grow(st.flags, 0),
        wins=grow(st.wins, 0.0),
        ids=grow(st.ids, -1),
        robot=grow(st.robot, 0),
        stamp=grow(st.stamp, 0.0),
        rev=grow(st.rev, 0),
        nbr=grow(st.nbr, -1),
        age=grow(st.age, 0),
        emask=grow(st.emask, 0),
        free=grow(st.free, 0),
        g_next=grow(st.g_next, -1),
        g_prev=grow(st.g_prev, -1),
        g_cell=grow(st.g_cell, -1),
    )


def grow_tombs(st: MapState, capacity: int) -> MapState:
    """Copy of ``st`` whose tombstone buffer holds ``capacity`` entries."""
    old = st.tomb_ids.shape[0]
    if capacity <= old:
        return st
    ids = np.zeros(capacity, np.int64)
    revs = np.zeros(capacity, np.int64)
    ids[:old] = st.tomb_ids
    revs[:old] = st.tomb_revs
    return st._replace(tomb_ids=ids, tomb_revs=revs)


def grow_table(st: MapState, table_size: int) -> MapState:
    """Copy of ``st`` with the hash table rebuilt at ``table_size`` entries (power of 2)."""
    t = 1 << int(np.ceil(np.log2(max(table_size, 16))))
    keys = np.full(t, EMPTY_KEY, np.int64)
    head = np.full(t, -1, np.int32)
    new = st._replace(g_keys=keys, g_head=head)
    _rehash(new, st.g_keys, st.g_head)
    return new


# --------------------------------------------------------------------------- grid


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


@nb.njit(cache=True)
def grid_update(st: MapState, s: int) -> None:
    """Re-file slot ``s`` after its position changed (no-op when it stayed in its cell)."""
    ix, iy, iz = cell_of(st.cell[0], st.pos[s, 0], st.pos[s, 1], st.pos[s, 2])
    j = st.g_cell[s]
    if j >= 0 and st.g_keys[j] == pack(ix, iy, iz):
        return
    grid_remove(st, s)
    grid_insert(st, s)


@nb.njit(cache=True)
def _scan_cell(
    st: MapState,
    j: int,
    qx: float,
    qy: float,
    qz: float,
    exclude: int,
    best: NDArray[np.float64],
    bslot: NDArray[np.int64],
) -> None:
    s = st.g_head[j]
    while s >= 0:
        if s != exclude:
            dx = st.pos[s, 0] - qx
            dy = st.pos[s, 1] - qy
            dz = st.pos[s, 2] - qz
            d = dx * dx + dy * dy + dz * dz
            if d < best[0] or (d == best[0] and s < bslot[0]):
                best[1] = best[0]
                bslot[1] = bslot[0]
                best[0] = d
                bslot[0] = s
            elif d < best[1] or (d == best[1] and s < bslot[1]):
                best[1] = d
                bslot[1] = s
        s = st.g_next[s]


@nb.njit(cache=True)
def nearest2(
    st: MapState, qx: float, qy: float, qz: float, max_r: float, exclude: int
) -> tuple[int, float, int, float]:
    """The two nearest live slots to q within ``max_r`` (m): (s1, d1², s2, d2²).

    Missing winners are -1 with distance ``inf``. Ties go to the lower slot. Exact:
    rings of cells are searched until no unvisited cell can hold a closer node.
    """
    best = np.array([np.inf, np.inf])
    bslot = np.array([-1, -1], dtype=np.int64)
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
            best[0] = np.inf
            best[1] = np.inf
            bslot[0] = -1
            bslot[1] = -1
            for s in range(st.ctr[C_SLOTS]):
                if (st.flags[s] & ALIVE) == 0 or s == exclude:
                    continue
                dx = st.pos[s, 0] - qx
                dy = st.pos[s, 1] - qy
                dz = st.pos[s, 2] - qz
                d = dx * dx + dy * dy + dz * dz
                if d < best[0] or (d == best[0] and s < bslot[0]):
                    best[1] = best[0]
                    bslot[1] = bslot[0]
                    best[0] = d
                    bslot[0] = s
                elif d < best[1] or (d == best[1] and s < bslot[1]):
                    best[1] = d
                    bslot[1] = s
            break
        for dx in range(-ring, ring + 1):
            for dy in range(-ring, ring + 1):
                edge_xy = abs(dx) == ring or abs(dy) == ring
                if edge_xy:
                    for dz in range(-ring, ring + 1):
                        j = table_find(st.g_keys, pack(cx + dx, cy + dy, cz + dz))
                        if j >= 0:
                            _scan_cell(st, j, qx, qy, qz, exclude, best, bslot)
                else:
                    for dz in (-ring, ring):
                        j = table_find(st.g_keys, pack(cx + dx, cy + dy, cz + dz))
                        if j >= 0:
                            _scan_cell(st, j, qx, qy, qz, exclude, best, bslot)
                        if ring == 0:
                            break
        # every unvisited cell is at least ``ring * cell`` away from q
        bound = ring * cell
        bound2 = bound * bound
        if best[1] <= bound2 or bound2 >= max_r2:
            break
        ring += 1
    s1 = bslot[0]
    s2 = bslot[1]
    d1 = best[0]
    d2 = best[1]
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


# --------------------------------------------------------------------------- nodes


@nb.njit(cache=True)
def add_node(st: MapState, x: float, y: float, z: float, stamp: float, robot: int) -> int:
    """Create a node at (x, y, z); returns its slot. Capacity and table room must exist."""
    if st.ctr[C_FREE] > 0:
        st.ctr[C_FREE] -= 1
        s = int(st.free[st.ctr[C_FREE]])
    else:
        s = int(st.ctr[C_SLOTS])
        st.ctr[C_SLOTS] += 1
    st.pos[s, 0] = x
    st.pos[s, 1] = y
    st.pos[s, 2] = z
    st.nor[s, 0] = 0.0
    st.nor[s, 1] = 0.0
    st.nor[s, 2] = 1.0
    st.flags[s] = ALIVE
    st.wins[s] = 1.0
    st.ids[s] = st.ctr[C_NEXT_ID]
    st.ctr[C_NEXT_ID] += 1
    st.robot[s] = robot
    st.stamp[s] = stamp
    st.rev[s] = st.ctr[C_REV]
    for k in range(st.nbr.shape[1]):
        st.nbr[s, k] = -1
        st.emask[s, k] = 0
        st.age[s, k] = 0
    st.ctr[C_ALIVE] += 1
    grid_insert(st, s)
    return s


@nb.njit(cache=True)
def edge_col(st: MapState, a: int, b: int) -> int:
    """Column of neighbour ``b`` in row ``a``, or -1."""
    for k in range(st.nbr.shape[1]):
        if st.nbr[a, k] == b:
            return k
    return -1


@nb.njit(cache=True)
def _clear_col(st: MapState, a: int, k: int) -> None:
    st.nbr[a, k] = -1
    st.emask[a, k] = 0
    st.age[a, k] = 0


@nb.njit(cache=True)
def remove_edge(st: MapState, a: int, b: int) -> bool:
    """Remove the edge a–b from every topology; True when it existed."""
    ka = edge_col(st, a, b)
    if ka < 0:
        return False
    _clear_col(st, a, ka)
    kb = edge_col(st, b, a)
    if kb >= 0:
        _clear_col(st, b, kb)
    rev = st.ctr[C_REV]
    st.rev[a] = rev
    st.rev[b] = rev
    return True


@nb.njit(cache=True)
def _free_col(st: MapState, a: int) -> int:
    """An empty column of row ``a``; a full row gives up its oldest edge."""
    oldest = -1
    oldest_age = -1
    for k in range(st.nbr.shape[1]):
        if st.nbr[a, k] < 0:
            return k
        if st.age[a, k] > oldest_age:
            oldest_age = st.age[a, k]
            oldest = k
    remove_edge(st, a, int(st.nbr[a, oldest]))
    return oldest


@nb.njit(cache=True)
def set_edge(st: MapState, a: int, b: int, bits: int, age: int) -> None:
    """Create or update edge a–b: its topology bits become ``bits`` and its age ``age``.

    ``bits == 0`` removes the edge.
    """
    if a == b:
        return
    if bits == 0:
        remove_edge(st, a, b)
        return
    # Rows are symmetric, so a–b is either in both rows or in neither; evicting the
    # oldest edge of a full row never touches the other endpoint's row.
    ka = edge_col(st, a, b)
    if ka < 0:
        ka = _free_col(st, a)
    kb = edge_col(st, b, a)
    if kb < 0:
        kb = _free_col(st, b)
    st.nbr[a, ka] = b
    st.nbr[b, kb] = a
    st.emask[a, ka] = bits
    st.emask[b, kb] = bits
    st.age[a, ka] = age
    st.age[b, kb] = age
    rev = st.ctr[C_REV]
    st.rev[a] = rev
    st.rev[b] = rev


@nb.njit(cache=True)
def remove_node(st: MapState, s: int) -> None:
    """Delete slot ``s``: its edges in every topology, its grid entry; log a tombstone."""
    if (st.flags[s] & ALIVE) == 0:
        return
    for k in range(st.nbr.shape[1]):
        b = st.nbr[s, k]
        if b >= 0:
            remove_edge(st, s, int(b))
    grid_remove(st, s)
    t = st.ctr[C_TOMB]
    if t < st.tomb_ids.shape[0]:
        st.tomb_ids[t] = st.ids[s]
        st.tomb_revs[t] = st.ctr[C_REV]
        st.ctr[C_TOMB] += 1
    st.flags[s] = 0
    st.ids[s] = -1
    st.free[st.ctr[C_FREE]] = s
    st.ctr[C_FREE] += 1
    st.ctr[C_ALIVE] -= 1
    st.ctr[C_DELS] += 1


@nb.njit(cache=True)
def move_node(st: MapState, s: int, x: float, y: float, z: float) -> None:
    st.pos[s, 0] = x
    st.pos[s, 1] = y
    st.pos[s, 2] = z
    st.rev[s] = st.ctr[C_REV]
    grid_update(st, s)


@nb.njit(cache=True)
def edge_list(st: MapState, bit: int) -> NDArray[np.int64]:
    """(E, 2) slot pairs a < b of the edges whose mask has ``bit`` (0 = any)."""
    n = 0
    for a in range(st.ctr[C_SLOTS]):
        if (st.flags[a] & ALIVE) == 0:
            continue
        for k in range(st.nbr.shape[1]):
            b = st.nbr[a, k]
            if b > a and (bit == 0 or (st.emask[a, k] & bit) != 0):
                n += 1
    out = np.empty((n, 2), np.int64)
    n = 0
    for a in range(st.ctr[C_SLOTS]):
        if (st.flags[a] & ALIVE) == 0:
            continue
        for k in range(st.nbr.shape[1]):
            b = st.nbr[a, k]
            if b > a and (bit == 0 or (st.emask[a, k] & bit) != 0):
                out[n, 0] = a
                out[n, 1] = b
                n += 1
    return out


@nb.njit(cache=True)
def edge_table(st: MapState) -> tuple[NDArray[np.int64], NDArray[np.uint8], NDArray[np.int32]]:
    """Every edge once: (E, 2) slot pairs a < b, (E,) topology bits, (E,) ages."""
    pairs = edge_list(st, 0)
    mask = np.empty(pairs.shape[0], np.uint8)
    age = np.empty(pairs.shape[0], np.int32)
    for e in range(pairs.shape[0]):
        k = edge_col(st, pairs[e, 0], pairs[e, 1])
        mask[e] = st.emask[pairs[e, 0], k]
        age[e] = st.age[pairs[e, 0], k]
    return pairs, mask, age
