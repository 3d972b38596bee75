"""Markdown tables of a path-length sweep from its per-run logs (written as runs end):

    .venv/bin/python tools/summarize_runs.py out/random/obstacle-removal.runs.jsonl [--png]
    .venv/bin/python tools/summarize_runs.py --merge a.runs.jsonl b.runs.jsonl [--png]

Without ``--merge`` each log is one sweep; with it, the logs are pieces of one sweep
(``--first-world``, or conditions run apart) and are summed as one. Two tables: every
condition over all the worlds it finished, then only the worlds every condition
finished (paired), with the failures and their reasons. ``--png`` also writes the efficiency
figure next to the log (``<log>.png``; random layouts only: the worlds are generated
again from their names, the log keeps no trajectories).
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

from topo_nav.apps.experiments.efficiency_plot import plot_efficiency
from topo_nav.apps.experiments.layouts import generate
from topo_nav.apps.experiments.path_length import RunResult
from topo_nav.apps.experiments.path_summary import (
    complete_worlds,
    markdown_table,
    results_from_log,
    summarize,
)


def main(paths: list[str], png: bool, merge: bool) -> None:
    for group in [paths] if merge else [[p] for p in paths]:
        name = " + ".join(group)
        every = results_from_log(*group)
        counts = ", ".join(f"{c} {len(rs)}" for c, rs in every.items())
        print(f"{name}: every condition over the worlds it finished ({counts})\n")
        print(markdown_table(every))
        print()
        if png:
            figure(Path(group[0]), every)
        results = complete_worlds(every)
        n = min(len(r) for r in results.values())
        print(f"{name}: the {n} worlds every condition finished\n")
        print(markdown_table(results))
        print()
        for cond, rs in results.items():
            reasons = Counter(
                r.reason.split(":")[1].strip() if ":" in r.reason else r.reason
                for r in rs
                if not r.success
            )
            if reasons:
                print(f"* `{cond}` failures: " + ", ".join(f"{n} {k}" for k, n in reasons.items()))
        print()


def figure(path: Path, results: dict[str, list[RunResult]]) -> None:
    """The efficiency figure of a random-layout sweep, from its log."""
    first = max(results.values(), key=len)
    worlds = []
    for r in first:  # world names are random-<experiment>-<seed>-<index>
        experiment, seed, index = r.world.removeprefix("random-").rsplit("-", 2)
        worlds.append(generate(experiment, int(seed), int(index)).world)  # type: ignore[arg-type]
    doc = {
        "experiment": worlds[0].name.removeprefix("random-").rsplit("-", 2)[0],
        "seed": worlds[0].name.rsplit("-", 2)[1],
        "conditions": {c: summarize(rs) for c, rs in results.items()},
    }
    out = path.with_suffix(".png")
    plot_efficiency(out, worlds, results, doc)
    print(f"wrote {out}\n")


if __name__ == "__main__":
    args = sys.argv[1:]
    flags = {"--png", "--merge"}
    main([a for a in args if a not in flags], "--png" in args, "--merge" in args)
