# obstacle-removal: paper 001 §VI-A, Table 2 / Fig. 10 (crawler, Livox Mid-360).
# The robot drives from the start around a long crate to a goal behind it; when it
# arrives (goal_reached 0) the crate is removed and the robot returns to the start.
# A map that forgets the crate (free-area / visibility deletion) allows the direct
# 7.0 m return; the detour round the crate's end at the planner's clearance is 9.46 m
# (the direct return is 26.0 % shorter). The crate is 5.0 m long so the geometry leaves
# room for the paper's ratio (12.49 -> 9.85 m, -21.1 %): with a 3.8 m crate the best
# detour is 8.64 m, and the direct return only 19 % shorter.
# Room 12 x 9 m, walls 1 m high, 0.3 m floor tiles with 3 mm roughness.
name: obstacle-removal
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
