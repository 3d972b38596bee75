"""Bench section ``ros2``: cloud-to-plan latency over real DDS, and decoder fuzzing.

``cloud_to_plan_ms``: ``topo-nav ros2-sim`` (demo world, wall-clock stamps) and
``topo-nav ros2`` run as two processes on a private domain, loopback only; this process
sends a goal behind the crate and records every ``plan`` message. The node stamps a
plan with the stamp of the cloud whose map update it was made on, so receipt time −
header stamp is the whole path: sim publishes TF and the cloud → DDS → decode → TF
lookups (the cloud placed in ``map`` at its stamp, base and sensor poses) → ATC-DT update
→ replan → publish → DDS → here. ``tf_lookup_ms``: the node's median cost of those lookups
per cloud.
``node_plan_ms`` is the node's own measure (cloud received → plan published).
``cloud_lag_ms``: every mapped cloud's age when mapped (the node's clock − its stamp:
DDS, queueing, TF waits and mapping), over the last minute, from ``~/status``; unlike the
plans, which come only when a map update changes the plan, it counts every cloud.
``lifecycle``: after the run the node is walked deactivate → cleanup → configure →
activate through ``~/change_state``: its own time per transition and the client's
round trip (``transition_ms_at_start``: the autostart's configure and activate, the
first configure paying the kernel warm-up).
``fuzz``: PointCloud2 messages through CDR and the decoder.
"""

from __future__ import annotations

import importlib.util
import math
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np


def _latency(quick: bool) -> dict[str, Any]:
    import json

    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path as PathMsg
    from sensor_msgs.msg import PointCloud2
    from std_msgs.msg import String

    from topo_nav.bridges.ros2 import conversions as C
    from topo_nav.bridges.ros2 import qos
    from topo_nav.bridges.ros2.harness import Client, NodeProcess, free_domain, wait_until
    from topo_nav.core.pose import pose_from_xyyaw

    duration = 20.0 if quick else 60.0
    domain = free_domain()
    with tempfile.TemporaryDirectory() as tmp:
        logs = Path(tmp)
        sim = NodeProcess(["ros2-sim", "--world", "demo"], domain=domain, log_dir=logs, name="sim")
        nav = NodeProcess(["ros2", "--robot", "crawler"], domain=domain, log_dir=logs, name="nav")
        client = Client(domain, name="bench_client")
        try:
            plans = client.topic("plan", PathMsg, qos.LATCHED)
            client.topic("topo_nav/status", String, qos.LATCHED)

            def status() -> dict[str, Any]:
                msg = client.last("topo_nav/status")
                return json.loads(msg.data) if msg is not None else {}

            client.wait_active(log=lambda: nav.text() + sim.text())
            wait_until(lambda: status().get("nodes", 0) > 20, 120, "the node's first map")
            first_transitions = dict(status().get("transition_ms") or {})
            goal_pub = client.node.create_publisher(PoseStamped, "goal_pose", qos.COMMAND)
            wait_until(lambda: goal_pub.get_subscription_count() > 0, 10, "goal_pose subscriber")
            clouds = client.topic("cloud_registered", PointCloud2, qos.SENSOR)
            goals = [(7.5, 0.0), (0.0, 2.5), (7.5, -2.5), (0.0, -2.5), (7.5, 2.5)]
            sent, last_sent = 0, -math.inf
            node_ms: list[float] = []
            deadline = time.monotonic() + duration
            while time.monotonic() < deadline:
                st = status()
                if st.get("plan_latency_ms") is not None:
                    node_ms.append(float(st["plan_latency_ms"]))
                idle = st.get("goal") in (None, "succeeded", "aborted", "rejected", "canceled")
                if idle and time.monotonic() - last_sent > 3.0:
                    # far goals, mostly in unknown space: the sub-goal moves as the map
                    # grows, so map updates keep causing replans
                    x, y = goals[sent % len(goals)]
                    sent += 1
                    last_sent = time.monotonic()
                    goal_pub.publish(
                        C.pose_stamped_from_matrix(
                            pose_from_xyyaw(x, y, 0.0), frame_id="map", stamp=0.0
                        )
                    )
                time.sleep(0.5)
            cloud_stamps = {C.stamp_seconds(m.header.stamp) for _, m in clouds}
            # a plan caused by a cloud's map update carries that cloud's stamp; plans
            # answering a new goal carry the node's clock and are left out
            samples = [
                1e3 * (t - C.stamp_seconds(m.header.stamp))
                for t, m in plans
                if C.stamp_seconds(m.header.stamp) in cloud_stamps
            ]
            goal_plans = len(plans) - len(samples)
            final = status()
            lifecycle = _lifecycle_round(client, status)
        finally:
            client.close()
            nav.stop()
            sim.stop()
    arr = np.asarray(samples)
    node_arr = np.unique(np.asarray(node_ms))
    return {
        "plans_after_cloud": len(samples),
        "plans_after_goal": goal_plans,
        "goals_sent": sent,
        "cloud_to_plan_ms": {
            "median": _r(np.median(arr)) if len(arr) else None,
            "p90": _r(np.percentile(arr, 90)) if len(arr) else None,
            "max": _r(arr.max()) if len(arr) else None,
        },
        "node_plan_ms_median": _r(np.median(node_arr)) if len(node_arr) else None,
        "cloud_lag_ms": final.get("cloud_lag_ms"),
        "map_nodes": final.get("nodes"),
        "frames": final.get("frames"),
        "cloud_processing_ms_last": final.get("last_cloud_ms"),
        "tf_lookup_ms": final.get("tf_lookup_ms"),
        "transition_ms_at_start": first_transitions,
        "lifecycle": lifecycle,
        "drops": final.get("drops"),
        "seconds": duration,
    }


