"""Bench sections ``planner`` and ``navigator``.

``planner``: the benchmark nav2_route's README reports (random start–goal queries on
square 4-connected lattices of 10 000, 90 000 and 1 000 000 nodes; its C++ Dijkstra:
0.232, 3.75 and 44.07 ms), with our compiled A* and Dijkstra through the full
``Planner.plan`` call (pose parsing, KD-tree snapping, search, ``Plan``: ``query_ms``)
and the compiled search alone (``search_ms``, what nav2_route times), and the networkx
planner on the 10 000 lattice as the in-process baseline.

``navigator``: ``replan_ms``, the time from a map change under the path (a node of the
path deleted and published) to the navigator holding the new plan: graph patch,
validity check and search, in the map-event callback; on lattices of 10⁴ and 10⁵ nodes
(8-connected by the proximity links), against the same events with the graph rebuilt
in full (``patch_max_share=0``) in the same process. With the default rules (drop
edges, ground-support links: ``graph_rules.rule_reach``) a patch re-applies them to
the ~800 nodes within ≈ 8 m of the change, so the quick run's lattices (3 600 and
10⁴ nodes) are the smallest on which that window stays under ``patch_max_share``.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

NAV2_ROUTE_MS = {10_000: 0.232, 90_000: 3.75, 1_000_000: 44.07}


def _queries(side: int, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 4) start x, y and goal x, y on distinct lattice nodes."""
    a = rng.integers(0, side, (n, 2))
    b = rng.integers(0, side, (n, 2))
    same = np.all(a == b, axis=1)
    b[same, 0] = (b[same, 0] + 1) % side
    return np.hstack([a, b]).astype(np.float64)


def _time_queries(planner: Any, m: Any, q: np.ndarray) -> tuple[float, float, float, float]:
    """(mean ms, p95 ms, mean cost, median ms) of ``planner.plan`` over the queries (the
    median next to the mean: on a shared machine a few preempted queries make the mean)."""
    times, costs = [], []
    for sx, sy, gx, gy in q:
        t0 = time.perf_counter()
        plan = planner.plan(m, (sx, sy), (gx, gy))
        times.append(time.perf_counter() - t0)
        costs.append(plan.cost)
    t = 1e3 * np.array(times)
    return float(t.mean()), float(np.percentile(t, 95)), float(np.mean(costs)), float(np.median(t))


def _time_searches(planner: Any, m: Any, q: np.ndarray, side: int, heuristic: bool) -> float:
    """Mean ms of the compiled search alone between the queries' nodes (what
    nav2_route's figure measures: ``findRoute`` on node ids, no snapping)."""
    ws = planner.workspace(m)
    zero = np.zeros(1)
    times = []
    for sx, sy, gx, gy in q.astype(np.int64):
        src = np.array([sy * side + sx], np.int64)
        t0 = time.perf_counter()
        ws.run(src, zero, int(gy * side + gx), heuristic=heuristic)
        times.append(time.perf_counter() - t0)
    return float(1e3 * np.mean(times))


