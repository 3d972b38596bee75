# layout-change-toward: the failure case of paper 001 Fig. 20 (crawler, Mid-360).
# When the robot reaches the goal behind the crate, the crate is moved 2.2 m *towards
# the robot*. Its old position is now hidden behind its new one, outside the convex
# free area in front of the robot, so free-area deletion keeps the stale nodes; the
# visibility rule deletes them once rays pass through. The return drives around the
# crate's new position (south), then straight home through the old position.
# Room 14 x 10 m (layout-change's is 14 x 11 m), walls 1 m high, 0.3 m floor tiles with
# 3 mm roughness; the crate is 3.6 m long (layout-change's 4.6 m).
name: layout-change-toward
description: the crate moves towards the robot; its stale nodes hide behind it
ground: {size: [14.0, 10.0], origin: [-2.0, -5.0], tile: 0.30, roughness: 0.003}
objects:
  - {id: wall_s, type: wall, start: [-1.9, -4.9], end: [11.9, -4.9], height: 1.0, thickness: 0.2}
  - {id: wall_e, type: wall, start: [11.9, -4.9], end: [11.9, 4.9], height: 1.0, thickness: 0.2}
  - {id: wall_n, type: wall, start: [11.9, 4.9], end: [-1.9, 4.9], height: 1.0, thickness: 0.2}
  - {id: wall_w, type: wall, start: [-1.9, 4.9], end: [-1.9, -4.9], height: 1.0, thickness: 0.2}
  - {id: crate, type: box, center: [4.0, 0.0, 0.4], size: [1.0, 3.6, 0.8]}
robot: {profile: crawler, start: [0.0, 0.0, 0.0]}
tasks:
  - {goal: [8.0, 0.0], via: [[3.0, 2.6], [5.0, 2.6]]}
  - {goal: [0.0, 0.0], via: [[7.2, -2.6], [5.0, -2.6]]}  # around the crate's new position
events:
  - {when: {goal_reached: 0}, move: crate, to: [6.2, 0.0, 0.4]}
