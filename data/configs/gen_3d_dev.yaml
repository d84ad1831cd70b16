# `wallflow bench data/configs/gen_3d_dev.yaml --jobs 2`: the DEVELOPMENT seeds
# 1-200 of the 3D families, both laws, ideal and rendered, 2 simulated minutes.
fixed:
  controller: 3d
  laws: both
  duration: 2min
vary:
  world: [gen:basins:1..200, gen:canyons:1..200, gen:hills:1..200]
  sensor: [ideal, rendered]
