# attention-tiles: paper 000 (DIABLO with a Robosense AC1), Table 1 / Figs. 5-9.
# DIABLO drives over 0.3 m floor tiles (3 mm roughness) past small protrusions of
# 20, 30, 50 and 80 mm (two of each, 0.10 x 0.10 m, beside the route on both sides)
# and past a 10 deg ramp (drivable, <= 20 deg) and a 25 deg ramp (too steep).
# DIABLO's max step is 40 mm, so the 50 and 80 mm protrusions are obstacles for it,
# as in the paper's 50 mm grid criterion; 20 and 30 mm are drivable.
# The route keeps >= 0.3 m clearance so the plain follower never touches them.
name: attention-tiles
description: DIABLO on tiles past small protrusions and two ramps
ground: {size: [8.0, 6.0], origin: [-1.0, -3.0], tile: 0.30, roughness: 0.003}
objects:
  - {id: wall_s, type: wall, start: [-0.9, -2.9], end: [6.9, -2.9], height: 0.8, thickness: 0.2}
  - {id: wall_e, type: wall, start: [6.9, -2.9], end: [6.9, 2.9], height: 0.8, thickness: 0.2}
  - {id: wall_n, type: wall, start: [6.9, 2.9], end: [-0.9, 2.9], height: 0.8, thickness: 0.2}
  - {id: wall_w, type: wall, start: [-0.9, 2.9], end: [-0.9, -2.9], height: 0.8, thickness: 0.2}
  - {id: bump20_a, type: protrusion, center: [1.5, 0.65], size: [0.10, 0.10], height: 0.020}
  - {id: bump30_a, type: protrusion, center: [2.5, 0.65], size: [0.10, 0.10], height: 0.030}
  - {id: bump50_a, type: protrusion, center: [3.5, 0.65], size: [0.10, 0.10], height: 0.050}
  - {id: bump80_a, type: protrusion, center: [4.5, 0.65], size: [0.10, 0.10], height: 0.080}
  - {id: bump80_b, type: protrusion, center: [2.0, -0.65], size: [0.10, 0.10], height: 0.080}
  - {id: bump50_b, type: protrusion, center: [3.0, -0.65], size: [0.10, 0.10], height: 0.050}
  - {id: bump30_b, type: protrusion, center: [4.0, -0.65], size: [0.10, 0.10], height: 0.030}
  - {id: bump20_b, type: protrusion, center: [5.0, -0.65], size: [0.10, 0.10], height: 0.020}
  - {id: ramp10, type: ramp, center: [5.6, 1.7], size: [1.0, 0.8], rise: 0.176, yaw: 0.0}
  - {id: ramp25, type: ramp, center: [5.6, -1.7], size: [0.8, 0.8], rise: 0.373, yaw: 0.0}
robot: {profile: diablo, start: [0.0, 0.0, 0.0]}
tasks:
  - {goal: [6.2, 0.0]}
  - {goal: [0.0, 0.0]}
