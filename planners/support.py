"""Does the ground between two points support the robot? A compiled walk over the
planning graph's nodes, level by level (docs/algorithms/planning.md, "Ground support").

A straight xy segment a → b is *supported* when it can be driven on mapped ground at
the level it starts on: sampled every ``step`` m, each sample has a graph node within
``radius`` (xy) whose tangent plane, evaluated at the sample's xy, lies within what
the robot can climb from the previous sample (its max step height plus the rise of its
max slope over the spacing, the simulator's own continuity rule); of several such
planes the walk takes the one nearest the previous height, so under a deck it stays on
the floor and up a ramp it follows the ramp. The last sample must reach b's height the
same way. On the way, no obstacle node may lie closer than ``clearance`` (xy, exact
distance to the segment) within the robot's body band above the ground it walks on:
the body band is level-aware, a deck above the robot or the floor below a platform
is not in the way.

Used for the planning graph's ground-support links (``graph_rules.ground_support_links``)
and for the any-angle shortcut of a node path (``shortcut_path``).
"""

from __future__ import annotations

import dataclasses
import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import NDArray

from topo_nav.planners.node_index import counting_sort
from topo_nav.planners.plan import Embodiment


@dataclass(frozen=True, eq=False)
class Buckets:
    """Points (N, 3) filed in a dense grid of square xy cells of ``cell`` m over their
    bounding box: the points of cell (ix, iy) (``floor(xy / cell) - origin``) are
    ``order[starts[c]:starts[c + 1]]`` with c = ix · ny + iy."""

    pos: NDArray[np.float64]
    order: NDArray[np.int64]
    starts: NDArray[np.int64]
    origin: NDArray[np.int64]  # (2,) cell of the grid's corner
    shape: NDArray[np.int64]  # (2,) nx, ny
    cell: float

    @staticmethod
    def of(pos: NDArray[np.float64], cell: float) -> Buckets:
        pos = np.ascontiguousarray(pos, dtype=np.float64).reshape(-1, 3)
        if len(pos) == 0:
            z = np.zeros(2, np.int64)
            return Buckets(pos, np.zeros(0, np.int64), np.zeros(2, np.int64), z, z + 1, cell)
        order, starts, origin, shape = _bucket_sort(pos, float(cell))
        return Buckets(pos, order, starts, origin, shape, float(cell))


@nb.njit(cache=True)
def _bucket_sort(
    pos: NDArray[np.float64], cell: float
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """(order, starts, origin, shape) of ``Buckets.of`` for N >= 1 points: a counting
    sort by cell, stable (within a cell the points keep their order)."""
    n = pos.shape[0]
    ix = np.empty(n, np.int64)
    iy = np.empty(n, np.int64)
    for i in range(n):
        ix[i] = math.floor(pos[i, 0] / cell)
        iy[i] = math.floor(pos[i, 1] / cell)
    lo_x, lo_y, hi_x, hi_y = ix[0], iy[0], ix[0], iy[0]
    for i in range(1, n):
        lo_x, hi_x = min(lo_x, ix[i]), max(hi_x, ix[i])
        lo_y, hi_y = min(lo_y, iy[i]), max(hi_y, iy[i])
    nx, ny = hi_x - lo_x + 1, hi_y - lo_y + 1
    for i in range(n):
        ix[i] = (ix[i] - lo_x) * ny + (iy[i] - lo_y)  # the cell, in place
    order = np.empty(n, np.int64)
    starts = counting_sort(ix, nx * ny, order)
    origin = np.empty(2, np.int64)
    origin[0], origin[1] = lo_x, lo_y
    shape = np.empty(2, np.int64)
    shape[0], shape[1] = nx, ny
    return order, starts, origin, shape


@nb.njit(cache=True, inline="always")
def _cell_range(
    starts: NDArray[np.int64], origin: NDArray[np.int64], shape: NDArray[np.int64], ix: int, iy: int
) -> tuple[int, int]:
    i = ix - origin[0]
    j = iy - origin[1]
    if i < 0 or j < 0 or i >= shape[0] or j >= shape[1]:
        return 0, 0
    c = i * shape[1] + j
    return starts[c], starts[c + 1]


#: normals of a mapped floor are off by a degree or so: over a segment of length L a
#: node's tangent plane may put the far end this much (per metre) off a flat floor
PLANE_NOISE = 0.02

# the walk's scalar parameters, packed in one float64 array (``GroundSupport._args``)
P_CELL, P_RADIUS, P_STEP, P_MAX_STEP, P_MAX_SLOPE, P_CLEARANCE, P_HEIGHT, P_OCELL = range(8)

Index = tuple[
    NDArray[np.float64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]
]  # (pos, order, starts, origin, shape) of a ``Buckets``
Obstacles = tuple[
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.float64],
]  # an ``Index`` and (O,) how far below the ground each obstacle still counts (m)


