"""Path-length experiments of paper 001 §VI: ``obstacle-removal`` (Table 2) and
``layout-change`` (Table 3), on the shipped world or on ``random`` generated layouts
(``layouts.generate``: world r of the seed for run r).

Per run and condition (the deletion mode ``none``, ``free_area``, ``visibility`` or
``free_area_paper``, the paper's rule as written):
the simulated crawler stands still for ``WARMUP_FRAMES`` frames (the map starts from
what it sees), then the ``Navigator`` drives the world's tasks in order (goals only; a
task's ``via`` is for the plain follower), the world's events fire when a goal is
reached, and the figure is the ground-truth xy length driven during the **last** task
(the return). Next to it, each task's *optimal* length: the shortest path for the
robot's footprint in the ground truth at the moment the task starts, to within the goal
tolerance (``optimal.optimal_path``); driven / optimal is the run's efficiency. A run
that collides or runs out of time (the world's ``time_limit``, over the whole run) fails:
it counts against ``success`` and is left out of the mean.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from topo_nav.apps.experiments import ExperimentOptions
from topo_nav.core.command import STOP
from topo_nav.core.config import Config, load_config
from topo_nav.core.progress import ProgressStep
from topo_nav.core.robots import RobotProfile

CONDITIONS = ("none", "free_area", "visibility", "free_area_paper")
WARMUP_FRAMES = 10
#: Extra sensor pitch (° nose-down) on top of the profile's mount unless the options say
#: otherwise. The crawler profile itself mounts the Mid-360 20° nose-down (see
#: ``topo_nav/core/profiles/crawler.yaml`` and docs/algorithms/planning.md), so none is added.
DEFAULT_SENSOR_PITCH_DEG = 0.0


@dataclass
class RunResult:
    """One run of one condition."""

    condition: str
    run: int
    seed: int
    success: bool
    reason: str
    path_length: float  # m, last task, ground truth
    task_lengths: list[float]
    replans: int  # plans adopted after the first during the last task
    trajectory: NDArray[np.float64]  # (T, 3) x, y, task index (-1 warm-up)
    sim_time: float
    wall_time: float
    nodes: int
    deleted: dict[str, int] = field(default_factory=dict)
    optimal: list[float] = field(default_factory=list)  # m, per task started
    collided: bool = False
    world: str = ""

    @property
    def efficiency(self) -> float:
        """Driven / optimal of the last task (``nan`` for a failed run)."""
        if not self.success or len(self.optimal) < len(self.task_lengths):
            return math.nan
        return self.path_length / self.optimal[-1]

    def to_dict(self) -> dict[str, Any]:
        return {
            "run": self.run,
            "world": self.world,
            "seed": self.seed,
            "success": self.success,
            "collided": self.collided,
            "reason": self.reason,
            "path_length": round(self.path_length, 4),
            "task_lengths": [round(v, 4) for v in self.task_lengths],
            "optimal_lengths": [round(v, 4) for v in self.optimal],
            "efficiency": round(self.efficiency, 4),
            "replans": self.replans,
            "sim_time_s": round(self.sim_time, 2),
            "wall_time_s": round(self.wall_time, 2),
            "final_nodes": self.nodes,
            "deleted_nodes": self.deleted,
        }


def default_config() -> Config:
    """The defaults, with the ``ompl`` planner when OMPL is installed: the paper's robot
    drives smooth paths, and raw node paths on an ATC-DT map zig-zag between nodes
    (that length is the planner's, not the map's)."""
    import importlib.util

    from topo_nav.planners import PlannerParams

    if importlib.util.find_spec("ompl") is None:
        return Config()
    return Config(planner=PlannerParams(planner="ompl"))


def run_seed(seed: int, run: int) -> int:
    """Seed of run ``run`` (the same in every condition)."""
    return int(np.random.SeedSequence([seed, run]).generate_state(1)[0])


def pitched(robot: RobotProfile, pitch_deg: float) -> RobotProfile:
    """``robot`` with its sensor pitched ``pitch_deg`` nose-down (added to the mount)."""
    r, p, y = robot.sensor.rpy_deg
    sensor = dataclasses.replace(robot.sensor, rpy_deg=(r, p + pitch_deg, y))
    return dataclasses.replace(robot, sensor=sensor)


def run_once(
    world: Any,
    robot: RobotProfile,
    config: Config,
    condition: str,
    run: int,
    seed: int,
    *,
    viz: Any = None,
    map_path: Path | None = None,
) -> RunResult:
    """Drive one run of ``condition`` (see the module docstring)."""
    from topo_nav.apps.experiments.optimal import optimal_path
    from topo_nav.navigation.goal import GoalStatus
    from topo_nav.navigation.stack import NavStack
    from topo_nav.sim import OdomNoise, Simulator

    t_wall = time.perf_counter()
    cfg = config.replace(deletion=dataclasses.replace(config.deletion, mode=condition))  # type: ignore[arg-type]
    s = run_seed(seed, run)
    sim = Simulator(world, profile=robot, seed=s, odom_noise=OdomNoise(seed=s))
    stack = NavStack.from_config(robot, cfg, seed=s)
    mapper, nav = stack.mapper, stack.navigator
    rows: list[tuple[float, float, float]] = [(*sim.xy_yaw[:2], -1.0)]
    cmd = STOP
    for _ in range(WARMUP_FRAMES):
        cmd = stack.tick(sim.step(STOP))
    lengths: list[float] = []
    optimal: list[float] = []
    tolerance = cfg.navigator.goal_tolerance
    success, reason, replans = True, "all goals reached", 0
    for i, task in enumerate(world.tasks):
        best = optimal_path(
            sim.objects, world.ground, robot, sim.xy_yaw[:2], task.goal, tolerance=tolerance
        )
        optimal.append(best.length)
        handle = stack.go_to(task.goal)
        driven = 0.0
        last_plan = None
        while not handle.done:
            if sim.collided or sim.time >= world.time_limit:
                break
            frame = sim.step(cmd)
            update = stack.observe(frame)
            cmd = stack.step(frame.pose, frame.stamp)
            x, y, _ = sim.xy_yaw
            driven += math.hypot(x - rows[-1][0], y - rows[-1][1])
            rows.append((x, y, float(i)))
            if viz is not None and viz.enabled:
                _log_step(viz, frame, sim, mapper, nav, last_plan, condition, run, update)
                last_plan = nav.plan
        lengths.append(driven)
        replans = handle.feedback.replans if handle.result is None else handle.result.replans
        if handle.status is not GoalStatus.SUCCEEDED:
            success = False
            if sim.collided:
                assert sim.collision is not None
                reason = f"task {i}: collided with {sim.collision.object_id!r}"
            elif not handle.done:
                reason = f"task {i}: time limit {world.time_limit:.0f} s reached"
            else:
                res = handle.result
                reason = f"task {i}: {handle.status.value}: {res.reason if res else ''}"
            break
        sim.goal_reached(i)
    traj = np.array(rows, np.float64)
    if viz is not None and viz.enabled:
        viz.log_trajectory(traj[:, :2], name=f"{condition}/run{run}")
        viz.log_map(mapper.map_, name=f"{condition}/run{run}")
    if map_path is not None:
        mapper.map_.save(map_path)
    return RunResult(
        condition=condition,
        run=run,
        seed=s,
        success=success and len(lengths) == len(world.tasks),
        reason=reason,
        path_length=lengths[-1] if success else math.nan,
        task_lengths=lengths,
        replans=int(replans),
        trajectory=traj,
        sim_time=sim.time,
        wall_time=time.perf_counter() - t_wall,
        nodes=len(mapper.map_),
        deleted={k: int(v) for k, v in mapper.stats["deleted"].items()},
        optimal=optimal,
        collided=sim.collided,
        world=world.name,
    )


def _log_step(
    viz: Any,
    frame: Any,
    sim: Any,
    mapper: Any,
    nav: Any,
    last_plan: Any,
    cond: str,
    run: int,
    update: Any = None,
) -> None:
    """Rerun: pose (and the free area when the deletion rule made one) every frame; scan
    and map every 5th; the plan when it changes."""
    k = sim.frame_index
    viz.set_time(frame.stamp, frame=k)
    viz.log_pose(sim.true_pose, sim.profile.footprint)
    if update is not None and update.free_area is not None:
        viz.log_free_area(update.free_area, z=0.02)
    if k % 5 == 0:
        viz.log_frame(frame, max_points=5000)
        viz.log_map(mapper.map_, name=f"{cond}/run{run}")
    if nav.plan is not None and nav.plan is not last_plan:
        viz.log_plan(nav.plan.poses[:, :2], name=f"{cond}/run{run}")


def without_g_max_floor(config: Config) -> Config:
    """``config`` with ATC-DT's edge-age threshold as IEEE Access Eq. 9–10 alone: the
    floor max(min_edge_age_threshold, edge_age_win_fraction · M) set to 0."""
    atc = dataclasses.replace(config.atc_dt, min_edge_age_threshold=0.0, edge_age_win_fraction=0.0)
    return config.replace(atc_dt=atc)


def sweep_worlds(
    name: str, options: ExperimentOptions, config: Config
) -> tuple[list[int], list[Any], list[Any]]:
    """The runs of a sweep: run indices (each the seed sequence's second number), the
    generated layouts (empty on a named world) and the worlds. With ``options.random`` =
    N, worlds ``first_world … first_world + N − 1`` of ``layouts.generate``; else
    ``options.runs`` runs on the named world.

    Raises:
        ConfigError: ``--random`` together with ``--world``.
    """
    from topo_nav.core.errors import ConfigError
    from topo_nav.sim import load_world

    if options.random is None:
        return list(range(options.runs)), [], [load_world(options.world or name)] * options.runs
    if options.world is not None:
        raise ConfigError("--random generates its worlds: do not give --world too")
    from topo_nav.apps.experiments.layouts import generate

    base = pitched(load_world(name).load_profile(), 0.0)
    pp = config.planner
    clearance = (
        pp.clearance
        if pp.clearance is not None
        else (0.5 * base.footprint.width + pp.clearance_margin)
    )
    indices = list(range(options.first_world, options.first_world + options.random))
    layouts = [
        generate(name, options.seed, r, profile=base, clearance=clearance)  # type: ignore[arg-type]
        for r in indices
    ]
    return indices, layouts, [lay.world for lay in layouts]


def run_experiment(name: str, options: ExperimentOptions) -> dict[str, Any]:
    """Run every condition of experiment ``name`` and write its outputs: on the world of
    ``options.world`` (default: the shipped world of the name), ``options.runs`` runs
    per condition, or with ``options.random`` = N on N generated layouts, one run each."""
    from topo_nav.apps.experiments.path_summary import document
    from topo_nav.core.atomic import write_text_atomic
    from topo_nav.core.errors import ConfigError
    from topo_nav.viz import make_viz

    config = load_config(options.config) if options.config else default_config()
    if not options.g_max_floor:
        config = without_g_max_floor(config)
    pitch = (
        DEFAULT_SENSOR_PITCH_DEG if options.sensor_pitch_deg is None else options.sensor_pitch_deg
    )
    conditions = options.conditions or CONDITIONS
    unknown = [c for c in conditions if c not in CONDITIONS]
    if unknown:
        raise ConfigError(f"unknown condition {unknown[0]!r} (known: {', '.join(CONDITIONS)})")
    indices, layouts, worlds = sweep_worlds(name, options, config)
    robot = pitched(worlds[0].load_profile(), pitch)
    if options.save_maps is not None:
        options.save_maps.mkdir(parents=True, exist_ok=True)
    results: dict[str, list[RunResult]] = {}
    t0 = time.perf_counter()
    total = len(worlds) * len(conditions)
    done = 0
    runs_log = None if options.json_out is None else options.json_out.with_suffix(".runs.jsonl")
    if runs_log is not None:
        runs_log.parent.mkdir(parents=True, exist_ok=True)
        runs_log.write_text("")
    for cond in conditions:
        results[cond] = []
    with make_viz(options.rrd, f"topo-nav-{name}", required=options.rrd is not None) as viz:
        # world by world, every condition on it: a sweep stopped early is still paired
        for r, world in zip(indices, worlds, strict=True):
            for cond in conditions:
                maps = options.save_maps
                res = run_once(
                    world,
                    robot,
                    config,
                    cond,
                    r,
                    options.seed,
                    viz=viz,
                    map_path=None if maps is None else maps / f"{cond}-{r}.topomap",
                )
                results[cond].append(res)
                done += 1
                if runs_log is not None:
                    import json

                    with runs_log.open("a", encoding="utf-8") as fh:
                        fh.write(json.dumps({"condition": cond, **res.to_dict()}) + "\n")
                if options.progress is not None:
                    figure = (
                        f"{res.path_length:.2f} m, optimal {res.optimal[-1]:.2f} m "
                        f"({res.efficiency:.3f})"
                        if res.success
                        else f"FAILED ({res.reason})"
                    )
                    options.progress(
                        ProgressStep(
                            done=done,
                            total=total,
                            note=f"{name} {cond} {world.name} run {r + 1}/{indices[-1] + 1}: "
                            f"{figure}, {res.replans} replans, {res.sim_time:.0f} s "
                            f"simulated, {res.wall_time:.0f} s wall",
                        )
                    )
    doc = document(
        name, worlds, layouts, robot, config, options, pitch, results, time.perf_counter() - t0
    )
    png = options.png
    if png is None and options.json_out is not None:
        png = options.json_out.with_suffix(".png")
    if png is not None:
        if layouts:
            from topo_nav.apps.experiments.efficiency_plot import plot_efficiency

            plot_efficiency(png, worlds, results, doc)
        else:
            from topo_nav.apps.experiments.plots import plot_trajectories

            plot_trajectories(png, worlds[0], results, doc)
        doc["png"] = str(png)
    if options.json_out is not None:
        import json

        write_text_atomic(options.json_out, json.dumps(doc, indent=2) + "\n")
    return doc


def obstacle_removal(options: ExperimentOptions) -> dict[str, Any]:
    """Paper 001 Table 2: the crate behind which the first goal lies is removed."""
    return run_experiment("obstacle-removal", options)


def layout_change(options: ExperimentOptions) -> dict[str, Any]:
    """Paper 001 Table 3: the crate is moved diagonally instead."""
    return run_experiment("layout-change", options)
