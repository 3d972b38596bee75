"""Surface geometry of topological-map nodes: normals, slope, traversability, topologies.

Compiled kernels over ``topo_nav.maps.state.MapState`` shared by ATC-DT (global map) and
GNG-DT (local layer). Each kernel works on a set of *slots* (int64 array) and leaves the
rest of the map alone, so a learner refreshes only what one frame changed:

    r1 = with_neighbours(st, touched)            # normals depend on the 1-ring
    estimate_normals(st, r1, min_points, cos_nor); classify_traversable(st, r1, max_slope)
    update_topology_edges(st, r1, cos_nor, max_step)
    update_contour(st, with_neighbours(st, r1), gap)  # contour depends on the ring's tra edges

``refresh_geometry`` does exactly that (ATC-DT); GNG-DT calls ``update_normals`` (the
graph estimate alone) and the same classification. Every kernel stamps a slot whose
normal, flags or edge bits it changes with the current map revision (``st.rev``), so
``TopoMap.changes_since`` sees geometry changes too.
Definitions (see ``docs/algorithms/atc_dt.md`` §3):

* normal: smallest-eigenvalue eigenvector of the covariance of the node and its ``pos``
  neighbours (PCA), oriented to +z, unit length. With fewer than two neighbours, or
  neighbours on one line with the node, the graph does not determine the plane; ATC-DT
  then takes the PCA of the node's own inputs (``st.evidence``, kept as it learns) when
  there are at least ``min_points`` of them spread over a surface, and otherwise marks
  the node UNKNOWN (it keeps its previous normal, made perpendicular to the line when
  there is one, for display only).
* side: the mean unit direction from a node's inputs towards the sensor that saw them
  (``st.evidence``), dotted with its normal: > 0 learned from above its surface, < 0
  from below (UNDERSIDE: a ceiling, a deck's underside). Judged with the normal of
  today, from the views of all its inputs, not from the sensor of the frame that
  happens to refresh it.
* slope: acos(n·z) (n is +z oriented), radians; traversable iff slope <= max slope, the
  normal is known and the node is not an underside.
* step between nodes i and j: |n̄·(p_j − p_i)| with n̄ = (n_i + n_j)/‖n_i + n_j‖, the
  height of one node over the mean tangent plane of the pair (m). Zero along a plane or
  a ramp, the box height between a box top and the floor.
* contour: traversable node whose ``tra`` neighbours, as xy directions sorted by angle,
  leave a gap >= gap_rad (fewer than two ``tra`` neighbours: the gap is 2π).
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from topo_nav.maps import state as S

# Below this ratio of middle to largest covariance eigenvalue the points are taken to
# lie on a line (the plane through them is undetermined).
_COLLINEAR_RATIO = 1e-6
# An input decides a side only when the sensor is this far (m) above (below) both the
# point and the node's plane through it: a surface at the sensor's own height is seen
# edge-on, where noise decides the side.
UNDERSIDE_MARGIN = 0.05
#: a node's input statistics weigh at most this many inputs; older ones fade as 1/W
EVIDENCE_WINDOW = 200.0
# the PCA of a node's own inputs gives its normal only when the middle eigenvalue is at
# least POINT_MIN_SPREAD of the largest (not one scan ring: a line leaves the plane
# undetermined) and the smallest at most POINT_MAX_THICKNESS of the middle (a surface,
# not a volume such as foliage)
POINT_MIN_SPREAD = 0.05
POINT_MAX_THICKNESS = 0.25
# a node with this many planar inputs of its own overrules a graph normal that differs
# from theirs by more than the nor angle (its neighbours straddle two surfaces)
BLEND_MIN_POINTS = 20.0
# a ``pos`` neighbour more than RIM_MIN_DROP (m) below a node seen from above (above
# one seen from below) and steeper than the nor angle from it is not on its level: a
# platform's side face under its rim, a thin deck's other surface. The graph PCA leaves
# it out when the rest span a level surface (``_rim_normal``); a node on a ramp that
# loses its downhill neighbours this way keeps the ramp's plane from the others
RIM_MIN_DROP = 0.05
RIM_MIN_SPREAD = 0.15
# a flat node is SIDED once it has this many inputs and its side (mean view direction ·
# normal) is at least SIDE_DECIDED in magnitude (≈ sin 1°: a deck's underside seen from
# the floor 5 m away, 0.2 m above the sensor, is decided)
SIDE_MIN_INPUTS = 5.0
SIDE_DECIDED = 0.02
# Step 2 (sided winners, with the opt-in ``atc_dt.plane_gate``; off by default, see
# docs/algorithms/levels.md §3): a SIDED node does not win an input more than
# (V_thv / 2) · sin θ_nor *behind* its surface (below a top seen from above, above an
# underside seen from below). The nodes of one surface stand about V_thv apart, so the
# inputs a node should learn lie within about V_thv / 2 of it (beyond, the next node of
# the surface is as near); on a surface through it tilted by at most θ_nor (the angle
# under which the learner takes two normals for one surface: the ``nor`` edge) they lie
# within that distance of its plane. An input farther behind it belongs to another
# surface: the face under a platform's rim seen edge-on from beside it, where the views
# decide no side and the rim node, the nearest node, would learn the face (issue 17,
# bridge). In front of the surface the paper's rule stands: what rises from a floor
# (a wall's foot, a box) is still learned by the floor nodes beside it, which the
# planner's obstacle and clearance rules count on
PLANE_GATE_REACH = 0.5


def plane_gate(vigilance: float, cos_nor: float) -> float:
    """The largest distance (m) behind a SIDED node's plane, along its normal, of an input
    the node may still win: ``PLANE_GATE_REACH`` · ``vigilance`` · sin θ_nor (0.086 m at
    V_thv 0.5 m, θ_nor 20°)."""
    return PLANE_GATE_REACH * vigilance * float(np.sqrt(max(0.0, 1.0 - cos_nor * cos_nor)))


# below this side (≈ sin 1°) a node is an underside: a surface seen edge-on, at the
# sensor's own height, has views on both sides of its plane and a side near 0
EDGE_ON = 0.02


@nb.njit(cache=True)
def _orient_up(n: NDArray[np.float64]) -> None:
    """Scale ``n`` (3,) to unit length and flip it to the +z hemisphere (in place)."""
    norm = np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
    if not norm > 1e-12:  # also catches NaN
        n[0] = 0.0
        n[1] = 0.0
        n[2] = 1.0
        return
    sign = 1.0
    if n[2] < 0.0 or (n[2] == 0.0 and (n[1] < 0.0 or (n[1] == 0.0 and n[0] < 0.0))):
        sign = -1.0
    for i in range(3):
        n[i] = sign * n[i] / norm


@nb.njit(cache=True)
def _perpendicular_to_line(prev: NDArray[np.float64], d: NDArray[np.float64]) -> None:
    """Write into ``prev`` the part of it perpendicular to unit direction ``d`` (3,)."""
    dot = prev[0] * d[0] + prev[1] * d[1] + prev[2] * d[2]
    for i in range(3):
        prev[i] -= dot * d[i]
    if prev[0] * prev[0] + prev[1] * prev[1] + prev[2] * prev[2] < 1e-12:
        # the old normal lay along the line: fall back to z (or x for a vertical line)
        if abs(d[2]) < 0.9:
            prev[0], prev[1], prev[2] = -d[2] * d[0], -d[2] * d[1], 1.0 - d[2] * d[2]
        else:
            prev[0], prev[1], prev[2] = 1.0 - d[0] * d[0], -d[0] * d[1], -d[0] * d[2]


@nb.njit(cache=True)
def _eig_of_points(
    pts: NDArray[np.float64], n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Ascending eigenvalues (3,) and eigenvectors (3, 3, columns) of the covariance of
    the first ``n`` rows of ``pts`` (m)."""
    mean = np.zeros(3)
    for i in range(n):
        mean += pts[i]
    mean /= n
    cov = np.zeros((3, 3))
    for i in range(n):
        dx = pts[i] - mean
        for a in range(3):
            for b in range(3):
                cov[a, b] += dx[a] * dx[b]
    cov /= n
    return np.linalg.eigh(cov)


