"""Robot A's room, robot B in its own frame: the run behind issue 15's first "done when".

Robot A's map of ``fleet-rooms`` (room A and the hall) is learned in this process by
the real mapper on simulated scans (``map_world``) and served by a ``topo-nav zenoh``
process in the fleet frame (A's frame, given identity). Robot B runs ``topo-nav zenoh
--sim fleet-rooms --own-frame --alignment estimate`` in another process, started in
the hall at (5, 0) facing west: its frame is 180° and 5 m off A's and it does not know
it. B drives two short legs in the hall (own-frame goals), registers its map against
A's, and is then sent a goal in A's room, in the fleet frame, that it has never seen.

Used by ``test_fleet_planning.py`` (fleet mode) and, for the figures of both modes::

    .venv/bin/python -m tests.bridges.zenoh.fleet_run --json out/fleet_ab.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from tests.bridges.zenoh.conftest import Router, wait_until
from tests.bridges.zenoh.test_node import Listener, NodeProc, ask

WORLD = "topo_nav/sim/worlds/fleet-rooms.yaml"
B_START = (5.0, 0.0, math.pi)  # world = fleet frame (A starts at the origin)
GOAL = (-2.0, 2.0)  # room A, north-west: never in B's view from the hall
LEGS = ((0.8, 1.0), (-0.5, -1.0))  # B's own frame: a short loop in the hall


def build_map_a(path: Path) -> Path:
    """Learn robot A's map (room A, then the hall through the door) and save it."""
    from topo_nav.apps.build.world import map_world
    from topo_nav.sim import load_world

    result = map_world(load_world(WORLD), seed=0)
    assert result.source.success, "robot A did not complete its tasks in fleet-rooms"
    result.mapper.map_.save(path)
    return path


def shortest_known(fleet_map: Any, start: tuple[float, float], goal: tuple[float, float]) -> float:
    """Length (m) of the shortest path on ``fleet_map`` (A* with α = 0: pure length)."""
    from topo_nav.planners import PlannerParams, get_planner

    plan = get_planner("astar", PlannerParams(alpha=0.0)).plan(fleet_map, start, goal)
    return float(plan.length)


