# `wallflow bench data/configs/bench_rendered.yaml --jobs 2`
# The rendered sensor (camera, dense flow, gyro derotation) in a room with
# acute and convex corners and in one with textureless wall sections, for three
# DIS presets and two levels of image noise (Gaussian, 8-bit grey levels).
# 36 runs of 3 simulated minutes; docs/bench.md has the results.
fixed:
  sensor: rendered
  duration: 3min
  log-every: 20
vary:
  world: [corner_room, gaps]
  flow: [dis-ultrafast, dis-fast, dis-medium]
  image-noise: [0, 4]
  seed: 1..3
plot: image-noise