@nb.njit(cache=True)
def _ground_at(
    x: float,
    y: float,
    z_prev: float,
    allow: float,
    nodes: Index,
    nor: NDArray[np.float64],
    prm: NDArray[np.float64],
) -> float:
    """Height of the ground at (x, y) after ``z_prev``: the tangent plane of the
    nearest node (xy, within the support radius) on the robot's level (its plane within
    the body height of ``z_prev``), when it is within ``allow`` of ``z_prev``; NaN when
    there is none, or when a node within the clearance stands on a surface more than
    ``allow`` and at most the body height above that ground (a box top or a ramp beside
    the way: a step up the robot would hit)."""
    pos, order, starts, origin, shape = nodes
    cell = prm[P_CELL]
    height = prm[P_HEIGHT]
    cx = int(np.floor(x / cell))
    cy = int(np.floor(y / cell))
    r2 = prm[P_RADIUS] * prm[P_RADIUS]
    c2 = prm[P_CLEARANCE] * prm[P_CLEARANCE]
    n = int(np.ceil(max(prm[P_RADIUS], prm[P_CLEARANCE]) / cell))
    best = np.nan
    best_d2 = np.inf
    raised = -np.inf  # highest plane of a node within the clearance
    for dx in range(-n, n + 1):
        for dy in range(-n, n + 1):
            lo, hi = _cell_range(starts, origin, shape, cx + dx, cy + dy)
            for e in range(lo, hi):
                q = order[e]
                ex = x - pos[q, 0]
                ey = y - pos[q, 1]
                d2 = ex * ex + ey * ey
                if (d2 > r2 and d2 > c2) or nor[q, 2] < 1e-3:
                    continue
                z = pos[q, 2] - (nor[q, 0] * ex + nor[q, 1] * ey) / nor[q, 2]
                if abs(z - z_prev) > height:  # another level
                    continue
                if d2 <= c2:
                    raised = max(raised, z)
                if d2 <= r2 and d2 < best_d2:
                    best_d2 = d2
                    best = z
    if np.isnan(best) or abs(best - z_prev) > allow or raised - best > allow:
        return np.nan
    return best


@nb.njit(cache=True)
def _any_ground(
    x: float, y: float, nodes: Index, nor: NDArray[np.float64], prm: NDArray[np.float64]
) -> bool:
    """Whether some node with a usable plane lies within the support radius of (x, y),
    at any height: without one ``_ground_at`` finds no ground there, whatever the
    previous height."""
    pos, order, starts, origin, shape = nodes
    cell = prm[P_CELL]
    cx = int(np.floor(x / cell))
    cy = int(np.floor(y / cell))
    r2 = prm[P_RADIUS] * prm[P_RADIUS]
    n = int(np.ceil(prm[P_RADIUS] / cell))
    for dx in range(-n, n + 1):
        for dy in range(-n, n + 1):
            lo, hi = _cell_range(starts, origin, shape, cx + dx, cy + dy)
            for e in range(lo, hi):
                q = order[e]
                ex = x - pos[q, 0]
                ey = y - pos[q, 1]
                if ex * ex + ey * ey <= r2 and nor[q, 2] >= 1e-3:
                    return True
    return False


