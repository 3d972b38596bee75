"""``topo-nav zenoh --sim`` processes: goal API, pose/plan/status, sharing, clean stop."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.bridges.zenoh.conftest import ROOT, Router, wait_until, zenoh
from topo_nav.bridges.zenoh import keys
from topo_nav.maps import TopoMap

pytestmark = pytest.mark.slow  # topo-nav zenoh processes

TOPO_NAV = [sys.executable, "-c", "import sys; from topo_nav.cli import main; sys.exit(main())"]


class NodeProc:
    """``topo-nav zenoh …`` as a child process."""

    def __init__(self, robot_id: str, router: Router, *args: str) -> None:
        self.robot_id = robot_id
        argv = [*TOPO_NAV, "zenoh", "--robot-id", robot_id,
                "--connect", router.endpoint, "--quiet", *args]  # fmt: skip
        self.proc = subprocess.Popen(
            argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
            env=dict(os.environ, PYTHONUNBUFFERED="1"),
        )  # fmt: skip

    def stop(self, timeout: float = 30.0) -> tuple[int, str, str]:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        out, err = self.proc.communicate(timeout=timeout)
        return self.proc.returncode, out, err


class Listener:
    """Latest JSON put per key under ``topo_nav/**`` (status, pose, plan)."""

    def __init__(self, session: Any) -> None:
        self.latest: dict[str, dict[str, Any]] = {}
        self.history: dict[str, list[dict[str, Any]]] = {}
        self._lock = threading.Lock()
        self.subs = [session.declare_subscriber(f"topo_nav/*/{leaf}", self._on)
                     for leaf in ("status", "pose", "plan")]  # fmt: skip

    def _on(self, sample: zenoh.Sample) -> None:
        doc = json.loads(sample.payload.to_string())
        with self._lock:
            self.latest[str(sample.key_expr)] = doc
            self.history.setdefault(str(sample.key_expr), []).append(doc)

    def get(self, key: str) -> dict[str, Any] | None:
        with self._lock:
            return self.latest.get(key)

    def all(self, key: str) -> list[dict[str, Any]]:
        with self._lock:
            return list(self.history.get(key, []))


def ask(router: Router, key: str, payload: bytes) -> dict[str, Any]:
    replies = list(router.session.get(key, payload=payload, timeout=10.0))
    assert replies and replies[0].ok is not None, f"no answer on {key}"
    return dict(json.loads(replies[0].ok.payload.to_string()))


@pytest.fixture
def listener(router: Router) -> Iterator[Listener]:
    lst = Listener(router.session)
    yield lst
    for s in lst.subs:
        s.undeclare()


def test_two_sim_nodes_goal_api_sharing_and_clean_stop(
    router: Router, listener: Listener, tmp_path: Path
) -> None:
    saved = tmp_path / "alpha.topomap"
    a = NodeProc("alpha", router, "--sim", "demo", "--rate", "2", "--save", str(saved))
    b = NodeProc("bravo", router, "--robot", "diablo", "--sim", "demo", "--start", "0,2,0",
                 "--rate", "1")  # fmt: skip
    try:

        def peers_see_each_other() -> bool:
            sa, sb = listener.get("topo_nav/alpha/status"), listener.get("topo_nav/bravo/status")
            if sa is None or sb is None:
                return False
            pa, pb = sa["sharing"]["peers"].get("bravo"), sb["sharing"]["peers"].get("alpha")
            return bool(pa and pb and pa["alive"] and pb["alive"] and pa["nodes"] and pb["nodes"])

        def state() -> Any:
            out = {}
            for name in ("alpha", "bravo"):
                st = listener.get(f"topo_nav/{name}/status")
                keep = ("sim_time", "pose", "collided", "goal", "nodes")
                out[name] = st and {
                    **{k: st[k] for k in keep},
                    "peers": st["sharing"]["peers"],
                }
            return out

        # 10-18 s at load 11 on a warm numba cache; a start-up that compiles kernels (a
        # cold cache: a fresh clone, a changed kernel) took over 90 s at that load
        wait_until(peers_see_each_other, 240, "both nodes to see each other's maps", diagnose=state)
        # bad requests are answered with a reason, and the node keeps serving
        for payload, why in ((b"{not json", "JSON"), (b'{"x": 1.0}', "missing"),
                             (b'{"x": 1, "y": 0, "frame": "odom"}', "unknown frame"),
                             (b'{"x": "a", "y": 0}', "number"), (b"[]", "object")):  # fmt: skip
            reply = ask(router, keys.robot_key("alpha", "goal"), payload)
            assert reply["accepted"] is False and why in reply["reason"], reply
        reply = ask(router, keys.robot_key("alpha", "goal"), b'{"x": 1.5, "y": 1.2, "yaw": 0.0}')
        assert reply["accepted"] is True and isinstance(reply["id"], int), reply
        gid = reply["id"]
        plan = wait_until(
            lambda: (p := listener.get("topo_nav/alpha/plan")) and p["goal_id"] == gid and p,
            30, "a plan for the goal",
        )  # fmt: skip
        assert len(plan["poses"]) >= 1 and plan["frame"] == "map"

        def dist(pose: dict[str, Any]) -> float:
            return math.hypot(pose["x"] - 1.5, pose["y"] - 1.2)

        d0 = dist(listener.all("topo_nav/alpha/pose")[-1])
        wait_until(lambda: dist(listener.all("topo_nav/alpha/pose")[-1]) < d0 - 0.3, 60,
                   "alpha to move toward its goal")  # fmt: skip
        cancel = ask(
            router, keys.robot_key("alpha", "goal/cancel"), json.dumps({"id": gid}).encode()
        )
        assert cancel == {"accepted": True, "id": gid, "reason": "canceled"}
        again = ask(
            router, keys.robot_key("alpha", "goal/cancel"), json.dumps({"id": gid}).encode()
        )
        assert again["accepted"] is False
        # the status is put at status_hz on the node's loop: wait for one taken after the refusals
        wait_until(
            lambda: (st := listener.get("topo_nav/alpha/status")) is not None
            and st["counts"]["goals_refused"] >= 5,
            30, "a status counting the 5 refused goals", diagnose=state,
        )  # fmt: skip
        fleet = router.fleet_maps()
        assert set(fleet) == {"alpha", "bravo"}
        assert fleet["alpha"].robot_names == ["alpha", "bravo"]
    finally:
        code_a, out_a, err_a = a.stop()
        code_b, _, err_b = b.stop()
    assert code_a == 0, err_a[-2000:]
    assert code_b == 0, err_b[-2000:]
    final = json.loads(out_a)
    assert final["robot"] == "alpha" and final["nodes"] > 0
    assert TopoMap.load(saved).revision == final["revision"]  # saved on the way out


