"""The invariants every ``TopoMap`` keeps (``TopoMap.check``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from topo_nav.maps import state as S
from topo_nav.maps.errors import MapInvariantError

if TYPE_CHECKING:
    from topo_nav.maps.topomap import TopoMap


@nb.njit(cache=True)
def _grid_faults(st: S.MapState) -> int:
    """0 when the hash grid files exactly the live slots, each in its own cell;
    otherwise a code naming the first fault."""
    n_slots = st.ctr[S.C_SLOTS]
    seen = np.zeros(n_slots, np.bool_)
    count = 0
    for j in range(st.g_keys.shape[0]):
        if st.g_keys[j] == S.EMPTY_KEY:
            continue
        s = st.g_head[j]
        prev = -1
        while s >= 0:
            if s >= n_slots or seen[s]:
                return 1  # list runs out of range or loops
            seen[s] = True
            count += 1
            if (st.flags[s] & S.ALIVE) == 0:
                return 2  # a dead slot is still filed
            if st.g_prev[s] != prev or st.g_cell[s] != j:
                return 3  # broken back link
            ix, iy, iz = S.cell_of(st.cell[0], st.pos[s, 0], st.pos[s, 1], st.pos[s, 2])
            if S.pack(ix, iy, iz) != st.g_keys[j]:
                return 4  # filed in the wrong cell
            prev = s
            s = st.g_next[s]
    if count != st.ctr[S.C_ALIVE]:
        return 5  # a live slot is missing from the grid
    return 0


_GRID_FAULTS = {
    1: "a grid cell list runs out of range or loops",
    2: "a deleted node is still in the spatial index",
    3: "a grid cell list has a broken back link",
    4: "a node is filed in the wrong grid cell (moved without re-filing)",
    5: "a live node is missing from the spatial index",
}


def check_state(m: TopoMap) -> None:
    st = m.state
    n_slots = int(st.ctr[S.C_SLOTS])

    def fail(msg: str) -> None:
        raise MapInvariantError(f"TopoMap invariant broken: {msg}")

    if n_slots > st.pos.shape[0]:
        fail("more slots used than allocated")
    alive = (st.flags[:n_slots] & S.ALIVE) != 0
    if int(alive.sum()) != int(st.ctr[S.C_ALIVE]):
        fail(f"live count {int(st.ctr[S.C_ALIVE])} != {int(alive.sum())} live slots")
    if np.any(st.flags[:n_slots][~alive]):
        fail("a deleted slot still carries flags")
    free = st.free[: int(st.ctr[S.C_FREE])]
    if (
        len(np.unique(free)) != len(free)
        or np.any(alive[free])
        or len(free) != n_slots - int(alive.sum())
    ):
        fail("free-slot list does not match the deleted slots")
    live = np.flatnonzero(alive)
    ids = st.ids[live]
    if len(np.unique(ids)) != len(ids):
        fail("duplicate node ids")
    if len(ids) and (ids.min() < 0 or ids.max() >= m.next_id):
        fail("a node id outside [0, next_id)")
    pos = st.pos[live]
    nor = st.nor[live]
    if not np.all(np.isfinite(pos)):
        fail("a node position is NaN or infinite")
    if not np.all(np.isfinite(nor)):
        fail("a node normal is NaN or infinite")
    if len(nor) and np.max(np.abs(np.linalg.norm(nor, axis=1) - 1.0)) > 1e-6:
        fail("a node normal does not have unit length")
    if not np.all(np.isfinite(st.wins[live])) or not np.all(np.isfinite(st.stamp[live])):
        fail("a winner count or stamp is NaN")
    nbr = st.nbr[:n_slots]
    emask = st.emask[:n_slots]
    used = nbr >= 0
    if np.any(used[~alive]):
        fail("a deleted node still has edges")
    if np.any((emask != 0) != used):
        fail("an edge slot with no topology (or a topology with no edge)")
    rows, cols = np.nonzero(used & alive[:, None])
    targets = nbr[rows, cols]
    if np.any(targets >= n_slots) or not np.all(alive[targets]):
        fail("an edge endpoint does not exist")
    if np.any(targets == rows):
        fail("a self-loop")
    key = rows.astype(np.int64) * (n_slots + 1) + targets
    if len(np.unique(key)) != len(key):
        fail("a duplicate edge")
    rkey = targets.astype(np.int64) * (n_slots + 1) + rows
    order = np.argsort(key)
    pos_r = np.searchsorted(key[order], rkey)
    pos_r = np.minimum(pos_r, max(len(key) - 1, 0))
    if len(key) and not np.array_equal(key[order][pos_r], rkey):
        fail("an edge is stored in only one of its endpoints")
    if len(key):
        back = order[pos_r]
        if not np.array_equal(emask[rows, cols], emask[rows[back], cols[back]]):
            fail("the two halves of an edge disagree on its topologies")
        if not np.array_equal(st.age[rows, cols], st.age[rows[back], cols[back]]):
            fail("the two halves of an edge disagree on its age")
    code = _grid_faults(st)
    if code:
        fail(_GRID_FAULTS[int(code)])
