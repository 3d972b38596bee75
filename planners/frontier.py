"""Which frontier to explore: the optimistic (free-space assumption) cost to the goal.

A goal in unknown space is approached through a *sub-goal*, a contour node of the
robot's map component. The rule of Toda & Masuyama (IEEE Access 2024) takes the contour
node nearest to the goal. Driving a learned map shows why that is not enough: the map's
contour also runs round the floor the sensor has not yet covered *beside the robot*, and
round the face of an obstacle between the robot and the goal; the contour node nearest
the goal then changes side from one map update to the next and the robot wanders.

``optimistic_cost`` scores candidates as a planner that assumes unknown space is free
would (as D* Lite on an unknown map or frontier-based exploration do): the straight
distance from the robot to the candidate plus the shortest 8-connected grid distance
from the candidate to the goal round every *known* obstacle node (grown by the
clearance). A candidate behind an obstacle face, or one whose way on is the long way
round, scores what that way really costs, so successive choices agree on one route.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from topo_nav.planners.clearance import grid_distances

# The grid may not grow beyond this many cells: the cell edge grows instead.
MAX_CELLS = 250_000
_MARGIN_M = 2.0  # free border round the map and goal, so routes can pass outside them


def grid_distance_to_goal(
    obstacle_xy: NDArray[np.float64],
    goal_xy: NDArray[np.float64],
    query_xy: NDArray[np.float64],
    clearance: float,
    cell: float,
) -> NDArray[np.float64]:
    """(Q,) m: the shortest 8-connected path from each ``query_xy`` (Q, 2) to ``goal_xy``
    (2,) through cells farther than ``clearance`` (m) from every ``obstacle_xy`` (K, 2)
    point; unknown space is free. ``inf`` where no such path exists. ``cell`` (m) is
    the grid edge, grown as needed to keep the grid within ``MAX_CELLS``.
    """
    from scipy import ndimage

    pts = np.vstack([query_xy, goal_xy[None], obstacle_xy.reshape(-1, 2)])
    lo = pts.min(axis=0) - _MARGIN_M
    span = pts.max(axis=0) + _MARGIN_M - lo
    cell = max(cell, math.sqrt(float(span[0] * span[1]) / MAX_CELLS))
    nx, ny = (np.ceil(span / cell).astype(int) + 1).tolist()

    def cell_of(xy: NDArray[np.float64]) -> NDArray[np.int64]:
        ij = np.floor((xy - lo) / cell).astype(np.int64)
        return np.clip(ij, 0, [nx - 1, ny - 1])

    free = np.ones((nx, ny), np.bool_)
    if len(obstacle_xy) and clearance > 0.0:
        occupied = np.zeros((nx, ny), np.bool_)
        oc = cell_of(obstacle_xy)
        occupied[oc[:, 0], oc[:, 1]] = True
        # distance from each cell centre to the nearest occupied cell: obstacle nodes lie
        # about V_thv apart on a face, so the gaps between them close too
        free = ndimage.distance_transform_edt(~occupied) * cell > clearance
    gi, gj = cell_of(goal_xy[None])[0].tolist()
    # the planner's grid search, over the whole field (no target cell); it expands the
    # goal's cell even when the rasterised clearance blocks it
    steps, _ = grid_distances(free, gi * ny + gj, -1)
    grid = steps.reshape(nx, ny) * cell
    # a query (a graph node, kept at the clearance from obstacles) can fall in a cell
    # the rasterised clearance just blocks: it then enters the grid at a neighbour
    q = cell_of(query_xy)
    out = np.full(len(query_xy), np.inf)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            i = np.clip(q[:, 0] + di, 0, nx - 1)
            j = np.clip(q[:, 1] + dj, 0, ny - 1)
            step = cell * math.hypot(di, dj)
            out = np.minimum(out, grid[i, j] + step)
    return out


def optimistic_cost(
    robot_xy: NDArray[np.float64],
    candidates_xy: NDArray[np.float64],
    goal_xy: NDArray[np.float64],
    obstacle_xy: NDArray[np.float64],
    clearance: float,
    cell: float,
) -> NDArray[np.float64]:
    """(C,) m: robot → candidate (straight) + candidate → goal (round known obstacles)."""
    to_goal = grid_distance_to_goal(obstacle_xy, goal_xy, candidates_xy, clearance, cell)
    return np.hypot(*(candidates_xy - robot_xy).T) + to_goal