@nb.njit(cache=True)
def _pca_normal(st: S.MapState, s: int, out: NDArray[np.float64]) -> bool:
    """Normal of slot ``s`` from itself and its ``pos`` neighbours, into ``out`` (3,);
    True when the neighbours determine the plane (at least two, not on one line)."""
    kmax = st.nbr.shape[1]
    pts = np.empty((kmax + 1, 3))
    pts[0] = st.pos[s]
    n = 1
    for k in range(kmax):
        j = st.nbr[s, k]
        if j >= 0 and (st.emask[s, k] & S.POS) != 0:
            pts[n] = st.pos[j]
            n += 1
    out[:] = st.nor[s]
    if n == 1:
        _orient_up(out)
        return False
    if n == 2:
        d = pts[1] - pts[0]
        dn = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        if dn > 1e-12:
            _perpendicular_to_line(out, d / dn)
        _orient_up(out)
        return False
    w, v = _eig_of_points(pts, n)
    if w[1] <= _COLLINEAR_RATIO * w[2]:
        _perpendicular_to_line(out, v[:, 2].copy())
        _orient_up(out)
        return False
    out[:] = v[:, 0]
    _orient_up(out)
    return True


@nb.njit(cache=True)
def _rim_normal(st: S.MapState, s: int, cos_nor: float, out: NDArray[np.float64]) -> bool:
    """Normal of slot ``s`` from itself and its ``pos`` neighbours *on its level*, into
    ``out`` (3,). The level is the side its own inputs were seen from in height (mean
    view z at least ``SIDE_DECIDED`` above or below, ``SIDE_MIN_INPUTS`` inputs): seen
    from above, the neighbours more than ``RIM_MIN_DROP`` below it and steeper than the
    nor angle down (the face under a rim, the underside under a thin deck's top) are
    left out; seen from below, those as far above it (the top over a deck's
    underside). True (``out`` written) only when some were left out, at least two
    remain, they spread over a surface (middle eigenvalue >= ``RIM_MIN_SPREAD`` of the
    largest: not a row of nodes along a wall's top), its normal is within the nor angle
    of level (|n_z| >= ``cos_nor``) and the inputs are on that side of it too (view ·
    normal at least ``SIDE_DECIDED`` in the same direction). Any other node (a wall,
    whose other neighbours span the wall; a node with no other level beside it) keeps
    the plain graph PCA."""
    ev = st.evidence
    vw = S.EV_VIEW
    if ev[s, S.EV_N] < SIDE_MIN_INPUTS or abs(ev[s, vw + 2]) < SIDE_DECIDED:
        return False
    sign = 1.0 if ev[s, vw + 2] > 0.0 else -1.0
    steep = np.sqrt(max(1.0 - cos_nor * cos_nor, 0.0)) / cos_nor  # tan of the nor angle
    kmax = st.nbr.shape[1]
    pts = np.empty((kmax + 1, 3))
    pts[0] = st.pos[s]
    n = 1
    dropped = 0
    for k in range(kmax):
        j = st.nbr[s, k]
        if j < 0 or (st.emask[s, k] & S.POS) == 0:
            continue
        dx = st.pos[j, 0] - st.pos[s, 0]
        dy = st.pos[j, 1] - st.pos[s, 1]
        off = sign * (st.pos[s, 2] - st.pos[j, 2])  # how far it lies beyond the seen side
        if off > RIM_MIN_DROP and off > steep * np.sqrt(dx * dx + dy * dy):
            dropped += 1
            continue
        pts[n] = st.pos[j]
        n += 1
    if dropped == 0 or n < 3:
        return False
    w, v = _eig_of_points(pts, n)
    if not w[2] > 0.0 or w[1] < RIM_MIN_SPREAD * w[2]:
        return False
    nrm = v[:, 0].copy()
    _orient_up(nrm)
    if nrm[2] < cos_nor:
        return False
    side = ev[s, vw] * nrm[0] + ev[s, vw + 1] * nrm[1] + ev[s, vw + 2] * nrm[2]
    if sign * side < SIDE_DECIDED:
        return False
    out[:] = nrm
    return True


