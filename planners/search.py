"""Compiled Dijkstra / A* on a ``TraversableGraph`` with early exit.

One kernel serves both: A* is Dijkstra with the Euclidean distance to the goal added to
the heap key (``heuristic=1``). The open list is a binary heap with lazy deletion; the
per-node arrays are reused across queries and validated by a generation stamp, so a
query costs what it explores, not the size of the graph. The kernel runs in slices of
``max_pops`` expansions and keeps its state in the workspace arrays, so the Python driver
can poll a cancel token and the time budget between slices.
"""

from __future__ import annotations

import math
import threading
import time

import numba as nb
import numpy as np
from numpy.typing import NDArray

from topo_nav.planners.errors import NoPathFound, PlanningCancelled, PlanningTimedOut
from topo_nav.planners.graph import TraversableGraph
from topo_nav.planners.plan import CancelToken

FOUND, EXHAUSTED, BUDGET = 0, 1, 2
SLICE_POPS = 50_000  # expansions between cancel/timeout checks (≈ 1–3 ms)
_MAX_GEN = int(np.iinfo(np.int32).max) - 1
_EMPTY = np.zeros(0, np.bool_)


@nb.njit(cache=True, inline="always")
def _push(keys: NDArray[np.float64], nodes: NDArray[np.int32], n: int, key: float, v: int) -> int:
    i = n
    keys[i] = key
    nodes[i] = v
    while i > 0:
        p = (i - 1) >> 1
        if keys[p] <= keys[i]:
            break
        keys[p], keys[i] = keys[i], keys[p]
        nodes[p], nodes[i] = nodes[i], nodes[p]
        i = p
    return n + 1


@nb.njit(cache=True, inline="always")
def _pop(keys: NDArray[np.float64], nodes: NDArray[np.int32], n: int) -> int:
    """Remove the root (read it before the call); returns the new size."""
    n -= 1
    keys[0] = keys[n]
    nodes[0] = nodes[n]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= n:
            break
        c = left
        if left + 1 < n and keys[left + 1] < keys[left]:
            c = left + 1
        if keys[i] <= keys[c]:
            break
        keys[c], keys[i] = keys[i], keys[c]
        nodes[c], nodes[i] = nodes[i], nodes[c]
        i = c
    return n


@nb.njit(cache=True)
def search_kernel(
    indptr: NDArray[np.int64],
    indices: NDArray[np.int32],
    weights: NDArray[np.float64],
    pos: NDArray[np.float64],
    srcs: NDArray[np.int64],
    src_cost: NDArray[np.float64],
    dst: int,
    heuristic: int,
    node_blocked: NDArray[np.bool_],
    edge_blocked: NDArray[np.bool_],
    dist: NDArray[np.float64],
    pred: NDArray[np.int32],
    seen: NDArray[np.int32],
    closed: NDArray[np.int32],
    gen: int,
    heap_keys: NDArray[np.float64],
    heap_nodes: NDArray[np.int32],
    heap_n: NDArray[np.int64],
    start: bool,
    max_pops: int,
) -> int:
    """Run up to ``max_pops`` expansions; FOUND, EXHAUSTED or BUDGET (call again with
    ``start=False`` to resume). The search starts from every ``srcs[k]`` at cost
    ``src_cost[k]`` (one source with cost 0 for a plain query; several for a first
    mile). ``node_blocked``/``edge_blocked`` may be empty."""
    use_nb = len(node_blocked) > 0
    use_eb = len(edge_blocked) > 0
    gx, gy, gz = pos[dst, 0], pos[dst, 1], pos[dst, 2]
    n = heap_n[0]
    if start:
        n = 0
        for k in range(len(srcs)):
            src = srcs[k]
            if seen[src] == gen and dist[src] <= src_cost[k]:
                continue
            dist[src] = src_cost[k]
            pred[src] = -1
            seen[src] = gen
            h = src_cost[k]
            if heuristic:
                dx, dy, dz = pos[src, 0] - gx, pos[src, 1] - gy, pos[src, 2] - gz
                h += math.sqrt(dx * dx + dy * dy + dz * dz)
            n = _push(heap_keys, heap_nodes, n, h, src)
    pops = 0
    while n > 0:
        u = heap_nodes[0]
        n = _pop(heap_keys, heap_nodes, n)
        if closed[u] == gen:
            continue
        closed[u] = gen
        if u == dst:
            heap_n[0] = n
            return FOUND
        du = dist[u]
        for e in range(indptr[u], indptr[u + 1]):
            if use_eb and edge_blocked[e]:
                continue
            v = indices[e]
            if closed[v] == gen or (use_nb and node_blocked[v]):
                continue
            nd = du + weights[e]
            if seen[v] != gen or nd < dist[v]:
                seen[v] = gen
                dist[v] = nd
                pred[v] = u
                key = nd
                if heuristic:
                    dx, dy, dz = pos[v, 0] - gx, pos[v, 1] - gy, pos[v, 2] - gz
                    key += math.sqrt(dx * dx + dy * dy + dz * dz)
                n = _push(heap_keys, heap_nodes, n, key, v)
        pops += 1
        if pops >= max_pops:
            heap_n[0] = n
            return BUDGET
    heap_n[0] = n
    return EXHAUSTED


