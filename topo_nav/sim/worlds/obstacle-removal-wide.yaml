# obstacle-removal-wide: paper 001 §VI-A (Table 2) with a crate long enough for the
# paper's ratio. In the shipped obstacle-removal world the crate (3.8 m) caps the gain
# of deletion at ~20 % for a planner that drives near-optimal detours (8.6-8.8 m vs the
# direct 7.0 m); the paper measured 21.1 % (12.49 -> 9.85 m). Here the crate is 5.0 m
# long: the detour round its end is ~9.3 m, the direct return 7.0 m (-25 %).
# Room 12 x 9 m, walls 1 m high, 0.3 m floor tiles with 3 mm roughness.
name: obstacle-removal-wide
description: go behind a 5 m crate, the crate is removed, return to the start
ground: {size: [12.0, 9.0], origin: [-2.0, -4.5], tile: 0.30, roughness: 0.003}
objects:
  - {id: wall_s, type: wall, start: [-1.9, -4.4], end: [9.9, -4.4], height: 1.0, thickness: 0.2}
  - {id: wall_e, type: wall, start: [9.9, -4.4], end: [9.9, 4.4], height: 1.0, thickness: 0.2}
  - {id: wall_n, type: wall, start: [9.9, 4.4], end: [-1.9, 4.4], height: 1.0, thickness: 0.2}
  - {id: wall_w, type: wall, start: [-1.9, 4.4], end: [-1.9, -4.4], height: 1.0, thickness: 0.2}
  - {id: crate, type: box, center: [3.5, 0.0, 0.4], size: [1.0, 5.0, 0.8]}
robot: {profile: crawler, start: [0.0, 0.0, 0.0]}
tasks:
  - {goal: [7.0, 0.0], via: [[2.5, 3.4], [4.5, 3.4]]}   # round the crate's north end
  - {goal: [0.0, 0.0]}                                  # straight back once it is gone
events:
  - {when: {goal_reached: 0}, remove: crate}
