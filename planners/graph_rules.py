"""The rules that turn a map's nodes and ``tra`` edges into the planning graph: which
nodes are obstacles (not the unknown ones), which are too close to obstacles or at a
drop's edge, which edges graze them, and the proximity and ground-support links that
bridge gaps in the learned ``tra`` topology. Vectorised over scipy ``cKDTree``s; the
ground walk is compiled (``planners.support``).

``graph_structure`` applies them in order to any set of nodes: to the whole map
(``build_graph``) or to a window round the nodes a map change touched
(``graph_patch.IncrementalGraph``). Every rule looks only a bounded xy distance away,
``RuleReach``; a rule added here must say how far it looks there, and the patched graph
then follows it (``tests/planners/test_graph_patch.py`` compares it with a rebuild).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

from topo_nav.core.params.planner import PlannerParams
from topo_nav.maps import state as S
from topo_nav.planners.plan import Embodiment
from topo_nav.planners.support import PLANE_NOISE, GroundSupport, ground_support


def drop_nodes(
    pos: NDArray[np.float64],
    normals: NDArray[np.float64],
    flags: NDArray[np.uint8],
    candidate: NDArray[np.bool_],
    radius: float,
    height: float,
) -> NDArray[np.bool_]:
    """(N,) the nodes that can mark a drop below a level (``drop_blocked``): a lower
    level (traversable nodes: the floor beside a ramp) or a face (a known normal within
    60° of horizontal: the side under a platform's edge) that is not *under* a level.
    A face is under a level when candidate nodes up to ``height`` above it lie within
    ``radius`` (xy) on both sides of its vertical plane (the back of a ramp under the
    platform it climbs to; the caller passes twice the body height, as a face counts
    down to a body height below a node); an edge has the level on one side only. Undersides never
    mark a drop, and neither do blends of an underside with the posts under it (their
    normals are not faces)."""
    from scipy.spatial import cKDTree

    known = (flags & (S.UNKNOWN | S.UNDERSIDE)) == 0
    face = known & (np.abs(normals[:, 2]) < 0.5)
    out = known & ((flags & S.TRAVERSABLE) != 0)
    faces, cand = np.flatnonzero(face), np.flatnonzero(candidate)
    if len(faces) == 0 or len(cand) == 0:
        return out | face
    pairs = cKDTree(pos[faces, :2]).sparse_distance_matrix(
        cKDTree(pos[cand, :2]), radius, output_type="ndarray"
    )
    j, k = faces[pairs["i"]], cand[pairs["j"]]
    dz = pos[k, 2] - pos[j, 2]
    above = (dz >= 0.0) & (dz <= height)
    j, k = j[above], k[above]
    nxy = normals[j, :2] / np.maximum(np.linalg.norm(normals[j, :2], axis=1, keepdims=True), 1e-9)
    side = np.einsum("ij,ij->i", nxy, pos[k, :2] - pos[j, :2])
    front = np.zeros(len(pos), bool)
    back = np.zeros(len(pos), bool)
    front[j[side > 0.1]] = True
    back[j[side < -0.1]] = True
    return out | (face & ~(front & back))


def obstacle_nodes(flags: NDArray[np.uint8], candidate: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """(N,) the nodes that are obstacles: not planning candidates and not UNKNOWN. A
    node whose normal could not be estimated yet is evidence of *something* there, but
    not of an obstacle (on a few-frame map most lone floor nodes are unknown): it is
    neither planned on nor kept clear of."""
    return ~candidate & ((flags & S.UNKNOWN) == 0)


def clearance_of(params: PlannerParams, body: Embodiment) -> float:
    """Required xy distance (m) from obstacle nodes: ``params.clearance``, or half the
    robot width plus ``clearance_margin``."""
    c = params.clearance
    return body.half_width + params.clearance_margin if c is None else c


@dataclass(frozen=True)
class RuleReach:
    """How far (m, in xy) the rules of ``graph_structure`` look.

    Attributes:
        node: whether a node is in the graph depends on the nodes within this distance
            of it (the clearance; plus, with a clearance, the drop-edge radius and the
            face test of the drop markers it reads: ``drop_blocked``, ``drop_nodes``).
        edge: whether an edge is in the graph depends on its two end nodes and on the
            nodes within this distance of its segment (grazing; a ground-support link's
            walk reads the ground within the support radius and the obstacles within
            the clearance, and those obstacles' drop marks and drop edges look ``node``
            farther).
        link: the longest edge the rules add between nodes the map does not join
            (proximity and ground-support links; 0 without).
    """

    node: float
    edge: float
    link: float


def rule_reach(params: PlannerParams, body: Embodiment, cell_size: float) -> RuleReach:
    """The reach of the rules ``graph_structure`` applies with these parameters."""
    c = clearance_of(params, body)
    drop = DROP_FACE_CELLS * cell_size  # a drop marker's face test
    node = c + 0.5 * cell_size + drop if c > 0.0 else c
    edge = c
    ground = max(params.ground_link_cells, 0.0) * cell_size
    if ground > 0.0:
        edge = max(edge, params.ground_support_cells * cell_size, c + max(node, drop))
    link = max(params.link_radius_cells, 0.0) * cell_size
    return RuleReach(node=node, edge=edge, link=max(link, ground))


#: a face marks a drop unless candidates lie on both sides of it within this many cells
DROP_FACE_CELLS = 2.0

#: what a caller already knows of the ground-support walks: given candidate pairs
#: (C, 2) int64 (node indices u < v) and the node verdicts (a ``GraphStructure`` whose
#: ``pairs`` are the edges so far and ``support`` the walk's ground), (walk (C,): the
#: pairs that must be walked, verdict (C,): the answer of each pair that is not walked)
KnownLinks = Callable[
    [NDArray[np.int64], "GraphStructure"], tuple[NDArray[np.bool_], NDArray[np.bool_]]
]


@dataclass(frozen=True)
class GraphStructure:
    """What the rules decide for a set of n nodes.

    Attributes:
        deg: (n,) slope acos(n·z) (degrees).
        candidate: (n,) flagged traversable and not steeper than ``max_slope_deg``.
        obstacle: (n,) the obstacle nodes the clearance keeps away from: every
            non-candidate that is not UNKNOWN (walls, box sides, clutter, ceilings).
        drop: (n,) the nodes that can mark a drop below a level (``drop_nodes``).
        at_edge: (n,) candidates at a drop's edge (``drop_blocked``): ground to stand
            on, but kept out of the graph and clear of by the ground walk.
        keep: (n,) candidates clear of obstacles and drops: the graph's nodes.
        pairs: (E, 2) int64 edges u < v between kept nodes (indices into the n nodes).
        support: the ground-support walk over the n nodes when the ground-support links
            built one (``structure_support``), else None.
    """

    deg: NDArray[np.float64]
    candidate: NDArray[np.bool_]
    obstacle: NDArray[np.bool_]
    drop: NDArray[np.bool_]
    at_edge: NDArray[np.bool_]
    keep: NDArray[np.bool_]
    pairs: NDArray[np.int64]
    support: GroundSupport | None = None


def graph_structure(
    pos: NDArray[np.float64],
    nor: NDArray[np.float64],
    flags: NDArray[np.uint8],
    tra: NDArray[np.int64],
    params: PlannerParams,
    body: Embodiment,
    cell_size: float,
    *,
    focus: NDArray[np.bool_] | None = None,
    known_links: KnownLinks | None = None,
) -> GraphStructure:
    """Apply the rules to n nodes: ``pos`` (n, 3) m, ``nor`` (n, 3) unit normals,
    ``flags`` (n,) map flag bits, ``tra`` (T, 2) int64 the map's ``tra`` edges u < v
    among them; ``cell_size`` (m) scales ``link_radius_cells``, the drop radii and the
    ground-support radii.

    A caller that needs only some of the edges (a graph patch: those touching its dirty
    nodes) passes ``focus`` (n,): then ``pairs`` holds exactly the edges with an end in
    ``focus`` (the others are not sought); ``known_links`` answers the ground-support
    walks it already knows (``KnownLinks``), the others are walked. The node verdicts
    do not depend on either."""
    nz = np.clip(nor[:, 2], -1.0, 1.0)
    deg = np.degrees(np.arccos(nz))
    candidate = ((flags & S.TRAVERSABLE) != 0) & (deg <= params.max_slope_deg)
    obstacle = obstacle_nodes(flags, candidate)
    clearance = clearance_of(params, body)
    blocked = clearance_blocked(pos[:, :2], pos[:, 2], candidate, clearance, body, obstacle)
    drop = drop_nodes(pos, nor, flags, candidate, DROP_FACE_CELLS * cell_size, 2.0 * body.height)
    at_edge = np.zeros(len(pos), bool)
    if clearance > 0.0:  # the edge lies between a node and the lower one beyond it
        edge = clearance + 0.5 * cell_size
        at_edge = drop_blocked(pos, nor, candidate, drop, edge, body)
    keep = candidate & ~blocked & ~at_edge
    pairs = tra[keep[tra[:, 0]] & keep[tra[:, 1]]] if len(tra) else np.zeros((0, 2), np.int64)
    if focus is not None:
        pairs = pairs[focus[pairs[:, 0]] | focus[pairs[:, 1]]]
    kept = np.flatnonzero(keep)
    local = np.full(len(pos), -1, np.int64)
    local[kept] = np.arange(len(kept))
    near = None if focus is None else focus[kept]
    link = max(params.link_radius_cells, 0.0) * cell_size
    if link > 0.0 and len(kept) > 1:
        links = proximity_links(
            pos[kept], nor[kept], local[pairs], link, body.max_step_height, focus=near
        )
        pairs = np.vstack([pairs, kept[links]])
    graze = grazing_pairs(pos, pairs, pos[obstacle], clearance, body)
    pairs = pairs[~graze]
    ground = max(params.ground_link_cells, 0.0) * cell_size
    support: GroundSupport | None = None
    if ground > 0.0 and len(kept) > 1:
        support = structure_support(
            pos, nor, flags, candidate, obstacle, drop, at_edge, params, body, cell_size
        )
        # the walk keeps these clear of obstacles at their own level: no grazing test
        known = None
        if known_links is not None:
            kl = known_links
            verdicts = GraphStructure(deg, candidate, obstacle, drop, at_edge, keep, pairs, support)

            def known(cand: NDArray[np.int64]) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
                return kl(kept[cand], verdicts)

        links = ground_support_links(
            pos[kept], nor[kept], local[pairs], ground, support, focus=near, known=known
        )
        pairs = np.vstack([pairs, kept[links]])
    return GraphStructure(
        deg=deg,
        candidate=candidate,
        obstacle=obstacle,
        drop=drop,
        at_edge=at_edge,
        keep=keep,
        pairs=pairs,
        support=support,
    )


def structure_support(
    pos: NDArray[np.float64],
    nor: NDArray[np.float64],
    flags: NDArray[np.uint8],
    candidate: NDArray[np.bool_],
    obstacle: NDArray[np.bool_],
    drop: NDArray[np.bool_],
    at_edge: NDArray[np.bool_],
    params: PlannerParams,
    body: Embodiment,
    cell_size: float,
) -> GroundSupport:
    """The ground n nodes support (``planners.support``), from their rule verdicts. The
    walk stands on every candidate (those too near an obstacle are ground too) and on
    the UNKNOWN nodes (a surface is there, its slope is not known: taken level), and
    keeps clear of the obstacles (the drop markers among them down to a body height)
    and of the candidates at a drop's edge."""
    rows = np.arange(len(pos), dtype=np.int64)
    return support_over(
        support_points(pos, nor, flags, candidate, obstacle, drop, at_edge, rows),
        params,
        body,
        cell_size,
    )


SupportPoints = tuple[
    NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]
]  # ground (G, 3), its normals (G, 3), obstacles (O, 3), which obstacles are drop markers


