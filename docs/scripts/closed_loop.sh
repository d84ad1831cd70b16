#!/usr/bin/env bash
# Reproduces docs/closed-loop.md: ideal vs rendered sensor in every built-in 2D
# world, the 10-seed hour in corner_room and gaps (and gaps with the
# missing-flow controller off), and a flight in a YAML mesh world.
# Usage: docs/scripts/closed_loop.sh [BUILD_DIR] [DURATION]   (defaults: build, 1h)
set -euo pipefail
cd "$(dirname "$0")/../.."
exe=${1:-build}/bin/wallflow
dur=${2:-1h}
out=runs/closed-loop
mkdir -p "$out"
for world in corridor corner_room gaps long_wall; do
  for sensor in ideal rendered; do
    nice "$exe" sim --world "$world" --sensor "$sensor" --duration 5min --no-progress \
      --out "$out/$world-$sensor" > /dev/null
  done
done
nice "$exe" sim --world data/worlds/example_room.yaml --sensor rendered --duration 5min \
  --no-progress --video --out "$out/example_room-rendered" > /dev/null
for seed in 1 2 3 4 5 6 7 8 9 10; do
  for world in corner_room gaps; do
    nice "$exe" sim --world "$world" --sensor rendered --duration "$dur" --seed "$seed" \
      --image-noise 2 --gyro-noise 0.005 --no-progress --no-map --log-every 20 \
      --out "$out/hour-$world-$seed" > /dev/null
  done
  nice "$exe" sim --world gaps --sensor rendered --missing-flow off --duration "$dur" \
    --seed "$seed" --image-noise 2 --gyro-noise 0.005 --no-progress --log-every 20 \
    --out "$out/hour-gaps-nomask-$seed" > /dev/null
done
python3 - "$out" <<'PY'
import json, sys, pathlib
root = pathlib.Path(sys.argv[1])
for d in sorted(root.iterdir()):
    f = d / "summary.json"
    if not f.exists(): continue
    s = json.loads(f.read_text())
    print(f"{d.name:32s} {s['sim_time_s']:8.0f} s  coll {s['collisions']:4d}  "
          f"min {s['min_clearance_m']:.3f}  mean {s['mean_clearance_m']:.3f}  "
          f"rms_d {s['rms_distance_error_m']:.3f}  rms_head {s['rms_heading_error_rad']*57.2958:5.1f} deg  "
          f"{s['steps_per_s']:6.0f} steps/s")
PY
