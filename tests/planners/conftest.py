"""Shared fixtures of the planner tests: hand-built maps with known answers."""

from __future__ import annotations

import itertools

import pytest

from topo_nav.maps import TopoMap
from topo_nav.planners.synthetic import lattice_map


@pytest.fixture
def lattice4() -> TopoMap:
    """4×4 lattice, 1 m spacing, flat: every edge costs exactly 1 (R = 0)."""
    return lattice_map(4)


@pytest.fixture
def two_islands() -> TopoMap:
    """Two 3×1 strips 5 m apart (ids 0–2 at y=0, ids 3–5 at y=5): no path between."""
    m = TopoMap(cell_size=1.0)
    a = [m.add_node((x, 0.0, 0.0), traversable=True) for x in (0.0, 1.0, 2.0)]
    b = [m.add_node((x, 5.0, 0.0), traversable=True) for x in (0.0, 1.0, 2.0)]
    for strip in (a, b):
        for u, v in itertools.pairwise(strip):
            m.add_edge(u, v, ("pos", "tra"))
    return m
