"""``diagnostic_msgs/DiagnosticArray`` of the node's status, for ``/diagnostics``
(``rqt_robot_monitor``, ``diagnostic_aggregator``): four statuses named
``topo_nav: inputs``, ``map``, ``planner``, ``goal``, each with an OK/WARN/ERROR level,
a one-line message and its values as key/value pairs. Built from ``status_dict`` (the
same numbers as ``~/status``), so it has no state of its own.
"""

from __future__ import annotations

import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from topo_nav.bridges.ros2.conversions import header

#: Clouds or a robot pose older than this (s) make ``inputs`` WARN.
STALE_S = 2.0
#: A cloud rate below this share of the sensor's rate makes ``inputs`` WARN (clouds lost
#: on the way: DDS dropping a best-effort stream, a driver or LIO skipping scans).
RATE_SHARE = 0.8


def _kv(values: dict[str, Any]) -> list[KeyValue]:
    return [KeyValue(key=k, value="" if v is None else str(v)) for k, v in values.items()]


def _status(name: str, level: bytes, message: str, hardware_id: str, values: dict[str, Any]) -> Any:
    return DiagnosticStatus(
        level=level, name=f"topo_nav: {name}", message=message, hardware_id=hardware_id,
        values=_kv(values),
    )  # fmt: skip


def inputs_level(status: dict[str, Any]) -> tuple[bytes, str]:
    cloud_age = status.get("cloud_age_s")
    tf_age = status.get("transform_age_s")
    if cloud_age is None:
        return DiagnosticStatus.WARN, "no cloud received yet"
    if tf_age is None:
        return DiagnosticStatus.WARN, "no robot pose in TF yet"
    if cloud_age > STALE_S:
        return DiagnosticStatus.WARN, f"no cloud for {cloud_age:.1f} s"
    if tf_age > STALE_S:
        return DiagnosticStatus.WARN, f"robot pose {tf_age:.1f} s old"
    rate, expected = status.get("cloud_rate_hz"), status.get("sensor_rate_hz")
    if rate is not None and expected and rate < RATE_SHARE * expected:
        return DiagnosticStatus.WARN, f"clouds at {rate:.1f} Hz, the sensor gives {expected:g} Hz"
    return DiagnosticStatus.OK, "clouds and transforms arriving"


def diagnostic_array(status: dict[str, Any], *, stamp: float) -> DiagnosticArray:
    """The four statuses of ``status`` (the node's ``status_dict``) at ``stamp`` (s)."""
    hw = str(status.get("robot_id", "robot"))
    drops = dict(status.get("drops", {}))
    level, msg = inputs_level(status)
    inputs = _status(
        "inputs", level, msg, hw,
        {
            "cloud_rate_hz": status.get("cloud_rate_hz"),
            "sensor_rate_hz": status.get("sensor_rate_hz"),
            "cloud_age_s": status.get("cloud_age_s"),
            "transform_age_s": status.get("transform_age_s"),
            "tf_lookup_ms": status.get("tf_lookup_ms"),
            "cloud_lag_ms_p90": (status.get("cloud_lag_ms") or {}).get("p90"),
            "pending_clouds": status.get("pending_clouds"),
            "mount": status.get("mount"),
            **{f"drops.{k}": v for k, v in sorted(drops.items())},
        },
    )  # fmt: skip
    nodes = int(status.get("nodes", 0))
    map_level = DiagnosticStatus.OK if nodes else DiagnosticStatus.WARN
    map_status = _status(
        "map", map_level, f"{nodes} nodes" if nodes else "empty map", hw,
        {"nodes": nodes, "traversable": status.get("traversable"),
         "revision": status.get("revision"), "frames": status.get("frames"),
         "last_cloud_ms": status.get("last_cloud_ms"), "map_loaded": status.get("map_loaded")},
    )  # fmt: skip
    latency = status.get("plan_latency_ms")
    failures = int(status.get("plan_failures", 0))
    planner = _status(
        "planner", DiagnosticStatus.OK, "ok" if not failures else f"{failures} failed plans", hw,
        {"planner": status.get("planner"), "last_plan_ms": status.get("last_plan_ms"),
         "plan_latency_ms": latency, "failures": failures},
    )  # fmt: skip
    goal = status.get("goal")
    goal_level = DiagnosticStatus.WARN if goal == "aborted" else DiagnosticStatus.OK
    goal_status = _status(
        "goal", goal_level, str(goal or "idle"), hw,
        {"state": goal, "lifecycle": status.get("lifecycle")},
    )  # fmt: skip
    arr = DiagnosticArray(header=header("", stamp))
    arr.status = [inputs, map_status, planner, goal_status]
    return arr


def finite_or_none(value: float, digits: int = 3) -> float | None:
    return round(value, digits) if math.isfinite(value) else None