#: a walk looking for gaps checks its samples for any ground at all every this many,
#: then in between (a gap fails the walk whatever the heights: found in a few looks)
GAP_STRIDE = 8
#: the string pulling looks for a gap first this far (m) either side of the point of
#: the segment nearest the last gap it found (the walks it tries fan out from one point
#: and cross the same hole: ~15 looks instead of a stride pass over the whole segment)
GAP_HINT_SPAN = 2.0


@nb.njit(cache=True)
def first_gap(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    nodes: Index,
    nor: NDArray[np.float64],
    prm: NDArray[np.float64],
    hint_x: float,
    hint_y: float,
) -> int:
    """A sample i (1..k-1, as ``walk`` spaces them) of the segment a → b with no ground
    under it at any height (``_any_ground``), or -1 when every sample has some: first
    the samples within ``GAP_HINT_SPAN`` of the point nearest (hint_x, hint_y) (NaN:
    no hint), then every ``GAP_STRIDE``-th, then those in between. Which gap is found
    depends on the order; whether there is one does not."""
    dx = b[0] - a[0]
    dy = b[1] - a[1]
    length = np.sqrt(dx * dx + dy * dy)
    k = max(1, int(np.ceil(length / prm[P_STEP])))
    if not np.isnan(hint_x) and length > 0.0:
        t = ((hint_x - a[0]) * dx + (hint_y - a[1]) * dy) / (length * length)
        mid = math.floor(min(1.0, max(0.0, t)) * k + 0.5)
        span = int(np.ceil(GAP_HINT_SPAN / prm[P_STEP]))
        for i in range(max(1, mid - span), min(k - 1, mid + span) + 1):
            t = i / k
            if not _any_ground(a[0] + t * dx, a[1] + t * dy, nodes, nor, prm):
                return i
    for first in range(GAP_STRIDE):
        for i in range(1 + first, k, GAP_STRIDE):
            t = i / k
            if not _any_ground(a[0] + t * dx, a[1] + t * dy, nodes, nor, prm):
                return i
    return -1


@nb.njit(cache=True)
def _obstacle_near(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    x: float,
    y: float,
    z: float,
    reach: float,
    obst: Obstacles,
    prm: NDArray[np.float64],
) -> bool:
    """An obstacle node within ``reach`` of (x, y), closer than the clearance to the xy
    segment a → b and in the body band over the ground z: up to the body height above,
    down to its own depth below (a step; a body height for the faces of drops)."""
    opos, oorder, ostarts, oorigin, oshape, depth = obst
    ocell = prm[P_OCELL]
    cx = int(np.floor(x / ocell))
    cy = int(np.floor(y / ocell))
    n = int(np.ceil(reach / ocell))
    r2 = reach * reach
    c2 = prm[P_CLEARANCE] * prm[P_CLEARANCE]
    abx = b[0] - a[0]
    aby = b[1] - a[1]
    ab2 = max(abx * abx + aby * aby, 1e-12)
    for dx in range(-n, n + 1):
        for dy in range(-n, n + 1):
            lo, hi = _cell_range(ostarts, oorigin, oshape, cx + dx, cy + dy)
            for e in range(lo, hi):
                o = oorder[e]
                ex = opos[o, 0] - x
                ey = opos[o, 1] - y
                if ex * ex + ey * ey > r2:
                    continue
                dz = opos[o, 2] - z
                if dz < -depth[o] or dz > prm[P_HEIGHT]:
                    continue
                t = ((opos[o, 0] - a[0]) * abx + (opos[o, 1] - a[1]) * aby) / ab2
                t = min(1.0, max(0.0, t))
                px = a[0] + t * abx - opos[o, 0]
                py = a[1] + t * aby - opos[o, 1]
                if px * px + py * py < c2:
                    return True
    return False


