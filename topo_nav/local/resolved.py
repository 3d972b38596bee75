"""Small obstacles resolved from close data, held until close data revises them (issue 14).

GNG-DT keeps learning from every frame. Once the robot moves away from a 50 mm
protrusion that relearning resolved (non-traversable nodes on it), the coarse,
voxel-averaged view from 1–2.5 m pulls those nodes down onto the floor, prunes the fine
ones and the step rule stops seeing it — the paper's premise that downsampled data loses
small features, now working against what the gaze found. Measured: on the scripted
approach of ``tests/local/test_active_loop.py`` the protrusion's non-traversable nodes are
gone 15–25 frames into the retreat (seeds 0–2); on ``attention-tiles`` a protrusion
resolved on the way out was floor again on the way back (docs/algorithms/gng_dt.md §9.7).

So the local layer keeps a set of *resolved obstacle points*: the positions of the
non-traversable nodes in the obstacle band seen while the robot base was within the
near zone (``close_distance``) and lying within ``anchor_radius`` of an attention
node's information-deficient points (what an attention node asked about; the local
mapper hands over only nodes at least half the climbable step above the base, so noisy
nodes under the floor are not held). Taking up every close node, and the relearned ones
at any distance, held spurious points round the robot until it was hemmed in on
``attention-tiles`` (gng_dt.md §9.7). Beyond the zone the held points stay, whatever far data makes
of the map; a held point is dropped only by a close frame that sees it whole in view and
has no non-traversable node within ``match_radius`` of it — the mirror of the attention
rule (far data neither clears an attention node nor un-resolves what close data
resolved). Points farther than ``keep_radius`` from the robot are forgotten, like the
map's nodes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

InView = Callable[[NDArray[np.float64]], NDArray[np.bool_]]


class ResolvedObstacles:
    """The held obstacle points (metres, world frame).

    Args:
        close_distance: xy distance (m) from the robot base within which the map's
            verdict is taken as it is (the near zone plus r_pos).
        match_radius: a close, in-view held point is kept while a non-traversable node
            lies within this distance (m, 3-D) of it.
        keep_radius: held points farther than this (m, xy) from the base are forgotten.
        anchor_radius: see ``update`` (m, xy).
        cell: held points are deduplicated on a grid of this cell size (m); the latest
            point of a cell wins.
    """

    def __init__(
        self,
        *,
        close_distance: float,
        match_radius: float,
        keep_radius: float,
        anchor_radius: float = 0.1,
        cell: float = 0.025,
    ) -> None:
        self.close_distance = float(close_distance)
        self.match_radius = float(match_radius)
        self.keep_radius = float(keep_radius)
        self.anchor_radius = float(anchor_radius)
        self.cell = float(cell)
        self.points: NDArray[np.float64] = np.zeros((0, 3))
        self.dropped = 0  # held points revised away by close data (a statistic)

    def __len__(self) -> int:
        return len(self.points)

    def update(
        self,
        obstacles: NDArray[np.floating],
        base: NDArray[np.floating],
        in_view: InView | None = None,
        *,
        anchors: NDArray[np.floating] | None = None,
    ) -> None:
        """One frame: ``obstacles`` (O, 3) the map's non-traversable node positions in
        the obstacle band, ``base`` (3,) the robot base, ``in_view`` which held points
        (Q, 3) the frame saw whole (``None``: all of them). ``anchors`` (K, 3): only
        obstacle nodes within ``anchor_radius`` (xy) of one are taken up — the
        information-deficient points of the attention nodes (what an attention node
        asked about), so a noisy node on the floor round the robot is not held;
        ``None`` takes up every close obstacle node."""
        obs = np.asarray(obstacles, np.float64).reshape(-1, 3)
        b = np.asarray(base, np.float64).reshape(-1)[:2]
        held = self.points
        if len(held):
            d = np.hypot(held[:, 0] - b[0], held[:, 1] - b[1])
            keep = d <= self.keep_radius
            ask = keep & (d <= self.close_distance)
            if ask.any() and in_view is not None:
                ask[ask] &= in_view(held[ask])
            if ask.any():
                matched = _any_within(held[ask], obs, self.match_radius)
                revised = np.flatnonzero(ask)[~matched]
                keep[revised] = False
                self.dropped += len(revised)
            held = held[keep]
        if len(obs):
            close = np.hypot(obs[:, 0] - b[0], obs[:, 1] - b[1]) <= self.close_distance
            if anchors is not None:
                a = np.asarray(anchors, np.float64).reshape(-1, 3)
                close[close] &= _any_within(obs[close, :2], a[:, :2], self.anchor_radius)
            held = np.concatenate([held, obs[close]])
        self.points = _dedupe_latest(held, self.cell)


def _any_within(
    pts: NDArray[np.float64], others: NDArray[np.float64], radius: float
) -> NDArray[np.bool_]:
    """(P,) whether some row of ``others`` lies within ``radius`` of each point (rows of
    the same width: 3-D or xy)."""
    if len(others) == 0:
        return np.zeros(len(pts), np.bool_)
    out = np.zeros(len(pts), np.bool_)
    r2 = radius * radius
    for a in range(0, len(pts), 256):  # bounded memory: 256 x O distances at a time
        d2 = ((pts[a : a + 256, None, :] - others[None, :, :]) ** 2).sum(axis=2)
        out[a : a + 256] = (d2 <= r2).any(axis=1)
    return out


def _dedupe_latest(pts: NDArray[np.float64], cell: float) -> NDArray[np.float64]:
    """``pts`` with one point per grid cell, the last one given (input order kept)."""
    if len(pts) < 2:
        return pts
    keys = np.floor(pts / cell).astype(np.int64)
    _, first_in_reversed = np.unique(keys[::-1], axis=0, return_index=True)
    last = np.sort(len(pts) - 1 - first_in_reversed)
    return np.ascontiguousarray(pts[last])
