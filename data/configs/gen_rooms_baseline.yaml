# `wallflow bench data/configs/gen_rooms_baseline.yaml --jobs 1`: the measurement
# baseline for the controller work of issue 13 (docs/generalization.md): the
# DEVELOPMENT seeds 1-5 of `rooms`, ideal and rendered sensor at the defaults,
# 5 simulated minutes, every step logged; then
#   docs/scripts/classify_contacts.py --baseline OUT
# lists per rendered contact mu against the true v/d, the fitted against the
# true wall angle, the valid fraction and the true flow ahead.
fixed:
  duration: 5min
  log-every: 1
vary:
  world: gen:rooms:1..5
  sensor: [ideal, rendered]
