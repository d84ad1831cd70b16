# A canyon twice as wide as the built-in one (docs/worlds.md `canyon`: 6 m): walls
# 8 m high at y = +-6 m, x in [-100, 100], flat floor z = 0 between them; start 1 m
# from the left wall, 1 m above the floor, heading +x (as the built-in's start).
# Used by docs/paper-3d.md Section 9b's window checks (docs/scripts/paper3d_windows.sh).
name: canyon_wide
is_3d: true
start:
  position: [-90.0, 5.0, 1.0]
  yaw_deg: 0
meshes:
  - name: left_wall
    wall: {from: [-100, 6], to: [100, 6], height: 8, base: 0}
    material: {procedural: {feature_size_m: 0.5, seed: 600}}
  - name: right_wall
    wall: {from: [-100, -6], to: [100, -6], height: 8, base: 0}
    material: {procedural: {feature_size_m: 0.5, seed: 601}}
  - name: floor
    quad: {size: [200, 12]}
    material: {procedural: {feature_size_m: 1.0, seed: 602}}