@nb.njit(cache=True)
def support_points(
    pos: NDArray[np.float64],
    nor: NDArray[np.float64],
    flags: NDArray[np.uint8],
    candidate: NDArray[np.bool_],
    obstacle: NDArray[np.bool_],
    drop: NDArray[np.bool_],
    at_edge: NDArray[np.bool_],
    rows: NDArray[np.int64],
) -> SupportPoints:
    """What ``structure_support`` files, of the nodes ``rows`` (K,) of arrays indexed
    alike (node arrays and verdicts; a map's slots and a patch's snapshot): the ground,
    candidates then UNKNOWN nodes (normal +z), and the obstacles, obstacle nodes then
    candidates at a drop's edge, each in the order of ``rows``; one compiled pass (a
    patch files 10⁵ nodes per plan)."""
    n_g = n_o = 0
    for r in rows:
        n_g += candidate[r] + ((flags[r] & S.UNKNOWN) != 0)
        n_o += obstacle[r] + (at_edge[r] and candidate[r])
    gpos = np.empty((n_g, 3))
    gnor = np.empty((n_g, 3))
    opos = np.empty((n_o, 3))
    odrop = np.zeros(n_o, np.bool_)
    g = o = 0
    for r in rows:
        if candidate[r]:
            for d in range(3):
                gpos[g, d] = pos[r, d]
                gnor[g, d] = nor[r, d]
            g += 1
        if obstacle[r]:
            for d in range(3):
                opos[o, d] = pos[r, d]
            odrop[o] = drop[r]
            o += 1
    for r in rows:
        if (flags[r] & S.UNKNOWN) != 0:
            for d in range(3):
                gpos[g, d] = pos[r, d]
            gnor[g, 0] = gnor[g, 1] = 0.0
            gnor[g, 2] = 1.0
            g += 1
        if at_edge[r] and candidate[r]:
            for d in range(3):
                opos[o, d] = pos[r, d]
            o += 1
    return gpos, gnor, opos, odrop


