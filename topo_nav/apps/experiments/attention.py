"""The attention experiment of paper 000 (Table 1, Fig. 5) as a closed loop (issue 14).

DIABLO drives each world's tasks with the whole stack (``NavStack``: the ATC-DT global
map, the GNG-DT local layer, the navigator with the local veto and the local layer's
speed limit, the gaze pitch on the command). Conditions, the same seed per run in each:

* ``plain``: GNG-DT alone (no attention, no relearning, no gaze, no slow-down; its own
  non-traversable nodes still veto the plan);
* ``attention_no_gaze``: attention nodes, relearning, slow-down and stop, but the pitch
  stays nominal;
* ``attention_gaze_15``: the paper: 15° within 0.5 m of an attention node;
* ``attention_gaze_chosen``: the pitch chosen to maximise the expected returns on the
  attention nodes near the robot (``topo_nav.local.viewpoint``);
* ``grid`` (on request): no local layer; the 20 mm grid of Fig. 5a maps alongside.

Worlds: ``attention-tiles``, ``attention-route`` and ``attention-random`` (a layout per
run, ``attention_worlds``). Figures per world and condition (``attention_report``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from topo_nav.apps.experiments import ExperimentOptions
from topo_nav.apps.experiments import attention_score as score
from topo_nav.core.command import STOP
from topo_nav.core.config import Config, load_config
from topo_nav.core.progress import ProgressStep
from topo_nav.core.robots import RobotProfile

CONDITIONS = ("plain", "attention_no_gaze", "attention_gaze_15", "attention_gaze_chosen")
KNOWN = (*CONDITIONS, "grid")
GAZE_MODE = {"attention_no_gaze": "off", "attention_gaze_15": "fixed",
             "attention_gaze_chosen": "chosen"}  # fmt: skip
PAPER = {"without_attention": 365, "with_attention": 448, "increase_pct": 22.7}
WARMUP_FRAMES = 10
#: DIABLO's cruise speed in the experiment (m/s; its profile allows 0.6): under the AC1's
#: 3 cm range noise a 50 mm protrusion is flagged only 0.7-0.9 m ahead (gng_dt.md §9.1),
#: and from 0.6 m/s the robot needs 0.25 m to stop
CRUISE_M_S = 0.4
#: the run whose frames go to the Rerun recording and the figures
RECORDED_RUN = 0


@dataclass
class RunRecord:
    """One run of one condition on one world: the figures and the run's time series."""

    world: str
    condition: str
    run: int
    seed: int
    success: bool = False
    reason: str = ""
    nodes_mean: float = 0.0
    nodes_final: int = 0
    recall: float | None = None
    final_recall: float | None = None
    covered: dict[str, bool] = field(default_factory=dict)
    false_positive_rate: float | None = None
    flicker: float | None = None
    gaze_share: float = 0.0
    gaze_switches: int = 0
    collision: str | None = None
    collision_obstacle: bool = False
    path_length: float = 0.0
    time_s: float = 0.0
    vetoes: int = 0
    protrusions: list[dict[str, Any]] = field(default_factory=list)
    frame_ms: float = 0.0
    viewpoint_ms: float | None = None
    wall_s: float = 0.0
    series: dict[str, list[float]] = field(default_factory=dict)
    final: Any = None  # the final TopoMap or GridBaseline, for the figure

    def to_dict(self) -> dict[str, Any]:
        out = {k: getattr(self, k) for k in (
            "run", "seed", "success", "reason", "nodes_final", "recall", "final_recall", "covered",
            "false_positive_rate", "gaze_switches", "collision", "collision_obstacle",
            "vetoes", "protrusions")}  # fmt: skip
        for k in ("nodes_mean", "gaze_share", "path_length", "time_s", "frame_ms", "wall_s"):
            out[k] = round(float(getattr(self, k)), 4)
        out["viewpoint_ms"] = None if self.viewpoint_ms is None else round(self.viewpoint_ms, 4)
        if self.condition == "grid":
            out["flicker"] = self.flicker
        return out