@nb.njit(cache=True)
def walk(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    nodes: Index,
    nor: NDArray[np.float64],
    obst: Obstacles,
    prm: NDArray[np.float64],
    gaps: bool = False,
) -> bool:
    """Whether the segment a → b ((3,) m each) is supported (see the module doc). With
    ``gaps`` it first looks for a sample with no ground at all (the same answer, found
    sooner when the segment crosses a gap; ~40 % more work when it does not)."""
    dx = b[0] - a[0]
    dy = b[1] - a[1]
    length = np.sqrt(dx * dx + dy * dy)
    k = max(1, int(np.ceil(length / prm[P_STEP])))
    ds = length / k
    allow = prm[P_MAX_STEP] + ds * np.tan(prm[P_MAX_SLOPE])
    clearance = prm[P_CLEARANCE]
    reach = np.sqrt(clearance * clearance + 0.25 * ds * ds)
    check_obstacles = clearance > 0.0 and obst[1].shape[0] > 0
    # a sample with no ground under it in xy fails the walk at any height: with
    # ``gaps``, look for such a gap first, spread along the segment, before the walk
    # proper (which must go in order, each sample's ground taken near the previous one)
    if gaps and first_gap(a, b, nodes, nor, prm, np.nan, np.nan) >= 0:
        return False
    z = a[2]
    for i in range(1, k):
        t = i / k
        x = a[0] + t * dx
        y = a[1] + t * dy
        z = _ground_at(x, y, z, allow, nodes, nor, prm)
        if np.isnan(z):  # no ground the robot can reach
            return False
        if check_obstacles and _obstacle_near(a, b, x, y, z, reach, obst, prm):
            return False
    if abs(b[2] - z) > allow:
        return False
    if check_obstacles:
        if _obstacle_near(a, b, a[0], a[1], a[2], reach, obst, prm):
            return False
        if _obstacle_near(a, b, b[0], b[1], b[2], reach, obst, prm):
            return False
    return True


@nb.njit(cache=True)
def walk_pairs(
    pts: NDArray[np.float64],
    pairs: NDArray[np.int64],
    nodes: Index,
    nor: NDArray[np.float64],
    obst: Obstacles,
    prm: NDArray[np.float64],
) -> NDArray[np.bool_]:
    """(E,) ``walk`` of every pair of rows of ``pts`` (E, 2)."""
    out = np.zeros(pairs.shape[0], np.bool_)
    for e in range(pairs.shape[0]):
        out[e] = walk(pts[pairs[e, 0]], pts[pairs[e, 1]], nodes, nor, obst, prm)
    return out


@nb.njit(cache=True, inline="always")
def same_surface(
    a: NDArray[np.float64],
    na: NDArray[np.float64],
    b: NDArray[np.float64],
    nb_: NDArray[np.float64],
    max_step: float,
) -> bool:
    """Each of a, b ((3,) m, unit normals na, nb_) within ``max_step`` plus
    ``PLANE_NOISE`` per metre of the other's tangent plane: one surface, no crease or
    side between them."""
    dx = b[0] - a[0]
    dy = b[1] - a[1]
    dz = b[2] - a[2]
    tol = max_step + PLANE_NOISE * np.sqrt(dx * dx + dy * dy + dz * dz)
    ha = abs(na[0] * dx + na[1] * dy + na[2] * dz)
    hb = abs(nb_[0] * dx + nb_[1] * dy + nb_[2] * dz)
    return ha <= tol and hb <= tol