def run_planner(quick: bool) -> dict[str, Any]:
    from topo_nav.planners import PlannerParams, get_planner
    from topo_nav.planners.graph_planners import GraphPlanner
    from topo_nav.planners.synthetic import lattice_map

    # a route graph, not a learned map: plan on exactly its edges
    params = PlannerParams(
        clearance=0.0,
        link_radius_cells=0.0,
        ground_link_cells=0.0,
        shortcut=False,
        first_mile_radius=0.0,
    )
    sides = (30, 60, 100) if quick else (100, 300, 1000)
    n_queries = 100 if quick else 1000
    rng = np.random.default_rng(0)
    import os

    out: dict[str, Any] = {
        "protocol": "uniform random start/goal nodes, 4-connected lattice",
        "load_before": round(os.getloadavg()[0], 2),
    }
    for side in sides:
        n = side * side
        t0 = time.perf_counter()
        m = lattice_map(side)
        build_map = time.perf_counter() - t0
        q = _queries(side, n_queries, rng)
        row: dict[str, Any] = {"nodes": n, "queries": n_queries, "map_build_s": round(build_map, 3)}
        for name in ("astar", "dijkstra"):
            planner = get_planner(name, params)
            t0 = time.perf_counter()
            planner.plan(m, q[0, :2], q[0, 2:])  # compiles and builds the CSR graph
            row[f"{name}_first_call_s"] = round(time.perf_counter() - t0, 3)
            mean, p95, cost, median = _time_queries(planner, m, q)
            row[f"{name}_query_ms"] = round(mean, 4)
            row[f"{name}_query_median_ms"] = round(median, 4)
            row[f"{name}_query_p95_ms"] = round(p95, 4)
            row[f"{name}_search_ms"] = round(
                _time_searches(planner, m, q, side, heuristic=name == "astar"), 4
            )
            row["mean_cost"] = round(cost, 3)
        row["query_ms"] = row["astar_query_ms"]
        row["search_ms"] = row["astar_search_ms"]
        if n in NAV2_ROUTE_MS:
            row["nav2_route_ms"] = NAV2_ROUTE_MS[n]
            row["search_vs_nav2_route"] = round(row["search_ms"] / NAV2_ROUTE_MS[n], 3)
            row["query_vs_nav2_route"] = round(row["query_ms"] / NAV2_ROUTE_MS[n], 3)
        out[f"lattice_{n}"] = row
        if side == sides[0] or n == 10_000:
            baseline_side, baseline_m, baseline_q = side, m, q
    # the default rules (issue 17: ground-support links, any-angle shortcut) on the same
    # 10 000 lattice and queries: the denser graph's planning time against the target
    dense = dataclasses.replace(
        params, ground_link_cells=PlannerParams().ground_link_cells, shortcut=True
    )
    dense_astar = get_planner("astar", dense)
    assert isinstance(dense_astar, GraphPlanner)
    t0 = time.perf_counter()
    g = dense_astar.graph(baseline_m)
    build_s = time.perf_counter() - t0
    mean, p95, _, median = _time_queries(dense_astar, baseline_m, baseline_q)
    # where the time goes: the same graph and queries without the shortcut's walks
    bare = get_planner("astar", dataclasses.replace(dense, shortcut=False))
    bare.plan(baseline_m, baseline_q[0, :2], baseline_q[0, 2:])
    b_mean, b_p95, _, b_median = _time_queries(bare, baseline_m, baseline_q)
    out["default_rules"] = {
        "nodes": baseline_side * baseline_side,
        "edges": int(len(g.indices) // 2),
        "graph_build_s": round(build_s, 3),
        "astar_query_ms": round(mean, 4),
        "astar_query_median_ms": round(median, 4),
        "astar_query_p95_ms": round(p95, 4),
        "no_shortcut_query_ms": round(b_mean, 4),
        "no_shortcut_query_median_ms": round(b_median, 4),
        "no_shortcut_query_p95_ms": round(b_p95, 4),
        "note": "ground-support links (3 cells) and the shortcut on; clearance 0; "
        "no_shortcut_*: the same graph and queries, the node path as planned",
    }
    # networkx on the 10 000 lattice (or the smallest in quick mode), same queries
    nx_planner = get_planner("networkx", params)
    astar = get_planner("astar", params)
    nq = 20 if quick else 100
    sub = baseline_q[:nq]
    nx_planner.plan(baseline_m, sub[0, :2], sub[0, 2:])
    astar.plan(baseline_m, sub[0, :2], sub[0, 2:])
    nx_mean, _, nx_cost, _ = _time_queries(nx_planner, baseline_m, sub)
    a_mean, _, a_cost, _ = _time_queries(astar, baseline_m, sub)
    out["networkx_query_ms"] = round(nx_mean, 3)
    out["networkx_nodes"] = baseline_side * baseline_side
    out["networkx_queries"] = nq
    out["astar_same_queries_ms"] = round(a_mean, 4)
    out["speedup_vs_networkx"] = round(nx_mean / a_mean, 1)
    out["same_costs_as_networkx"] = bool(abs(nx_cost - a_cost) < 1e-6 * max(1.0, a_cost))
    out["load_after"] = round(os.getloadavg()[0], 2)
    out["targets"] = {"query_ms": "<= nav2_route_ms", "speedup_vs_networkx": ">= 10"}
    out["note"] = (
        "query_ms: the whole Planner.plan call (pose parsing, KD-tree snapping, search, "
        "Plan); search_ms: the compiled search alone between node ids, as nav2_route's "
        "findRoute is timed"
    )
    return out


def _replans(side: int, reps: int, params: Any) -> tuple[np.ndarray, np.ndarray, Any]:
    """(wall ms, CPU ms, the planner) of ``reps`` replans on a side × side lattice (0.5 m):
    each deletes the middle node of the current plan and publishes the change."""
    from topo_nav.core.robots import load_profile
    from topo_nav.navigation.navigator import GoalStatus, Navigator, make_planner
    from topo_nav.navigation.source import MapSource
    from topo_nav.planners.synthetic import lattice_map

    robot = load_profile("crawler")
    m = lattice_map(side, spacing=0.5)
    source = MapSource(m)
    planner = make_planner(robot, params)
    nav = Navigator(mapper=source, robot=robot, planner=planner)
    far = 0.5 * (side - 1)
    nav.step(np.eye(4), 0.0)
    handle = nav.go_to((far, far))
    assert handle.status is GoalStatus.ACTIVE
    wall, cpu = [], []
    for _ in range(reps):
        plan = nav.plan
        assert plan is not None
        victim = int(plan.node_ids[len(plan) // 2])
        m.remove_node(victim)
        c0, t0 = time.process_time(), time.perf_counter()
        source.publish()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        new = nav.plan
        assert new is not None and new is not plan and victim not in new.node_ids
    return 1e3 * np.array(wall), 1e3 * np.array(cpu), planner


def run_navigator(quick: bool) -> dict[str, Any]:
    import os
    from dataclasses import replace

    from topo_nav.planners import PlannerParams

    params = PlannerParams(clearance=0.2)
    out: dict[str, Any] = {
        "event": "a node of the path ahead deleted, then published",
        "load_before": round(os.getloadavg()[0], 2),
    }
    sides = (60, 100) if quick else (100, 317)
    reps = 20 if quick else 50
    for side in sides:
        n = side * side
        wall, cpu, planner = _replans(side, reps, params)
        # the baseline: the same events, the graph rebuilt whole on each (fewer at 10⁵)
        base_reps = reps if n <= 10_000 else max(reps // 5, 5)
        b_wall, b_cpu, _ = _replans(side, base_reps, replace(params, patch_max_share=0.0))
        graphs = planner.graphs
        counts = graphs.counts
        row = {
            "nodes": n,
            "replans": reps,
            "replan_ms": round(float(wall.mean()), 3),
            "replan_median_ms": round(float(np.median(wall)), 3),
            "replan_p90_ms": round(float(np.percentile(wall, 90)), 3),
            "replan_p95_ms": round(float(np.percentile(wall, 95)), 3),
            "replan_min_ms": round(float(wall.min()), 3),
            "replan_cpu_median_ms": round(float(np.median(cpu)), 3),
            "graph_patches": counts["patches"],
            "graph_builds": counts["builds"],
            "patch_window_nodes": graphs.last_window,
            "rebuild_replans": base_reps,
            "rebuild_replan_ms": round(float(b_wall.mean()), 3),
            "rebuild_replan_median_ms": round(float(np.median(b_wall)), 3),
            "rebuild_replan_cpu_median_ms": round(float(np.median(b_cpu)), 3),
            "speedup_vs_rebuild": round(float(np.median(b_wall) / np.median(wall)), 1),
        }
        out[f"lattice_{n}"] = row
        out["replan_ms"] = row["replan_ms"]
        out["replan_nodes"] = n
        if n == 10_000:
            out["replan_ms_1e4"] = row["replan_ms"]
        if n >= 100_000:
            out["replan_ms_1e5"] = row["replan_ms"]
    out["load_after"] = round(os.getloadavg()[0], 2)
    out["targets"] = {"replan_ms_1e4": "<= 10", "replan_ms_1e5": "<= 30"}
    out["note"] = (
        "replan_ms: mean wall time of the map event (graph patch, path check, new plan); "
        "cpu: process time of the same; rebuild_*: the same events with the graph rebuilt "
        "whole; load_*: the 1-min load average (a 2-core machine shared with other jobs "
        "inflates wall time)"
    )
    return out