def default_config() -> Config:
    """The defaults with DIABLO's cruise speed capped at ``CRUISE_M_S``."""
    from topo_nav.core.params.navigation import NavigatorParams

    return Config(robot="diablo", navigator=NavigatorParams(max_linear=CRUISE_M_S))


def run_seed(seed: int, run: int) -> int:
    """Seed of run ``run`` (the same in every condition)."""
    return int(np.random.SeedSequence([seed, run]).generate_state(1)[0])


def condition_config(config: Config, condition: str) -> Config:
    """``config`` with the attention and gaze switches of ``condition``."""
    att = dataclasses.replace(config.attention, enabled=condition in GAZE_MODE)
    gaze = dataclasses.replace(config.gaze, mode=GAZE_MODE.get(condition, "off"))
    return config.replace(attention=att, gaze=gaze)


def run_once(
    world: Any,
    robot: RobotProfile,
    config: Config,
    condition: str,
    run: int,
    seed: int,
    *,
    viz: Any = None,
) -> RunRecord:
    """Drive the world's tasks once under ``condition``; score the final map."""
    from topo_nav.navigation.goal import GoalStatus
    from topo_nav.navigation.stack import NavStack
    from topo_nav.sim import Simulator

    t_wall = time.perf_counter()
    s = run_seed(seed, run)
    rec = RunRecord(world.name, condition, run, s)
    truth = score.protrusions(world, robot)
    events = score.ProtrusionEvents(truth)
    sim = Simulator(world, profile=robot, seed=s)
    cfg = condition_config(config, condition)
    stack = NavStack.from_config(
        robot, cfg, seed=s, robot_id="diablo", local_layer=condition != "grid"
    )
    grid = _grid(world, cfg) if condition == "grid" else None
    keys = (
        "t",
        "x",
        "y",
        "pitch_deg",
        "nodes",
        "attention",
        "gazing",
        "speed",
        "cmd_v",
        "held",
        "cap",
    )
    series: dict[str, list[float]] = {k: [] for k in keys}
    spent, vp_ms = [0.0], []
    cmd = STOP

    def frame_step(k: int) -> None:
        nonlocal cmd
        frame = sim.step(cmd)
        t0 = time.perf_counter()
        stack.observe(frame)
        if grid is not None:
            grid.update(frame)
        spent[0] += time.perf_counter() - t0
        cmd = stack.step(frame.pose, frame.stamp)
        local, upd = stack.local, stack.last_local
        x, y, _ = sim.xy_yaw
        att = upd.attention if upd is not None else np.zeros((0, 3))
        gazing = bool(upd is not None and upd.gazing)
        obstacles = local.obstacle_points() if local is not None else np.zeros((0, 3))
        events.update(k, np.array([x, y]), att, obstacles, gazing)
        if local is not None and local.gaze.chooser is not None and gazing:
            vp_ms.append(local.gaze.last_decision_ms)
        cap = None if local is None else local.last_speed_limit
        values = (frame.stamp, x, y, math.degrees(sim.pitch),
                  len(local.map_) if local is not None else 0, len(att), float(gazing),
                  sim.speed[0], cmd.linear, float(stack.navigator.held_by_veto),
                  -1.0 if cap is None else cap)  # fmt: skip
        for key, v in zip(keys, values, strict=True):
            series[key].append(float(v))
        if viz is not None and run == RECORDED_RUN:
            _record(viz, stack, frame, sim, k, condition)

    k = 0
    for _ in range(WARMUP_FRAMES):
        frame_step(k)
        k += 1
    rec.success, rec.reason = True, "all goals reached"
    t_start = sim.time
    for i, task in enumerate(world.tasks):
        handle = stack.go_to(task.goal)
        while not handle.done and not sim.collided and sim.time < world.time_limit:
            frame_step(k)
            k += 1
        if handle.status is not GoalStatus.SUCCEEDED:
            rec.success = False
            rec.reason = _failure(sim, handle, i, world.time_limit)
            break
        sim.goal_reached(i)
    rec.time_s = sim.time - t_start
    xy = np.column_stack([series["x"], series["y"]])
    rec.path_length = float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0
    if sim.collision is not None:
        rec.collision = sim.collision.object_id
        rec.collision_obstacle = any(t.id == rec.collision and t.obstacle for t in truth)
    rec.vetoes = int(stack.navigator.counts["vetoes"])
    rec.protrusions = events.per_protrusion()
    rec.series = series
    rec.gaze_share = float(np.mean(series["gazing"])) if series["gazing"] else 0.0
    rec.frame_ms = spent[0] / max(1, k) * 1000.0
    rec.viewpoint_ms = float(np.median(vp_ms)) if vp_ms else None
    _score_final(rec, world, robot, stack, grid, truth)
    rec.wall_s = time.perf_counter() - t_wall
    stack.close()
    return rec