@nb.njit(cache=True)
def trace_back(pred: NDArray[np.int32], dst: int) -> NDArray[np.int64]:
    """Graph indices from the source to ``dst`` along ``pred``."""
    n = 0
    v = dst
    while v >= 0:
        n += 1
        v = pred[v]
    out = np.empty(n, np.int64)
    v = dst
    for i in range(n - 1, -1, -1):
        out[i] = v
        v = pred[v]
    return out


class SearchWorkspace:
    """Per-graph search arrays, reused across queries (guarded by a lock)."""

    def __init__(self, graph: TraversableGraph) -> None:
        n = graph.n_nodes
        self.graph = graph
        self.dist = np.zeros(n)
        self.pred = np.full(n, -1, np.int32)
        self.seen = np.zeros(n, np.int32)
        self.closed = np.zeros(n, np.int32)
        self.gen = 0
        cap = len(graph.indices) + 1
        self.heap_keys = np.empty(cap)
        self.heap_nodes = np.empty(cap, np.int32)
        self.heap_n = np.zeros(1, np.int64)
        self.lock = threading.Lock()

    def _next_gen(self) -> int:
        self.gen += 1
        if self.gen >= _MAX_GEN:
            self.seen[:] = 0
            self.closed[:] = 0
            self.gen = 1
        return self.gen

    def run(
        self,
        srcs: NDArray[np.int64],
        src_cost: NDArray[np.float64],
        dst: int,
        *,
        heuristic: bool,
        node_blocked: NDArray[np.bool_] | None = None,
        edge_blocked: NDArray[np.bool_] | None = None,
        cancel: CancelToken | None = None,
        deadline: float = math.inf,
    ) -> tuple[NDArray[np.int64], float]:
        """Cheapest path from any source (entered at its ``src_cost``) to ``dst`` (graph
        indices, starting at the source it came from) and its cost.

        Raises:
            NoPathFound, PlanningCancelled, PlanningTimedOut.
        """
        g = self.graph
        srcs = np.ascontiguousarray(srcs, np.int64)
        src_cost = np.ascontiguousarray(src_cost, np.float64)
        nb_arr = _EMPTY if node_blocked is None else node_blocked
        eb_arr = _EMPTY if edge_blocked is None else edge_blocked
        with self.lock:
            gen = self._next_gen()
            first = True
            while True:
                status = search_kernel(
                    g.indptr,
                    g.indices,
                    g.weights,
                    g.pos,
                    srcs,
                    src_cost,
                    dst,
                    1 if heuristic else 0,
                    nb_arr,
                    eb_arr,
                    self.dist,
                    self.pred,
                    self.seen,
                    self.closed,
                    gen,
                    self.heap_keys,
                    self.heap_nodes,
                    self.heap_n,
                    first,
                    SLICE_POPS,
                )
                first = False
                if status == FOUND:
                    return trace_back(self.pred, dst), float(self.dist[dst])
                if status == EXHAUSTED:
                    raise NoPathFound(
                        f"no traversable path from node {int(g.ids[srcs[0]])} "
                        f"to node {int(g.ids[dst])}"
                    )
                if cancel is not None and cancel.cancelled:
                    raise PlanningCancelled("planning cancelled by the caller")
                if time.perf_counter() > deadline:
                    raise PlanningTimedOut("planning took longer than its time budget")