def support_over(
    points: SupportPoints, params: PlannerParams, body: Embodiment, cell_size: float
) -> GroundSupport:
    """The ``GroundSupport`` of ``support_points`` with these parameters."""
    gpos, gnor, opos, odrop = points
    return ground_support(
        gpos,
        gnor,
        opos,
        radius=params.ground_support_cells * cell_size,
        body=body,
        max_slope=math.radians(params.max_slope_deg),
        clearance=clearance_of(params, body),
        drop=odrop,
    )


#: half-length class width (m) of ``grazing_pairs``' searches: most edges are shorter
#: than 2 × this, each longer class doubles it.
GRAZE_BIN = 0.25


def _band(dz: NDArray[np.float64], body: Embodiment) -> NDArray[np.bool_]:
    """Height differences (obstacle − floor) in the body band: from a step below the
    floor to the body height above it (lower is a drop, higher is overhead)."""
    return (dz >= -body.max_step_height) & (dz <= body.height)


def clearance_blocked(
    xy: NDArray[np.float64],
    z: NDArray[np.float64],
    candidate: NDArray[np.bool_],
    clearance: float,
    body: Embodiment,
    obstacle: NDArray[np.bool_] | None = None,
) -> NDArray[np.bool_]:
    """(N,) True for candidate nodes closer than ``clearance`` in xy to an obstacle node:
    an ``obstacle`` node (default: every non-candidate) in the body band, or a flat node
    more than a step above (a box top)."""
    from scipy.spatial import cKDTree

    blocked = np.zeros(len(xy), bool)
    cand = np.flatnonzero(candidate)
    if clearance <= 0.0 or len(cand) == 0:
        return blocked
    tree_c = cKDTree(xy[cand])
    obst = np.flatnonzero(~candidate if obstacle is None else obstacle)
    if len(obst):
        pairs = tree_c.sparse_distance_matrix(cKDTree(xy[obst]), clearance, output_type="ndarray")
        i, j = cand[pairs["i"]], obst[pairs["j"]]
        blocked[i[_band(z[j] - z[i], body)]] = True
    pairs = tree_c.sparse_distance_matrix(tree_c, clearance, output_type="ndarray")
    i, j = cand[pairs["i"]], cand[pairs["j"]]
    dz = z[j] - z[i]
    blocked[i[(dz > body.max_step_height) & (dz <= body.height)]] = True
    return blocked