@nb.njit(cache=True)
def _point_normal(
    ev: NDArray[np.float64], s: int, min_points: float, out: NDArray[np.float64]
) -> bool:
    """Normal of slot ``s`` from the PCA of its own inputs (``st.evidence`` row), into
    ``out`` (3,); False (``out`` untouched) with fewer than ``min_points`` inputs or
    inputs that do not spread over a surface (see ``POINT_MIN_SPREAD``)."""
    if ev[s, S.EV_N] < min_points:
        return False
    c = S.EV_COV
    cov = np.empty((3, 3))
    cov[0, 0] = ev[s, c]
    cov[0, 1] = cov[1, 0] = ev[s, c + 1]
    cov[0, 2] = cov[2, 0] = ev[s, c + 2]
    cov[1, 1] = ev[s, c + 3]
    cov[1, 2] = cov[2, 1] = ev[s, c + 4]
    cov[2, 2] = ev[s, c + 5]
    w, v = np.linalg.eigh(cov)
    if not w[2] > 0.0 or w[1] < POINT_MIN_SPREAD * w[2] or w[0] > POINT_MAX_THICKNESS * w[1]:
        return False
    out[:] = v[:, 0]
    _orient_up(out)
    return True


@nb.njit(cache=True)
def update_normals(st: S.MapState, slots: NDArray[np.int64]) -> None:
    """Graph PCA normal of every live slot in ``slots`` (in place in ``st.nor``), as
    GNG-DT uses it: a node the graph does not determine keeps its previous normal (made
    perpendicular to its line) and is not marked UNKNOWN. A slot whose normal changes is
    stamped with the current map revision."""
    out = np.empty(3)
    rev = st.ctr[S.C_REV]
    for i in range(slots.shape[0]):
        s = slots[i]
        if (st.flags[s] & S.ALIVE) == 0:
            continue
        _pca_normal(st, s, out)
        if out[0] != st.nor[s, 0] or out[1] != st.nor[s, 1] or out[2] != st.nor[s, 2]:
            st.nor[s] = out
            st.rev[s] = rev


