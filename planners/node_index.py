"""Nearest-node and radius queries over the planning graph's nodes (xy): a uniform grid
built in O(N) by a counting sort of the nodes by cell, compiled.

Why not scipy's ``cKDTree``: a patched planning graph is a new graph, and building a
``cKDTree`` over 10⁵ nodes takes ~10–25 ms, the whole budget of a replan; the grid
takes ~1 ms. It answers the calls the planners make the way ``cKDTree`` does:

* ``query(x, k=1, distance_upper_bound=inf)``: the k nearest nodes with distance
  strictly below the bound, nearest first; a missing neighbour is distance ``inf`` and
  index N. A single point and k = 1 give scalars, k > 1 arrays (k,); points (M, 2) give
  (M,) or (M, k).
* ``query_ball_point(x, r)``: indices of the nodes within distance r (inclusive),
  ascending.

Ties in distance go to the lower index, so the answers depend only on the node
positions (a patched graph and a rebuilt one snap alike), not on the grid or on the
order of the nodes within a cell: the index of a patched graph is the old one
renumbered, its new and changed nodes refiled (``NodeIndex.patched``, O(N) int passes
instead of bounds and a counting sort).
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray


@nb.njit(cache=True)
def _bounds(xy: NDArray[np.float64]) -> tuple[float, float, float, float]:
    """(min x, min y, max x, max y) of (N, 2) points, N >= 1."""
    lo_x, lo_y, hi_x, hi_y = xy[0, 0], xy[0, 1], xy[0, 0], xy[0, 1]
    for i in range(1, xy.shape[0]):
        lo_x, hi_x = min(lo_x, xy[i, 0]), max(hi_x, xy[i, 0])
        lo_y, hi_y = min(lo_y, xy[i, 1]), max(hi_y, xy[i, 1])
    return lo_x, lo_y, hi_x, hi_y


@nb.njit(cache=True)
def _bin(
    xy: NDArray[np.float64], lo_x: float, lo_y: float, h: float, nx: int, ny: int
) -> tuple[NDArray[np.int64], NDArray[np.int32]]:
    """(start (nx·ny + 1,), items (N,)): the nodes of cell c are items[start[c]:start[c+1]],
    ascending."""
    n = xy.shape[0]
    cell = np.empty(n, np.int64)
    for i in range(n):
        cx = min(max(math.floor((xy[i, 0] - lo_x) / h), 0), nx - 1)
        cy = min(max(math.floor((xy[i, 1] - lo_y) / h), 0), ny - 1)
        cell[i] = cy * nx + cx
    items = np.empty(n, np.int32)
    return counting_sort(cell, nx * ny, items), items


@nb.njit(cache=True)
def counting_sort(cell: NDArray[np.int64], n_cells: int, order: NDArray[Any]) -> NDArray[np.int64]:
    """Stable counting sort of N items by ``cell`` (N,) in [0, n_cells): fills ``order``
    (N,) (any integer dtype) so that the items of cell c are order[start[c]:start[c+1]]
    in ascending order; returns start (n_cells + 1,)."""
    start = np.zeros(n_cells + 1, np.int64)
    for i in range(cell.shape[0]):
        start[cell[i] + 1] += 1
    for c in range(n_cells):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    for i in range(cell.shape[0]):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1
    return start


@nb.njit(cache=True, inline="always")
def _offer(
    d2: float, i: int, k: int, best_d: NDArray[np.float64], best_i: NDArray[np.int64]
) -> None:
    """Insert (d2, i) into the k best kept sorted by (distance, index)."""
    if d2 > best_d[k - 1] or (d2 == best_d[k - 1] and i >= best_i[k - 1]):
        return
    j = k - 1
    while j > 0 and (best_d[j - 1] > d2 or (best_d[j - 1] == d2 and best_i[j - 1] > i)):
        best_d[j] = best_d[j - 1]
        best_i[j] = best_i[j - 1]
        j -= 1
    best_d[j] = d2
    best_i[j] = i


@nb.njit(cache=True, inline="always")
def _scan(
    xy: NDArray[np.float64],
    start: NDArray[np.int64],
    items: NDArray[np.int32],
    c: int,
    qx: float,
    qy: float,
    up2: float,
    k: int,
    best_d: NDArray[np.float64],
    best_i: NDArray[np.int64],
) -> None:
    for p in range(start[c], start[c + 1]):
        v = items[p]
        dx = xy[v, 0] - qx
        dy = xy[v, 1] - qy
        d2 = dx * dx + dy * dy
        if d2 < up2:
            _offer(d2, v, k, best_d, best_i)


@nb.njit(cache=True)
def _knn(
    xy: NDArray[np.float64],
    start: NDArray[np.int64],
    items: NDArray[np.int32],
    lo_x: float,
    lo_y: float,
    h: float,
    nx: int,
    ny: int,
    q: NDArray[np.float64],
    k: int,
    upper: float,
    out_d: NDArray[np.float64],
    out_i: NDArray[np.int64],
) -> None:
    """k nearest nodes to each query (M, 2) with distance < ``upper``: rings of cells
    round the query's cell (clamped to just outside the grid), stopping at the first
    ring whose nodes cannot be nearer than the k-th best."""
    n = xy.shape[0]
    best_d = np.empty(k)
    best_i = np.empty(k, np.int64)
    up2 = upper * upper
    for m in range(q.shape[0]):
        qx, qy = q[m, 0], q[m, 1]
        best_d[:] = np.inf
        best_i[:] = n
        # the query's cell, clamped to just outside the grid (floats first: no overflow)
        cx = math.floor(min(max((qx - lo_x) / h, -1.0), nx + 0.5))
        cy = math.floor(min(max((qy - lo_y) / h, -1.0), ny + 0.5))
        # every node is at least this far: the distance to the grid's box along an axis
        off = max(lo_x - qx, qx - (lo_x + nx * h), lo_y - qy, qy - (lo_y + ny * h), 0.0)
        r_min = max(-cx, cx - (nx - 1), -cy, cy - (ny - 1), 0)
        r_max = max(cx, nx - 1 - cx, cy, ny - 1 - cy)
        for r in range(r_min, r_max + 1):
            # every node in ring r is at least (r - 1)·h away (less a rounding margin)
            bound = max(max((r - 1) * h, off) * (1.0 - 1e-12) - 1e-12, 0.0)
            bound2 = bound * bound
            if bound2 > best_d[k - 1] or bound2 >= up2:
                break
            for j in range(max(cy - r, 0), min(cy + r, ny - 1) + 1):
                if j == cy - r or j == cy + r:
                    for i in range(max(cx - r, 0), min(cx + r, nx - 1) + 1):
                        _scan(xy, start, items, j * nx + i, qx, qy, up2, k, best_d, best_i)
                else:
                    if cx - r >= 0:
                        _scan(xy, start, items, j * nx + cx - r, qx, qy, up2, k, best_d, best_i)
                    if cx + r <= nx - 1:
                        _scan(xy, start, items, j * nx + cx + r, qx, qy, up2, k, best_d, best_i)
        for t in range(k):
            out_d[m, t] = math.sqrt(best_d[t]) if best_i[t] < n else np.inf
            out_i[m, t] = best_i[t]


@nb.njit(cache=True)
def _ball(
    xy: NDArray[np.float64],
    start: NDArray[np.int64],
    items: NDArray[np.int32],
    lo_x: float,
    lo_y: float,
    h: float,
    nx: int,
    ny: int,
    qx: float,
    qy: float,
    r: float,
) -> NDArray[np.int64]:
    """Indices of the nodes within ``r`` of (qx, qy), ascending."""
    i0 = math.floor(min(max((qx - r - lo_x) / h, 0.0), nx + 0.5))
    i1 = math.floor(min(max((qx + r - lo_x) / h, -1.0), nx - 1.0))
    j0 = math.floor(min(max((qy - r - lo_y) / h, 0.0), ny + 0.5))
    j1 = math.floor(min(max((qy + r - lo_y) / h, -1.0), ny - 1.0))
    out = np.empty(xy.shape[0], np.int64)
    n = 0
    r2 = r * r
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            c = j * nx + i
            for p in range(start[c], start[c + 1]):
                v = items[p]
                dx = xy[v, 0] - qx
                dy = xy[v, 1] - qy
                if dx * dx + dy * dy <= r2:
                    out[n] = v
                    n += 1
    found = out[:n]
    found.sort()
    return found


@nb.njit(cache=True)
def _rebin(
    start: NDArray[np.int64],
    items: NDArray[np.int32],
    new_of_old: NDArray[np.int64],
    refile: NDArray[np.bool_],
    xy: NDArray[np.float64],
    lo_x: float,
    lo_y: float,
    h: float,
    nx: int,
    ny: int,
) -> tuple[bool, NDArray[np.int64], NDArray[np.int32]]:
    """The bins of ``_bin`` after a patch: the old items renumbered (``new_of_old``,
    -1: gone), those to ``refile`` (new indices: new or changed nodes) dropped and
    filed at their cells now, after the others of the cell. (False, ...) when one lies
    outside the grid's box (the bounds of the queries would not hold)."""
    n = xy.shape[0]
    n_cells = nx * ny
    cell = np.full(n, -1, np.int64)
    count = np.zeros(n_cells + 1, np.int64)
    for c in range(n_cells):
        for p in range(start[c], start[c + 1]):
            v = new_of_old[items[p]]
            if v >= 0 and not refile[v]:
                cell[v] = c
                count[c + 1] += 1
    for v in range(n):
        if not refile[v]:
            continue
        fx = (xy[v, 0] - lo_x) / h
        fy = (xy[v, 1] - lo_y) / h
        if not (0.0 <= fx < nx and 0.0 <= fy < ny):
            return False, start, items
        c = min(math.floor(fy), ny - 1) * nx + min(math.floor(fx), nx - 1)
        cell[v] = c
        count[c + 1] += 1
    for c in range(n_cells):
        count[c + 1] += count[c]
    out = np.empty(n, np.int32)
    fill = count[:-1].copy()
    for c in range(n_cells):  # the kept ones first, in their old order (ascending)
        for p in range(start[c], start[c + 1]):
            v = new_of_old[items[p]]
            if v >= 0 and not refile[v]:
                out[fill[c]] = v
                fill[c] += 1
    for v in range(n):
        if refile[v]:
            out[fill[cell[v]]] = v
            fill[cell[v]] += 1
    return True, count, out