def test_sigkilled_node_is_kept_and_its_restart_from_the_saved_map_converges(
    router: Router, listener: Listener, tmp_path: Path
) -> None:
    """Real ``topo-nav zenoh --sim`` robots: bravo is SIGKILLed mid-stream, alpha keeps its
    last map and marks it gone; bravo restarts from its (older) saved map; alpha's fleet
    map ends equal to the merge of both robots' final saved maps."""
    a_map, a_fleet, b_map = (
        tmp_path / "a.topomap",
        tmp_path / "a_fleet.topomap",
        tmp_path / "b.topomap",
    )
    a = NodeProc("alpha", router, "--sim", "demo", "--rate", "2", "--save", str(a_map),
                 "--save-fleet", str(a_fleet))  # fmt: skip
    b = NodeProc("bravo", router, "--sim", "demo", "--start", "0,2,0", "--rate", "2",
                 "--save", str(b_map))  # fmt: skip
    b2 = None
    try:

        def bravo_at_alpha() -> dict[str, Any] | None:
            st = listener.get("topo_nav/alpha/status")
            return st["sharing"]["peers"].get("bravo") if st else None

        wait_until(lambda: (p := bravo_at_alpha()) and p["alive"] and p["last_seq"] > 30, 90,
                   "alpha to hear bravo")  # fmt: skip
        assert b_map.exists()
        b.proc.send_signal(signal.SIGKILL)
        b.proc.wait(timeout=10)
        gone = wait_until(lambda: (p := bravo_at_alpha()) and not p["alive"] and p, 20, "gone")
        assert gone["nodes"] > 0 and gone["gone_events"] == 1  # its last map is kept
        b2 = NodeProc("bravo", router, "--sim", "demo", "--start", "0,2,0", "--rate", "2",
                      "--map", str(b_map), "--save", str(b_map), "--duration", "8",
                      "--status-json", str(tmp_path / "b2.json"))  # fmt: skip
        code, _, err = (
            b2.stop(timeout=120) if b2.proc.wait(timeout=120) is not None else (1, "", "")
        )
        assert code == 0, err[-2000:]
        final_b = json.loads((tmp_path / "b2.json").read_text())
        wait_until(lambda: (p := bravo_at_alpha()) and p["epoch"] == final_b["sharing"]["epoch"]
                   and p["last_seq"] == final_b["sharing"]["seq"], 30,
                   "alpha to hear the restarted bravo's last delta")  # fmt: skip
    finally:
        code_a, out_a, err_a = a.stop()
        if b.proc.poll() is None:
            b.proc.kill()
    assert code_a == 0, err_a[-2000:]
    seen = json.loads(out_a)["sharing"]["peers"]["bravo"]
    assert seen["restarts"] == 1 and seen["gone_events"] >= 1
    from topo_nav.maps.merge import merge
    from topo_nav.maps.nodeset import NodeSet

    parts = [NodeSet.from_topomap(TopoMap.load(a_map), "alpha"),
             NodeSet.from_topomap(TopoMap.load(b_map), "bravo")]  # fmt: skip
    assert TopoMap.load(a_fleet) == merge(parts).map


def test_without_sim_the_node_serves_its_saved_map_and_refuses_goals(
    router: Router, tmp_path: Path
) -> None:
    from tests.maps.sharing_mapgen import random_history
    from topo_nav.maps.nodeset import NodeSet

    m = random_history(7, robot="solo", n_batches=10).map
    m.save(tmp_path / "solo.topomap")
    node = NodeProc("solo", router, "--map", str(tmp_path / "solo.topomap"))
    try:
        snap = wait_until(lambda: router.snapshot("solo", timeout=1.0), 60, "solo's snapshot")
        assert snap.same_content(NodeSet.from_topomap(m, "solo"))
        reply = ask(router, keys.robot_key("solo", "goal"), b'{"x": 1.0, "y": 1.0}')
        assert reply["accepted"] is False and "--sim" in reply["reason"]
    finally:
        code, _, err = node.stop()
    assert code == 0, err[-2000:]