def _lifecycle_round(client: Any, status: Any) -> dict[str, Any]:
    """Deactivate, clean up, configure and activate the running node through
    ``~/change_state`` (as ``nav2_lifecycle_manager`` does): the node's own time per
    transition (``transition_ms``) and the client's round trip per call (ms)."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    from topo_nav.bridges.ros2.harness import wait_until

    steps = [
        ("deactivate", Transition.TRANSITION_DEACTIVATE),
        ("cleanup", Transition.TRANSITION_CLEANUP),
        ("configure", Transition.TRANSITION_CONFIGURE),
        ("activate", Transition.TRANSITION_ACTIVATE),
    ]
    round_trip: dict[str, float] = {}
    for name, tid in steps:
        t0 = time.perf_counter()
        req = ChangeState.Request(transition=Transition(id=tid))
        res = client.call(ChangeState, "/topo_nav/change_state", req, 60)
        round_trip[name] = round(1e3 * (time.perf_counter() - t0), 1)
        if not res.success:
            return {"failed": name, "call_ms": round_trip}
    since = time.time()
    wait_until(lambda: client.messages["topo_nav/status"][-1][0] > since, 20, "a new status")
    return {"node_ms": status().get("transition_ms"), "call_ms": round_trip}


def _r(x: float) -> float:
    return round(float(x), 2) if math.isfinite(float(x)) else float("nan")


def run(quick: bool) -> dict[str, Any]:
    if importlib.util.find_spec("rclpy") is None:
        return {"skipped": "the ros2 extra is not installed"}
    from topo_nav.bridges.ros2 import fuzz

    rep = fuzz.run(2_000 if quick else 10_000)
    out: dict[str, Any] = {"fuzz": rep.as_dict()}
    out["fuzz"].pop("refusal_kinds")
    out["fuzz"]["messages_per_s"] = round(rep.messages / max(rep.seconds, 1e-9))
    load_before = os.getloadavg()[0]
    out.update(_latency(quick))
    out["load_average_1min"] = [round(load_before, 2), round(os.getloadavg()[0], 2)]
    out["python"] = sys.version.split()[0]
    return out
