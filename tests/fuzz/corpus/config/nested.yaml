speed: 2
flow_noise_rel: 0.116
start: [1, 2, 90deg]
belief:
  filter: true
  coverage: 0.3
no-map: true