class NodeIndex:
    """Uniform grid over (N, 2) xy points (m), about two points per cell.

    Args:
        xy: (N, 2+) point coordinates (columns past the second are ignored; a C-ordered
            float64 array is used without a copy), N >= 1.
    """

    def __init__(self, xy: NDArray[np.float64]) -> None:
        self.xy = np.ascontiguousarray(xy, dtype=np.float64)
        self.n = len(self.xy)
        lo_x, lo_y, hi_x, hi_y = _bounds(self.xy)
        lo = np.array([lo_x, lo_y])
        span = np.array([hi_x - lo_x, hi_y - lo_y])
        target = max(self.n / 2.0, 1.0)
        h = max(math.sqrt(float(span[0] * span[1]) / target), float(span.max()) / target)
        self.h = h if h > 0.0 and math.isfinite(h) else 1.0
        self.lo = lo
        self.nx = int(span[0] / self.h) + 1
        self.ny = int(span[1] / self.h) + 1
        self.start, self.items = _bin(self.xy, lo[0], lo[1], self.h, self.nx, self.ny)
        self.n_built = self.n  # nodes when the grid was sized

    def patched(
        self, xy: NDArray[np.float64], new_of_old: NDArray[np.int64], refile: NDArray[np.bool_]
    ) -> NodeIndex:
        """The index of a patched graph's nodes ``xy`` (N', 2+): this one's nodes
        renumbered by ``new_of_old`` (N,) (-1: gone) and the nodes ``refile`` (N',)
        (new, or moved) filed anew; the same grid while every node lies in its box
        and the count stays within a quarter of the one it was sized for, else built
        anew."""
        pts = np.ascontiguousarray(xy, dtype=np.float64)
        n = len(pts)
        if n == 0 or abs(n - self.n_built) > 0.25 * self.n_built:
            return NodeIndex(pts)
        lo_x, lo_y = float(self.lo[0]), float(self.lo[1])
        ok, start, items = _rebin(
            self.start, self.items, new_of_old, refile, pts, lo_x, lo_y, self.h, self.nx, self.ny
        )
        if not ok:
            return NodeIndex(pts)
        out = object.__new__(NodeIndex)
        out.xy, out.n, out.h, out.lo, out.nx, out.ny = pts, n, self.h, self.lo, self.nx, self.ny
        out.start, out.items, out.n_built = start, items, self.n_built
        return out

    def query(self, x: ArrayLike, k: int = 1, distance_upper_bound: float = math.inf) -> Any:
        """(distances, indices) of the ``k`` nearest points closer than the bound."""
        q = np.asarray(x, dtype=np.float64)
        single = q.ndim == 1
        q2 = np.ascontiguousarray(q.reshape(-1, 2))
        d = np.empty((len(q2), k))
        i = np.empty((len(q2), k), np.int64)
        lo_x, lo_y = float(self.lo[0]), float(self.lo[1])
        _knn(
            self.xy,
            self.start,
            self.items,
            lo_x,
            lo_y,
            self.h,
            self.nx,
            self.ny,
            q2,
            int(k),
            float(distance_upper_bound),
            d,
            i,
        )
        if k == 1:
            d, i = d[:, 0], i[:, 0]
            if single:
                return float(d[0]), int(i[0])
            return d, i
        return (d[0], i[0]) if single else (d, i)

    def query_ball_point(self, x: ArrayLike, r: float) -> list[int]:
        """Indices (ascending) of the points within ``r`` of the point ``x`` (2,)."""
        q = np.asarray(x, dtype=np.float64).reshape(-1)
        lo_x, lo_y = float(self.lo[0]), float(self.lo[1])
        found = _ball(
            self.xy, self.start, self.items, lo_x, lo_y, self.h, self.nx, self.ny, q[0], q[1], r
        )
        return [int(v) for v in found]
