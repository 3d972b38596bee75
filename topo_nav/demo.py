"""The showcase run behind ``topo-nav demo``.

Stage 1 (this file, issue 2): load the ``demo`` world and drive the crawler through
its tasks with pure pursuit on ground truth; the crate is removed on the way back.
Later stages hook the ATC-DT mapper, the planner and Rerun into ``run_demo`` through
the ``on_frame`` callback of ``topo_nav.sim.run.run_world`` and extend the summary.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

DEMO_WORLD = "demo"
DEFAULT_OUT = Path("out/demo")


def run_demo(
    out_dir: str | Path = DEFAULT_OUT,
    *,
    seed: int = 0,
    progress: Callable[[dict[str, float]], None] | None = None,
) -> dict[str, Any]:
    """Run the demo into ``out_dir``; returns the summary (also ``summary.json`` there).

    Outputs: ``cloud.ply`` (5 cm voxels, x y z hit_id), ``trajectory.csv/json``,
    ``topdown.png``, ``world.yaml`` and ``profile.yaml`` (what the run used),
    ``summary.json``.
    """
    from topo_nav.sim import load_world
    from topo_nav.sim.run import run_world

    world = load_world(DEMO_WORLD)
    return run_world(world, out_dir, seed=seed, progress=progress)
