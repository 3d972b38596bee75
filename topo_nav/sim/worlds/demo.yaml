# demo: the compact crawler world of `topo-nav demo` (obstacle-removal in small).
# The crawler drives around a crate to a goal behind it; on arrival the crate is
# removed and it drives straight home. A post, a low 30 mm step (drivable) and a
# 10 deg ramp (drivable) give the scan some variety.
# Room 10 x 7 m, walls 1 m high, 0.3 m tiles with 3 mm roughness.
name: demo
description: compact crawler showcase; a crate is removed on the way back
ground: {size: [10.0, 7.0], origin: [-1.5, -3.5], tile: 0.30, roughness: 0.003}
objects:
  - {id: wall_s, type: wall, start: [-1.4, -3.4], end: [8.4, -3.4], height: 1.0, thickness: 0.2}
  - {id: wall_e, type: wall, start: [8.4, -3.4], end: [8.4, 3.4], height: 1.0, thickness: 0.2}
  - {id: wall_n, type: wall, start: [8.4, 3.4], end: [-1.4, 3.4], height: 1.0, thickness: 0.2}
  - {id: wall_w, type: wall, start: [-1.4, 3.4], end: [-1.4, -3.4], height: 1.0, thickness: 0.2}
  - {id: crate, type: box, center: [3.5, 0.0, 0.35], size: [0.8, 2.6, 0.7]}
  - {id: post, type: cylinder, center: [6.2, 2.4], radius: 0.15, height: 1.2}
  - {id: step, type: step, center: [1.5, -2.2], size: [1.0, 0.8], height: 0.03}
  - {id: ramp, type: ramp, center: [5.5, -2.3], size: [1.5, 1.0], rise: 0.26, yaw: 0.0}
robot: {profile: crawler, start: [0.0, 0.0, 0.0]}
tasks:
  - {goal: [6.5, 0.0], via: [[2.5, 2.0], [4.5, 2.0]]}   # around the crate's north end
  - {goal: [0.0, 0.0]}                                  # straight back once it is gone
events:
  - {when: {goal_reached: 0}, remove: crate}
