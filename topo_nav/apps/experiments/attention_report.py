"""The attention experiment's outputs: the JSON document, the config, the figures.

Per world one PNG (``<json stem>-<world>.png``) in the spirit of paper 000 Fig. 5, on
the recorded run: the final local map of each condition from above — traversable green,
non-traversable red, attention orange — with the driven trajectory and the protrusions;
below, the body pitch over time (with the attention-node count) and the node counts.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from topo_nav.apps.experiments import ExperimentOptions
from topo_nav.apps.experiments import attention_score as score
from topo_nav.core.atomic import write_text_atomic
from topo_nav.core.config import Config, write_config
from topo_nav.io.figures import pyplot, save_png

if TYPE_CHECKING:
    from topo_nav.apps.experiments.attention import RunRecord

GREEN, RED, ORANGE = "#28be46", "#d02828", "#ff8c00"
COLOURS = {"plain": "0.35", "attention_no_gaze": "tab:blue", "attention_gaze_15": ORANGE,
           "attention_gaze_chosen": "tab:purple", "grid": "0.6"}  # fmt: skip
#: a protrusion counts for "the gaze fires near it" when the robot's base came this close
ROUTE_NEAR_M = 0.5


def stats(values: Sequence[float | None]) -> dict[str, Any]:
    """Mean, median, spread (sample std, min, max) and the values; ``None``s left out."""
    vals = [float(v) for v in values if v is not None and np.isfinite(v)]
    if not vals:
        return {"n": 0, "mean": None, "median": None, "std": None, "values": []}
    return {
        "n": len(vals),
        "mean": float(np.mean(vals)),
        "median": float(np.median(vals)),
        "std": float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0,
        "min": float(np.min(vals)),
        "max": float(np.max(vals)),
        "values": [round(v, 6) for v in vals],
    }


def _protrusion_rows(records: list[RunRecord]) -> list[dict[str, Any]]:
    return [row for r in records for row in r.protrusions]


def summarize(cond: str, records: list[RunRecord]) -> dict[str, Any]:
    """Per-condition figures over the runs of one world."""
    rows = _protrusion_rows(records)
    relevant = [p for p in rows if p["obstacle"] and p["route_min_m"] <= ROUTE_NEAR_M]
    out: dict[str, Any] = {
        "success": sum(r.success for r in records),
        "collisions": sum(r.collision is not None for r in records),
        "collisions_obstacle": sum(r.collision_obstacle for r in records),
        "obstacle_recall": stats([r.recall for r in records]),
        "final_recall": stats([r.final_recall for r in records]),
        "false_positive_rate": stats([r.false_positive_rate for r in records]),
        "gaze_share": stats([r.gaze_share for r in records]),
        "path_length_m": stats([r.path_length for r in records if r.success]),
        "time_s": stats([r.time_s for r in records if r.success]),
        "vetoes": stats([float(r.vetoes) for r in records]),
        "local_ms_per_frame": stats([r.frame_ms for r in records]),
        "obstacles_near_route": len(relevant),
        "gaze_fired_share": (
            float(np.mean([p["gazed_m"] is not None for p in relevant])) if relevant else None
        ),
        "flagged_m": stats([p["flagged_m"] for p in rows if p["obstacle"]]),
        "gazed_m": stats([p["gazed_m"] for p in rows if p["obstacle"]]),
        "covered_m": stats([p["covered_m"] for p in rows if p["obstacle"]]),
        "resolved_m": stats([p["resolved_m"] for p in rows]),
        "frames_to_resolve": stats([p["frames_to_resolve"] for p in rows]),
        "covered_share_by_height": _by_height(records),
        "runs": [r.to_dict() for r in records],
    }
    if cond == "grid":
        out["flicker"] = stats([r.flicker for r in records])
    else:
        out["nodes"] = stats([r.nodes_mean for r in records])
        out["nodes_final"] = stats([float(r.nodes_final) for r in records])
        out["gaze_switches"] = stats([float(r.gaze_switches) for r in records])
    if cond == "attention_gaze_chosen":
        out["viewpoint_ms_per_decision"] = stats([r.viewpoint_ms for r in records])
    return out


def _by_height(records: list[RunRecord]) -> dict[str, float]:
    hits: dict[str, list[bool]] = {}
    for r in records:
        for row in r.protrusions:
            key = f"{round(row['height_m'] * 1000)}mm"
            hits.setdefault(key, []).append(bool(r.covered.get(row["id"], False)))
    return {k: float(np.mean(v)) for k, v in sorted(hits.items())}


def paired_frames(a: list[RunRecord], b: list[RunRecord]) -> dict[str, Any]:
    """Frames to resolve, protrusion by protrusion on the same seeds, of ``b`` minus
    ``a`` (negative: ``b`` resolves faster); pairs where both resolved."""
    diffs = []
    for ra, rb in zip(a, b, strict=False):
        fa = {p["id"]: p["frames_to_resolve"] for p in ra.protrusions}
        for p in rb.protrusions:
            x, y = fa.get(p["id"]), p["frames_to_resolve"]
            if x is not None and y is not None:
                diffs.append(float(y - x))
    d = np.array(diffs)
    return {
        "pairs": len(diffs),
        "fewer": int((d < 0).sum()),
        "equal": int((d == 0).sum()),
        "more": int((d > 0).sum()),
        "difference": stats(diffs),
    }


def document(
    worlds: dict[str, Any],
    config: Config,
    options: ExperimentOptions,
    results: dict[str, dict[str, list[RunRecord]]],
    wall: float,
) -> dict[str, Any]:
    from topo_nav.apps.experiments.attention import PAPER
    from topo_nav.local.gng.embodiment import climbable_step

    robot = next(iter(worlds.values())).load_profile()
    per_world: dict[str, Any] = {}
    for name, by_cond in results.items():
        conds = {c: summarize(c, rs) for c, rs in by_cond.items()}
        entry: dict[str, Any] = {"world_source": worlds[name].source, "conditions": conds}
        base = conds.get("plain", {}).get("nodes", {}).get("mean")
        if base:
            entry["increase_pct"] = {
                c: round((v["nodes"]["mean"] - base) / base * 100.0, 2)
                for c, v in conds.items()
                if c != "plain" and "nodes" in v and v["nodes"]["mean"] is not None
            }  # paper Eq. 7
        if "attention_gaze_15" in by_cond and "attention_gaze_chosen" in by_cond:
            entry["chosen_minus_15_frames_to_resolve"] = paired_frames(
                by_cond["attention_gaze_15"], by_cond["attention_gaze_chosen"]
            )
        per_world[name] = entry
    return {
        "experiment": "attention",
        "worlds": per_world,
        "runs": options.runs,
        "seed": options.seed,
        "robot": {
            "profile": robot.name,
            "climbable_step_m": climbable_step(robot),
            "sensor": robot.sensor.__dict__,
        },
        "paper": PAPER,
        "definitions": {
            "nodes": "per run, the node count averaged over the run's frames (paper's Avg. nodes)",
            "increase_pct": "(N_cond - N_plain) / N_plain * 100 over the runs' means (Eq. 7)",
            "obstacle_recall": "share of the protrusions >= the climbable step that the local "
            f"map covered (a non-traversable node within {score.COVER_MARGIN} m of it) when "
            "the robot's base was nearest to it",
            "final_recall": "the same on the final map (nodes beyond keep_radius, 8 m, are "
            "gone by then)",
            "false_positive_rate": "share of flat-floor nodes (ground truth, >= "
            f"{score.FLOOR_MARGIN} m from every object) marked non-traversable",
            "flagged/gazed/covered/resolved_m": "robot base to protrusion footprint (m) at "
            f"the first frame with an attention node within {score.ASSOC_MARGIN} m of it / "
            "the same while gazing / a non-traversable node on it / no attention node left "
            "near it (and covered, for an obstacle)",
            "frames_to_resolve": "frames from the first gaze at it (or its flag) to resolved",
            "gaze_fired_share": f"share of the obstacle protrusions the base came within "
            f"{ROUTE_NEAR_M} m of that were gazed at",
            "collisions_obstacle": "runs ended by the footprint over a protrusion >= the "
            "climbable step",
            "spread": "std: sample standard deviation (ddof=1) over the runs",
        },
        "config": config.to_dict(),
        "wall_time_s": round(wall, 1),
    }


def write_outputs(
    doc: dict[str, Any],
    options: ExperimentOptions,
    worlds: dict[str, Any],
    results: dict[str, dict[str, list[RunRecord]]],
    config: Config,
    *,
    figures: bool = True,
) -> None:
    """JSON (and the config it used next to it) and, with ``figures``, one PNG per world
    (default: next to the JSON; the figures draw the recorded run only, so the experiment
    redraws them after the first and the last run)."""
    import json
    from pathlib import Path

    png = options.png
    if png is None and options.json_out is not None:
        png = options.json_out.with_suffix(".png")
    if png is not None:
        doc["png"] = {}
        for name in results:
            doc["png"][name] = str(Path(png).with_name(f"{Path(png).stem}-{name}.png"))
    if png is not None and figures:
        for name, by_cond in results.items():
            path = Path(png).with_name(f"{Path(png).stem}-{name}.png")
            plot(path, worlds[name], by_cond)
    if options.json_out is not None:
        cfg = write_config(config, options.json_out.parent, options.json_out.stem + ".config.yaml")
        doc["config_file"] = str(cfg)
        write_text_atomic(options.json_out, json.dumps(doc, indent=2) + "\n")


def draw_local_map(ax: Any, m: Any) -> None:
    """A local map from above in the colours of paper 000 Fig. 5: traversable (green),
    non-traversable (red) and attention (orange) nodes."""
    pos, trav, att = m.positions, m.traversable, m.attention
    ax.scatter(pos[trav, 0], pos[trav, 1], s=4, c=GREEN, lw=0, label="traversable")
    ax.scatter(pos[~trav, 0], pos[~trav, 1], s=8, c=RED, lw=0, label="non-traversable")
    ax.scatter(pos[att, 0], pos[att, 1], s=12, c=ORANGE, lw=0, label="attention")


def draw_protrusions(ax: Any, world: Any) -> None:
    """Protrusion footprints with their height (mm); obstacles for DIABLO in black."""
    from matplotlib.patches import Polygon

    for t in score.protrusions(world, world.load_profile()):
        ax.add_patch(Polygon(t.footprint, fill=False, ec="k" if t.obstacle else "0.5", lw=0.8))
        ax.annotate(f"{round(t.height * 1000)}", t.footprint.mean(axis=0) + np.array([0.0, 0.09]),
                    ha="center", fontsize=7)  # fmt: skip


def plot(path: Any, world: Any, by_cond: dict[str, list[RunRecord]]) -> None:
    plt = pyplot()

    from topo_nav.apps.experiments.attention import RECORDED_RUN

    conds = [c for c in by_cond if by_cond[c] and by_cond[c][RECORDED_RUN].final is not None]
    cols = max(len(conds), 2)
    fig = plt.figure(figsize=(4.6 * cols, 8.4))
    rows = fig.add_gridspec(2, 1, height_ratios=[1.2, 1.0])
    top = rows[0].subgridspec(1, cols)
    bottom = rows[1].subgridspec(1, 2, width_ratios=[1.6, 1.0])
    lo, hi = np.asarray(world.ground.lower), np.asarray(world.ground.upper)
    for k, cond in enumerate(conds):
        ax = fig.add_subplot(top[0, k])
        rec = by_cond[cond][RECORDED_RUN]
        if cond == "grid":
            cells = rec.final.obstacle_cells()
            c = rec.final.cell_centres(cells)
            ax.scatter(c[:, 0], c[:, 1], s=2, c=RED, marker="s", lw=0, label="obstacle cell")
        else:
            draw_local_map(ax, rec.final)
        ax.plot(rec.series["x"], rec.series["y"], color="k", lw=0.8, label="driven")
        draw_protrusions(ax, world)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        end = "" if rec.success else f"\n{rec.reason}"
        ax.set_title(f"{cond.replace('_', ' ')} (run {RECORDED_RUN}){end}", fontsize=9)
        if k == 0:
            ax.legend(loc="lower right", fontsize=6, markerscale=2)
    ax = fig.add_subplot(bottom[0, 0])
    ax2 = ax.twinx()
    for cond in conds:
        s = by_cond[cond][RECORDED_RUN].series
        if cond.startswith("attention"):
            ax.plot(s["t"], s["pitch_deg"], color=COLOURS[cond], label=f"pitch, {cond}")
            ax2.plot(s["t"], s["attention"], color=COLOURS[cond], lw=0.6, ls=":")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("body pitch (deg, + looks down); dotted: attention nodes (right)")
    ax2.set_ylabel("attention nodes", fontsize=9)
    ax.set_title(f"{world.name}: active gaze (recorded run)", fontsize=10)
    ax.legend(loc="upper left", fontsize=7)
    ax = fig.add_subplot(bottom[0, 1])
    for cond in conds:
        s = by_cond[cond][RECORDED_RUN].series
        if cond != "grid":
            ax.plot(s["t"], s["nodes"], color=COLOURS[cond], label=cond.replace("_", " "))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("GNG-DT nodes")
    ax.set_title("node count", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout(w_pad=2.0)
    save_png(fig, path, dpi=100)
