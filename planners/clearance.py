"""Where the robot may drive off the graph: an xy grid built from the map.

A cell is *allowed* when it is at least ``clearance`` from every obstacle (the map's
non-traversable nodes, and the ``pos`` edges between them, so a wall sampled by nodes
0.5 m apart is a continuous line and not a row of posts, and each face node's stretch of
face, ``face_extents``, so a wall's end or a block's corner is not cut off at its last
node; and for a given path, the tops of boxes above its level), and within ``support`` of the
planning graph (its nodes and ``tra`` edges), so a shortcut never runs through space the
robot has not mapped. Both distances come from one ``scipy.ndimage.distance_transform_edt``
each, so a validity check is an array lookup (≈ 20× faster than a KD-tree query).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numpy.typing import NDArray

from topo_nav.maps import TopoMap
from topo_nav.maps import state as S
from topo_nav.planners.graph import TraversableGraph


@nb.njit(cache=True)
def _draw_segments(
    mask: NDArray[np.bool_], seg: NDArray[np.float64], ox: float, oy: float, res: float
) -> None:
    """Set the cells along each (S, 4) segment x0, y0, x1, y1 (sampled at res/2)."""
    h, w = mask.shape
    for k in range(seg.shape[0]):
        x0, y0, x1, y1 = seg[k, 0], seg[k, 1], seg[k, 2], seg[k, 3]
        n = math.ceil(math.hypot(x1 - x0, y1 - y0) / (0.5 * res)) + 1
        for i in range(n + 1):
            t = i / n
            cx = math.floor((x0 + t * (x1 - x0) - ox) / res)
            cy = math.floor((y0 + t * (y1 - y0) - oy) / res)
            if 0 <= cy < h and 0 <= cx < w:
                mask[cy, cx] = True


@nb.njit(cache=True)
def _segments_ok(
    allowed: NDArray[np.bool_], pts: NDArray[np.float64], ox: float, oy: float, res: float
) -> bool:
    """True when every cell along the (N, 2) polyline ``pts`` is allowed."""
    h, w = allowed.shape
    for k in range(pts.shape[0] - 1):
        x0, y0, x1, y1 = pts[k, 0], pts[k, 1], pts[k + 1, 0], pts[k + 1, 1]
        n = math.ceil(math.hypot(x1 - x0, y1 - y0) / (0.25 * res)) + 1
        for i in range(n + 1):
            t = i / n
            cx = math.floor((x0 + t * (x1 - x0) - ox) / res)
            cy = math.floor((y0 + t * (y1 - y0) - oy) / res)
            if not (0 <= cy < h and 0 <= cx < w) or not allowed[cy, cx]:
                return False
    return True


@nb.njit(cache=True)
def grid_distances(
    allowed: NDArray[np.bool_], src: int, dst: int
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """8-connected shortest distances (in cells; diagonal √2) from flat cell ``src`` over
    the allowed cells of the (H, W) grid, and each cell's predecessor: (H·W,) each,
    ``inf`` / -1 where unreached. The source is expanded even when blocked (the robot
    stands there); with ``dst`` >= 0 the search stops once that cell is settled, with
    -1 it fills the whole field."""
    h, w = allowed.shape
    n = h * w
    dist = np.full(n, np.inf)
    pred = np.full(n, -1, np.int64)
    done = np.zeros(n, np.bool_)
    keys = np.empty(8 * n + 1)
    vals = np.empty(8 * n + 1, np.int64)
    size = 0
    dist[src] = 0.0
    keys[0], vals[0], size = 0.0, src, 1
    diag = math.sqrt(2.0)
    while size > 0:
        # pop the minimum (binary heap)
        u = vals[0]
        size -= 1
        keys[0], vals[0] = keys[size], vals[size]
        i = 0
        while True:
            left = 2 * i + 1
            if left >= size:
                break
            c = left + 1 if left + 1 < size and keys[left + 1] < keys[left] else left
            if keys[i] <= keys[c]:
                break
            keys[i], keys[c] = keys[c], keys[i]
            vals[i], vals[c] = vals[c], vals[i]
            i = c
        if done[u]:
            continue
        done[u] = True
        if u == dst:
            break
        ur, uc = u // w, u % w
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                if dr == 0 and dc == 0:
                    continue
                vr, vc = ur + dr, uc + dc
                if vr < 0 or vr >= h or vc < 0 or vc >= w or not allowed[vr, vc]:
                    continue
                v = vr * w + vc
                nd = dist[u] + (diag if dr != 0 and dc != 0 else 1.0)
                if nd < dist[v]:
                    dist[v] = nd
                    pred[v] = u
                    j = size
                    keys[j], vals[j] = nd, v
                    size += 1
                    while j > 0:
                        p = (j - 1) >> 1
                        if keys[p] <= keys[j]:
                            break
                        keys[p], keys[j] = keys[j], keys[p]
                        vals[p], vals[j] = vals[j], vals[p]
                        j = p
    return dist, pred


@nb.njit(cache=True)
def _grid_dijkstra(allowed: NDArray[np.bool_], src: int, dst: int) -> NDArray[np.int64]:
    """Cells (flat indices) of the shortest 8-connected path src → dst over allowed
    cells (the start cell may be blocked: the robot is already there); empty if none."""
    dist, pred = grid_distances(allowed, src, dst)
    if not np.isfinite(dist[dst]):
        return np.zeros(0, np.int64)
    count = 0
    v = dst
    while v >= 0:
        count += 1
        v = pred[v]
    out = np.empty(count, np.int64)
    v = dst
    for k in range(count - 1, -1, -1):
        out[k] = v
        v = pred[v]
    return out


# a node whose normal leans at least this far from vertical (|n_xy|) is part of a face
_FACE_NXY = 0.7


def face_extents(m: TopoMap, obstacle_xy: NDArray[np.float64]) -> NDArray[np.float64]:
    """(K, 4) x0, y0, x1, y1: the stretch of face each obstacle node of ``obstacle_xy``
    (K', 2) on a vertical face stands for, the map's cell (≈ V_thv) either side of it
    along the face (square to its normal, in xy).

    Why: a learner's node is the mean of the surface points round it, and an input
    closer than V_thv to a node makes no new one, so the end of a wall or the corner of
    a block lies up to V_thv past its last node. Cut off at the nodes, the shortcut the
    smoother takes round a doorway's wall end or a corridor block's corner passed
    0.1–0.25 m from it (random layouts, doorways and corridors). Half a cell was not
    enough: replayed, a corridor block's corner lay 0.28 m past its last node
    (random-layout-change-0-15) and a partition's end 0.55 m from every node
    (random-layout-change-0-8); both crawlers hit them.
    """
    if len(obstacle_xy) == 0 or len(m) == 0:
        return np.zeros((0, 4))
    from scipy.spatial import cKDTree

    pos, nor = m.positions, m.normals
    d, i = cKDTree(pos[:, :2]).query(obstacle_xy)  # the nodes themselves (d = 0)
    n = nor[i[d < 1e-9], :2]
    xy = obstacle_xy[d < 1e-9]
    norm = np.hypot(n[:, 0], n[:, 1])
    face = norm >= _FACE_NXY
    tangent = np.stack([-n[face, 1], n[face, 0]], axis=1) / norm[face, None]
    half = m.cell_size * tangent
    return np.ascontiguousarray(np.hstack([xy[face] - half, xy[face] + half]))


def wall_segments(m: TopoMap, g: TraversableGraph) -> NDArray[np.float64]:
    """(S, 4) x0, y0, x1, y1: the walls the planner keeps clear of off the graph, the
    ``pos`` edges between obstacle nodes in the body band and each face node's
    ``face_extents``, over the whole map (for first and last miles; ``ClearanceGrid``
    draws the same inside its box)."""
    return np.ascontiguousarray(
        np.vstack([ClearanceGrid.obstacle_segments(m, g), face_extents(m, g.obstacle_xy)])
    )


def path_level(g: TraversableGraph, path_xy: NDArray[np.float64] | None) -> NDArray[np.bool_]:
    """(n,) the graph nodes of the components the node path ``path_xy`` (P, 2) runs
    through (every node without a path): the ground it can drive to, ramps included."""
    if path_xy is None or len(path_xy) == 0 or g.n_nodes == 0:
        return np.ones(g.n_nodes, np.bool_)
    _, near = g.tree().query(np.asarray(path_xy, np.float64)[:, :2])  # type: ignore[attr-defined]
    return np.isin(g.component, np.unique(g.component[np.asarray(near).reshape(-1)]))


def raised_above(
    g: TraversableGraph, own: NDArray[np.bool_], where: NDArray[np.bool_], pos: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(K, 2) xy of the map nodes ``pos`` (N, 3) more than a step and at most the body
    height above the nearest (xy) graph node of ``own & where`` (n,): for a robot on
    ``own``, the flat top of a box it cannot climb. Map nodes, not graph nodes: the
    graph leaves most of such a top out (its nodes beside a drop), yet it is no less
    an obstacle for the robot below."""
    mine = np.flatnonzero(own & where)
    if len(pos) == 0 or len(mine) == 0:
        return np.zeros((0, 2))
    from scipy.spatial import cKDTree

    _, near = cKDTree(g.pos[mine, :2]).query(pos[:, :2])
    dz = pos[:, 2] - g.pos[mine[near], 2]
    return pos[(dz > g.body.max_step_height) & (dz <= g.body.height), :2]


class ClearanceGrid:
    """Allowed-space grid over an xy box of one map revision (built per smoothing call,
    over the plan's bounding box plus a margin, so huge maps cost what the plan spans).

    Attributes:
        origin: (2,) xy of the lower-left corner of cell (0, 0) (m).
        resolution: cell edge (m); coarsened when the box would exceed ``max_cells``.
        obstacle_distance: (H, W) distance (m) from each cell to the nearest obstacle.
        support_distance: (H, W) distance (m) to the nearest graph node or edge.
        allowed: (H, W) obstacle_distance ≥ clearance and support_distance ≤ support.

    With ``path_xy`` (P, 2), the node path being smoothed, only the graph components it
    runs through support the allowed space, and the map's nodes more than a step
    above it (``raised_above``; graph or not: the flat top of a crate lower than the
    sensor, traversable but not reachable) are obstacles. *Why*: such a top has nearly
    no face nodes (random-obstacle-removal-0-3: 2 on a 3 m crate), so the grid saw
    none there, and its own graph nodes gave the shortcut support across it.
    """

    def __init__(
        self,
        m: TopoMap,
        g: TraversableGraph,
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        *,
        clearance: float,
        support: float,
        resolution: float = 0.05,
        max_cells: int = 4_000_000,
        path_xy: NDArray[np.float64] | None = None,
    ) -> None:
        from scipy.ndimage import distance_transform_edt

        lo = np.asarray(lo, np.float64)
        hi = np.asarray(hi, np.float64)
        span = np.maximum(hi - lo, resolution)
        res = max(float(resolution), math.sqrt(float(span[0] * span[1]) / max_cells))
        self.resolution = res
        self.clearance = float(clearance)
        self.support = float(support)
        self.origin = lo.copy()
        w, h = (int(v) for v in np.ceil(span / res) + 1)
        # obstacles and graph parts up to ``reach`` outside the box still matter inside
        reach = max(clearance, support) + res
        box_lo, box_hi = lo - reach, hi + reach
        obstacle = np.zeros((h, w), np.bool_)
        obst_xy = g.obstacle_xy[_inside(g.obstacle_xy, box_lo, box_hi)]
        self._mark(obstacle, obst_xy)
        seg = np.vstack([self.obstacle_segments(m, g), face_extents(m, obst_xy)])
        _draw_segments(obstacle, seg[_seg_inside(seg, box_lo, box_hi)], lo[0], lo[1], res)
        # a path's smoothing keeps to its own level: another component's nodes neither
        # support a shortcut nor, when they are a box's top above it, let one cross
        own = path_level(g, path_xy)
        gxy = g.pos[:, :2]
        near = _inside(gxy, box_lo, box_hi)
        mp = m.positions
        self._mark(obstacle, raised_above(g, own, near, mp[_inside(mp[:, :2], box_lo, box_hi)]))
        support_mask = np.zeros((h, w), np.bool_)
        if own.any():
            self._mark(support_mask, gxy[own & near])
            src = np.repeat(np.arange(g.n_nodes), np.diff(g.indptr))
            keep = own[src]
            src, dst = src[keep], g.indices[keep]
            gseg = np.hstack([gxy[src], gxy[dst]])
            gseg = np.ascontiguousarray(gseg[_seg_inside(gseg, box_lo, box_hi)])
            _draw_segments(support_mask, gseg, lo[0], lo[1], res)
        self.obstacle_distance = (
            distance_transform_edt(~obstacle) * res if obstacle.any() else np.full((h, w), np.inf)
        )
        self.support_distance = (
            distance_transform_edt(~support_mask) * res
            if support_mask.any()
            else np.full((h, w), np.inf)
        )
        self.allowed = (self.obstacle_distance >= clearance) & (self.support_distance <= support)

    @staticmethod
    def obstacle_segments(m: TopoMap, g: TraversableGraph) -> NDArray[np.float64]:
        """(S, 4) ``pos`` edges between two non-traversable nodes in the body band
        (walls, box sides; clearance-blocked floor nodes and ceilings are not obstacles)."""
        st = m.state
        pairs = S.edge_list(st, int(S.POS))
        if len(pairs) == 0:
            return np.zeros((0, 4))
        trav = (st.flags[pairs] & S.TRAVERSABLE) != 0
        sel = pairs[~trav[:, 0] & ~trav[:, 1]]
        tree = g.tree()
        if len(sel) and tree is not None:
            ends = st.pos[sel.reshape(-1)]
            _, near = tree.query(ends[:, :2])  # type: ignore[attr-defined]
            dz = (ends[:, 2] - g.pos[near, 2]).reshape(-1, 2)
            band = (dz >= -g.body.max_step_height) & (dz <= g.body.height)
            sel = sel[band[:, 0] & band[:, 1]]
        return np.ascontiguousarray(np.hstack([st.pos[sel[:, 0], :2], st.pos[sel[:, 1], :2]]))

    def _mark(self, mask: NDArray[np.bool_], xy: NDArray[np.float64]) -> None:
        c = np.floor((xy - self.origin) / self.resolution).astype(np.int64)
        h, w = mask.shape
        ok = (c[:, 0] >= 0) & (c[:, 0] < w) & (c[:, 1] >= 0) & (c[:, 1] < h)
        mask[c[ok, 1], c[ok, 0]] = True

    def with_path(self, pts: NDArray[np.float64]) -> AllowedSpace:
        """The allowed space plus the cells along the node path ``pts`` (N, 2+): the
        graph's path is trusted as found, so smoothing starts from a valid path and can
        only keep or cut it, never leave allowed space elsewhere."""
        mark = self.allowed.copy()
        seg = np.hstack([pts[:-1, :2], pts[1:, :2]]) if len(pts) > 1 else np.zeros((0, 4))
        _draw_segments(
            mark, np.ascontiguousarray(seg), self.origin[0], self.origin[1], self.resolution
        )
        self._mark(mark, pts[:, :2])
        return AllowedSpace(mark, self.origin, self.resolution)

    def space(self) -> AllowedSpace:
        return AllowedSpace(self.allowed, self.origin, self.resolution)


class AllowedSpace:
    """A boolean grid with lookups: ``is_valid(x, y)`` and ``polyline_valid(pts)``."""

    def __init__(
        self, allowed: NDArray[np.bool_], origin: NDArray[np.float64], resolution: float
    ) -> None:
        self.allowed = allowed
        self.ox = float(origin[0])
        self.oy = float(origin[1])
        self.res = float(resolution)
        self.h, self.w = allowed.shape

    def is_valid(self, x: float, y: float) -> bool:
        """True when (x, y) is allowed (outside the grid is not)."""
        r = math.floor((y - self.oy) / self.res)
        c = math.floor((x - self.ox) / self.res)
        return 0 <= r < self.h and 0 <= c < self.w and bool(self.allowed[r, c])

    def polyline_valid(self, pts: NDArray[np.float64]) -> bool:
        """True when every cell along the (N, 2+) polyline is allowed (dense check)."""
        xy = np.ascontiguousarray(pts[:, :2], dtype=np.float64)
        return bool(_segments_ok(self.allowed, xy, self.ox, self.oy, self.res))

    def grid_path(
        self, a: NDArray[np.float64], b: NDArray[np.float64], margin: float = 2.0
    ) -> NDArray[np.float64] | None:
        """(K, 2) shortest 8-connected path of allowed cell centres from a to b inside
        their bounding box plus ``margin`` (m); the exact end points replace the first and
        last centres. None when there is none."""
        lo = np.minimum(a[:2], b[:2]) - margin
        hi = np.maximum(a[:2], b[:2]) + margin
        r0 = max(0, math.floor((lo[1] - self.oy) / self.res))
        c0 = max(0, math.floor((lo[0] - self.ox) / self.res))
        r1 = min(self.h, math.floor((hi[1] - self.oy) / self.res) + 1)
        c1 = min(self.w, math.floor((hi[0] - self.ox) / self.res) + 1)
        window = np.ascontiguousarray(self.allowed[r0:r1, c0:c1])
        h, w = window.shape
        ra, ca = (
            math.floor((a[1] - self.oy) / self.res) - r0,
            math.floor((a[0] - self.ox) / self.res) - c0,
        )
        rb, cb = (
            math.floor((b[1] - self.oy) / self.res) - r0,
            math.floor((b[0] - self.ox) / self.res) - c0,
        )
        if not (0 <= ra < h and 0 <= ca < w and 0 <= rb < h and 0 <= cb < w):
            return None
        cells = _grid_dijkstra(window, ra * w + ca, rb * w + cb)
        if len(cells) == 0:
            return None
        r, c = cells // w + r0, cells % w + c0
        xy = np.stack([self.ox + (c + 0.5) * self.res, self.oy + (r + 0.5) * self.res], axis=1)
        xy[0], xy[-1] = a[:2], b[:2]
        return xy


def _inside(
    xy: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> NDArray[np.bool_]:
    return np.all((xy >= lo) & (xy <= hi), axis=1) if len(xy) else np.zeros(0, bool)


def _seg_inside(
    seg: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Segments whose bounding box meets the box [lo, hi]."""
    if len(seg) == 0:
        return np.zeros(0, bool)
    smin = np.minimum(seg[:, :2], seg[:, 2:])
    smax = np.maximum(seg[:, :2], seg[:, 2:])
    return np.all((smax >= lo) & (smin <= hi), axis=1)