@nb.njit(cache=True)
def estimate_normals(
    st: S.MapState, slots: NDArray[np.int64], min_points: float, cos_nor: float
) -> None:
    """ATC-DT's normals of the live ``slots``: the graph PCA where the ``pos``
    neighbours determine the plane, else the PCA of the node's own inputs (at least
    ``min_points``), else UNKNOWN (see the module doc). Where both exist and differ by
    more than the ``nor`` angle (|n_g·n_p| <= ``cos_nor``) while the node has at least
    ``BLEND_MIN_POINTS`` planar inputs, the neighbours straddle two surfaces (a node on
    a platform's rim joined to the face below it) and the node's own inputs win. Before
    that, a node with a face below it takes the graph PCA of its neighbours on its level
    when they span a level surface (``_rim_normal``): its own inputs straddle the edge
    too (no plane, or a tilted one). Changed slots are stamped."""
    out = np.empty(3)
    own = np.empty(3)
    rim = np.empty(3)
    rev = st.ctr[S.C_REV]
    clear = np.uint8(~S.UNKNOWN & 0xFF)
    for i in range(slots.shape[0]):
        s = slots[i]
        if (st.flags[s] & S.ALIVE) == 0:
            continue
        old = st.flags[s]
        if _pca_normal(st, s, out):
            st.flags[s] &= clear
            if _rim_normal(st, s, cos_nor, rim):
                out[:] = rim  # its level decides (its own inputs blend the edge too)
            elif _point_normal(st.evidence, s, BLEND_MIN_POINTS, own):
                dot = out[0] * own[0] + out[1] * own[1] + out[2] * own[2]
                if abs(dot) <= cos_nor:
                    out[:] = own
        elif _point_normal(st.evidence, s, min_points, out):
            st.flags[s] &= clear
        else:
            st.flags[s] |= S.UNKNOWN
        if out[0] != st.nor[s, 0] or out[1] != st.nor[s, 1] or out[2] != st.nor[s, 2]:
            st.nor[s] = out
            st.rev[s] = rev
        if st.flags[s] != old:
            st.rev[s] = rev


