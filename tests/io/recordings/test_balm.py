"""The BALM hall: a real 64-beam LiDAR recording (45 scans, FAST-LIO topics) in, a map
out, scored against the floor and wall planes fitted to the recording's own points.

The map is built through the public path: ``open_recording`` → ``FrameMaker`` →
``GlobalMapper.process`` (``run_build``), with every point of every scan (no
subsampling). Figures measured on this machine (seed 0): floor nodes 96.4 %
traversable, wall nodes 99.8 % not traversable (a node whose normal the graph cannot
give takes the PCA of its own inputs, else it is unknown: docs/algorithms/atc_dt.md
§3); the bounds below leave room for float differences between machines, not for a
different algorithm. The same map plans 20 seeded floor pairs within 1.05 of the
straight line; a map of every eighth scan plans only 5 of them (xfail: issue 17 open);
a map of one scan has no traversable node with a default normal.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.io.export.nav2_loader import load_route_graph
from tests.io.recordings.planes import classify_nodes, floor_and_walls
from topo_nav.apps.build.recording import run_build
from topo_nav.apps.floor_pairs import floor_pairs, plan_pairs
from topo_nav.core.config import Config
from topo_nav.core.params.deletion import DeletionParams
from topo_nav.core.params.planner import PlannerParams
from topo_nav.core.robots import load_profile
from topo_nav.io.export import describe_map, export_map
from topo_nav.io.recordings import FrameMaker, open_recording
from topo_nav.mapping import GlobalMapper
from topo_nav.navigation.navigator import make_planner

pytestmark = pytest.mark.slow  # the real BALM recording

BALM = Path(__file__).resolve().parents[3].parent / "shared" / "data" / "balm_hall_fastlio"


@pytest.fixture(scope="module")
def balm() -> Path:
    if not (BALM / "metadata.yaml").is_file():
        pytest.fail(f"the BALM recording is missing: {BALM} (shared/ must sit beside the repo)")
    return BALM


@pytest.fixture(scope="module")
def hall(balm: Path) -> tuple[Any, Any, Any, Any]:
    """The whole recording learned once: (recording, frame maker, mapper, summary)."""
    rec = open_recording(bag=balm)
    robot = load_profile("crawler")
    maker = FrameMaker(robot=robot, frame_id=rec.world_frame)
    mapper = GlobalMapper(robot=robot, seed=0, frame_id=rec.world_frame)
    summary = run_build(rec, maker, mapper)
    return rec, maker, mapper, summary


def test_balm_hall_floor_traversable_walls_not(hall: tuple[Any, Any, Any, Any]) -> None:
    rec, maker, mapper, summary = hall
    assert len(rec) == 45
    m = mapper.map_
    m.check()
    assert summary.frames == 45 and summary.frames_refused == 0
    assert summary.points > 3_000_000
    assert m.frame_id == "camera_init"
    # the hand-held sensor is 1.5-2.0 m above the floor (measured per scan)
    assert min(maker.heights) > 1.4 and max(maker.heights) < 2.1

    scans = list(rec)
    pts = np.vstack([s.points[::8] for s in scans]).astype(np.float64)
    lowest_sensor = min(s.sensor_pose[2, 3] for s in scans)
    floor, walls, floor_pts = floor_and_walls(pts, lowest_sensor - 0.8, np.random.default_rng(0))
    assert np.degrees(np.arccos(floor.normal[2])) < 5.0  # world z is (nearly) up
    assert len(walls) >= 2
    floor_nodes, wall_nodes = classify_nodes(m.positions, floor, walls, floor_pts)
    trav = m.traversable
    assert floor_nodes.sum() > 1000 and wall_nodes.sum() > 300
    floor_share = float(trav[floor_nodes].mean())
    wall_share = float((~trav[wall_nodes]).mean())
    print(
        f"BALM: floor nodes {floor_nodes.sum()} traversable {floor_share:.3f}; wall nodes "
        f"{wall_nodes.sum()} non-traversable {wall_share:.3f}; "
        f"{summary.frames_per_s:.2f} frames/s, {summary.points_per_s:,.0f} points/s"
    )
    _report(m.positions, trav, floor_nodes, wall_nodes, summary.as_dict(), floor_share, wall_share)
    assert floor_share >= 0.95
    assert wall_share >= 0.95
    # the hall does not change while it is recorded: deletion (default visibility) thins
    # the map by well under 1 %
    assert summary.deleted == mapper.stats["deleted"]
    assert set(summary.deleted) == {"visibility"}  # by rule, as ``deletion.mode`` names it
    assert sum(summary.deleted.values()) < 0.01 * len(m), summary.deleted


def test_balm_hall_plans_are_as_short_as_the_floor_allows(
    hall: tuple[Any, Any, Any, Any], balm: Path
) -> None:
    """20 seeded pairs on the fitted floor with a clear straight segment between them:
    within 1.05 of the straight line on the full map (the learned edges alone: 1.09
    median)."""
    _, _, mapper, _ = hall
    robot = load_profile("crawler")
    pairs, _ = floor_pairs(mapper.map_, 20, seed=0)
    assert len(pairs) == 20
    planner = make_planner(robot, PlannerParams(), "astar")
    full = plan_pairs(planner, mapper.map_, pairs)
    assert full["planned"] == 20 and full["within_1_05"] == 20, full
    learned = dataclasses.replace(PlannerParams(), ground_link_cells=0.0, shortcut=False)
    before = plan_pairs(make_planner(robot, learned, "astar"), mapper.map_, pairs)
    assert before["ratio_median"] > 1.05, "the test lost the zig-zag it guards against"
    print(f"BALM pairs: full {full['ratio_median']} (max {full['ratio_max']})")


@pytest.mark.xfail(
    reason="issue 17 open: the 6-scan map's floor is not connected where 15 of today's 20 "
    "pairs end (5/20 planned; the pairs drawn from the full map before the level-normal "
    "rule changed it by one node planned 16/20 on the identical 6-scan map)",
    strict=False,
)
def test_balm_hall_six_scan_map_plans_the_same_pairs(
    hall: tuple[Any, Any, Any, Any], balm: Path
) -> None:
    """A map of every eighth scan (6 scans) plans most of the full map's floor pairs,
    and more than the learned edges alone."""
    _, _, mapper, _ = hall
    robot = load_profile("crawler")
    pairs, _ = floor_pairs(mapper.map_, 20, seed=0)
    planner = make_planner(robot, PlannerParams(), "astar")
    learned = dataclasses.replace(PlannerParams(), ground_link_cells=0.0, shortcut=False)
    rec = open_recording(bag=balm)
    sparse = GlobalMapper(robot=robot, seed=0, frame_id=rec.world_frame)
    run_build(rec, FrameMaker(robot=robot, frame_id=rec.world_frame), sparse, every=8)
    few = plan_pairs(planner, sparse.map_, pairs)
    few_before = plan_pairs(make_planner(robot, learned, "astar"), sparse.map_, pairs)
    print(
        f"BALM pairs every 8th: {few['planned']}/20 planned "
        f"(learned edges alone {few_before['planned']}/20)"
    )
    assert few["planned"] >= 15 and few["planned"] > few_before["planned"], (few, few_before)


def test_a_map_of_one_real_scan_labels_no_default_normal(balm: Path) -> None:
    rec = open_recording(bag=balm)
    robot = load_profile("crawler")
    mapper = GlobalMapper(robot=robot, seed=0, frame_id=rec.world_frame)
    run_build(rec, FrameMaker(robot=robot, frame_id=rec.world_frame), mapper, max_frames=1)
    m = mapper.map_
    default = np.all(np.abs(m.normals) == [0.0, 0.0, 1.0], axis=1)
    # the footprint samples lie in the plane of the (level) base pose: the nodes under
    # the robot may estimate exactly (0, 0, 1) from them, and that is evidence, not a default
    sensor = next(iter(open_recording(bag=balm))).sensor_pose[:3, 3]
    reach = 0.5 * float(np.hypot(robot.footprint.length, robot.footprint.width))
    under = np.hypot(*(m.positions[:, :2] - sensor[:2]).T) <= reach
    assert m.unknown.sum() > 0, "one scan leaves nodes whose normal cannot be estimated"
    bad = m.traversable & default & ~under
    assert not bad.any(), f"traversable nodes with a default normal at {m.positions[bad]}"
    assert not (m.traversable & m.unknown).any()
    assert describe_map(m)["unknown"] == int(m.unknown.sum())


def test_balm_hall_free_area_does_not_thin_the_ceiling(balm: Path) -> None:
    """The free area is judged up to ``band_max`` only: before that limit the sparsely
    scanned 8 m ceiling over it went by Eq. 8, 920 deletions (13 % of the map)."""
    rec = open_recording(bag=balm)
    robot = load_profile("crawler")
    maker = FrameMaker(robot=robot, frame_id=rec.world_frame)
    config = Config(deletion=DeletionParams(mode="free_area"))
    mapper = GlobalMapper(robot=robot, config=config, seed=0, frame_id=rec.world_frame)
    summary = run_build(rec, maker, mapper)
    mapper.map_.check()
    deleted = summary.deleted.get("free_area", 0)
    assert 0 < deleted < 0.03 * summary.nodes, summary.deleted


def _report(
    pos: np.ndarray,
    trav: np.ndarray,
    floor: np.ndarray,
    wall: np.ndarray,
    summary: dict[str, object],
    floor_share: float,
    wall_share: float,
) -> None:
    """With TOPO_NAV_REPORT_DIR set, write balm_scores.json and balm_scores.png there
    (top view: floor nodes green when traversable, red when not; wall nodes blue when
    not traversable, orange when they are; other nodes grey)."""
    out = os.environ.get("TOPO_NAV_REPORT_DIR")
    if not out:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from topo_nav.core.atomic import write_bytes_atomic, write_text_atomic

    d = Path(out)
    scores = {
        "floor_nodes": int(floor.sum()),
        "floor_traversable_share": floor_share,
        "wall_nodes": int(wall.sum()),
        "wall_non_traversable_share": wall_share,
        "build": summary,
    }
    write_text_atomic(d / "balm_scores.json", json.dumps(scores, indent=2) + "\n")
    fig, ax = plt.subplots(figsize=(7, 9), dpi=110)
    other = ~floor & ~wall
    ax.scatter(pos[other, 0], pos[other, 1], s=1, c="#cccccc", linewidths=0)
    for mask, color in (
        (floor & trav, "#27ae60"),
        (floor & ~trav, "#e74c3c"),
        (wall & ~trav, "#2d6cdf"),
        (wall & trav, "#ff8c00"),
    ):
        ax.scatter(pos[mask, 0], pos[mask, 1], s=3, c=color, linewidths=0)
    ax.set_aspect("equal")
    ax.set_title(
        f"BALM hall: floor {100 * floor_share:.1f} % traversable, "
        f"walls {100 * wall_share:.1f} % not"
    )
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    plt.close(fig)
    write_bytes_atomic(d / "balm_scores.png", buf.getvalue())


def test_balm_map_exports_a_valid_nav2_route_graph(balm: Path, tmp_path: Path) -> None:
    rec = open_recording(bag=balm)
    robot = load_profile("crawler")
    maker = FrameMaker(robot=robot, frame_id=rec.world_frame)
    mapper = GlobalMapper(robot=robot, seed=0, frame_id=rec.world_frame)
    run_build(rec, maker, mapper, max_frames=10)
    out = tmp_path / "hall.geojson"
    counts = export_map(mapper.map_, "geojson", out, robot=robot)
    graph = load_route_graph(out)  # raises where nav2_route would refuse the file
    assert len(graph) == counts["nodes"] > 100
    edges = [e for n in graph.values() for e in n.edges]
    assert len(edges) == counts["edges"] and all(e.cost >= 0 for e in edges)
    assert {n.frame_id for n in graph.values()} == {"camera_init"}


HALL_GOAL = (-18.0, 12.0)  # the README's plan across the hall from (0, 0)
STRAIGHT = float(np.hypot(*HALL_GOAL))  # 21.63 m


def _cli_length(capsys: pytest.CaptureFixture[str], args: list[str]) -> float:
    """The drivable length (m) ``topo-nav plan`` prints, after checking it reached the goal."""
    from topo_nav.cli import main

    assert main(args) == 0, capsys.readouterr().err
    line = capsys.readouterr().out.strip().splitlines()[0]
    assert line.endswith("to the goal"), line
    return float(line.split("length ")[1].split(" m")[0])


def test_the_readme_plan_across_the_hall_is_the_straight_line(
    hall: tuple[Any, Any, Any, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # issue 17: `topo-nav plan --map hall.topomap --start 0,0 --goal -18,12` planned
    # 24.17 m for the 21.63 m straight line; within 1.05 of it now
    path = tmp_path / "hall.topomap"
    hall[2].map_.save(path)
    goal = f"{HALL_GOAL[0]},{HALL_GOAL[1]}"
    length = _cli_length(capsys, ["plan", "--map", str(path), "--start", "0,0", "--goal", goal])
    assert STRAIGHT <= length + 1e-3 <= 1.05 * STRAIGHT, f"{length:.3f} m for {STRAIGHT:.3f} m"


def test_cli_map_of_every_eighth_scan_reports_unknown_nodes_and_plans_across_the_hall(
    balm: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # the README's recording commands: `map build --every 8`, `map info`, `plan`
    from topo_nav.cli import main

    path = tmp_path / "hall8.topomap"
    assert main(["map", "build", "--bag", str(balm), "--every", "8", "-o", str(path)]) == 0
    assert "frames      6 learned" in capsys.readouterr().out
    assert main(["map", "info", str(path)]) == 0
    info = capsys.readouterr().out
    unknown = int(info.split("unknown ")[1].split(",")[0].split(")")[0])
    assert unknown > 0, info
    goal = f"{HALL_GOAL[0]},{HALL_GOAL[1]}"
    length = _cli_length(capsys, ["plan", "--map", str(path), "--start", "0,0", "--goal", goal])
    # a 6-scan map plans across the hall (measured 22.73 m: 1.051 × the straight line)
    assert STRAIGHT <= length + 1e-3 <= 1.1 * STRAIGHT, f"{length:.3f} m for {STRAIGHT:.3f} m"


def test_cli_bench_reports_the_plan_length_ratio_on_the_hall(
    balm: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # `topo-nav bench --only balm_plans --bag DIR` (quick: the 6-scan map and its own
    # pairs): the ratio over the straight line and the planning time, beside the
    # learned-edges baseline of before issue 17 on the same pairs
    from topo_nav.cli import main

    out = tmp_path / "bench.json"
    args = ["bench", "--only", "balm_plans", "--quick", "--bag", str(balm), "--json", str(out)]
    assert main(args) == 0, capsys.readouterr().err
    sec = json.loads(out.read_text())["balm_plans"]
    assert sec["pairs"] == 20 and sec["pairs_from"] == "every_8"
    new, old = sec["every_8"]["astar"], sec["every_8"]["baseline_learned_edges"]
    for res in (new, old):
        assert res["pairs"] == 20 and math.isfinite(res["ms_median"]) and res["ms_median"] > 0.0
        assert res["graph_edges"] > 0 and res["graph_build_ms"] > 0.0
    assert new["planned"] >= old["planned"], (new, old)
    assert new["graph_edges"] > old["graph_edges"], "the ground-support links add edges"
    assert 1.0 <= new["ratio_median"] <= old["ratio_median"], (new, old)
