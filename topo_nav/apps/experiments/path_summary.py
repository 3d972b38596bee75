"""Figures of the path-length experiments: per condition, the return's length (the
paper's Tables 2–3: mean, sample variance, reduction against ``none``) and its
efficiency driven / optimal (mean, median, variance, worst), success and collisions."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from topo_nav.core.config import Config
from topo_nav.core.robots import RobotProfile

if TYPE_CHECKING:
    from topo_nav.apps.experiments import ExperimentOptions
    from topo_nav.apps.experiments.path_length import RunResult

PAPER = {
    "obstacle-removal": {"none": 12.4880, "deletion": 9.8536, "reduction_pct": 21.10},
    "layout-change": {"none": 16.8163, "deletion": 14.3462, "reduction_pct": 14.69},
}
TARGETS = {"obstacle-removal": 21.0, "layout-change": 15.0}


def spread(values: Sequence[float], *, worst: str = "max") -> dict[str, Any]:
    """``mean``, ``median``, ``var`` (sample, ddof = 1), ``q1`` and ``q3`` (quartiles,
    numpy's linear interpolation), ``min``, ``max`` and ``worst`` (the ``max`` or the
    ``min``) of ``values``, all ``None`` when there are none."""
    arr = np.asarray([v for v in values if math.isfinite(v)], np.float64)
    keys = ("n", "mean", "median", "var", "q1", "q3", "min", "max", "worst")
    if len(arr) == 0:
        return {k: None for k in keys} | {"n": 0}
    out: dict[str, Any] = {
        "n": len(arr),
        "mean": float(arr.mean()),
        "median": float(np.median(arr)),
        "var": float(arr.var(ddof=1)) if len(arr) > 1 else 0.0,
        "q1": float(np.quantile(arr, 0.25)),
        "q3": float(np.quantile(arr, 0.75)),
        "min": float(arr.min()),
        "max": float(arr.max()),
    }
    out["worst"] = out[worst]
    return out


def summarize(results: list[RunResult]) -> dict[str, Any]:
    """Per condition: ``path_length {mean, var, median, min, max, values}`` and
    ``efficiency`` (return; ``outbound_efficiency`` for the first task) over the
    successful runs, ``success``, ``collisions``, ``replans {mean}``, the failures
    with their reason and every run's detail."""
    ok = [r for r in results if r.success]
    lengths = spread([r.path_length for r in ok])
    out_eff = [r.task_lengths[0] / r.optimal[0] for r in ok if len(r.task_lengths) > 1]
    return {
        "path_length": {
            "mean": lengths["mean"],
            "var": lengths["var"],
            "median": lengths["median"],
            "min": lengths["min"],
            "max": lengths["max"],
            "values": [round(r.path_length, 4) for r in ok],
        },
        "optimal": spread([r.optimal[-1] for r in ok]),
        "efficiency": spread([r.efficiency for r in ok])
        | {"values": [round(r.efficiency, 4) for r in ok]},
        "outbound_efficiency": spread(out_eff),
        "success": len(ok),
        "success_rate": len(ok) / len(results) if results else None,
        "collisions": sum(1 for r in results if r.collided),
        "replans": {"mean": float(np.mean([r.replans for r in ok])) if ok else None},
        "failed": [
            {"run": r.run, "world": r.world, "reason": r.reason} for r in results if not r.success
        ],
        "runs": [r.to_dict() for r in results],
    }  # fmt: skip


def paired_reduction(base: list[RunResult], other: list[RunResult]) -> dict[str, Any] | None:
    """Per run r (paired by run index: the same world and seeds) where both conditions
    succeeded: 1 − L_other / L_none of the return (%), its mean, median and spread."""
    by_run = {a.run: a for a in base}
    pairs = [(by_run[b.run], b) for b in other if b.run in by_run]
    pairs = [(a, b) for a, b in pairs if a.success and b.success]
    if not pairs:
        return None
    red = [100.0 * (1.0 - b.path_length / a.path_length) for a, b in pairs]
    return spread(red, worst="min") | {"pairs": len(pairs)}


def document(
    name: str,
    worlds: Sequence[Any],
    layouts: Sequence[Any],
    robot: RobotProfile,
    config: Config,
    options: ExperimentOptions,
    pitch: float,
    results: dict[str, list[RunResult]],
    wall: float,
) -> dict[str, Any]:
    """The experiment's JSON document."""
    from topo_nav.apps.experiments.path_length import WARMUP_FRAMES

    conds = {c: summarize(rs) for c, rs in results.items()}
    base = conds.get("none", {}).get("path_length", {}).get("mean")
    reduction = {}
    paired = {}
    for c, summary in conds.items():
        mean = summary["path_length"]["mean"]
        if c != "none" and base and mean is not None:
            reduction[c] = round((base - mean) / base * 100.0, 2)
        if c != "none" and "none" in results:
            paired[c] = paired_reduction(results["none"], results[c])
    cfg = config.to_dict()
    cfg.pop("deletion", None)
    random = options.random is not None
    return {
        "experiment": name,
        "world": "random" if random else worlds[0].name,
        "world_source": "layouts.generate" if random else worlds[0].source,
        "random_worlds": options.random,
        "first_world": options.first_world,
        "runs": len(worlds),
        "seed": options.seed,
        "conditions": conds,
        "reduction_pct": reduction,
        "paired_reduction_pct": paired,
        "figure": "ground-truth xy length (m) driven during the world's last task",
        "efficiency": "driven / optimal of the last task; optimal = shortest path of the "
        "disc inscribed in the footprint in the ground truth when the task starts, to "
        "within the goal tolerance (apps/experiments/optimal.py)",
        "variance": "sample variance (ddof=1) over the successful runs",
        "excluded": "runs that collide, abort or exceed the time limit count against "
        "success and are left out of mean, var, median and values",
        "robot": {"profile": robot.name, "sensor_pitch_deg_added": pitch},
        "g_max_floor": options.g_max_floor,
        "warmup_frames": WARMUP_FRAMES,
        "time_limit_s": [w.time_limit for w in worlds] if random else worlds[0].time_limit,
        "config": {
            **cfg,
            "deletion": {
                k: v for k, v in dataclasses.asdict(config.deletion).items() if k != "mode"
            },
            "deletion_mode": "the condition",
        },
        "layouts": [lay.describe() for lay in layouts],
        "paper": PAPER.get(name.removesuffix("-paper")),
        "target_reduction_pct": TARGETS.get(name),
        "wall_time_s": round(wall, 1),
    }