@nb.njit(cache=True)
def _pull(
    pts: NDArray[np.float64],
    pnor: NDArray[np.float64],
    fixed: int,
    nodes: Index,
    nor: NDArray[np.float64],
    obst: Obstacles,
    prm: NDArray[np.float64],
) -> NDArray[np.int64]:
    """Indices of the string-pulled polyline through ``pts`` (K, 3) with normals
    ``pnor`` (K, 3): from each kept point the farthest later point on the same surface
    (``same_surface``) it walks to straight; the first ``fixed`` points are kept as they
    are (a first mile over unseen ground)."""
    n = pts.shape[0]
    keep = np.empty(n, np.int64)
    m = min(max(fixed, 1), n)  # the first point is always kept
    for i in range(m):
        keep[i] = i
    i = m - 1
    hint_x = hint_y = np.nan  # where the last gap was found
    while i < n - 1:
        nxt = i + 1
        for j in range(n - 1, i + 1, -1):
            if not same_surface(pts[i], pnor[i], pts[j], pnor[j], prm[P_MAX_STEP]):
                continue
            # after the first try from i fails, the others likely cross the same gap:
            # look for gaps first, near the last one found (the answers are the same)
            if j < n - 1:
                gap = first_gap(pts[i], pts[j], nodes, nor, prm, hint_x, hint_y)
                if gap >= 0:
                    dx = pts[j, 0] - pts[i, 0]
                    dy = pts[j, 1] - pts[i, 1]
                    k = max(1, int(np.ceil(np.sqrt(dx * dx + dy * dy) / prm[P_STEP])))
                    hint_x = pts[i, 0] + gap / k * dx
                    hint_y = pts[i, 1] + gap / k * dy
                    continue
            if walk(pts[i], pts[j], nodes, nor, obst, prm):
                nxt = j
                break
        keep[m] = nxt
        m += 1
        i = nxt
    return keep[:m]


