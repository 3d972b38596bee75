# layout-change: paper 001 §VI-B, Table 3 / Fig. 15 (crawler, Livox Mid-360).
# As obstacle-removal, but when the robot reaches the goal behind the crate the crate
# moves diagonally (+1.5 m x, +3.0 m y) instead of being removed: it now closes the
# northern passage and frees the straight line home. Without deletion the stale crate
# nodes force the return south round the old position (~9.9 m); with deletion it is
# nearly straight (~8.1 m, -18 %; paper: 16.82 -> 14.35 m, -14.7 %). The crate is 4.6 m
# long so the geometry leaves room for the paper's ratio (with 3.6 m it is ~14 %).
# Room 14 x 11 m, walls 1 m high, 0.3 m floor tiles with 3 mm roughness.
name: layout-change
description: go behind a 4.6 m crate, the crate is moved diagonally, return to the start
ground: {size: [14.0, 11.0], origin: [-2.0, -5.5], tile: 0.30, roughness: 0.003}
objects:
  - {id: wall_s, type: wall, start: [-1.9, -5.4], end: [11.9, -5.4], height: 1.0, thickness: 0.2}
  - {id: wall_e, type: wall, start: [11.9, -5.4], end: [11.9, 5.4], height: 1.0, thickness: 0.2}
  - {id: wall_n, type: wall, start: [11.9, 5.4], end: [-1.9, 5.4], height: 1.0, thickness: 0.2}
  - {id: wall_w, type: wall, start: [-1.9, 5.4], end: [-1.9, -5.4], height: 1.0, thickness: 0.2}
  - {id: crate, type: box, center: [4.0, 0.0, 0.4], size: [1.0, 4.6, 0.8]}
robot: {profile: crawler, start: [0.0, 0.0, 0.0]}
tasks:
  - {goal: [8.0, 0.0], via: [[3.0, 3.5], [5.0, 3.5]]}   # round the crate's north end
  - {goal: [0.0, 0.0]}                                  # straight back: the line is free
events:
  - {when: {goal_reached: 0}, move: crate, to: [5.5, 3.0, 0.4]}
