"""``topo-nav demo``: the showcase, on the embedded simulator (no ROS, no network)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from topo_nav.cli import app


@app.command()
def demo(
    out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")] = Path("out/demo"),
    seed: Annotated[int, typer.Option(help="Seed of the run.")] = 0,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress lines.")] = False,
) -> None:
    """Drive the crawler through the demo world and write cloud, trajectory, PNG, summary."""
    from topo_nav.cli.sim import stderr_progress
    from topo_nav.demo import run_demo
    from topo_nav.sim.run import summary_lines

    summary = run_demo(out, seed=seed, progress=None if quiet else stderr_progress("demo"))
    for line in summary_lines(summary, out):
        typer.echo(line)
    if not summary["success"]:
        raise typer.Exit(1)
