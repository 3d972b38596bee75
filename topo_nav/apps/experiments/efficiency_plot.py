"""The figure of the path-length experiments on random layouts: the return's driven /
optimal per condition over every world (box and points), and the first worlds with
each condition's return drawn over them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from topo_nav.apps.world_plot import draw_marks, draw_world
from topo_nav.io.figures import pyplot, save_png

COLOURS = {
    "none": "#7f8c8d",
    "free_area": "#2980b9",
    "visibility": "#27ae60",
    "free_area_paper": "#c0392b",
}
WORLDS_SHOWN = 3


def plot_efficiency(
    path: Path, worlds: list[Any], results: dict[str, list[Any]], doc: dict[str, Any]
) -> None:
    """Write the PNG (see the module docstring); failed runs are marked with an X.
    ``worlds`` are those of the longest condition's runs; a condition that did not run
    world i (a sweep summed from pieces) is left out of its panel."""
    plt = pyplot()
    conds = list(results)
    shown = min(WORLDS_SHOWN, len(worlds))
    fig, axes = plt.subplots(1, 1 + shown, figsize=(5.0 * (1 + shown), 5.0), squeeze=False)
    ax = axes[0][0]
    data = [[r.efficiency for r in results[c] if r.success] for c in conds]
    ax.boxplot([d if d else [float("nan")] for d in data], showfliers=False)
    for k, (c, d) in enumerate(zip(conds, data, strict=True), start=1):
        ax.plot([k] * len(d), d, ".", color=COLOURS.get(c, "black"), alpha=0.6)
    labels = []
    for c in conds:
        s = doc["conditions"][c]
        med = s["efficiency"]["median"]
        labels.append(
            f"{c}\n{s['success']}/{len(results[c])} ok"
            + (f"\nmedian {med:.3f}" if med is not None else "")
        )
    ax.set_xticks(range(1, len(conds) + 1), labels, fontsize=8)
    ax.axhline(1.0, color="black", lw=0.6, ls=":")
    ax.set_ylabel("return: driven / optimal")
    ax.set_title(f"{len(worlds)} random layouts, seed {doc['seed']}", fontsize=9)
    last = len(worlds[0].tasks) - 1
    for i in range(shown):
        ax = axes[0][1 + i]
        draw_world(ax, worlds[i], marks=False)
        runs = {c: next((r for r in results[c] if r.world == worlds[i].name), None) for c in conds}
        for c, r in runs.items():
            if r is None:
                continue
            t = r.trajectory
            if len(t) == 0:  # summed from a run log: no trajectories kept
                continue
            ret = t[:, 2] == last
            ax.plot(t[ret, 0], t[ret, 1], color=COLOURS.get(c, "black"), lw=1.3, label=c)
            if not r.success:
                ax.plot(t[-1, 0], t[-1, 1], "X", color="red", ms=10, mec="black")
        draw_marks(ax, worlds[i])
        opt = next(r for r in runs.values() if r is not None).optimal
        ax.set_title(
            f"{worlds[i].name}: {worlds[i].description}\noptimal return "
            + (f"{opt[-1]:.2f} m" if len(opt) == len(worlds[i].tasks) else "n/a"),
            fontsize=8,
        )
        if i == 0 and ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"{doc['experiment']}: return efficiency (returns drawn in colour)")
    fig.tight_layout()
    save_png(fig, path, dpi=90)
