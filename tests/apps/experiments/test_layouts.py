"""The random-layout generator: seeded, balanced, and every world usable by construction."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from topo_nav.apps.experiments import ExperimentOptions
from topo_nav.apps.experiments.layouts import KINDS, MOVES, generate
from topo_nav.apps.experiments.optimal import optimal_path
from topo_nav.apps.experiments.path_summary import paired_reduction, spread
from topo_nav.cli import main
from topo_nav.core.errors import ConfigError
from topo_nav.sim import Simulator
from topo_nav.sim.primitives import moved
from topo_nav.sim.world import world_from_dict

N = 4


@pytest.fixture(scope="module")
def removal() -> list:
    return [generate("obstacle-removal", 3, i) for i in range(N)]


@pytest.fixture(scope="module")
def change() -> list:
    return [generate("layout-change", 3, i) for i in range(N)]


def test_the_same_seed_and_index_give_the_same_world(removal: list) -> None:
    again = generate("obstacle-removal", 3, 2)
    assert again.world.to_dict() == removal[2].world.to_dict()
    other = generate("obstacle-removal", 4, 2)
    assert other.world.to_dict() != removal[2].world.to_dict()


def test_kinds_and_moves_cycle_with_the_index(removal: list, change: list) -> None:
    assert [lay.kind for lay in removal] == [KINDS[i % 3] for i in range(N)]
    assert all(lay.move is None for lay in removal)
    assert [lay.move for lay in change] == [MOVES[i % 3] for i in range(N)]
    assert [lay.kind for lay in change] == [KINDS[(i // 3) % 3] for i in range(N)]


def test_every_world_is_usable(removal: list, change: list) -> None:
    for lay in removal + change:
        w = lay.world
        assert world_from_dict(w.to_dict()).to_dict() == w.to_dict(), "round trip"
        sim = Simulator(w)  # the start does not collide (it raises otherwise)
        start, goal = np.array(w.robot.start[:2]), np.array(w.tasks[0].goal)
        assert w.tasks[1].goal == w.robot.start[:2], "the return goes home"
        robot = sim.profile
        out = optimal_path(w.objects, w.ground, robot, start, goal, radius=0.53)
        # at the planner's clearance + 0.1 m (0.53 m for the crawler), as the generator checks
        assert out.length >= 1.1 * np.linalg.norm(goal - start), f"{w.name}: crate not in the way"
        [ev] = w.events
        assert ev.when.goal_reached == 0 and ev.object_id == "crate"
        after = [o for o in w.objects if o.id != "crate"]
        if ev.action == "move":
            after.append(moved(w.objects[w.object_index("crate")], ev.to or ()))
        back = optimal_path(after, w.ground, robot, goal, start, radius=0.53)
        assert back.found, f"{w.name}: no return at the planner's clearance"
        thick, length, height = lay.crate_size
        assert 0.4 <= thick <= 1.2 and 1.5 <= length <= 5.0 and 0.5 <= height <= 1.0, lay


def test_spread_and_paired_reduction() -> None:
    s = spread([1.0, 2.0, 4.0, math.nan])
    assert (s["n"], s["mean"], s["median"], s["worst"]) == (3, pytest.approx(7 / 3), 2.0, 4.0)
    assert s["var"] == pytest.approx(np.var([1.0, 2.0, 4.0], ddof=1))
    assert spread([])["mean"] is None

    class R:
        def __init__(self, run: int, ok: bool, length: float) -> None:
            self.run, self.success, self.path_length = run, ok, length

    base = [R(0, True, 10.0), R(1, True, 8.0), R(2, False, math.nan)]
    other = [R(0, True, 7.0), R(1, False, math.nan), R(2, True, 5.0)]
    red = paired_reduction(base, other)  # type: ignore[arg-type]
    assert red is not None and red["pairs"] == 1 and red["median"] == pytest.approx(30.0)


def test_random_options_are_checked(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ConfigError, match="random must be >= 1"):
        ExperimentOptions(random=0)
    code = main(["experiment", "obstacle-removal", "--random", "1", "--world", "demo"])
    assert code == 2 and "--random generates its worlds" in capsys.readouterr().err


def test_no_g_max_floor_is_the_formula_alone() -> None:
    from topo_nav.apps.experiments.path_length import default_config, without_g_max_floor

    base = default_config()
    assert base.atc_dt.min_edge_age_threshold > 0 and base.atc_dt.edge_age_win_fraction > 0
    off = without_g_max_floor(base)
    assert (off.atc_dt.min_edge_age_threshold, off.atc_dt.edge_age_win_fraction) == (0.0, 0.0)
    assert off.replace(atc_dt=base.atc_dt) == base, "nothing else changes"


def test_first_world_runs_a_sweep_in_pieces() -> None:
    """Worlds K .. K+N-1 with run index = world index: the pieces are the whole sweep's."""
    from topo_nav.apps.experiments.path_length import default_config, sweep_worlds

    config = default_config()
    whole, whole_layouts, _ = sweep_worlds(
        "layout-change", ExperimentOptions(random=5, seed=2), config
    )
    idx, layouts, worlds = sweep_worlds(
        "layout-change", ExperimentOptions(random=2, first_world=3, seed=2), config
    )
    assert idx == [3, 4] and whole == [0, 1, 2, 3, 4], f"run indices {idx}, whole {whole}"
    assert [w.name for w in worlds] == ["random-layout-change-2-3", "random-layout-change-2-4"]
    assert [lay.describe() for lay in layouts] == [lay.describe() for lay in whole_layouts[3:]], (
        "a piece's worlds differ from the same worlds of the whole sweep"
    )
    with pytest.raises(ConfigError, match="first_world needs random"):
        ExperimentOptions(first_world=3)
    with pytest.raises(ConfigError, match="first_world must be >= 0"):
        ExperimentOptions(random=2, first_world=-1)


