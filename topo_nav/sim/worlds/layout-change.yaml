# layout-change: paper 001 §VI-B, Table 3 / Fig. 15 (crawler, Livox Mid-360).
# As obstacle-removal, but when the robot reaches the goal behind the crate the crate
# is moved diagonally (+1.5 m x, +2.8 m y) instead of removed: it now blocks the
# northern passage and frees the straight line home. Without deletion the stale crate
# nodes force a detour south of the old position (~9.5 m); with deletion the robot
# returns straight (8.0 m).
# Room 14 x 10 m, walls 1 m high, 0.3 m floor tiles with 3 mm roughness.
name: layout-change
description: go behind a crate, the crate is moved diagonally, return to the start
ground: {size: [14.0, 10.0], origin: [-2.0, -5.0], tile: 0.30, roughness: 0.003}
objects:
  - {id: wall_s, type: wall, start: [-1.9, -4.9], end: [11.9, -4.9], height: 1.0, thickness: 0.2}
  - {id: wall_e, type: wall, start: [11.9, -4.9], end: [11.9, 4.9], height: 1.0, thickness: 0.2}
  - {id: wall_n, type: wall, start: [11.9, 4.9], end: [-1.9, 4.9], height: 1.0, thickness: 0.2}
  - {id: wall_w, type: wall, start: [-1.9, 4.9], end: [-1.9, -4.9], height: 1.0, thickness: 0.2}
  - {id: crate, type: box, center: [4.0, 0.0, 0.4], size: [1.0, 3.6, 0.8]}
robot: {profile: crawler, start: [0.0, 0.0, 0.0]}
tasks:
  - {goal: [8.0, 0.0], via: [[3.0, 2.6], [5.0, 2.6]]}   # around the crate's north end
  - {goal: [0.0, 0.0]}                                  # straight back: the line is free
events:
  - {when: {goal_reached: 0}, move: crate, to: [5.5, 2.8, 0.4]}
