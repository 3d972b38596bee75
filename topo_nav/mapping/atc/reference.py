"""Plain-numpy, linear-scan reference of ATC-DT (the same algorithm as ``atc_kernel``).

No numba, no spatial index, no fixed-capacity arrays: winners by a full distance scan,
edges in a dict of dicts. Fed the same sample indices, it must build the same map as
``ATCDT`` (same nodes, edges, bits and ages; positions within 1e-9). The tests check
that; ``topo-nav bench`` times it against the compiled learner in the same process.

Geometry is refreshed as in ``geometry.refresh_geometry`` (normals and edge bits on the
1-ring of the touched nodes, contour on the 2-ring), written out in numpy, and so are
the input statistics (``geometry.add_evidence``) and the sided winners.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from topo_nav.mapping.atc.kernel import FRAME_POINTS_MAX, FRAME_POINTS_RADIUS
from topo_nav.maps import TopoMap
from topo_nav.maps import state as S
from topo_nav.maps.geometry import (
    BLEND_MIN_POINTS,
    EDGE_ON,
    EVIDENCE_WINDOW,
    POINT_MAX_THICKNESS,
    POINT_MIN_SPREAD,
    RIM_MIN_DROP,
    RIM_MIN_SPREAD,
    SIDE_DECIDED,
    SIDE_MIN_INPUTS,
    UNDERSIDE_MARGIN,
)

_COLLINEAR_RATIO = 1e-6


class ATCDTReference:
    """Linear-scan ATC-DT. Node ``i`` is the i-th node created (or loaded).

    Args mirror ``ATCDT``'s resolved constants: ``vigilance`` (m), learning-rate
    divisors, ``edge_age_reset``, ``cos_nor``, ``max_step`` (m), ``max_slope`` (rad),
    ``contour_gap`` (rad), ``max_degree``, ``min_edge_age_threshold``, ``edge_age_win_fraction``,
    ``normal_min_points``, ``sided_winners``, ``plane_gate``.
    """

    def __init__(
        self,
        *,
        vigilance: float,
        winner_divisor: float = 10.0,
        neighbour_divisor: float = 100.0,
        edge_age_reset: int = 0,
        cos_nor: float = math.cos(math.radians(20.0)),
        max_step: float = 0.05,
        max_slope: float = math.radians(20.0),
        contour_gap: float = math.radians(135.0),
        max_degree: int = 16,
        min_edge_age_threshold: float = 40.0,
        edge_age_win_fraction: float = 0.2,
        normal_min_points: int = 5,
        sided_winners: bool = True,
        plane_gate: bool = False,
    ) -> None:
        self.vigilance = vigilance
        self.winner_divisor = winner_divisor
        self.neighbour_divisor = neighbour_divisor
        self.edge_age_reset = edge_age_reset
        self.cos_nor = cos_nor
        self.max_step = max_step
        self.max_slope = max_slope
        self.contour_gap = contour_gap
        self.max_degree = max_degree
        self.min_edge_age_threshold = min_edge_age_threshold
        self.edge_age_win_fraction = edge_age_win_fraction
        self.normal_min_points = normal_min_points
        self.sided_winners = sided_winners
        self.plane_gate = plane_gate
        self.pos = np.zeros((0, 3))
        self.nor = np.zeros((0, 3))
        self.wins = np.zeros(0)
        self.traversable = np.zeros(0, bool)
        self.contour = np.zeros(0, bool)
        self.unknown = np.zeros(0, bool)
        self.underside = np.zeros(0, bool)
        self.sided = np.zeros(0, bool)
        self.evidence = np.zeros((0, S.N_EVIDENCE))
        self._origin: NDArray[np.float64] | None = None
        self.edges: dict[int, dict[int, list[int]]] = {}  # i -> {j: [bits, age]}
        self.deleted_count = 0.0
        self.deleted_age_sum = 0.0

    @classmethod
    def from_map(cls, m: TopoMap, **kwargs: float) -> ATCDTReference:
        """Start from the live nodes of ``m`` (in slot order) and its edges."""
        ref = cls(**kwargs)  # type: ignore[arg-type]
        ref.pos = m.positions
        ref.nor = m.normals
        ref.wins = m.wins
        ref.traversable = m.traversable
        ref.contour = m.contour
        ref.unknown = m.unknown
        ref.underside = m.underside
        ref.sided = m.sided
        ref.evidence = m.evidence
        rows, mask, age = m.edge_table()
        ref.edges = {i: {} for i in range(len(ref.pos))}
        for (a, b), bits, g in zip(rows.tolist(), mask.tolist(), age.tolist(), strict=True):
            ref.edges[a][b] = [bits, g]
            ref.edges[b][a] = [bits, g]
        return ref

    # ------------------------------------------------------------------ learning
    def _add(self, v: NDArray[np.float64]) -> int:
        self.pos = np.vstack([self.pos, v])
        self.nor = np.vstack([self.nor, [0.0, 0.0, 1.0]])
        self.wins = np.append(self.wins, 1.0)
        self.traversable = np.append(self.traversable, False)
        self.contour = np.append(self.contour, False)
        self.unknown = np.append(self.unknown, True)  # a +z default, not an estimate
        self.underside = np.append(self.underside, False)
        self.sided = np.append(self.sided, False)
        self.evidence = np.vstack([self.evidence, np.zeros(S.N_EVIDENCE)])
        i = len(self.pos) - 1
        self._add_evidence(i, v, self._origin)
        self.edges[i] = {}
        return i

    def _add_evidence(self, i: int, v: NDArray[np.float64], o: NDArray[np.float64] | None) -> None:
        """``geometry.add_evidence`` in plain Python (the same operations in order)."""
        ev = self.evidence[i]
        n = min(ev[S.EV_N] + 1.0, EVIDENCE_WINDOW)
        w = 1.0 / n
        m, c = S.EV_MEAN, S.EV_COV
        d = [float(v[k]) - ev[m + k] for k in range(3)]
        for k in range(3):
            ev[m + k] += w * d[k]
        keep = 1.0 - w
        for col, (a, b) in enumerate(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))):
            ev[c + col] = keep * (ev[c + col] + w * d[a] * d[b])
        ev[S.EV_N] = n
        u = [math.nan] * 3 if o is None else [float(o[k]) - float(v[k]) for k in range(3)]
        r = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
        if not r > 1e-9:
            u, r = [0.0, 0.0, 0.0], 1.0
        for k in range(3):
            ev[S.EV_VIEW + k] += w * (u[k] / r - ev[S.EV_VIEW + k])

    @staticmethod
    def _side(
        o: NDArray[np.float64], p: NDArray[np.float64], n: NDArray[np.float64]
    ) -> NDArray[np.int64]:
        """``geometry.sensor_side`` of points ``p`` (K, 3) with normals ``n`` (K, 3)."""
        height = o[2] - p[:, 2]
        plane = (o[0] - p[:, 0]) * n[:, 0] + (o[1] - p[:, 1]) * n[:, 1] + (o[2] - p[:, 2]) * n[:, 2]
        mu = UNDERSIDE_MARGIN
        return np.where(
            (height > mu) & (plane > mu), 1, np.where((height < -mu) & (plane < -mu), -1, 0)
        )

    def _bits(self, i: int, j: int) -> int:
        bits = int(S.POS)
        known = not (self.unknown[i] or self.unknown[j])
        if abs(float(self.nor[i] @ self.nor[j])) > self.cos_nor and known:
            bits |= int(S.NOR)
        if self.traversable[i] and self.traversable[j] and self._step(i, j) <= self.max_step:
            bits |= int(S.TRA)
        return bits

    def _step(self, i: int, j: int) -> float:
        nsum = self.nor[i] + self.nor[j]
        norm = float(np.linalg.norm(nsum))
        if norm < 1e-9:
            return math.inf
        return abs(float(nsum @ (self.pos[j] - self.pos[i]))) / norm

    def fit_samples(
        self,
        points: NDArray[np.float64],
        idx: NDArray[np.int64],
        origin: NDArray[np.float64] | None = None,
    ) -> set[int]:
        """Learn ``points[idx]`` seen from the sensor ``origin`` (3,) m (``None``: no side
        evidence, no sided winners); returns the touched node indices."""
        vig2 = self.vigilance * self.vigilance
        touched: set[int] = set()
        o = None if origin is None else np.asarray(origin, dtype=np.float64)
        self._origin = o
        sided = self.sided_winners and o is not None and bool(np.isfinite(o).all())
        for t in idx.tolist():
            v = points[t].astype(np.float64)
            n = len(self.pos)
            if n < 2:
                touched.add(self._add(v))
                continue
            diff = self.pos - v
            d = diff[:, 0] * diff[:, 0] + diff[:, 1] * diff[:, 1] + diff[:, 2] * diff[:, 2]
            if sided and self.sided.any():
                assert o is not None
                # a SIDED node does not win an input seen from the other side, nor one
                # more than V_thv / 2 · sin θ_nor behind its surface (another surface)
                seen = self._side(o, np.broadcast_to(v, self.pos.shape), self.nor)
                other = np.where(self.underside, seen == 1, seen == -1)
                off = (
                    -diff[:, 0] * self.nor[:, 0]
                    - diff[:, 1] * self.nor[:, 1]
                    - diff[:, 2] * self.nor[:, 2]
                )
                behind = np.where(self.underside, off, -off)
                gate = 0.5 * self.vigilance * math.sin(math.acos(self.cos_nor))
                if self.plane_gate:
                    other = other | (behind > gate)
                d[self.sided & other] = np.inf
            s1 = int(np.argmin(d))
            d1 = float(d[s1])
            d[s1] = np.inf
            s2 = int(np.argmin(d))
            d2 = float(d[s2])
            if not d1 < vig2:
                touched.add(self._add(v))
                continue
            close2 = d2 < vig2
            self.pos[s1] = self.pos[s1] + (v - self.pos[s1]) / (self.winner_divisor * self.wins[s1])
            self.wins[s1] += 1.0
            self._add_evidence(s1, v, o)
            touched.add(s1)
            if close2:
                for j in self.edges[s1]:
                    self.pos[j] = self.pos[j] + (v - self.pos[j]) / (
                        self.neighbour_divisor * self.wins[j]
                    )
                    touched.add(j)
            for j, e in self.edges[s1].items():
                e[1] += 1
                self.edges[j][s1][1] = e[1]
            if close2:
                full = max(len(self.edges[s1]), len(self.edges[s2])) >= self.max_degree
                if s2 not in self.edges[s1] and full:
                    raise RuntimeError("reference: a node's edge row is full")
                bits = self._bits(s1, s2)
                self.edges[s1][s2] = [bits, self.edge_age_reset]
                self.edges[s2][s1] = [bits, self.edge_age_reset]
                touched.add(s2)
            ages = np.array([e[1] for e in self.edges[s1].values()], dtype=np.float64)
            if len(ages) == 0:
                continue
            q1, q3 = np.percentile(ages, [25.0, 75.0])
            g_thr = q3 + (q3 - q1)
            if self.deleted_count > 0:
                w = self.deleted_count / (self.deleted_count + len(ages))
                g_max = (self.deleted_age_sum / self.deleted_count) * w + g_thr * (1.0 - w)
            else:
                g_max = g_thr
            g_max = max(
                g_max, self.min_edge_age_threshold, self.edge_age_win_fraction * self.wins[s1]
            )
            for j in [j for j, e in self.edges[s1].items() if e[1] > g_max]:
                self.deleted_count += 1.0
                self.deleted_age_sum += self.edges[s1][j][1]
                del self.edges[s1][j]
                del self.edges[j][s1]
                touched.add(j)
        self._fold_frame_points(points, touched)
        self.refresh(touched)
        return touched

    def _fold_frame_points(self, points: NDArray[np.float64], touched: set[int]) -> None:
        """``kernel.fold_frame_points``: unknown touched nodes learn the frame's points
        within FRAME_POINTS_RADIUS · V_thv (the lowest FRAME_POINTS_MAX indices)."""
        r = FRAME_POINTS_RADIUS * self.vigilance
        pts = np.asarray(points, dtype=np.float64)
        for i in sorted(touched):
            if not self.unknown[i]:
                continue
            d = pts - self.pos[i]
            near = np.flatnonzero(
                d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2] <= r * r
            )
            for p in near[:FRAME_POINTS_MAX].tolist():
                self._add_evidence(i, pts[p], self._origin)

    # ------------------------------------------------------------------ geometry
    def _ring(self, nodes: set[int]) -> set[int]:
        out = set(nodes)
        for i in nodes:
            out.update(self.edges[i])
        return out

    def _point_normal(self, i: int, min_points: float) -> NDArray[np.float64] | None:
        """The PCA of node ``i``'s own inputs, or None (``geometry._point_normal``)."""
        ev = self.evidence[i]
        if ev[S.EV_N] < min_points:
            return None
        xx, xy, xz, yy, yz, zz = ev[S.EV_COV : S.EV_COV + 6]
        w, vec = np.linalg.eigh(np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))
        if w[2] > 0.0 and w[1] >= POINT_MIN_SPREAD * w[2] and w[0] <= POINT_MAX_THICKNESS * w[1]:
            return _orient_up(vec[:, 0].copy())
        return None

    def _rim_normal(self, i: int, nbrs: list[int]) -> NDArray[np.float64] | None:
        """``geometry._rim_normal``: the PCA of node ``i`` and its neighbours on the
        level it was seen from (those more than RIM_MIN_DROP beyond that side and
        steeper than the nor angle left out, the rest spread, level, seen from that side), or
        None."""
        view = self.evidence[i, S.EV_VIEW : S.EV_VIEW + 3]
        if self.evidence[i, S.EV_N] < SIDE_MIN_INPUTS or abs(view[2]) < SIDE_DECIDED:
            return None
        sign = 1.0 if view[2] > 0.0 else -1.0
        d = self.pos[nbrs] - self.pos[i]
        off = -sign * d[:, 2]
        steep = math.sqrt(max(1.0 - self.cos_nor**2, 0.0)) / self.cos_nor
        beyond = (off > RIM_MIN_DROP) & (off > steep * np.hypot(d[:, 0], d[:, 1]))
        if not beyond.any() or int((~beyond).sum()) < 2:
            return None
        pts = np.vstack([self.pos[i], self.pos[np.asarray(nbrs)[~beyond]]])
        centred = pts - pts.mean(axis=0)
        w, vec = np.linalg.eigh(centred.T @ centred / len(pts))
        if not w[2] > 0.0 or w[1] < RIM_MIN_SPREAD * w[2]:
            return None
        n = _orient_up(vec[:, 0].copy())
        if n[2] < self.cos_nor:
            return None
        return n if sign * float(view @ n) >= SIDE_DECIDED else None

    def _normal(self, i: int) -> tuple[NDArray[np.float64], bool]:
        """(normal, known): the graph PCA (unless the node's own inputs, planar and
        many, disagree by more than the nor angle), else the PCA of the node's inputs,
        else the previous normal (made perpendicular to its line) marked unknown."""
        nbrs = list(self.edges[i])
        prev = self.nor[i].copy()
        if not nbrs:
            fallback = _orient_up(prev)
        else:
            pts = np.vstack([self.pos[i], self.pos[nbrs]])
            if len(pts) == 2:
                d = pts[1] - pts[0]
                dn = float(np.linalg.norm(d))
                fallback = _orient_up(_perpendicular(prev, d / dn) if dn > 1e-12 else prev)
            else:
                centred = pts - pts.mean(axis=0)
                w, vec = np.linalg.eigh(centred.T @ centred / len(pts))
                if w[1] > _COLLINEAR_RATIO * w[2]:
                    rim = self._rim_normal(i, nbrs)
                    if rim is not None:
                        return rim, True
                    graph = _orient_up(vec[:, 0].copy())
                    own = self._point_normal(i, BLEND_MIN_POINTS)
                    if own is not None and abs(float(graph @ own)) <= self.cos_nor:
                        return own, True
                    return graph, True
                fallback = _orient_up(_perpendicular(prev, vec[:, 2]))
        own = self._point_normal(i, self.normal_min_points)
        if own is not None:
            return own, True
        return fallback, False

    def refresh(self, touched: set[int]) -> None:
        ring1 = self._ring(touched)
        for i in sorted(ring1):
            self.nor[i], known = self._normal(i)
            self.unknown[i] = not known
            flat = abs(self.nor[i, 2]) >= math.cos(self.max_slope)
            view = self.evidence[i, S.EV_VIEW : S.EV_VIEW + 3]
            side = view[0] * self.nor[i, 0] + view[1] * self.nor[i, 1] + view[2] * self.nor[i, 2]
            self.underside[i] = bool(flat and side < -EDGE_ON)
            n_in = self.evidence[i, S.EV_N]
            self.sided[i] = bool(
                flat and known and n_in >= SIDE_MIN_INPUTS and abs(side) >= SIDE_DECIDED
            )
            self.traversable[i] = bool(flat and known and not self.underside[i])
        for i in sorted(ring1):
            for j, e in self.edges[i].items():
                e[0] = self._bits(i, j)
                self.edges[j][i][0] = e[0]
        for i in sorted(self._ring(ring1)):
            tra = [j for j, e in self.edges[i].items() if e[0] & int(S.TRA)]
            if len(tra) < 2:
                gap = 2.0 * math.pi
            else:
                d = self.pos[tra, :2] - self.pos[i, :2]
                ang = np.sort(np.arctan2(d[:, 1], d[:, 0]))
                gap = max(float(ang[0] + 2.0 * math.pi - ang[-1]), float(np.diff(ang).max()))
            self.contour[i] = bool(self.traversable[i] and gap >= self.contour_gap)

    def edge_set(self) -> dict[tuple[int, int], tuple[int, int]]:
        """{(i, j) with i < j: (bits, age)}."""
        return {
            (i, j): (e[0], e[1]) for i, row in self.edges.items() for j, e in row.items() if i < j
        }


def _perpendicular(prev: NDArray[np.float64], d: NDArray[np.float64]) -> NDArray[np.float64]:
    out = prev - float(prev @ d) * d
    if float(out @ out) < 1e-12:
        if abs(d[2]) < 0.9:
            out = np.array([-d[2] * d[0], -d[2] * d[1], 1.0 - d[2] * d[2]])
        else:
            out = np.array([1.0 - d[0] * d[0], -d[0] * d[1], -d[0] * d[2]])
    return out


def _orient_up(n: NDArray[np.float64]) -> NDArray[np.float64]:
    norm = float(np.linalg.norm(n))
    if not norm > 1e-12:
        return np.array([0.0, 0.0, 1.0])
    flip = n[2] < 0.0 or (n[2] == 0.0 and (n[1] < 0.0 or (n[1] == 0.0 and n[0] < 0.0)))
    return (-n if flip else n) / norm
