# `wallflow bench data/configs/gen_2d_test.yaml --jobs 2`: the generalisation
# benchmark in 2D (docs/generalization.md). The TEST seeds 1001-1100 of both 2D
# families, the ideal and the rendered sensor at today's defaults, 5 simulated
# minutes each: 400 runs. Report on these seeds; never tune on them (tune on
# data/configs/gen_2d_dev.yaml). docs/scripts/generalization.sh runs it and
# classifies the contacts; log-every 1 keeps every step for that.
fixed:
  duration: 5min
  log-every: 1
vary:
  world: [gen:rooms:1001..1100, gen:halls:1001..1100]
  sensor: [ideal, rendered]
