"""Experiments that reproduce the papers' tables in simulation (docs/PAPERS.md §7).

``EXPERIMENTS`` maps a name to ``"module:function"``; the function takes one
``ExperimentOptions`` and returns the JSON-ready result (it also writes the JSON, the
PNG and, on request, the maps and a Rerun recording). ``topo-nav experiment NAME``
dispatches through it; add an experiment by adding an entry.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from topo_nav.core.errors import ConfigError
from topo_nav.core.progress import Progress

EXPERIMENTS: dict[str, str] = {
    "obstacle-removal": "topo_nav.apps.experiments.path_length:obstacle_removal",
    "layout-change": "topo_nav.apps.experiments.path_length:layout_change",
    "attention": "topo_nav.apps.experiments.attention:attention",
    "attention-sweep": "topo_nav.apps.experiments.attention_sweep:sweep",
    "multi-level": "topo_nav.apps.experiments.multilevel:multilevel",
}


@dataclass(frozen=True)
class ExperimentOptions:
    """What every experiment accepts.

    Attributes:
        runs: seeded runs per condition.
        seed: base seed; run r uses the seed sequence (seed, r), the same in every
            condition, so conditions differ only by the condition.
        world: world name or file (``None``: the experiment's default world).
        json_out: where the result JSON goes (``None``: not written).
        png: trajectories figure (``None``: next to ``json_out``, or not written).
        save_maps: directory for every run's final map ``<condition>-<run>.topomap``.
        rrd: Rerun recording of the runs (needs the ``viz`` extra).
        config: YAML config file (``None``: defaults).
        conditions: subset of the experiment's conditions (``None``: all).
        sensor_pitch_deg: sensor pitch override (° nose down) for experiments that
            drive a robot profile (``None``: the experiment's default; −20 mounts the
            crawler's Mid-360 level, as on the paper's robot).
        random: path-length experiments: run on this many generated layouts
            (``layouts.generate``, world r of ``seed`` for run r, one run each) instead
            of ``runs`` runs on ``world`` (``None``: the shipped world).
        first_world: with ``random``, the index of the first generated world: the sweep
            runs worlds ``first_world … first_world + random − 1`` (run r = world r, seed
            sequence (seed, r)), so a 50-world sweep can run in pieces whose per-run logs
            add up to the whole one.
        g_max_floor: ``False`` drops the floor under ATC-DT's edge-age threshold
            (IEEE Access Eq. 9–10 alone, the paper's rule).
        progress: hears of every finished run (``done`` = runs finished of all the
            conditions' runs, ``note`` = that run's figures).
    """

    runs: int = 10
    seed: int = 0
    world: str | None = None
    json_out: Path | None = None
    png: Path | None = None
    save_maps: Path | None = None
    rrd: Path | None = None
    config: Path | None = None
    conditions: tuple[str, ...] | None = None
    sensor_pitch_deg: float | None = None
    random: int | None = None
    first_world: int = 0
    g_max_floor: bool = True
    progress: Progress | None = None

    def __post_init__(self) -> None:
        if self.runs < 1:
            raise ConfigError(f"runs must be >= 1, got {self.runs}")
        if self.random is not None and self.random < 1:
            raise ConfigError(f"random must be >= 1 worlds, got {self.random}")
        if self.first_world < 0:
            raise ConfigError(f"first_world must be >= 0, got {self.first_world}")
        if self.first_world and self.random is None:
            raise ConfigError("first_world needs random (it indexes the generated worlds)")


def get_experiment(name: str) -> Callable[[ExperimentOptions], dict[str, Any]]:
    """The experiment function registered as ``name``.

    Raises:
        ConfigError: unknown name (the message lists the known ones).
    """
    if name not in EXPERIMENTS:
        raise ConfigError(f"unknown experiment {name!r} (known: {', '.join(EXPERIMENTS)})")
    module, function = EXPERIMENTS[name].split(":")
    fn: Callable[[ExperimentOptions], dict[str, Any]] = getattr(
        importlib.import_module(module), function
    )
    return fn


__all__ = ["EXPERIMENTS", "ExperimentOptions", "get_experiment"]
