"""Visibility deletion: clamped per-node log-odds from ray evidence (beyond paper 001).

Per frame, the scan is binned into a range image in the *sensor* frame (azimuth over
360° in ``az_bins``, elevation over the sensor's vertical field of view in ``el_bins``);
each bin keeps its nearest return. For every live node within ``evidence_range`` whose
direction falls inside the field of view, the 3×3 bins around its direction decide:

* **hit**: a return of those bins lies within ``hit_radius`` of the node;
* **miss**: no hit, every return of those bins lies at least ``miss_margin`` beyond
  the node along its ray (nothing in front of it or on it), and the ray of at least one
  of them crossed the node's tangent plane within ``cross_radius`` of the node and
  went on for ``miss_margin`` or more: it went through the surface patch the node
  stands for. A ray grazing a floor or a wall crosses that plane where it lands, so
  such nodes never collect misses; a poor normal only makes the crossing rarer;
* otherwise (occluded: a nearer return; out of view; no return): no evidence.

Log-odds start at 0 for a new node, move by ``log_odds_hit`` / ``log_odds_miss`` and
are clamped to [log_odds_min, log_odds_max] (OctoMap); a node whose log-odds drop below
``delete_below`` is deleted, so a well-seen node needs several frames of misses.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numpy.typing import NDArray

from topo_nav.core.frame import Frame
from topo_nav.core.params.deletion import DeletionParams
from topo_nav.core.robots import RobotProfile
from topo_nav.mapping.deletion.common import DeletionResult, facing, live_within, remove_slots
from topo_nav.maps import TopoMap
from topo_nav.maps import state as S

# evidence codes
NONE, HIT, MISS = 0, 1, 2


@nb.njit(cache=True)
def _direction_bin(
    d: NDArray[np.float64],
    rot: NDArray[np.float64],
    az_bins: int,
    el_bins: int,
    el_min: float,
    el_max: float,
) -> tuple[int, int, float]:
    """(azimuth bin, elevation bin or -1 outside the FOV, range) of world offset ``d``."""
    # sensor-frame direction: rot is the sensor's rotation (columns = sensor axes)
    sx = rot[0, 0] * d[0] + rot[1, 0] * d[1] + rot[2, 0] * d[2]
    sy = rot[0, 1] * d[0] + rot[1, 1] * d[1] + rot[2, 1] * d[2]
    sz = rot[0, 2] * d[0] + rot[1, 2] * d[1] + rot[2, 2] * d[2]
    r = np.sqrt(sx * sx + sy * sy + sz * sz)
    if r < 1e-9:
        return 0, -1, 0.0
    el = np.arcsin(min(1.0, max(-1.0, sz / r)))
    if el < el_min or el >= el_max:
        return 0, -1, r
    az = np.arctan2(sy, sx)
    ia = int((az + np.pi) / (2.0 * np.pi) * az_bins) % az_bins
    ie = min(int((el - el_min) / (el_max - el_min) * el_bins), el_bins - 1)
    return ia, ie, r


@nb.njit(cache=True)
def build_range_image(
    points: NDArray[np.float32],
    origin: NDArray[np.float64],
    rot: NDArray[np.float64],
    az_bins: int,
    el_bins: int,
    el_min: float,
    el_max: float,
    frame_no: int,
    bin_frame: NDArray[np.int64],
    bin_range: NDArray[np.float64],
    bin_point: NDArray[np.float64],
) -> None:
    """Nearest return per bin. A bin is valid iff ``bin_frame[b] == frame_no`` (no reset)."""
    d = np.empty(3)
    for i in range(points.shape[0]):
        for a in range(3):
            d[a] = points[i, a] - origin[a]
        ia, ie, r = _direction_bin(d, rot, az_bins, el_bins, el_min, el_max)
        if ie < 0:
            continue
        b = ie * az_bins + ia
        if bin_frame[b] != frame_no or r < bin_range[b]:
            bin_frame[b] = frame_no
            bin_range[b] = r
            for a in range(3):
                bin_point[b, a] = points[i, a]


@nb.njit(cache=True, inline="always")
def _passes_through(
    ret: NDArray[np.float64],
    ret_range: float,
    origin: NDArray[np.float64],
    h: NDArray[np.float64],
    n0: float,
    n1: float,
    n2: float,
    plane: float,
    cr2: float,
    miss_margin: float,
) -> bool:
    """Did the ray origin → ``ret`` cross the plane (n, through h) within sqrt(cr2) of h
    and return at least ``miss_margin`` beyond the crossing?"""
    ux = (ret[0] - origin[0]) / ret_range
    uy = (ret[1] - origin[1]) / ret_range
    uz = (ret[2] - origin[2]) / ret_range
    denom = n0 * ux + n1 * uy + n2 * uz
    if abs(denom) < 1e-6:
        return False
    t = plane / denom
    if t <= 0.0 or ret_range < t + miss_margin:
        return False
    cx = origin[0] + t * ux - h[0]
    cy = origin[1] + t * uy - h[1]
    cz = origin[2] + t * uz - h[2]
    return cx * cx + cy * cy + cz * cz <= cr2


@nb.njit(cache=True)
def node_evidence(
    st: S.MapState,
    slots: NDArray[np.int64],
    origin: NDArray[np.float64],
    rot: NDArray[np.float64],
    az_bins: int,
    el_bins: int,
    el_min: float,
    el_max: float,
    min_range: float,
    frame_no: int,
    bin_frame: NDArray[np.int64],
    bin_range: NDArray[np.float64],
    bin_point: NDArray[np.float64],
    hit_radius: float,
    miss_margin: float,
    cross_radius: float,
) -> NDArray[np.int8]:
    """(len(slots),) NONE / HIT / MISS for each slot (see the module doc)."""
    out = np.zeros(slots.shape[0], np.int8)
    d = np.empty(3)
    hr2 = hit_radius * hit_radius
    cr2 = cross_radius * cross_radius
    for i in range(slots.shape[0]):
        s = slots[i]
        for a in range(3):
            d[a] = st.pos[s, a] - origin[a]
        ia, ie, r = _direction_bin(d, rot, az_bins, el_bins, el_min, el_max)
        if ie < 0 or r < min_range:
            continue
        # n·(h − o): the tangent plane's offset as seen from the sensor
        n0, n1, n2 = st.nor[s, 0], st.nor[s, 1], st.nor[s, 2]
        plane = n0 * d[0] + n1 * d[1] + n2 * d[2]
        hit = False
        all_beyond = True  # no return of the 3×3 bins is near or in front of the node
        crossed = False  # some ray went through the node's surface patch
        for de in range(-1, 2):
            e = ie + de
            if e < 0 or e >= el_bins:
                continue
            for da in range(-1, 2):
                b = e * az_bins + (ia + da) % az_bins
                if bin_frame[b] != frame_no:
                    continue
                ex = bin_point[b, 0] - st.pos[s, 0]
                ey = bin_point[b, 1] - st.pos[s, 1]
                ez = bin_point[b, 2] - st.pos[s, 2]
                if ex * ex + ey * ey + ez * ez <= hr2:
                    hit = True
                if bin_range[b] <= r + miss_margin:
                    all_beyond = False
                elif not crossed:
                    crossed = _passes_through(
                        bin_point[b],
                        bin_range[b],
                        origin,
                        st.pos[s],
                        n0,
                        n1,
                        n2,
                        plane,
                        cr2,
                        miss_margin,
                    )
        if hit:
            out[i] = HIT
        elif all_beyond and crossed:
            out[i] = MISS
    return out


@nb.njit(cache=True)
def update_log_odds(
    st: S.MapState,
    slots: NDArray[np.int64],
    evidence: NDArray[np.int8],
    log_odds: NDArray[np.float64],
    owner: NDArray[np.int64],
    l_hit: float,
    l_miss: float,
    l_min: float,
    l_max: float,
    delete_below: float,
) -> NDArray[np.int64]:
    """Apply the evidence; returns the slots to delete. A slot whose node id changed
    (slot reused) starts again from 0."""
    doomed = np.empty(slots.shape[0], np.int64)
    n = 0
    for i in range(slots.shape[0]):
        s = slots[i]
        if owner[s] != st.ids[s]:
            owner[s] = st.ids[s]
            log_odds[s] = 0.0
        if evidence[i] == HIT:
            log_odds[s] = min(l_max, log_odds[s] + l_hit)
        elif evidence[i] == MISS:
            log_odds[s] = max(l_min, log_odds[s] + l_miss)
            if log_odds[s] < delete_below:
                doomed[n] = s
                n += 1
    return doomed[:n]


class VisibilityDeleter:
    """Keeps per-node log-odds (arrays aligned with map slots, grown with the map)."""

    rule = "visibility"  # its name in the mapper's stats and the ``deletion.mode`` values

    def __init__(self, params: DeletionParams, robot: RobotProfile) -> None:
        self.params = params
        self.robot = robot
        sensor = robot.sensor
        self.el_min = math.radians(sensor.vfov_min_deg)
        self.el_max = math.radians(sensor.vfov_max_deg)
        n_bins = params.az_bins * params.el_bins
        self._bin_frame = np.full(n_bins, -1, np.int64)
        self._bin_range = np.zeros(n_bins)
        self._bin_point = np.zeros((n_bins, 3))
        self._frame_no = 0
        self.log_odds = np.zeros(0)
        self._owner = np.zeros(0, np.int64)

    def _grow(self, capacity: int) -> None:
        old = len(self.log_odds)
        if capacity <= old:
            return
        lo = np.zeros(capacity)
        owner = np.full(capacity, -1, np.int64)
        lo[:old] = self.log_odds
        owner[:old] = self._owner
        self.log_odds, self._owner = lo, owner

    def log_odds_of(self, m: TopoMap) -> NDArray[np.float64]:
        """(N,) current log-odds of the live nodes of ``m`` (0 for nodes never examined)."""
        self._grow(m.capacity)
        live = m.live_slots()
        known = self._owner[live] == m.state.ids[live]
        return np.where(known, self.log_odds[live], 0.0)

    def evidence(self, m: TopoMap, frame: Frame) -> tuple[NDArray[np.int64], NDArray[np.int8]]:
        """(slots examined, their NONE/HIT/MISS evidence) for this frame."""
        p = self.params
        self._frame_no += 1
        assert frame.sensor_pose is not None
        origin = np.ascontiguousarray(frame.sensor_pose[:3, 3])
        rot = np.ascontiguousarray(frame.sensor_pose[:3, :3])
        args = (p.az_bins, p.el_bins, self.el_min, self.el_max)
        build_range_image(
            frame.points,
            origin,
            rot,
            *args,
            self._frame_no,
            self._bin_frame,
            self._bin_range,
            self._bin_point,
        )
        st = m.state
        slots = live_within(st, origin[0], origin[1], origin[2], p.evidence_range)
        slots = slots[facing(st, slots, origin)]  # one level is no evidence about another
        ev = node_evidence(
            st,
            slots,
            origin,
            rot,
            *args,
            float(self.robot.sensor.min_range),
            self._frame_no,
            self._bin_frame,
            self._bin_range,
            self._bin_point,
            p.hit_radius,
            p.miss_margin,
            p.cross_radius,
        )
        return slots, ev

    def apply(self, m: TopoMap, frame: Frame) -> DeletionResult:
        """Gather this frame's evidence, update the log-odds, delete repeated misses."""
        p = self.params
        self._grow(m.capacity)
        slots, ev = self.evidence(m, frame)
        doomed = update_log_odds(
            m.state,
            slots,
            ev,
            self.log_odds,
            self._owner,
            p.log_odds_hit,
            p.log_odds_miss,
            p.log_odds_min,
            p.log_odds_max,
            p.delete_below,
        )
        ids, nbrs = remove_slots(m.state, doomed)
        hits = int(np.count_nonzero(ev == HIT))
        misses = int(np.count_nonzero(ev == MISS))
        return DeletionResult(
            ids, nbrs, candidates=hits + misses, counts={"hits": hits, "misses": misses}
        )
