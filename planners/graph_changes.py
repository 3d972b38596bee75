"""What a graph patch starts from: which slots of the map changed since the snapshot of
the last update, how long the edges the rules read are, and which live slots lie near
a set of points (compiled passes over the map's arrays)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numpy.typing import NDArray

from topo_nav.maps import state as S


@nb.njit(cache=True)
def changed_slots(
    st: S.MapState,
    rev0: int,
    n_slots: int,
    pos: NDArray[np.float64],
    nor: NDArray[np.float64],
    flags: NDArray[np.uint8],
    ids: NDArray[np.int64],
    nbr: NDArray[np.int32],
    emask: NDArray[np.uint8],
) -> NDArray[np.int64]:
    """Slots (ascending) whose inputs differ from the snapshot (pos, nor, flags, ids,
    nbr, emask (C, ...)); a slot dead in both is unchanged. A slot is compared when it
    is stamped at or after revision ``rev0`` (every map kernel stamps the slots it
    edits, which ``TopoMap.changes_since`` relies on too) or its flags or id differ (a
    deletion): a writer that moved a node without stamping it would not be seen."""
    out = np.empty(n_slots, np.int64)
    c = 0
    k_max = st.nbr.shape[1]
    for s in range(n_slots):
        f, f0 = st.flags[s], flags[s]
        if st.rev[s] < rev0 and f == f0 and st.ids[s] == ids[s]:
            continue
        if (f & S.ALIVE) == 0 and (f0 & S.ALIVE) == 0:
            continue
        diff = f != f0 or st.ids[s] != ids[s]
        for d in range(3):
            if diff:
                break
            diff = st.pos[s, d] != pos[s, d] or st.nor[s, d] != nor[s, d]
        for k in range(k_max):
            if diff:
                break
            diff = st.nbr[s, k] != nbr[s, k] or st.emask[s, k] != emask[s, k]
        if diff:
            out[c] = s
            c += 1
    return out[:c]


@nb.njit(cache=True)
def edge_reach(
    st: S.MapState, slots: NDArray[np.int64], bits: int, out: NDArray[np.float64]
) -> None:
    """``out[s]`` = the longest edge (m, 3-D) of topology ``bits`` at each of ``slots``
    (0 for a dead slot or one without such edges)."""
    for a in slots:
        best = 0.0
        if (st.flags[a] & S.ALIVE) != 0:
            for k in range(st.nbr.shape[1]):
                b = st.nbr[a, k]
                if b >= 0 and (st.emask[a, k] & bits) != 0:
                    dx = st.pos[a, 0] - st.pos[b, 0]
                    dy = st.pos[a, 1] - st.pos[b, 1]
                    dz = st.pos[a, 2] - st.pos[b, 2]
                    best = max(best, math.sqrt(dx * dx + dy * dy + dz * dz))
        out[a] = best


@nb.njit(cache=True)
def with_neighbours(
    nbr: NDArray[np.int32], old_nbr: NDArray[np.int32], slots: NDArray[np.int64]
) -> NDArray[np.int64]:
    """``slots`` and their neighbours in either edge table (C, K), each once."""
    seen = set()
    for s in slots:
        seen.add(s)
        for k in range(nbr.shape[1]):
            if nbr[s, k] >= 0:
                seen.add(np.int64(nbr[s, k]))
            if old_nbr[s, k] >= 0:
                seen.add(np.int64(old_nbr[s, k]))
    out = np.empty(len(seen), np.int64)
    for i, s in enumerate(seen):
        out[i] = s
    return out


@nb.njit(cache=True, inline="always")
def _mix(kx: int, ky: int) -> int:
    h = np.uint64(kx) * np.uint64(0x9E3779B97F4A7C15) ^ np.uint64(ky) * np.uint64(
        0xC2B2AE3D27D4EB4F
    )
    return int(h ^ (h >> np.uint64(29)))


@nb.njit(cache=True)
def _hash_points(
    pts: NDArray[np.float64], h: float
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], int]:
    """The M >= 1 points (M, 2) hashed into square cells of edge ``h`` (open addressing):
    (key_x, key_y, head, next, mask); the points of cell (kx, ky) are the chain from
    ``head[_slot(...)]`` along ``next``."""
    m = pts.shape[0]
    t = 16
    while t < 2 * m:
        t *= 2
    mask = t - 1
    key_x = np.empty(t, np.int64)
    key_y = np.empty(t, np.int64)
    head = np.full(t, -1, np.int64)
    nxt = np.full(m, -1, np.int64)
    for p in range(m):
        kx, ky = math.floor(pts[p, 0] / h), math.floor(pts[p, 1] / h)
        i = _slot(kx, ky, key_x, key_y, head, mask)
        key_x[i], key_y[i] = kx, ky
        nxt[p] = head[i]
        head[i] = p
    return key_x, key_y, head, nxt, mask


@nb.njit(cache=True, inline="always")
def _slot(
    kx: int,
    ky: int,
    key_x: NDArray[np.int64],
    key_y: NDArray[np.int64],
    head: NDArray[np.int64],
    mask: int,
) -> int:
    """The table slot of cell (kx, ky): its own, or the empty one where it would go."""
    i = _mix(kx, ky) & mask
    while head[i] >= 0 and (key_x[i] != kx or key_y[i] != ky):
        i = (i + 1) & mask
    return i


@nb.njit(cache=True)
def near_points(
    st: S.MapState, n_slots: int, pts: NDArray[np.float64], r: float
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The live slots (ascending) within xy distance ``r`` (m) of one of the points
    ``pts`` (M, 2), and that distance to the nearest: the points hashed into cells of
    edge r, each slot in their bounding box looks at its 3×3 cells."""
    out = np.empty(n_slots, np.int64)
    out_d = np.empty(n_slots)
    m = pts.shape[0]
    if m == 0:
        return out[:0], out_d[:0]
    key_x, key_y, head, nxt, mask = _hash_points(pts, r)
    lo_x, lo_y, hi_x, hi_y = np.inf, np.inf, -np.inf, -np.inf
    for p in range(m):
        x, y = pts[p, 0], pts[p, 1]
        lo_x, lo_y, hi_x, hi_y = min(lo_x, x), min(lo_y, y), max(hi_x, x), max(hi_y, y)
    r2 = r * r
    c = 0
    for s in range(n_slots):
        x, y = st.pos[s, 0], st.pos[s, 1]
        if x < lo_x - r or x > hi_x + r or y < lo_y - r or y > hi_y + r:
            continue
        if (st.flags[s] & S.ALIVE) == 0:
            continue
        kx, ky = math.floor(x / r), math.floor(y / r)
        best = np.inf
        for cx in range(kx - 1, kx + 2):
            for cy in range(ky - 1, ky + 2):
                p = head[_slot(cx, cy, key_x, key_y, head, mask)]
                while p >= 0:
                    dx, dy = pts[p, 0] - x, pts[p, 1] - y
                    best = min(best, dx * dx + dy * dy)
                    p = nxt[p]
        if best <= r2:
            out[c] = s
            out_d[c] = math.sqrt(best)
            c += 1
    return out[:c], out_d[:c]


