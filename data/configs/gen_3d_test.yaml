# `wallflow bench data/configs/gen_3d_test.yaml --jobs 2`: the generalisation
# benchmark in 3D (docs/generalization.md). The TEST seeds 1001-1100 of the
# three 3D families, both laws (wall and terrain), the ideal and the rendered
# sphere sensor at today's defaults, 2 simulated minutes each (a 3D flight
# stops at its first contact): 600 runs.
fixed:
  controller: 3d
  laws: both
  duration: 2min
vary:
  world: [gen:basins:1001..1100, gen:canyons:1001..1100, gen:hills:1001..1100]
  sensor: [ideal, rendered]