@dataclass(frozen=True, eq=False)
class GroundSupport:
    """The walk's indices over one planning graph: its nodes and its obstacle nodes.

    Attributes:
        nodes: graph nodes in cells of ``radius``; normals (N, 3) beside them.
        obstacles: obstacle nodes in cells of the clearance; depth (O,) how far below
            the ground each still counts (m: a step, or a body height for drop faces).
            The walk reads only the points filed (``order``): a file kept across graph
            patches (``support_file``) also holds points it has dropped.
        radius: support radius (m); step: sample spacing (m).
        body: the embodiment (step height, body height); max_slope: rad; clearance: m.
    """

    nodes: Buckets
    normals: NDArray[np.float64]
    obstacles: Buckets
    depth: NDArray[np.float64]
    radius: float
    step: float
    body: Embodiment
    max_slope: float
    clearance: float

    def _args(self) -> tuple[Index, NDArray[np.float64], Obstacles, NDArray[np.float64]]:
        n, o = self.nodes, self.obstacles
        prm = np.array(
            [
                n.cell,
                self.radius,
                self.step,
                self.body.max_step_height,
                self.max_slope,
                self.clearance,
                self.body.height,
                o.cell,
            ]
        )
        return (
            (n.pos, n.order, n.starts, n.origin, n.shape),
            self.normals,
            (o.pos, o.order, o.starts, o.origin, o.shape, self.depth),
            prm,
        )

    @staticmethod
    def over(
        *,
        nodes: Buckets,
        normals: NDArray[np.float64],
        obstacles: Buckets,
        depth: NDArray[np.float64],
        radius: float,
        body: Embodiment,
        max_slope: float,
        clearance: float,
    ) -> GroundSupport:
        """The support of filed ground ``nodes`` (normals (N, 3) by point index) and
        ``obstacles`` (depth (O,) by point index); samples every ``radius / 2``."""
        return GroundSupport(
            nodes=nodes,
            normals=np.ascontiguousarray(normals, dtype=np.float64).reshape(-1, 3),
            obstacles=obstacles,
            depth=np.ascontiguousarray(depth, dtype=np.float64),
            radius=float(radius),
            step=0.5 * float(radius),
            body=body,
            max_slope=float(max_slope),
            clearance=float(clearance),
        )

    def with_obstacles(self, points: NDArray[np.float64]) -> GroundSupport:
        """The same ground with (P, 3) more obstacle ``points`` (counted a step below
        the ground, as small obstacles on it)."""
        pts = np.asarray(points, np.float64).reshape(-1, 3)
        filed = self.obstacles.order  # the points filed (a kept file holds dropped ones too)
        extra = np.vstack([self.obstacles.pos[filed], pts])
        depth = np.concatenate([self.depth[filed], np.full(len(pts), self.body.max_step_height)])
        return dataclasses.replace(
            self, obstacles=Buckets.of(extra, self.obstacles.cell), depth=depth
        )

    def supported(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
        """Whether the segment a → b ((3,) m) is supported (module doc)."""
        return bool(walk(np.asarray(a, np.float64), np.asarray(b, np.float64), *self._args()))

    def supported_pairs(
        self, pts: NDArray[np.float64], pairs: NDArray[np.int64]
    ) -> NDArray[np.bool_]:
        """(E,) ``supported`` for each pair of rows (E, 2) of ``pts`` (P, 3)."""
        if len(pairs) == 0:
            return np.zeros(0, bool)
        p = np.ascontiguousarray(pts, dtype=np.float64)
        return np.asarray(walk_pairs(p, np.ascontiguousarray(pairs, np.int64), *self._args()))

    def shortcut(
        self, pts: NDArray[np.float64], normals: NDArray[np.float64], fixed: int = 0
    ) -> NDArray[np.float64]:
        """(Q, 3) the polyline ``pts`` (K, 3) with unit ``normals`` (K, 3) string-pulled
        over supported ground, one surface at a time: a subsequence of it with the same
        end points, never longer; the first ``fixed`` points are kept as they are."""
        p = np.ascontiguousarray(pts, dtype=np.float64)
        if len(p) < 3:
            return p.copy()
        pn = np.ascontiguousarray(normals, dtype=np.float64).reshape(-1, 3)
        return p[_pull(p, pn, int(fixed), *self._args())]


def ground_support(
    pos: NDArray[np.float64],
    normals: NDArray[np.float64],
    obstacle_pos: NDArray[np.float64],
    *,
    radius: float,
    body: Embodiment,
    max_slope: float,
    clearance: float,
    drop: NDArray[np.bool_] | None = None,
) -> GroundSupport:
    """A ``GroundSupport`` over graph nodes ``pos`` (N, 3) with unit ``normals`` and
    obstacle nodes ``obstacle_pos`` (O, 3), of which ``drop`` (O,) also bound the level
    above them (they count down to a body height below the ground; default none);
    samples every ``radius / 2``."""
    n_obst = len(obstacle_pos)
    deep = np.zeros(n_obst, bool) if drop is None else np.asarray(drop, bool)
    depth = np.where(deep, body.height, body.max_step_height).astype(np.float64)
    return GroundSupport.over(
        nodes=Buckets.of(pos, radius),
        normals=normals,
        obstacles=Buckets.of(obstacle_pos, max(clearance, radius)),
        depth=depth,
        radius=radius,
        body=body,
        max_slope=max_slope,
        clearance=clearance,
    )


_CACHE: weakref.WeakKeyDictionary[object, GroundSupport] = weakref.WeakKeyDictionary()
_BUILDERS: weakref.WeakKeyDictionary[object, Callable[[], GroundSupport]] = (
    weakref.WeakKeyDictionary()
)


def register_support(graph: object, build: Callable[[], GroundSupport]) -> None:
    """How to build the ``GroundSupport`` of ``graph`` (a ``TraversableGraph``) when it
    is first asked for (``support_of``); kept as long as the graph lives."""
    _BUILDERS[graph] = build


def share_support(graph: object, like: object) -> None:
    """``graph`` supports the same ground as ``like`` (a copy of it with new metadata)."""
    if like in _CACHE:
        _CACHE[graph] = _CACHE[like]
    elif like in _BUILDERS:
        _BUILDERS[graph] = _BUILDERS[like]


def support_of(graph: object, fallback: Callable[[], GroundSupport]) -> GroundSupport:
    """The ``GroundSupport`` of ``graph``, built once: by its registered builder, else by
    ``fallback``."""
    got = _CACHE.get(graph)
    if got is None:
        got = _BUILDERS.pop(graph, fallback)()
        _CACHE[graph] = got
    return got