@nb.njit(cache=True, inline="always")
def sensor_side(
    ox: float,
    oy: float,
    oz: float,
    px: float,
    py: float,
    pz: float,
    n0: float,
    n1: float,
    n2: float,
    margin: float,
) -> int:
    """From which side a sensor at o sees the surface through p with (+z-oriented) unit
    normal n, for one input: +1 above (o more than ``margin`` above p *and* in front of
    the plane), -1 below (both behind), 0 undecided (edge-on, or the two tests disagree:
    a ramp rising above the sensor is seen from above its plane; a far floor whose
    normal is a little off can put the sensor behind its plane)."""
    height = oz - pz
    plane = (ox - px) * n0 + (oy - py) * n1 + (oz - pz) * n2
    if height > margin and plane > margin:
        return 1
    if height < -margin and plane < -margin:
        return -1
    return 0


@nb.njit(cache=True, inline="always")
def add_evidence(
    ev: NDArray[np.float64],
    s: int,
    x: float,
    y: float,
    z: float,
    ox: float,
    oy: float,
    oz: float,
) -> None:
    """Fold input (x, y, z) seen from the sensor at (ox, oy, oz) (m; NaN: unknown) into
    row ``s`` of ``st.evidence``: running mean and covariance of the inputs and mean
    unit direction towards the sensor (weight 1/n, n capped at ``EVIDENCE_WINDOW``)."""
    n = min(ev[s, S.EV_N] + 1.0, EVIDENCE_WINDOW)
    w = 1.0 / n
    m = S.EV_MEAN
    d0 = x - ev[s, m]
    d1 = y - ev[s, m + 1]
    d2 = z - ev[s, m + 2]
    ev[s, m] += w * d0
    ev[s, m + 1] += w * d1
    ev[s, m + 2] += w * d2
    keep = 1.0 - w
    c = S.EV_COV
    ev[s, c] = keep * (ev[s, c] + w * d0 * d0)
    ev[s, c + 1] = keep * (ev[s, c + 1] + w * d0 * d1)
    ev[s, c + 2] = keep * (ev[s, c + 2] + w * d0 * d2)
    ev[s, c + 3] = keep * (ev[s, c + 3] + w * d1 * d1)
    ev[s, c + 4] = keep * (ev[s, c + 4] + w * d1 * d2)
    ev[s, c + 5] = keep * (ev[s, c + 5] + w * d2 * d2)
    ev[s, S.EV_N] = n
    ux = ox - x
    uy = oy - y
    uz = oz - z
    r = np.sqrt(ux * ux + uy * uy + uz * uz)
    if not r > 1e-9:  # no sensor (NaN) or the input at the sensor: no direction
        ux = uy = uz = 0.0
        r = 1.0
    v = S.EV_VIEW
    ev[s, v] += w * (ux / r - ev[s, v])
    ev[s, v + 1] += w * (uy / r - ev[s, v + 1])
    ev[s, v + 2] += w * (uz / r - ev[s, v + 2])


@nb.njit(cache=True, inline="always")
def node_side(st: S.MapState, s: int) -> float:
    """The node's mean view direction · its normal: > 0 learned from above, < 0 from
    below, 0 without inputs."""
    v = S.EV_VIEW
    return (
        st.evidence[s, v] * st.nor[s, 0]
        + st.evidence[s, v + 1] * st.nor[s, 1]
        + st.evidence[s, v + 2] * st.nor[s, 2]
    )