def results_from_log(*paths: Any) -> dict[str, list[RunResult]]:
    """The runs of one or more ``<json>.runs.jsonl`` logs (written as each run ends), by
    condition, ordered by run index, as ``RunResult`` without trajectories: a sweep
    stopped early, or run in pieces (``--first-world``), can still be summed. A run
    (condition, run index) logged twice counts once, the later line.

    Raises:
        ConfigError: the logs mix experiments or seeds (different world names for one
            run index).
    """
    import json
    from pathlib import Path

    from topo_nav.apps.experiments.path_length import RunResult
    from topo_nav.core.errors import ConfigError

    runs: dict[tuple[str, int], RunResult] = {}
    worlds: dict[int, str] = {}
    for path in paths:
        for line in Path(path).read_text(encoding="utf-8").splitlines():
            if not line.strip():
                continue
            row = json.loads(line)
            res = RunResult(
                condition=row["condition"],
                run=row["run"],
                seed=row["seed"],
                success=row["success"],
                reason=row["reason"],
                path_length=float(row["path_length"]) if row["success"] else math.nan,
                task_lengths=row["task_lengths"],
                replans=row["replans"],
                trajectory=np.zeros((0, 3)),
                sim_time=row["sim_time_s"],
                wall_time=row["wall_time_s"],
                nodes=row["final_nodes"],
                deleted=row["deleted_nodes"],
                optimal=row["optimal_lengths"],
                collided=row["collided"],
                world=row["world"],
            )
            if worlds.setdefault(res.run, res.world) != res.world:
                raise ConfigError(
                    f"{path}: run {res.run} is world {res.world!r}, another log's is "
                    f"{worlds[res.run]!r}: logs of different sweeps"
                )
            runs[(res.condition, res.run)] = res
    out: dict[str, list[RunResult]] = {cond: [] for cond, _ in runs}  # as first logged
    for (cond, _), res in sorted(runs.items(), key=lambda kv: kv[0][1]):
        out[cond].append(res)
    return out


def complete_worlds(results: dict[str, list[RunResult]]) -> dict[str, list[RunResult]]:
    """Only the runs of worlds (run indices) every condition has finished: a sweep stops
    mid-world, and pieces may have run different conditions."""
    common = set.intersection(*({r.run for r in rs} for rs in results.values()))
    return {c: [r for r in rs if r.run in common] for c, rs in results.items()}


def markdown_table(results: dict[str, list[RunResult]]) -> str:
    """One row per condition: worlds, success, collisions, the return's driven / optimal
    (median, IQR, min–max, mean, variance), the outbound's median, the return's length
    and the reductions against ``none`` (of the means, and the median of the paired
    ones, paired by run index)."""
    head = (
        "| condition | runs | success | collisions | return driven/optimal: median | IQR "
        "| min–max | mean | variance | outbound median | return mean (m) | reduction vs "
        "`none` (means) | paired reduction, median |\n|" + "---|" * 13
    )
    rows = [head]
    base = summarize(results["none"]) if "none" in results else None

    def f(v: Any, fmt: str = ".3f") -> str:
        return "–" if v is None else format(v, fmt)

    for cond, rs in results.items():
        s = summarize(rs)
        e = s["efficiency"]
        mean = s["path_length"]["mean"]
        red = None
        if base is not None and cond != "none" and mean is not None and base["path_length"]["mean"]:
            red = 100.0 * (1.0 - mean / base["path_length"]["mean"])
        paired = (
            paired_reduction(results["none"], rs) if base is not None and cond != "none" else None
        )
        rows.append(
            f"| `{cond}` | {len(rs)} | {s['success']}/{len(rs)} "
            f"({100.0 * s['success'] / len(rs):.0f} %) "
            f"| {s['collisions']} | {f(e['median'])} | {f(e['q1'])}–{f(e['q3'])} "
            f"| {f(e['min'])}–{f(e['max'])} | {f(e['mean'])} | {f(e['var'], '.4f')} "
            f"| {f(s['outbound_efficiency']['median'])} | {f(mean, '.2f')} "
            f"| {f(red, '.1f')} % | {f(paired['median'] if paired else None, '.1f')} % |"
        )  # fmt: skip
    return "\n".join(rows)
