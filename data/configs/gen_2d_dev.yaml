# `wallflow bench data/configs/gen_2d_dev.yaml --jobs 2`: the DEVELOPMENT seeds
# 1-200 of both 2D families (tune on these, report on gen_2d_test.yaml), the
# ideal and the rendered sensor at today's defaults, 5 simulated minutes each.
fixed:
  duration: 5min
  log-every: 1
vary:
  world: [gen:rooms:1..200, gen:halls:1..200]
  sensor: [ideal, rendered]