@nb.njit(cache=True)
def classify_traversable(st: S.MapState, slots: NDArray[np.int64], max_slope_rad: float) -> None:
    """UNDERSIDE, SIDED and TRAVERSABLE of the live ``slots``.

    UNDERSIDE: flat and ``node_side`` < -``EDGE_ON`` (learned from below). SIDED: flat,
    known, at least ``SIDE_MIN_INPUTS`` inputs, |``node_side``| >= ``SIDE_DECIDED``.
    TRAVERSABLE: slope
    acos(n·z) <= ``max_slope_rad``, normal known (not UNKNOWN), not an underside. A map
    without input statistics (GNG-DT) reduces to the slope test.
    """
    cos_max = np.cos(max_slope_rad)
    bits = np.uint8(S.TRAVERSABLE | S.UNDERSIDE | S.SIDED)
    clear = np.uint8(~bits & 0xFF)
    rev = st.ctr[S.C_REV]
    for i in range(slots.shape[0]):
        s = slots[i]
        if (st.flags[s] & S.ALIVE) == 0:
            continue
        old = st.flags[s]
        new = old & clear
        known = (old & S.UNKNOWN) == 0
        flat = abs(st.nor[s, 2]) >= cos_max
        side = node_side(st, s)
        if flat and side < -EDGE_ON:  # a wall has two sides, neither an underside
            new |= S.UNDERSIDE
        if (
            flat
            and known
            and st.evidence[s, S.EV_N] >= SIDE_MIN_INPUTS
            and abs(side) >= SIDE_DECIDED
        ):
            new |= S.SIDED
        if flat and known and (new & S.UNDERSIDE) == 0:
            new |= S.TRAVERSABLE
        if new != old:
            st.flags[s] = new
            st.rev[s] = rev


@nb.njit(cache=True, inline="always")
def step_height(st: S.MapState, i: int, j: int) -> float:
    """Height (m) of node j over the mean tangent plane of nodes i and j (see module doc)."""
    sx = st.nor[i, 0] + st.nor[j, 0]
    sy = st.nor[i, 1] + st.nor[j, 1]
    sz = st.nor[i, 2] + st.nor[j, 2]
    norm = np.sqrt(sx * sx + sy * sy + sz * sz)
    if norm < 1e-9:  # opposite normals: no common plane, treat as a wall
        return np.inf
    dx = st.pos[j, 0] - st.pos[i, 0]
    dy = st.pos[j, 1] - st.pos[i, 1]
    dz = st.pos[j, 2] - st.pos[i, 2]
    return abs(sx * dx + sy * dy + sz * dz) / norm


@nb.njit(cache=True, inline="always")
def edge_bits(st: S.MapState, i: int, j: int, cos_nor: float, max_step: float) -> int:
    """Topology bits a ``pos`` edge i–j gets from the decision functions f^o (Eq. 7);
    an UNKNOWN normal is in neither ``nor`` nor ``tra``."""
    bits = int(S.POS)
    dot = st.nor[i, 0] * st.nor[j, 0] + st.nor[i, 1] * st.nor[j, 1] + st.nor[i, 2] * st.nor[j, 2]
    if abs(dot) > cos_nor and ((st.flags[i] | st.flags[j]) & S.UNKNOWN) == 0:
        bits |= int(S.NOR)
    if (
        (st.flags[i] & S.TRAVERSABLE) != 0
        and (st.flags[j] & S.TRAVERSABLE) != 0
        and step_height(st, i, j) <= max_step
    ):
        bits |= int(S.TRA)
    return bits


@nb.njit(cache=True)
def update_topology_edges(
    st: S.MapState, slots: NDArray[np.int64], cos_nor: float, max_step: float
) -> None:
    """Recompute the NOR and TRA bits of every ``pos`` edge of ``slots``.

    NOR iff |n_i·n_j| > ``cos_nor``; TRA iff both nodes are traversable and
    ``step_height`` <= ``max_step`` (m). Both halves of an edge are kept equal; an edge
    whose bits change stamps both endpoints with the current map revision.
    """
    rev = st.ctr[S.C_REV]
    for i in range(slots.shape[0]):
        s = slots[i]
        if (st.flags[s] & S.ALIVE) == 0:
            continue
        for k in range(st.nbr.shape[1]):
            j = st.nbr[s, k]
            if j < 0 or (st.emask[s, k] & S.POS) == 0:
                continue
            bits = np.uint8(edge_bits(st, s, j, cos_nor, max_step))
            if bits != st.emask[s, k]:
                st.emask[s, k] = bits
                kj = S.edge_col(st, j, s)
                st.emask[j, kj] = bits
                st.rev[s] = rev
                st.rev[j] = rev