def drop_blocked(
    pos: NDArray[np.float64],
    normals: NDArray[np.float64],
    candidate: NDArray[np.bool_],
    known: NDArray[np.bool_],
    radius: float,
    body: Embodiment,
) -> NDArray[np.bool_]:
    """(N,) True for candidate nodes closer than ``radius`` in xy to a ``known`` node
    that lies more than a step and at most a body height below their tangent plane: the
    ground ends there (the edge of a platform over the floor, the side of a ramp, seen
    as the lower level beside it or as the face under the edge); a robot whose centre
    came nearer would hang over it. The caller's ``radius`` is the clearance plus half
    a node spacing: the edge lies somewhere between a node and the lower node beyond
    it. Measured from the tangent plane, so the next node down a ramp is no drop.
    (Undersides are not ``known`` here: a deck's underside lies right under its top.)"""
    from scipy.spatial import cKDTree

    blocked = np.zeros(len(pos), bool)
    cand, low = np.flatnonzero(candidate), np.flatnonzero(known)
    if radius <= 0.0 or len(cand) == 0 or len(low) == 0:
        return blocked
    pairs = cKDTree(pos[cand, :2]).sparse_distance_matrix(
        cKDTree(pos[low, :2]), radius, output_type="ndarray"
    )
    i, j = cand[pairs["i"]], low[pairs["j"]]
    h = np.einsum("ij,ij->i", normals[i], pos[j] - pos[i])
    dz = pos[j, 2] - pos[i, 2]
    blocked[i[(h < -body.max_step_height) & (dz >= -body.height) & (i != j)]] = True
    return blocked