def _grid(world: Any, cfg: Config) -> Any:
    from topo_nav.apps.grid_baseline import GridBaseline

    return GridBaseline(
        lower=world.ground.lower, upper=world.ground.upper,
        window_radius=cfg.gng_dt.window_radius, max_height=cfg.gng_dt.max_height,
    )  # fmt: skip


def _failure(sim: Any, handle: Any, task: int, limit: float) -> str:
    if sim.collided:
        return f"task {task}: collided with {sim.collision.object_id!r}"
    if not handle.done:
        return f"task {task}: time limit {limit:.0f} s reached"
    res = handle.result
    return f"task {task}: {handle.status.value}: {res.reason if res else ''}"


def _score_final(
    rec: RunRecord, world: Any, robot: RobotProfile, stack: Any, grid: Any, truth: list[Any]
) -> None:
    """Recall and false-positive rate of the final local map (or grid), node counts."""
    dist = score.ObjectDistance(world)
    if grid is not None:
        cells = grid.obstacle_cells()
        res = score.recall(truth, np.c_[grid.cell_centres(cells), np.zeros(len(cells))])
        seen = np.flatnonzero(grid.state.reshape(-1) >= 0)
        centres = np.c_[grid.cell_centres(seen), np.zeros(len(seen))]
        floor = score.floor_mask(world, robot, centres, dist)
        rec.false_positive_rate = score.false_positive_rate(
            floor, grid.state.reshape(-1)[seen] == 1
        )
        rec.flicker = grid.flicker
        rec.final = grid
    else:
        m = stack.local.map_
        rec.nodes_mean = float(np.mean(rec.series["nodes"])) if rec.series["nodes"] else 0.0
        rec.nodes_final = len(m)
        pos, trav = m.positions, m.traversable
        res = score.recall(truth, pos[~trav])
        rec.false_positive_rate = score.false_positive_rate(
            score.floor_mask(world, robot, pos, dist), ~trav
        )
        rec.gaze_switches = stack.local.gaze.switches
        rec.final = m
    rec.final_recall, rec.covered = res["recall"], res["covered"]
    # recall when it mattered: the map as it stood when the robot was nearest each one
    at_closest = [p["covered_at_closest"] for p in rec.protrusions if p["obstacle"]]
    rec.recall = float(np.mean(at_closest)) if at_closest else None


def _record(viz: Any, stack: Any, frame: Any, sim: Any, k: int, condition: str) -> None:
    """Rerun: pose, scan, local map (every 2nd frame), attention nodes, plan, pitch."""
    viz.set_time(frame.stamp, frame=k)
    viz.log_pose(sim.true_pose, sim.profile.footprint)
    viz.log_frame(frame, max_points=5000, name="scan")
    local, upd, nav = stack.local, stack.last_local, stack.navigator
    if local is not None and k % 2 == 0:
        viz.log_map(local.map_, name="local")
    if upd is not None:
        viz.log_points("attention", upd.attention, colors=[(255, 140, 0)], radius=0.05)
        viz.log_scalar("attention_nodes", len(upd.attention))
        viz.log_scalar("nodes", upd.n_nodes)
    if nav.plan is not None:
        viz.log_plan(nav.plan.poses[:, :2], name=condition)
    viz.log_scalar("gaze_pitch_deg", math.degrees(sim.pitch))