def _log_row(cond: str, run: int, ok: bool, eff: float, world: str = "") -> str:
    import json

    return json.dumps(
        {
            "condition": cond,
            "run": run,
            "world": world or f"random-obstacle-removal-0-{run}",
            "seed": 7,
            "success": ok,
            "collided": not ok,
            "reason": "all goals reached" if ok else "task 0: collided with 'crate'",
            "path_length": 2.0 * eff,
            "task_lengths": [1.0, 2.0 * eff],
            "optimal_lengths": [1.0, 2.0],
            "efficiency": eff,
            "replans": 1,
            "sim_time_s": 1.0,
            "wall_time_s": 1.0,
            "final_nodes": 10,
            "deleted_nodes": {},
        }
    )


def test_logs_of_a_sweep_in_pieces_are_summed_by_world(tmp_path: Path) -> None:
    from topo_nav.apps.experiments.path_summary import (
        complete_worlds,
        markdown_table,
        results_from_log,
    )

    a, b = tmp_path / "a.runs.jsonl", tmp_path / "b.runs.jsonl"
    # piece a: worlds 0-1 both conditions; piece b: worlds 2-3 visibility only, world 1
    # again (a rerun: the later line counts)
    a.write_text(
        "\n".join([_log_row("visibility", 0, True, 1.0), _log_row("none", 0, True, 1.5)])
        + "\n"
        + "\n".join([_log_row("visibility", 1, False, 9.0), _log_row("none", 1, True, 1.2)])
    )
    b.write_text(
        "\n".join(
            [
                _log_row("visibility", 3, True, 1.3),
                _log_row("visibility", 2, True, 1.1),
                _log_row("visibility", 1, True, 1.2),
            ]
        )
    )
    every = results_from_log(a, b)
    assert [r.run for r in every["visibility"]] == [0, 1, 2, 3], "ordered by run, once each"
    assert all(r.success for r in every["visibility"]), "world 1's rerun replaces its failure"
    both = complete_worlds(every)
    assert [r.run for r in both["visibility"]] == [0, 1] == [r.run for r in both["none"]]
    table = markdown_table(every)
    vis = next(line for line in table.splitlines() if line.startswith("| `visibility`"))
    # efficiencies 1.0, 1.2, 1.1, 1.3: median 1.15, quartiles 1.075 and 1.225
    assert "| 4 | 4/4 (100 %) | 0 | 1.150 | 1.075–1.225 | 1.000–1.300 |" in vis, vis
    c = tmp_path / "c.runs.jsonl"
    c.write_text(_log_row("none", 0, True, 1.0, world="random-layout-change-0-0"))
    with pytest.raises(ConfigError, match="logs of different sweeps"):
        results_from_log(a, c)