def csr_pairs(indptr: NDArray[np.int64], indices: NDArray[np.int32]) -> NDArray[np.int64]:
    """(E, 2) undirected edges u < v of a symmetric CSR."""
    src = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))
    one = src < indices
    return np.stack([src[one], indices[one].astype(np.int64)], axis=1)


@nb.njit(cache=True)
def csr_from_pairs(n: int, pairs: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int32]]:
    """Symmetric CSR (indptr (n+1,), sorted indices) of undirected ``pairs`` (E, 2)
    (each edge once; a counting sort by row, then each row sorted)."""
    indptr = np.zeros(n + 1, np.int64)
    for e in range(pairs.shape[0]):
        indptr[pairs[e, 0] + 1] += 1
        indptr[pairs[e, 1] + 1] += 1
    for g in range(n):
        indptr[g + 1] += indptr[g]
    fill = indptr[:-1].copy()
    indices = np.empty(indptr[n], np.int32)
    for e in range(pairs.shape[0]):
        u, v = pairs[e, 0], pairs[e, 1]
        indices[fill[u]] = v
        fill[u] += 1
        indices[fill[v]] = u
        fill[v] += 1
    for g in range(n):
        sort_segment(indices, indptr[g], indptr[g + 1])
    return indptr, indices


@nb.njit(cache=True, inline="always")
def sort_segment(a: NDArray[Any], lo: int, hi: int) -> None:
    """Sort ``a[lo:hi]`` in place: insertion sort for a short row (no view, no call),
    numpy's sort for a long one."""
    if hi - lo > 32:
        a[lo:hi].sort()
        return
    for i in range(lo + 1, hi):
        v = a[i]
        j = i - 1
        while j >= lo and a[j] > v:
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = v


