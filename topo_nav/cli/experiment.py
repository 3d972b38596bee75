"""``topo-nav experiment NAME``: the papers' experiments in simulation.

    topo-nav experiment obstacle-removal --runs 10 --seed 0 --json out/or.json
    topo-nav experiment layout-change --random 50 --seed 0 --json out/lc-random.json

Writes the JSON (per-condition means, variances, values, success, replans, the config
used, the seed), a PNG of every run's trajectories next to it, and on request every
final map (``--save-maps DIR``) and a Rerun recording (``--rrd FILE``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from topo_nav.cli import app
from topo_nav.cli.choices import (
    EXPERIMENT_CONDITIONS,
    ExperimentName,
    choices_text,
    comma_choices,
    split_commas,
)
from topo_nav.cli.progress import progress_display

ALL_CONDITIONS = tuple(dict.fromkeys(c for cs in EXPERIMENT_CONDITIONS.values() for c in cs))
CONDITIONS_HELP = "; ".join(
    f"{name.value}: {', '.join(conds)}" for name, conds in EXPERIMENT_CONDITIONS.items()
)


@app.command()
def experiment(
    name: Annotated[
        ExperimentName,
        typer.Argument(
            metavar="NAME", help=f"The experiment: {choices_text(tuple(ExperimentName))}."
        ),
    ],
    runs: Annotated[int, typer.Option(help="Seeded runs per condition.")] = 10,
    seed: Annotated[int, typer.Option(help="Base seed (run r uses (seed, r)).")] = 0,
    world: Annotated[str | None, typer.Option(help="World name or YAML file.")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Result JSON.")] = None,
    png: Annotated[Path | None, typer.Option(help="Figure (default: next to --json).")] = None,
    save_maps: Annotated[
        Path | None, typer.Option(help="Write every final map as DIR/CONDITION-RUN.topomap.")
    ] = None,
    rrd: Annotated[Path | None, typer.Option(help="Rerun recording of the runs.")] = None,
    config: Annotated[Path | None, typer.Option(help="topo-nav config YAML.")] = None,
    conditions: Annotated[
        str | None,
        typer.Option(
            help=f"Comma-separated subset of the conditions ({CONDITIONS_HELP}).",
            callback=comma_choices(ALL_CONDITIONS),
        ),
    ] = None,
    sensor_pitch: Annotated[
        float | None,
        typer.Option(
            help="Extra sensor pitch (deg, nose down); default: the experiment's "
            "(-20 mounts the crawler's Mid-360 level)."
        ),
    ] = None,
    random: Annotated[
        int | None,
        typer.Option(
            min=1,
            help="Path-length experiments: run on N generated layouts (one run each) "
            "instead of the shipped world.",
        ),
    ] = None,
    first_world: Annotated[
        int,
        typer.Option(
            min=0,
            help="With --random: index of the first generated world (runs worlds "
            "K .. K+N-1, seeds as in the whole sweep), to run a sweep in pieces.",
        ),
    ] = 0,
    g_max_floor: Annotated[
        bool,
        typer.Option(help="Keep the floor under ATC-DT's edge-age threshold g_max."),
    ] = True,
) -> None:
    """Run an experiment and print its summary (JSON on stdout when --json is not given)."""
    import json

    from topo_nav.apps.experiments import ExperimentOptions, get_experiment

    chosen = split_commas(conditions)
    foreign = [c for c in chosen or () if c not in EXPERIMENT_CONDITIONS[name]]
    if foreign:
        raise typer.BadParameter(
            f"{foreign[0]!r} is not a condition of {name.value} "
            f"(its conditions: {', '.join(EXPERIMENT_CONDITIONS[name])}).",
            param_hint="'--conditions'",
        )
    from topo_nav.io.figures import check_plotting

    check_plotting()  # the figure (and the attention scoring's polygons) need matplotlib
    fn = get_experiment(name.value)
    with progress_display(f"experiment {name.value}", log_notes=True) as progress:
        options = ExperimentOptions(
            runs=runs,
            seed=seed,
            world=world,
            json_out=json_out,
            png=png,
            save_maps=save_maps,
            rrd=rrd,
            config=config,
            conditions=chosen,
            sensor_pitch_deg=sensor_pitch,
            random=random,
            first_world=first_world,
            g_max_floor=g_max_floor,
            progress=progress,
        )
        doc = fn(options)
    for cond, summary in doc.get("conditions", {}).items():
        pl = summary.get("path_length", {})
        mean = pl.get("mean")
        figure = "n/a" if mean is None else f"{mean:.3f} m (var {pl.get('var', 0.0):.4f})"
        eff = summary.get("efficiency", {}).get("median")
        if eff is not None:
            figure += f", driven/optimal median {eff:.3f}"
        typer.echo(f"{cond:>15}: {figure}, success {summary.get('success')}/{doc.get('runs')}")
    for cond, pct in doc.get("reduction_pct", {}).items():
        typer.echo(f"reduction {cond}: {pct:.2f} %")
    if json_out is not None:
        typer.echo(f"wrote {json_out}", err=True)
    else:
        typer.echo(json.dumps(doc, indent=2))