def attention(options: ExperimentOptions) -> dict[str, Any]:
    """Every condition, ``options.runs`` seeded runs on each world; JSON, PNG, maps."""
    from topo_nav.apps.experiments.attention_report import document, write_outputs
    from topo_nav.apps.experiments.attention_worlds import DEFAULT_WORLDS, world_for_run
    from topo_nav.core.errors import ConfigError
    from topo_nav.viz import make_viz

    config = load_config(options.config) if options.config else default_config()
    conditions = options.conditions or CONDITIONS
    unknown = [c for c in conditions if c not in KNOWN]
    if unknown:
        raise ConfigError(f"unknown condition {unknown[0]!r} (known: {', '.join(KNOWN)})")
    specs = tuple(options.world.split(",")) if options.world else DEFAULT_WORLDS
    first = [world_for_run(n, run_seed(options.seed, 0)) for n in specs]
    for w in first:
        if w.ground is None:
            raise ConfigError(f"{w.source}: the attention experiment needs a ground rectangle")
    worlds = {w.name: w for w in first}  # results and figures are keyed by world name
    names = {w.name: spec for w, spec in zip(first, specs, strict=True)}
    if options.save_maps is not None:
        options.save_maps.mkdir(parents=True, exist_ok=True)
    results: dict[str, dict[str, list[RunRecord]]] = {
        n: {c: [] for c in conditions} for n in worlds
    }
    t0 = time.perf_counter()
    total = len(names) * len(conditions) * options.runs
    doc: dict[str, Any] = {}
    with make_viz(options.rrd, "topo-nav-attention", required=options.rrd is not None) as viz:
        # run-major: after every run index the outputs hold that many complete runs of
        # every world and condition, so a stopped experiment leaves balanced figures
        for r in range(options.runs):
            for name, spec in names.items():
                world = world_for_run(spec, run_seed(options.seed, r))
                robot = world.load_profile()
                for cond in conditions:
                    scope = viz.scope(f"{name}/{cond}") if options.rrd else None
                    rec = run_once(world, robot, config, cond, r, options.seed, viz=scope)
                    if options.save_maps is not None and cond != "grid":
                        rec.final.save(options.save_maps / f"{world.name}-{cond}-{r}.topomap")
                    results[name][cond].append(rec)
                    if options.progress is not None:
                        done = sum(len(v) for by in results.values() for v in by.values())
                        options.progress(
                            ProgressStep(
                                done=done, total=total, note=_progress_line(rec, options.runs)
                            )
                        )
                    if r != RECORDED_RUN:
                        rec.final = None  # keep only what the figures draw
            doc = document(worlds, config, options, results, time.perf_counter() - t0)
            doc["runs_completed"] = r + 1
            write_outputs(
                doc, options, worlds, results, config, figures=r == 0 or r + 1 == options.runs
            )
    return doc


def _progress_line(rec: RunRecord, runs: int) -> str:
    rc = "n/a" if rec.recall is None else f"{rec.recall:.2f}"
    what = f"{rec.nodes_mean:.0f} nodes" if rec.condition != "grid" else "grid"
    return (
        f"attention {rec.world} {rec.condition} run {rec.run + 1}/{runs}: {what}, recall {rc}, "
        f"gaze {100 * rec.gaze_share:.0f} %, {rec.path_length:.1f} m in {rec.time_s:.0f} s, "
        f"{rec.frame_ms:.0f} ms/frame, {rec.wall_s:.0f} s wall"
        + ("" if rec.success else f" ({rec.reason})")
    )