def grazing_pairs(
    pos: NDArray[np.float64],
    pairs: NDArray[np.int64],
    obstacle_pos: NDArray[np.float64],
    clearance: float,
    body: Embodiment,
) -> NDArray[np.bool_]:
    """(E,) True for edges whose xy segment passes closer than ``clearance`` to an
    obstacle node in the body band of its lower end: both ends can be clear of a wall
    node while the straight line between them grazes it."""
    from scipy.spatial import cKDTree

    hit_any = np.zeros(len(pairs), bool)
    if clearance <= 0.0 or len(obstacle_pos) == 0 or len(pairs) == 0:
        return hit_any
    a, b = pos[pairs[:, 0]], pos[pairs[:, 1]]
    mid = 0.5 * (a[:, :2] + b[:, :2])
    half = 0.5 * np.hypot(*(b[:, :2] - a[:, :2]).T)
    obstacles = cKDTree(obstacle_pos[:, :2])
    # an edge grazes a point only if its midpoint lies within clearance + its half length
    # of it; one search radius for all (the longest edge's) made every obstacle point
    # pair with every edge metres around it (a shortcut or ground link is metres long,
    # most edges a few decimetres). Edges are searched in classes of half length up to
    # GRAZE_BIN · 2^k, each with its own radius: the same pairs are tested, far fewer
    # of the others.
    top = float(half.max())
    hi, lo = GRAZE_BIN, -1.0
    while lo < top:
        sel = np.flatnonzero((half > lo) & (half <= hi))
        lo, hi = hi, 2.0 * hi
        if len(sel) == 0:
            continue
        near = cKDTree(mid[sel]).sparse_distance_matrix(
            obstacles, clearance + float(half[sel].max()), output_type="ndarray"
        )
        if len(near) == 0:
            continue
        e, o = sel[near["i"]], near["j"]
        pa, q = a[e, :2], obstacle_pos[o, :2]
        ab = b[e, :2] - pa
        t = np.einsum("ij,ij->i", q - pa, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12)
        d = np.hypot(*(q - (pa + np.clip(t, 0.0, 1.0)[:, None] * ab)).T)
        dz = obstacle_pos[o, 2] - np.minimum(a[e, 2], b[e, 2])
        hit_any[np.unique(e[(d < clearance) & _band(dz, body)])] = True
    return hit_any


def proximity_links(
    pos: NDArray[np.float64],
    normals: NDArray[np.float64],
    pairs: NDArray[np.int64],
    radius: float,
    max_step: float,
    *,
    focus: NDArray[np.bool_] | None = None,
) -> NDArray[np.int64]:
    """(L, 2) extra edges u < v between graph nodes within ``radius`` (xy) that the map
    does not join, where the step |n̄·(p_v − p_u)| (n̄ the mean unit normal, the same
    test the learners use for ``tra``) is at most ``max_step`` plus, across a crease,
    L·sin(θ/2) (θ the angle between the normals: a ramp's foot or top is no step).

    Why: ATC-DT joins two nodes only when one input has both within V_thv, and ages the
    edge out when later inputs (sparse, far from the sensor) do not; the learned ``tra``
    topology then has holes where the floor is known and flat. The caller still drops
    links that graze an obstacle. With ``focus`` (N,) only the links with an end there.
    """
    cand = unjoined_pairs(pos, pairs, radius, focus)
    if len(cand) == 0:
        return cand
    nbar = normals[cand[:, 0]] + normals[cand[:, 1]]
    # across a crease of angle θ the mean plane leaves either node up to L·sin(θ/2) off
    half = 0.5 * np.linalg.norm(normals[cand[:, 0]] - normals[cand[:, 1]], axis=1)
    nbar /= np.maximum(np.linalg.norm(nbar, axis=1, keepdims=True), 1e-12)
    d = pos[cand[:, 1]] - pos[cand[:, 0]]
    step = np.abs(np.einsum("ij,ij->i", nbar, d))
    return cand[step <= max_step + np.linalg.norm(d, axis=1) * half]


