# The soak: 12 simulated hours per run on the ideal sensor at the paper's flow
# noise (Fig 7: 11.6 % of the mean |flow|) in two built-in worlds, seeds 1-100:
# 200 runs, 2,400 simulated hours. docs/reliability.md has the results.
#   nice wallflow bench data/configs/soak.yaml --jobs 1 --out runs/soak
fixed:
  sensor: ideal
  duration: 12h
  flow-noise-rel: 0.116
  log-every: 2000
vary:
  world: [corner_room, gaps]
  seed: 1..100