@nb.njit(cache=True)
def max_angular_gap(st: S.MapState, s: int, bit: int) -> float:
    """Largest gap (rad) between the sorted xy directions from slot ``s`` to its
    neighbours in topology ``bit``; 2π with fewer than two such neighbours."""
    kmax = st.nbr.shape[1]
    ang = np.empty(kmax)
    n = 0
    for k in range(kmax):
        j = st.nbr[s, k]
        if j >= 0 and (st.emask[s, k] & bit) != 0:
            ang[n] = np.arctan2(st.pos[j, 1] - st.pos[s, 1], st.pos[j, 0] - st.pos[s, 0])
            n += 1
    if n < 2:
        return 2.0 * np.pi
    a = np.sort(ang[:n])
    gap = a[0] + 2.0 * np.pi - a[n - 1]
    for i in range(1, n):
        g = a[i] - a[i - 1]
        gap = max(gap, g)
    return gap


@nb.njit(cache=True)
def update_contour(st: S.MapState, slots: NDArray[np.int64], gap_rad: float) -> None:
    """CONTOUR flag: traversable and ``max_angular_gap`` over ``tra`` edges >= ``gap_rad``."""
    clear = np.uint8(~S.CONTOUR & 0xFF)
    rev = st.ctr[S.C_REV]
    for i in range(slots.shape[0]):
        s = slots[i]
        if (st.flags[s] & S.ALIVE) == 0:
            continue
        old = st.flags[s]
        if (st.flags[s] & S.TRAVERSABLE) != 0 and max_angular_gap(st, s, int(S.TRA)) >= gap_rad:
            st.flags[s] |= S.CONTOUR
        else:
            st.flags[s] &= clear
        if st.flags[s] != old:
            st.rev[s] = rev


@nb.njit(cache=True)
def slope_deg(st: S.MapState, slots: NDArray[np.int64]) -> NDArray[np.float64]:
    """(len(slots),) slope of each slot's normal from vertical, degrees."""
    out = np.empty(slots.shape[0])
    for i in range(slots.shape[0]):
        nz = min(1.0, abs(st.nor[slots[i], 2]))
        out[i] = np.degrees(np.arccos(nz))
    return out


@nb.njit(cache=True)
def with_neighbours(st: S.MapState, slots: NDArray[np.int64]) -> NDArray[np.int64]:
    """Sorted unique live slots of ``slots`` and of their ``pos`` neighbours."""
    kmax = st.nbr.shape[1]
    buf = np.empty(slots.shape[0] * (kmax + 1), np.int64)
    n = 0
    for i in range(slots.shape[0]):
        s = slots[i]
        if (st.flags[s] & S.ALIVE) == 0:
            continue
        buf[n] = s
        n += 1
        for k in range(kmax):
            j = st.nbr[s, k]
            if j >= 0 and (st.emask[s, k] & S.POS) != 0:
                buf[n] = j
                n += 1
    return np.unique(buf[:n])


def refresh_geometry(
    st: S.MapState,
    touched: NDArray[np.int64],
    max_slope_rad: float,
    cos_nor: float,
    max_step: float,
    gap_rad: float,
    min_points: float,
) -> NDArray[np.int64]:
    """Bring normals (``estimate_normals``, inputs as the fallback from ``min_points``),
    flags, NOR/TRA bits and contour up to date after the nodes ``touched`` (moved, added,
    or their edges or inputs changed); returns the slots whose derived state was
    recomputed (the 2-ring of ``touched``)."""
    return _refresh_geometry(st, touched, max_slope_rad, cos_nor, max_step, gap_rad, min_points)


@nb.njit(cache=True)
def _refresh_geometry(
    st: S.MapState,
    touched: NDArray[np.int64],
    max_slope_rad: float,
    cos_nor: float,
    max_step: float,
    gap_rad: float,
    min_points: float,
) -> NDArray[np.int64]:
    ring1 = with_neighbours(st, touched)
    estimate_normals(st, ring1, min_points, cos_nor)
    classify_traversable(st, ring1, max_slope_rad)
    update_topology_edges(st, ring1, cos_nor, max_step)
    ring2 = with_neighbours(st, ring1)
    update_contour(st, ring2, gap_rad)
    return ring2


def live_slots(st: S.MapState) -> NDArray[np.int64]:
    """(N,) int64 slots of every live node (for a full refresh)."""
    n = int(st.ctr[S.C_SLOTS])
    return np.flatnonzero(st.flags[:n] & S.ALIVE).astype(np.int64)