@nb.njit(cache=True)
def segments_near(
    a: NDArray[np.float64], b: NDArray[np.float64], pts: NDArray[np.float64], r: float
) -> NDArray[np.bool_]:
    """(C,) whether the xy segment a[i] → b[i] ((C, 2+) m each) passes within ``r`` (m,
    inclusive) of one of the points ``pts`` (M, 2): the points hashed into cells of edge
    h = max(r, longest segment), each segment looks at the (at most 4 × 4) cells its
    bounding box grown by r covers."""
    c_n = a.shape[0]
    out = np.zeros(c_n, np.bool_)
    m = pts.shape[0]
    if m == 0 or c_n == 0:
        return out
    h = max(r, 1e-9)
    for e in range(c_n):
        h = max(h, abs(b[e, 0] - a[e, 0]), abs(b[e, 1] - a[e, 1]))
    key_x, key_y, head, nxt, mask = _hash_points(pts, h)
    r2 = r * r
    for e in range(c_n):
        ax, ay, bx, by = a[e, 0], a[e, 1], b[e, 0], b[e, 1]
        abx, aby = bx - ax, by - ay
        ab2 = abx * abx + aby * aby
        x0, x1 = math.floor((min(ax, bx) - r) / h), math.floor((max(ax, bx) + r) / h)
        y0, y1 = math.floor((min(ay, by) - r) / h), math.floor((max(ay, by) + r) / h)
        for cx in range(x0, x1 + 1):
            if out[e]:
                break
            for cy in range(y0, y1 + 1):
                if out[e]:
                    break
                p = head[_slot(cx, cy, key_x, key_y, head, mask)]
                while p >= 0:
                    qx, qy = pts[p, 0] - ax, pts[p, 1] - ay
                    f = 0.0 if ab2 <= 0.0 else min(1.0, max(0.0, (qx * abx + qy * aby) / ab2))
                    dx, dy = qx - f * abx, qy - f * aby
                    if dx * dx + dy * dy <= r2:
                        out[e] = True
                        break
                    p = nxt[p]
    return out


class Snapshot:
    """Per-slot copy of the map inputs at the last update, and the rules' verdict
    (``obstacle``: an obstacle node; ``keep``: a graph node; ``candidate``, ``drop``,
    ``at_edge``: what the ground-support walk stands on and keeps clear of,
    ``graph_rules.GraphStructure``)."""

    INPUTS = ("pos", "nor", "flags", "ids", "nbr", "emask")
    VERDICTS = ("obstacle", "keep", "candidate", "drop", "at_edge")

    def __init__(self, st: S.MapState, n_slots: int, cap: int) -> None:
        k = st.nbr.shape[1]
        self.pos = np.zeros((cap, 3))
        self.nor = np.zeros((cap, 3))
        self.flags = np.zeros(cap, np.uint8)
        self.ids = np.full(cap, -1, np.int64)
        self.nbr = np.full((cap, k), -1, np.int32)
        self.emask = np.zeros((cap, k), np.uint8)
        self.obstacle = np.zeros(cap, np.bool_)
        self.keep = np.zeros(cap, np.bool_)
        self.candidate = np.zeros(cap, np.bool_)
        self.drop = np.zeros(cap, np.bool_)
        self.at_edge = np.zeros(cap, np.bool_)
        self.reach = np.zeros(cap)  # longest rule edge at the slot (m)
        self.take(st, np.arange(n_slots))

    def take(self, st: S.MapState, slots: NDArray[np.int64]) -> None:
        """Copy the inputs of ``slots`` from the map."""
        self.pos[slots] = st.pos[slots]
        self.nor[slots] = st.nor[slots]
        self.flags[slots] = st.flags[slots]
        self.ids[slots] = st.ids[slots]
        self.nbr[slots] = st.nbr[slots]
        self.emask[slots] = st.emask[slots]

    @property
    def capacity(self) -> int:
        return len(self.flags)

    def grow(self, st: S.MapState, n_slots: int) -> Snapshot:
        """A snapshot with room for ``n_slots`` (the new slots dead)."""
        if n_slots <= self.capacity:
            return self
        new = Snapshot(st, 0, max(n_slots, 2 * self.capacity))
        for name in (*self.INPUTS, *self.VERDICTS, "reach"):
            getattr(new, name)[: self.capacity] = getattr(self, name)
        return new
