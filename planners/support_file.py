"""The ground-support walk's points kept filed across graph patches.

Every planning graph carries the ground its any-angle shortcut walks on
(``support.GroundSupport``): the ground points (candidates, then UNKNOWN nodes taken
level) and the obstacle points (obstacle nodes, then candidates at a drop's edge) of
all live slots, each filed by xy cell. Gathering and filing them from scratch is an
O(N) pass and a counting sort (~3.5 ms at 10⁵ nodes) on every patch, though a patch
changes the verdicts of a few hundred slots. ``SupportFile`` keeps them filed from
patch to patch and refiles only the slots the patch may have changed (the changed
slots and the dirty ones whose verdicts it re-decided):

* the points live in append-only buffers: a point whose membership, position, normal
  or depth changed is dropped from the file and appended anew, so a support handed
  out earlier (views of the buffers up to the length it saw) is never modified;
* each support has its own ``order``/``starts`` (O(N + cells) ints, merged from the
  last ones: the kept entries of each cell, with the new ones put in their place);
* within a cell the entries keep the order a fresh ``support_points`` + ``Buckets.of``
  gives them (by kind, then slot), so every walk reads the same points in the same
  order and gives the same answer, ties included. The cell grid covers the points
  with a margin; a point beyond it, or full buffers, files everything anew.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numpy.typing import NDArray

from topo_nav.core.params.planner import PlannerParams
from topo_nav.maps import state as S
from topo_nav.planners.graph import SupportVerdicts
from topo_nav.planners.graph_rules import clearance_of
from topo_nav.planners.node_index import counting_sort
from topo_nav.planners.plan import Embodiment
from topo_nav.planners.support import Buckets, GroundSupport

KIND_SHIFT = 40  # an entry's key: kind << KIND_SHIFT | slot (the order within a cell)
Entries = tuple[NDArray[np.bool_], NDArray[np.float64]]  # member (K, D), aux (K, D, A)
MARGIN_CELLS = 8  # a new grid reaches this many cells (plus a tenth) beyond the points


@nb.njit(cache=True)
def _refile(
    pos: NDArray[np.float64],
    aux: NDArray[np.float64],
    key: NDArray[np.int64],
    cell: NDArray[np.int64],
    live: NDArray[np.bool_],
    ent: NDArray[np.int64],
    n_used: int,
    slots: NDArray[np.int64],
    member: NDArray[np.bool_],
    new_pos: NDArray[np.float64],
    new_aux: NDArray[np.float64],
    size: float,
    origin: NDArray[np.int64],
    shape: NDArray[np.int64],
    order: NDArray[np.int64],
    starts: NDArray[np.int64],
) -> tuple[int, NDArray[np.int64], NDArray[np.int64]]:
    """Refile the entries of ``slots`` (D,) ascending: ``member`` (K, D) whether slot i
    has an entry of kind k, at ``new_pos`` (D, 3) with ``new_aux`` (K, D, A). An entry
    whose values are unchanged stays; the others are dropped (``live``) and appended at
    ``n_used``; ``ent`` (K, S) slot → entry. Returns (new n_used, order, starts), or
    n_used = -1 when the buffers are full or a point lies beyond the grid (the state
    is then to be filed anew)."""
    n_kinds, n_aux = member.shape[0], new_aux.shape[2]
    cap = len(key)
    n_cells = shape[0] * shape[1]
    added = np.empty(member.sum(), np.int64)
    n_add = 0
    for k in range(n_kinds):  # kind-major, slots ascending: appended in key order
        for i in range(len(slots)):
            s = slots[i]
            e = ent[k, s]
            if e >= 0 and member[k, i]:
                same = True
                for d in range(3):
                    same = same and pos[e, d] == new_pos[i, d]
                for d in range(n_aux):
                    same = same and aux[e, d] == new_aux[k, i, d]
                if same:
                    continue
            if e >= 0:
                live[e] = False
                ent[k, s] = -1
            if not member[k, i]:
                continue
            ix = math.floor(new_pos[i, 0] / size) - origin[0]
            iy = math.floor(new_pos[i, 1] / size) - origin[1]
            if n_used == cap or ix < 0 or iy < 0 or ix >= shape[0] or iy >= shape[1]:
                return -1, order, starts
            for d in range(3):
                pos[n_used, d] = new_pos[i, d]
            for d in range(n_aux):
                aux[n_used, d] = new_aux[k, i, d]
            key[n_used] = (k << KIND_SHIFT) | s
            cell[n_used] = ix * shape[1] + iy
            live[n_used] = True
            ent[k, s] = n_used
            added[n_add] = n_used
            n_add += 1
            n_used += 1
    # the new entries by cell, stably (they are in key order already)
    if n_add > n_cells // 16:
        by_cell = np.empty(n_add, np.int64)
        counting_sort(cell[added[:n_add]], n_cells, by_cell)
        added = added[by_cell]
    else:
        added = added[:n_add][np.argsort(cell[added[:n_add]], kind="mergesort")]
    out = np.empty(len(order) + n_add, np.int64)
    new_starts = np.empty(n_cells + 1, np.int64)
    w = j = 0
    for c in range(n_cells):
        new_starts[c] = w
        for p in range(starts[c], starts[c + 1]):
            e = order[p]
            if not live[e]:
                continue
            while j < n_add and cell[added[j]] == c and key[added[j]] < key[e]:
                out[w] = added[j]
                w += 1
                j += 1
            out[w] = e
            w += 1
        while j < n_add and cell[added[j]] == c:
            out[w] = added[j]
            w += 1
            j += 1
    new_starts[n_cells] = w
    return n_used, out[:w], new_starts


class _File:
    """One filed point set (ground or obstacles): append-only buffers and the grid."""

    def __init__(self, *, n_kinds: int, n_aux: int, size: float) -> None:
        self.n_kinds, self.n_aux, self.size = n_kinds, n_aux, size
        self.n_used = -1  # not filed yet

    def file_anew(
        self,
        n_slots: int,
        slots: NDArray[np.int64],
        member: NDArray[np.bool_],
        aux: NDArray[np.float64],
        pos: NDArray[np.float64],
    ) -> None:
        """File every entry of ``slots`` (all live slots) from empty buffers."""
        n = int(member.sum())
        cap = 2 * n + 1024
        self.pos = np.empty((cap, 3))
        self.aux = np.empty((cap, self.n_aux))
        self.key = np.empty(cap, np.int64)
        self.cell = np.empty(cap, np.int64)
        self.live = np.zeros(cap, np.bool_)
        self.ent = np.full((self.n_kinds, n_slots), -1, np.int64)
        at = pos[np.any(member, axis=0)]
        lo = np.floor(at[:, :2].min(axis=0) / self.size) if n else np.zeros(2)
        hi = np.floor(at[:, :2].max(axis=0) / self.size) if n else np.zeros(2)
        pad = MARGIN_CELLS + np.ceil(0.1 * (hi - lo))
        self.origin = (lo - pad).astype(np.int64)
        self.shape = (hi - lo + 2 * pad + 1).astype(np.int64)
        self.order = np.zeros(0, np.int64)
        self.starts = np.zeros(int(self.shape[0] * self.shape[1]) + 1, np.int64)
        self.n_used = 0
        if not self.refile(slots, member, aux, pos):
            raise AssertionError("a fresh file has room for every point")

    def refile(
        self,
        slots: NDArray[np.int64],
        member: NDArray[np.bool_],
        aux: NDArray[np.float64],
        pos: NDArray[np.float64],
    ) -> bool:
        """Refile ``slots`` (see ``_refile``); False: to be filed anew."""
        if self.n_used < 0:
            return False
        need = int(slots.max()) + 1 if len(slots) else 0
        if need > self.ent.shape[1]:  # new slots: no entries yet
            grown = np.full((self.n_kinds, max(need, 2 * self.ent.shape[1])), -1, np.int64)
            grown[:, : self.ent.shape[1]] = self.ent
            self.ent = grown
        n_used, order, starts = _refile(
            self.pos,
            self.aux,
            self.key,
            self.cell,
            self.live,
            self.ent,
            self.n_used,
            slots,
            member,
            pos,
            aux,
            self.size,
            self.origin,
            self.shape,
            self.order,
            self.starts,
        )
        if n_used < 0:
            self.n_used = -1
            return False
        self.n_used, self.order, self.starts = n_used, order, starts
        return True

    def buckets(self) -> Buckets:
        """The file now, as the walk reads it (views that later refiles never touch)."""
        n = self.n_used
        return Buckets(self.pos[:n], self.order, self.starts, self.origin, self.shape, self.size)


class SupportFile:
    """The ground and obstacle points of the walk (``graph_rules.support_points``),
    filed by cell and kept across patches (module docstring). Mutable, owned by one
    ``IncrementalGraph``; the supports it hands out are never modified."""

    def __init__(self, params: PlannerParams, body: Embodiment, cell_size: float) -> None:
        self.radius = params.ground_support_cells * cell_size
        self.clearance = clearance_of(params, body)
        self.max_slope = math.radians(params.max_slope_deg)
        self.body = body
        self.ground = _File(n_kinds=2, n_aux=3, size=self.radius)
        self.obstacles = _File(n_kinds=2, n_aux=1, size=max(self.clearance, self.radius))

    def update(
        self,
        verdicts: SupportVerdicts,
        flags: NDArray[np.uint8],
        pos: NDArray[np.float64],
        nor: NDArray[np.float64],
        slots: NDArray[np.int64],
        n_slots: int,
    ) -> GroundSupport:
        """The support after the slots ``slots`` (ascending) may have changed (the
        first call files every live slot): ``verdicts`` holds the rule verdicts and
        ``flags``/``pos``/``nor`` the map's inputs, per slot (a patch's snapshot)."""
        p, ground, obstacles = self._entries(verdicts, flags, pos, nor, slots)
        ok_g = self.ground.refile(slots, *ground, p)
        ok_o = self.obstacles.refile(slots, *obstacles, p)
        if not (ok_g and ok_o):  # file anew (every live slot) what could not be refiled
            live = np.flatnonzero((flags[:n_slots] & S.ALIVE) != 0)
            p, ground, obstacles = self._entries(verdicts, flags, pos, nor, live)
            if not ok_g:
                self.ground.file_anew(n_slots, live, *ground, p)
            if not ok_o:
                self.obstacles.file_anew(n_slots, live, *obstacles, p)
        n_o = self.obstacles.n_used
        return GroundSupport.over(
            nodes=self.ground.buckets(),
            normals=self.ground.aux[: self.ground.n_used],
            obstacles=self.obstacles.buckets(),
            depth=self.obstacles.aux[:n_o, 0],
            radius=self.radius,
            body=self.body,
            max_slope=self.max_slope,
            clearance=self.clearance,
        )

    def _entries(
        self,
        v: SupportVerdicts,
        flags: NDArray[np.uint8],
        pos: NDArray[np.float64],
        nor: NDArray[np.float64],
        slots: NDArray[np.int64],
    ) -> tuple[NDArray[np.float64], Entries, Entries]:
        """(positions (D, 3), ground (member (2, D), aux (2, D, 3): normals), obstacles
        (member (2, D), aux (2, D, 1): depth)) of ``slots``, as ``support_points`` files them:
        ground = candidates (their normal), then UNKNOWN nodes (level); obstacles =
        obstacle nodes (a drop marker down to a body height), then candidates at a
        drop's edge (down to a step)."""
        f = flags[slots]
        alive = (f & S.ALIVE) != 0
        cand = alive & v.candidate[slots]
        unknown = alive & ((f & S.UNKNOWN) != 0)
        obst = alive & v.obstacle[slots]
        edge = cand & v.at_edge[slots]
        d = len(slots)
        g_aux = np.empty((2, d, 3))
        g_aux[0] = nor[slots]
        g_aux[1] = (0.0, 0.0, 1.0)
        step, height = self.body.max_step_height, self.body.height
        o_aux = np.empty((2, d, 1))
        o_aux[0, :, 0] = np.where(v.drop[slots], height, step)
        o_aux[1, :, 0] = step
        p = np.ascontiguousarray(pos[slots])
        return p, (np.stack([cand, unknown]), g_aux), (np.stack([obst, edge]), o_aux)