def run_b(router: Router, map_a: Path, plan_on: str, *, timeout: float = 300.0) -> dict[str, Any]:
    """One run of robot B (``plan_on`` own or fleet); returns its figures."""
    from topo_nav.bridges.zenoh import decode_map, keys
    from topo_nav.maps.align import transform_error, transform_xyyaw

    lst = Listener(router.session)
    a = NodeProc("alpha", router, "--map", str(map_a))
    b = NodeProc(
        "bravo", router, "--sim", WORLD, "--start", ",".join(str(v) for v in B_START),
        "--own-frame", "--alignment", "estimate", "--plan-on", plan_on, "--rate", "0",
    )  # fmt: skip
    out: dict[str, Any] = {"plan_on": plan_on}

    def st() -> dict[str, Any]:
        return lst.get("topo_nav/bravo/status") or {}

    def goal_done(gid: int) -> bool:
        g = st().get("goal") or {}
        return g.get("id") == gid and g.get("status") in ("succeeded", "aborted", "canceled")

    try:
        wait_until(st, timeout, "robot B's first status")
        for x, y in LEGS:
            reply = ask(router, keys.robot_key("bravo", "goal"),
                        json.dumps({"x": x, "y": y, "frame": "bravo/odom"}).encode())  # fmt: skip
            assert reply["accepted"], f"robot B refused a leg in the hall: {reply}"
            gid = int(reply["id"])
            wait_until(partial(goal_done, gid), timeout, "robot B's leg in the hall", diagnose=st)
        # "once the maps overlap": an estimate made after B has seen the hall (an earlier
        # one from a few frames may have been adopted already, and is refined now)
        v0 = int(st()["sharing"]["frame"]["version"])
        wait_until(lambda: st()["sharing"]["frame"]["version"] > v0, timeout,
                   "robot B's alignment", diagnose=lambda: st()["sharing"]["frame"])  # fmt: skip
        frame = st()["sharing"]["frame"]
        x, y, z, yaw = frame["transform"]
        dt, dyaw = transform_error(
            transform_xyyaw(x, y, z, yaw), transform_xyyaw(*B_START[:2], 0.0, B_START[2])
        )
        out |= {"alignment": frame, "align_error_m": dt, "align_error_deg": math.degrees(dyaw)}
        # where B is when the goal is sent: its last pose (own frame, every scan) in the
        # fleet frame by the true transform (B is standing still after its legs)
        own = lst.all("topo_nav/bravo/pose")[-1]
        c, s_ = math.cos(B_START[2]), math.sin(B_START[2])
        start = (
            B_START[0] + c * own["x"] - s_ * own["y"],
            B_START[1] + s_ * own["x"] + c * own["y"],
        )
        # what B's planning map was built from when the goal is sent: its fleet map may
        # lag the new alignment by up to refresh_s (the goal makes it catch up)
        out["fleet_map_at_goal"] = st().get("fleet_map")
        t0 = time.monotonic()
        reply = ask(router, keys.robot_key("bravo", "goal"),
                    json.dumps({"x": GOAL[0], "y": GOAL[1], "frame": "map"}).encode())  # fmt: skip
        out["goal_reply"] = reply
        first_plan = wait_until(
            lambda: next((p for p in lst.all("topo_nav/bravo/plan") if p.get("goal_id") == reply["id"]), None),  # noqa: E501
            60.0, "robot B's first plan to the goal",
        )  # fmt: skip
        out["first_plan"] = {"length": first_plan["length"], "subgoal": first_plan["subgoal"]}
        n_pose = len(lst.all("topo_nav/bravo/pose"))
        wait_until(lambda: goal_done(reply["id"]), timeout, "robot B's goal in room A",
                   diagnose=st)  # fmt: skip
        g = st()["goal"]
        out["trajectory_own"] = [[p["x"], p["y"]] for p in lst.all("topo_nav/bravo/pose")[n_pose:]]
        out |= {"goal": g, "goal_wall_s": time.monotonic() - t0, "start": start}
        replies = [r.ok for r in router.session.get(f"{keys.FLEET_MAP}?robot=bravo", timeout=10.0)]
        fleet = decode_map(next(r for r in replies if r is not None).payload.to_bytes())
        out["fleet_nodes"] = len(fleet)
        out["fleet_xy"] = fleet.positions[:, :2].round(3).tolist()
        out["fleet_traversable"] = fleet.traversable.tolist()
        out["shortest_known_m"] = shortest_known(fleet, start, GOAL)
        out["driven_m"] = g["driven_m"]
        out["b_status"] = st()
    finally:
        for p in (b, a):
            rc, _, err = p.stop()
            out.setdefault("exit", {})[p.robot_id] = rc
            if rc != 0:
                out.setdefault("stderr", []).append(err[-2000:])
        for s in lst.subs:
            s.undeclare()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=Path("out/fleet_ab.json"))
    ap.add_argument("--modes", default="fleet,own")
    args = ap.parse_args()
    args.json.parent.mkdir(parents=True, exist_ok=True)
    map_a = build_map_a(args.json.with_suffix(".alpha.topomap"))
    results = {}
    for mode in args.modes.split(","):
        router = Router()
        try:
            results[mode] = run_b(router, map_a, mode, timeout=900.0)
        finally:
            router.close()
        r = results[mode]
        print(f"{mode}: driven {r.get('driven_m')} m, shortest known {r.get('shortest_known_m')}"
              f" m, alignment {r.get('align_error_m')} m / {r.get('align_error_deg')} deg, "
              f"goal {r.get('goal', {}).get('status')}", file=sys.stderr, flush=True)  # fmt: skip
    plot(results, args.json.with_suffix(".png"))
    for r in results.values():  # the picture has them; the JSON keeps the figures
        for key in ("fleet_xy", "fleet_traversable", "trajectory_own"):
            r.pop(key, None)
    args.json.write_text(json.dumps(results, indent=2, default=float))
    return 0


def plot(results: dict[str, Any], png: Path) -> None:
    """Fleet map and robot B's drive to the goal in each mode (fleet frame)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from topo_nav.io.figures import save_png
    from topo_nav.maps.align import apply, transform_xyyaw

    truth = transform_xyyaw(B_START[0], B_START[1], 0.0, B_START[2])
    fig, ax = plt.subplots(1, len(results), figsize=(6.5 * len(results), 4.5), squeeze=False)
    for a, (mode, r) in zip(ax[0], results.items(), strict=True):
        if "fleet_xy" in r:
            xy, tra = np.array(r["fleet_xy"]), np.array(r["fleet_traversable"], bool)
            a.scatter(xy[tra, 0], xy[tra, 1], s=3, c="0.75", label="fleet map: traversable")
            a.scatter(xy[~tra, 0], xy[~tra, 1], s=3, c="0.3", label="obstacle")
        if r.get("trajectory_own"):
            own = np.array(r["trajectory_own"])
            w = apply(truth, np.column_stack([own, np.zeros(len(own))]))
            a.plot(w[:, 0], w[:, 1], "tab:blue", lw=2, label=f"B, {r.get('driven_m')} m")
        a.plot(*GOAL, "r*", ms=14, label="goal")
        short = r.get("shortest_known_m", float("nan"))
        a.set(title=f"plan_on: {mode}; shortest known {short:.2f} m", aspect="equal",
              xlabel="x (m, fleet = A's frame)", ylabel="y (m)")  # fmt: skip
        a.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    save_png(fig, png, dpi=100)


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    raise SystemExit(main())
