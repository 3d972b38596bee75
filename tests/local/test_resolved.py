"""Obstacles resolved from close data are held against far data (``local/resolved.py``)."""

from __future__ import annotations

import numpy as np

from topo_nav.local.resolved import ResolvedObstacles

BUMP = np.array([[1.0, 0.0, 0.05]])
NONE = np.zeros((0, 3))


def held() -> ResolvedObstacles:
    r = ResolvedObstacles(close_distance=0.65, match_radius=0.05, keep_radius=8.0)
    r.update(BUMP, np.array([0.5, 0.0, 0.0]), anchors=BUMP)  # seen from 0.5 m
    assert len(r) == 1, "a close obstacle node near an anchor is taken up"
    return r


def test_far_data_does_not_unresolve_a_close_verdict() -> None:
    r = held()
    for x in (0.2, -0.5, -1.5):  # backing away: the map lost it
        r.update(NONE, np.array([x, 0.0, 0.0]), lambda q: np.ones(len(q), bool))
    assert np.allclose(r.points, BUMP), "far frames without the obstacle must keep it"


def test_close_data_in_view_revises_it() -> None:
    r = held()
    r.update(NONE, np.array([0.5, 0.0, 0.0]), lambda q: np.zeros(len(q), bool))
    assert len(r) == 1, "close but out of view (below the sensor): kept"
    r.update(
        BUMP + np.array([0.0, 0.0, 0.02]),
        np.array([0.5, 0.0, 0.0]),
        lambda q: np.ones(len(q), bool),
    )
    assert len(r) == 1, "a non-traversable node within match_radius confirms it"
    r.update(NONE, np.array([0.5, 0.0, 0.0]), lambda q: np.ones(len(q), bool))
    assert len(r) == 0 and r.dropped == 1, "close, in view and no obstacle node: dropped"


def test_only_close_nodes_near_an_anchor_are_taken_up() -> None:
    r = ResolvedObstacles(close_distance=0.65, match_radius=0.05, keep_radius=8.0)
    far = np.array([[3.0, 0.0, 0.05]])
    stray = np.array([[0.8, 0.4, 0.05]])
    r.update(np.concatenate([far, stray]), np.array([0.5, 0.0, 0.0]), anchors=BUMP)
    assert len(r) == 0, f"took up {r.points.tolist()} (too far, or no anchor near)"


def test_points_beyond_keep_radius_are_forgotten_and_cells_deduplicated() -> None:
    r = held()
    r.update(BUMP + np.array([0.005, 0.0, 0.0]), np.array([0.5, 0.0, 0.0]))
    assert len(r) == 1 and r.points[0, 0] == 1.005, "one point per 2.5 cm cell, the latest"
    r.update(NONE, np.array([10.0, 0.0, 0.0]))
    assert len(r) == 0, "forgotten beyond keep_radius"
