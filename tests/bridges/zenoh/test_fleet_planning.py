"""Issue 15, first "done when": robot B, in its own frame (180° and 5 m off, unknown to
it), aligns to robot A's map once they overlap and reaches a goal in A's room that it
has never seen, on a path within 10 % of the shortest known path (real Zenoh, separate
processes; the figures of both modes: ``python -m tests.bridges.zenoh.fleet_run``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.bridges.zenoh.conftest import Router
from tests.bridges.zenoh.fleet_run import build_map_a, run_b

pytest.importorskip("small_gicp")


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_robot_b_aligns_and_plans_into_room_a_on_the_fleet_map(
    router: Router, tmp_path: Path
) -> None:
    map_a = build_map_a(tmp_path / "alpha.topomap")
    r = run_b(router, map_a, "fleet")
    print(  # the figures of the note (pytest -rP shows them)
        f"fleet: driven {r.get('driven_m')} m, shortest known {r.get('shortest_known_m')} m, "
        f"alignment {r.get('align_error_m')} m / {r.get('align_error_deg')} deg, first plan "
        f"{r.get('first_plan')}, fleet map when the goal came {r.get('fleet_map_at_goal')}"
    )
    assert r["exit"] == {"alpha": 0, "bravo": 0}, f"a node did not stop cleanly: {r.get('stderr')}"
    assert r["align_error_m"] <= 0.10, (
        f"alignment off by {r['align_error_m']:.3f} m: {r['alignment']}"
    )
    assert r["align_error_deg"] <= 2.0, f"alignment off by {r['align_error_deg']:.2f}°"
    assert r["goal_reply"]["accepted"], f"the goal in room A was refused: {r['goal_reply']}"
    assert not r["first_plan"]["subgoal"], (
        f"on the fleet map the goal must be known (no exploring); B's fleet map when the goal "
        f"came: {r['fleet_map_at_goal']}"
    )
    assert r["goal"]["status"] == "succeeded", f"robot B did not reach room A: {r['goal']}"
    ratio = r["driven_m"] / r["shortest_known_m"]
    assert ratio <= 1.10, (
        f"robot B drove {r['driven_m']:.2f} m, {100 * (ratio - 1):.1f} % over the shortest "
        f"known path ({r['shortest_known_m']:.2f} m)"
    )
    assert r["b_status"]["collided"] is False, "robot B collided"
