"""The compiled ATC-DT learning loop (paper 001 §IV-A, Steps 1–7; docs/PAPERS.md §1).

One call learns λ samples of one frame in place on a ``MapState``. The sample indices
are drawn by the caller (``ATCDT``) so that the plain-numpy reference
(``topo_nav.mapping.atc.reference``) can be fed the identical stream.

Edge-age threshold (Toda & Masuyama, IEEE Access 2024, Eq. 9–10, SOINN+ style)::

    g_thr = Q3(Γ) + IQR(Γ)                          Γ: ages of s1's edges
    g_max = ḡ_del·|Γ_del|/(|Γ_del|+|Γ|) + g_thr·(1 − |Γ_del|/(|Γ_del|+|Γ|))

Γ_del (all edges ever deleted by this rule) is kept as two running numbers in
``edge_stats`` = [count, sum of ages]; edges of s1 older than max(g_max,
``min_age_threshold``, ``age_win_fraction`` · M_s1) lose every topology. (Once
|Γ_del| ≫ |Γ|, g_max is the mean deleted age, a fixed point near where it started; the
floor keeps edges whose lens between two nodes is sampled rarely, as on floors seen at
grazing angles or under a repeating scan pattern.)
Quartiles interpolate linearly between order statistics (numpy's default).

Beyond the paper (``docs/algorithms/atc_dt.md`` §2–3): every input a node wins (or is
created from) is folded into the node's input statistics (``geometry.add_evidence``:
mean, covariance, direction towards the sensor), and with ``sided`` the winners of Step 2 are
the nearest nodes *that may learn the input*: a SIDED flat node (its inputs decided one
side of its surface) does not win an input seen from the other side, which belongs to
another surface (the top and the underside of a deck thinner than V_thv).
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from topo_nav.mapping.deletion.common import points_within
from topo_nav.maps import state as S
from topo_nav.maps.geometry import add_evidence, edge_bits, sensor_side
from topo_nav.maps.grid import offer

#: an UNKNOWN node touched by a frame also learns the frame's points within this
#: fraction of V_thv (its own patch), at most FRAME_POINTS_MAX of them (lowest indices)
FRAME_POINTS_RADIUS = 0.5
FRAME_POINTS_MAX = 32

# indices into ``edge_stats``
E_DEL_COUNT = 0
E_DEL_AGE_SUM = 1


@nb.njit(cache=True, inline="always")
def _touch(
    st: S.MapState,
    s: int,
    mark: NDArray[np.int64],
    mark_val: int,
    out: NDArray[np.int64],
    n: int,
    stamp: float,
    robot: int,
) -> int:
    """Record slot ``s`` as touched by this frame (once); returns the new count."""
    st.stamp[s] = stamp
    st.robot[s] = robot
    st.rev[s] = st.ctr[S.C_REV]
    if mark[s] != mark_val:
        mark[s] = mark_val
        out[n] = s
        n += 1
    return n


@nb.njit(cache=True, inline="always")
def _admissible(
    flags: NDArray[np.uint8],
    pos: NDArray[np.float64],
    nor: NDArray[np.float64],
    s: int,
    qx: float,
    qy: float,
    qz: float,
    origin: NDArray[np.float64],
    margin: float,
    plane_gate: float,
) -> bool:
    """May slot ``s`` learn input q seen from ``origin``? Not when it is SIDED and the
    input lies more than ``plane_gate`` m behind its surface (below a top, above an
    underside: another surface, as the face under a platform's rim seen edge-on, where
    no side is decided) or is seen from the other side of its surface
    (``geometry.sensor_side``)."""
    f = flags[s]
    if (f & S.SIDED) == 0:
        return True
    off = (qx - pos[s, 0]) * nor[s, 0] + (qy - pos[s, 1]) * nor[s, 1] + (qz - pos[s, 2]) * nor[s, 2]
    behind = off if (f & S.UNDERSIDE) != 0 else -off
    if behind > plane_gate:
        return False
    e = sensor_side(
        origin[0], origin[1], origin[2], qx, qy, qz, nor[s, 0], nor[s, 1], nor[s, 2], margin
    )
    if (f & S.UNDERSIDE) != 0:
        return e != 1
    return e != -1


@nb.njit(cache=True, inline="always")
def _scan_cell_sided(
    g_head: NDArray[np.int32],
    g_next: NDArray[np.int32],
    pos: NDArray[np.float64],
    nor: NDArray[np.float64],
    flags: NDArray[np.uint8],
    j: int,
    qx: float,
    qy: float,
    qz: float,
    origin: NDArray[np.float64],
    margin: float,
    plane_gate: float,
    d1: float,
    s1: int,
    d2: float,
    s2: int,
) -> tuple[float, int, float, int]:
    """``state.scan_cell`` over the nodes that may learn q (``_admissible``, asked only
    of a node that would enter the two best)."""
    s = g_head[j]
    while s >= 0:
        dx = pos[s, 0] - qx
        dy = pos[s, 1] - qy
        dz = pos[s, 2] - qz
        d = dx * dx + dy * dy + dz * dz
        if (d < d2 or (d == d2 and s < s2)) and _admissible(
            flags, pos, nor, s, qx, qy, qz, origin, margin, plane_gate
        ):
            d1, s1, d2, s2 = offer(d1, s1, d2, s2, d, s)
        s = g_next[s]
    return d1, s1, d2, s2


@nb.njit(cache=True, inline="always")
def winners(
    g_keys: NDArray[np.int64],
    g_head: NDArray[np.int32],
    g_next: NDArray[np.int32],
    pos: NDArray[np.float64],
    nor: NDArray[np.float64],
    flags: NDArray[np.uint8],
    cell: float,
    reach: int,
    qx: float,
    qy: float,
    qz: float,
    max_r: float,
    origin: NDArray[np.float64],
    margin: float,
    plane_gate: float,
    sided: bool,
) -> tuple[int, float, int, float]:
    """Two nearest live slots within ``max_r`` <= ``reach`` · ``cell`` (m) of q: (s1,
    d1², s2, d2²), -1/inf when missing; with ``sided`` only slots that may learn q seen
    from ``origin`` (``_admissible``). Same answer and tie rule (lower slot) as
    ``state.nearest2`` with that ``max_r``: every node within ``max_r`` of q lies in the
    (2·reach + 1)³ cells around q's cell, so scanning those is exact. Takes the arrays,
    not the ``MapState``, and keeps the two best in scalars (see ``maps.grid.offer``)."""
    d1 = d2 = np.inf
    s1 = s2 = -1
    cx, cy, cz = S.cell_of(cell, qx, qy, qz)
    for dx in range(-reach, reach + 1):
        for dy in range(-reach, reach + 1):
            for dz in range(-reach, reach + 1):
                j = S.table_find(g_keys, S.pack(cx + dx, cy + dy, cz + dz))
                if j < 0:
                    continue
                if sided:
                    d1, s1, d2, s2 = _scan_cell_sided(
                        g_head, g_next, pos, nor, flags, j, qx, qy, qz, origin, margin,
                        plane_gate, d1, s1, d2, s2,
                    )  # fmt: skip
                else:
                    d1, s1, d2, s2 = S.scan_cell(
                        g_head, g_next, pos, j, qx, qy, qz, -1, d1, s1, d2, s2
                    )
    r2 = max_r * max_r
    if d1 > r2:
        d1, s1 = np.inf, -1
    if d2 > r2:
        d2, s2 = np.inf, -1
    return s1, d1, s2, d2


@nb.njit(cache=True, inline="always")
def _sort_small(a: NDArray[np.float64], n: int) -> None:
    """Insertion sort of ``a[:n]`` in place (n <= max_degree: no allocation)."""
    for i in range(1, n):
        v = a[i]
        j = i - 1
        while j >= 0 and a[j] > v:
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = v


@nb.njit(cache=True, inline="always")
def quantile_sorted(a: NDArray[np.float64], n: int, q: float) -> float:
    """Quantile ``q`` ∈ [0, 1] of the sorted ``a[:n]`` (linear interpolation)."""
    pos = q * (n - 1)
    lo = int(np.floor(pos))
    hi = min(lo + 1, n - 1)
    t = pos - lo
    return a[lo] + (a[hi] - a[lo]) * t


@nb.njit(cache=True, inline="always")
def edge_age_threshold(ages: NDArray[np.float64], n: int, edge_stats: NDArray[np.float64]) -> float:
    """g_max of IEEE Access Eq. 9–10 for the ``n`` edge ages in ``ages`` (sorted in place)."""
    _sort_small(ages, n)
    a = ages
    q1 = quantile_sorted(a, n, 0.25)
    q3 = quantile_sorted(a, n, 0.75)
    g_thr = q3 + (q3 - q1)
    n_del = edge_stats[E_DEL_COUNT]
    if n_del <= 0.0:
        return g_thr
    w = n_del / (n_del + n)
    return (edge_stats[E_DEL_AGE_SUM] / n_del) * w + g_thr * (1.0 - w)


@nb.njit(cache=True, inline="always")
def _evicted_by_new_edge(st: S.MapState, a: int) -> int:
    """Neighbour that ``set_edge`` would drop from a full row ``a`` (-1 if it has room);
    mirrors ``state._free_col`` (the first column of maximal age)."""
    oldest = -1
    oldest_age = -1
    for k in range(st.nbr.shape[1]):
        if st.nbr[a, k] < 0:
            return -1
        if st.age[a, k] > oldest_age:
            oldest_age = st.age[a, k]
            oldest = k
    return int(st.nbr[a, oldest])


@nb.njit(cache=True)
def _new_node(
    st: S.MapState,
    x: float,
    y: float,
    z: float,
    stamp: float,
    robot: int,
    origin: NDArray[np.float64],
) -> int:
    """Step 3's new node at the input: UNKNOWN until its geometry is refreshed (its +z
    normal is a default), its input statistics started with the input."""
    s = S.add_node(st, x, y, z, stamp, robot)
    st.flags[s] |= S.UNKNOWN
    add_evidence(st.evidence, s, x, y, z, origin[0], origin[1], origin[2])
    return s


@nb.njit(cache=True)
def fit_frame(
    st: S.MapState,
    points: NDArray[np.float64],
    idx: NDArray[np.int64],
    vigilance: float,
    winner_divisor: float,
    neighbour_divisor: float,
    edge_age_reset: int,
    cos_nor: float,
    max_step: float,
    stamp: float,
    robot: int,
    edge_stats: NDArray[np.float64],
    min_age_threshold: float,
    age_win_fraction: float,
    mark: NDArray[np.int64],
    mark_val: int,
    touched: NDArray[np.int64],
    origin: NDArray[np.float64],
    side_margin: float,
    plane_gate: float,
    sided: bool,
) -> tuple[int, int]:
    """Learn the samples ``points[idx]`` (P, 3) m seen from the sensor at ``origin``
    (3,) m (NaN: unknown, no side evidence and no sided winners). Returns (n_touched,
    n_added).

    ``touched[:n_touched]`` receives every slot whose position, winner count, edges or
    input statistics changed (each once); ``mark`` (capacity,) is scratch aligned with
    the slots. The caller reserves room for ``len(idx)`` new nodes and bumps the map
    revision.
    """
    vig2 = vigilance * vigilance
    kmax = st.nbr.shape[1]
    ages = np.empty(kmax)
    cell = st.cell[0]
    reach = max(1, int(np.ceil(vigilance / cell)))
    sided = sided and bool(np.isfinite(origin).all())
    ox, oy, oz = origin[0], origin[1], origin[2]
    ev = st.evidence
    n_t = 0
    n_added = 0
    for t in range(idx.shape[0]):
        # Step 1: one input from the current data set
        vx = points[idx[t], 0]
        vy = points[idx[t], 1]
        vz = points[idx[t], 2]
        # Step 0: the first two inputs become the two initial nodes
        if st.ctr[S.C_ALIVE] < 2:
            s = _new_node(st, vx, vy, vz, stamp, robot, origin)
            n_t = _touch(st, s, mark, mark_val, touched, n_t, stamp, robot)
            n_added += 1
            continue
        # Step 2: winners by position (exact within V_thv through the hash grid), among
        # the nodes that may learn this input (sided)
        s1, d1, s2, d2 = winners(
            st.g_keys, st.g_head, st.g_next, st.pos, st.nor, st.flags, cell, reach,
            vx, vy, vz, vigilance, origin, side_margin, plane_gate, sided,
        )  # fmt: skip
        # Step 3: vigilance test
        if s1 < 0 or not d1 < vig2:
            s = _new_node(st, vx, vy, vz, stamp, robot, origin)
            n_t = _touch(st, s, mark, mark_val, touched, n_t, stamp, robot)
            n_added += 1
            continue
        close2 = s2 >= 0 and d2 < vig2
        # Step 4: winner, then (when s2 is close too) s1's position neighbours
        m1 = st.wins[s1]
        st.pos[s1, 0] = st.pos[s1, 0] + (vx - st.pos[s1, 0]) / (winner_divisor * m1)
        st.pos[s1, 1] = st.pos[s1, 1] + (vy - st.pos[s1, 1]) / (winner_divisor * m1)
        st.pos[s1, 2] = st.pos[s1, 2] + (vz - st.pos[s1, 2]) / (winner_divisor * m1)
        # re-filing is rare (nodes move by 1/(10·M) of an input's offset): out of line
        if not S.filed_at(st.g_cell, st.g_keys, st.pos, cell, s1):
            S.grid_update(st, s1)
        st.wins[s1] = m1 + 1.0
        add_evidence(ev, s1, vx, vy, vz, ox, oy, oz)
        n_t = _touch(st, s1, mark, mark_val, touched, n_t, stamp, robot)
        if close2:
            for k in range(kmax):
                j = st.nbr[s1, k]
                if j < 0 or (st.emask[s1, k] & S.POS) == 0:
                    continue
                mj = st.wins[j]
                st.pos[j, 0] = st.pos[j, 0] + (vx - st.pos[j, 0]) / (neighbour_divisor * mj)
                st.pos[j, 1] = st.pos[j, 1] + (vy - st.pos[j, 1]) / (neighbour_divisor * mj)
                st.pos[j, 2] = st.pos[j, 2] + (vz - st.pos[j, 2]) / (neighbour_divisor * mj)
                if not S.filed_at(st.g_cell, st.g_keys, st.pos, cell, j):
                    S.grid_update(st, j)
                n_t = _touch(st, j, mark, mark_val, touched, n_t, stamp, robot)
        # Step 5: age s1's position edges, then create / refresh s1–s2
        for k in range(kmax):
            j = st.nbr[s1, k]
            if j >= 0 and (st.emask[s1, k] & S.POS) != 0:
                st.age[s1, k] += 1
                st.age[j, S.neighbour_col(st.nbr, j, s1)] += 1
        if close2:
            bits = np.uint8(edge_bits(st, s1, s2, cos_nor, max_step))
            k12 = S.neighbour_col(st.nbr, s1, s2)
            if k12 >= 0:  # refresh in place (both halves)
                k21 = S.neighbour_col(st.nbr, s2, s1)
                st.emask[s1, k12] = bits
                st.emask[s2, k21] = bits
                st.age[s1, k12] = edge_age_reset
                st.age[s2, k21] = edge_age_reset
            else:
                for a in (s1, s2):
                    x = _evicted_by_new_edge(st, a)
                    if x >= 0:
                        n_t = _touch(st, x, mark, mark_val, touched, n_t, stamp, robot)
                S.set_edge(st, s1, s2, int(bits), edge_age_reset)
            n_t = _touch(st, s2, mark, mark_val, touched, n_t, stamp, robot)
        # Step 6: adaptive age threshold over s1's edges
        n_e = 0
        for k in range(kmax):
            if st.nbr[s1, k] >= 0:
                ages[n_e] = st.age[s1, k]
                n_e += 1
        if n_e == 0:
            continue
        floor = max(min_age_threshold, age_win_fraction * st.wins[s1])
        g_max = max(edge_age_threshold(ages, n_e, edge_stats), floor)
        for k in range(kmax):
            j = st.nbr[s1, k]
            if j >= 0 and st.age[s1, k] > g_max:
                edge_stats[E_DEL_COUNT] += 1.0
                edge_stats[E_DEL_AGE_SUM] += st.age[s1, k]
                S.remove_edge(st, s1, j)
                n_t = _touch(st, j, mark, mark_val, touched, n_t, stamp, robot)
        # Step 7: next sample (the caller replaces V with the next frame)
    return n_t, n_added


@nb.njit(cache=True)
def fold_frame_points(
    st: S.MapState,
    slots: NDArray[np.int64],
    points: NDArray[np.float64],
    grid: tuple[NDArray[np.int64], NDArray[np.int32], NDArray[np.int32]],
    radius: float,
    origin: NDArray[np.float64],
    max_points: int,
) -> int:
    """Fold into the input statistics of every UNKNOWN slot of ``slots`` the points of
    the frame within ``radius`` m (the grid's cell) of it, the ``max_points`` with the
    lowest indices: where the graph is too thin to give a normal, the frame itself
    shows the surface round the node. Returns the number of points folded."""
    buf = np.empty(points.shape[0], np.int64)
    total = 0
    for i in range(slots.shape[0]):
        s = slots[i]
        if (st.flags[s] & S.ALIVE) == 0 or (st.flags[s] & S.UNKNOWN) == 0:
            continue
        n = points_within(
            points, grid, radius, st.pos[s, 0], st.pos[s, 1], st.pos[s, 2], radius, buf
        )
        for k in range(min(n, max_points)):
            p = buf[k]
            add_evidence(
                st.evidence, s, points[p, 0], points[p, 1], points[p, 2],
                origin[0], origin[1], origin[2],
            )  # fmt: skip
        total += min(n, max_points)
    return total
