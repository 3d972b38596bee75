# obstacle-removal: paper 001 §VI-A, Table 2 / Fig. 10 (crawler, Livox Mid-360).
# The robot drives from the start around a wide crate to a goal behind it; when it
# arrives (goal_reached 0) the crate is removed and the robot returns to the start.
# A map that forgets the crate (free-area / visibility deletion) allows the direct
# 7.0 m return; the via route around the crate is 9.2 m (the direct one is 24 %
# shorter; an optimal planner's detour with 0.5 m clearance is ~8.7 m, -19 %).
# Room 12 x 8 m, walls 1 m high, 0.3 m floor tiles with 3 mm roughness.
name: obstacle-removal
description: go behind a crate, the crate is removed, return to the start
ground: {size: [12.0, 8.0], origin: [-2.0, -4.0], tile: 0.30, roughness: 0.003}
objects:
  - {id: wall_s, type: wall, start: [-1.9, -3.9], end: [9.9, -3.9], height: 1.0, thickness: 0.2}
  - {id: wall_e, type: wall, start: [9.9, -3.9], end: [9.9, 3.9], height: 1.0, thickness: 0.2}
  - {id: wall_n, type: wall, start: [9.9, 3.9], end: [-1.9, 3.9], height: 1.0, thickness: 0.2}
  - {id: wall_w, type: wall, start: [-1.9, 3.9], end: [-1.9, -3.9], height: 1.0, thickness: 0.2}
  - {id: crate, type: box, center: [3.5, 0.0, 0.4], size: [1.0, 3.8, 0.8]}
robot: {profile: crawler, start: [0.0, 0.0, 0.0]}
tasks:
  - {goal: [7.0, 0.0], via: [[2.5, 2.6], [4.5, 2.6]]}   # around the crate's north end
  - {goal: [0.0, 0.0]}                                  # straight back once it is gone
events:
  - {when: {goal_reached: 0}, remove: crate}