def unjoined_pairs(
    pos: NDArray[np.float64],
    pairs: NDArray[np.int64],
    radius: float,
    focus: NDArray[np.bool_] | None = None,
) -> NDArray[np.int64]:
    """(C, 2) int64 pairs u < v of the nodes ``pos`` (N, 3) within ``radius`` (xy) that
    ``pairs`` (E, 2, u < v) does not hold yet; with ``focus`` (N,) only the pairs with an
    end there (sought from those nodes only: a patch's few dirty nodes in its window)."""
    from scipy.spatial import cKDTree

    tree = cKDTree(pos[:, :2])
    if focus is None:
        cand = tree.query_pairs(radius, output_type="ndarray").astype(np.int64)
    else:
        at = np.flatnonzero(focus)
        if len(at) == 0:
            return np.zeros((0, 2), np.int64)
        near = cKDTree(pos[at, :2]).sparse_distance_matrix(tree, radius, output_type="ndarray")
        i, j = at[near["i"]], near["j"].astype(np.int64)
        # a pair of two focus nodes is found from both ends: keep it once
        one = (i != j) & (~focus[j] | (i < j))
        cand = np.stack([i[one], j[one]], axis=1)
    if len(cand) == 0:
        return np.zeros((0, 2), np.int64)
    cand = np.sort(cand, axis=1)
    if len(pairs):
        n = len(pos)
        known = np.isin(cand[:, 0] * n + cand[:, 1], pairs[:, 0] * n + pairs[:, 1])
        cand = cand[~known]
    return cand


def ground_support_links(
    pos: NDArray[np.float64],
    normals: NDArray[np.float64],
    pairs: NDArray[np.int64],
    radius: float,
    support: GroundSupport,
    *,
    focus: NDArray[np.bool_] | None = None,
    known: Callable[[NDArray[np.int64]], tuple[NDArray[np.bool_], NDArray[np.bool_]]] | None = None,
) -> NDArray[np.int64]:
    """(L, 2) extra edges u < v between graph nodes within ``radius`` (xy) not joined
    yet whose straight segment the ground supports (``GroundSupport.supported``: the
    robot can drive it on mapped ground at its level, clear of obstacles) and whose
    ends lie on one surface (``support.same_surface``: each end within the max step plus
    ``PLANE_NOISE`` per metre of the other's tangent plane). A node inside a ramp and the
    floor beside it are not joined across the ramp's side, even when the floor node's
    normal, blended with the ramp's, tilts towards it; creases (a ramp's foot) are left
    to the learned edges and the proximity links.

    Why: after a few frames ATC-DT's winner/second-winner edges are far too sparse to
    plan on (1.6 ``pos`` edges a node on a real street recording), and node paths over
    them zig-zag; the ground between two nodes, not the learner's edge list, is what
    says the robot can go from one to the other.

    With ``focus`` (N,) only the links with an end there; ``known`` answers the pairs
    whose walk the caller already knows (as ``KnownLinks`` without the verdicts: given
    the candidate pairs, which to walk and the answer of the others).
    """
    if radius <= 0.0 or len(pos) < 2:
        return np.zeros((0, 2), np.int64)
    cand = unjoined_pairs(pos, pairs, radius, focus)
    if len(cand) == 0:
        return cand
    # a pair farther apart in height than the robot can climb over its length cannot be
    # supported: skip the walk
    d = pos[cand[:, 1]] - pos[cand[:, 0]]
    dxy = np.hypot(d[:, 0], d[:, 1])
    tol = support.body.max_step_height + PLANE_NOISE * np.hypot(dxy, d[:, 2])
    from_u = np.abs(np.einsum("ij,ij->i", normals[cand[:, 0]], d))
    from_v = np.abs(np.einsum("ij,ij->i", normals[cand[:, 1]], d))
    cand = cand[(from_u <= tol) & (from_v <= tol)]
    if known is None:
        return cand[support.supported_pairs(pos, cand)]
    walk, ok = known(cand)
    ok = ok.copy()
    ok[walk] = support.supported_pairs(pos, cand[walk])
    return cand[ok]
