#!/usr/bin/env bash
# Reproduces the flight table of docs/paper-3d.md Section 9b (60 s, seed 11, canyon and
# terrain, ideal and rendered sensors, with and without 11.6 % flow noise) and prints
# each run's bands. Usage: docs/scripts/paper3d_flights.sh [BUILD_DIR] [OUT]
#   (defaults: build, runs/paper3d-flights; 34 runs, about 13 min on 2 cores)
#   summarise only: docs/scripts/paper3d_flights.sh --summary OUT
set -euo pipefail
cd "$(dirname "$0")/../.."
summary() {
python3 - "$1" <<'PY'
import csv, json, math, pathlib, sys
root = pathlib.Path(sys.argv[1])
for d in sorted(p for p in root.iterdir() if (p / "summary.json").exists()):
    s = json.loads((d / "summary.json").read_text())
    rows = list(csv.DictReader(open(d / "trajectory.csv")))
    late = [r for r in rows if float(r["t"]) >= 10.0]
    alt = [float(r["altitude"]) for r in late if math.isfinite(float(r["altitude"]))]
    half = 6.0 if s["world"] == "canyon_wide" else 3.0  # docs/scripts/paper3d_canyon_wide.yaml
    wall = [half - abs(float(r["y"])) for r in late]
    x = [float(r["x"]) for r in rows]
    txt = f"{d.name:34s} coll {s['collisions']}  flown {s['sim_time_s']:5.1f} s  min clearance {s['min_clearance_m']:.2f} m"
    if alt: txt += f"  altitude [{min(alt):.2f}, {max(alt):.2f}] mean {sum(alt)/len(alt):.2f} m"
    if s["world"].startswith("canyon") and wall:
        txt += f"  nearer wall [{min(wall):.2f}, {max(wall):.2f}] mean {sum(wall)/len(wall):.2f} m  x {x[0]:.0f} -> {x[-1]:.0f} m"
    print(txt)
PY
}
if [[ "${1:-}" == "--summary" ]]; then summary "$2"; exit 0; fi
exe=${1:-build}/bin/wallflow
out=${2:-runs/paper3d-flights}
mkdir -p "$out"
run() {  # name, then sim options
  local name=$1; shift
  nice "$exe" sim --controller 3d --duration 60s --seed 11 --no-progress --out "$out/$name" "$@" > /dev/null
}
for world in canyon terrain; do
  for sensor in ideal rendered; do
    run "$world-$sensor" --world "$world" --sensor "$sensor"
    run "$world-$sensor-noise" --world "$world" --sensor "$sensor" --flow-noise-rel 0.116
  done
done
run canyon-rendered-wall-only --world canyon --sensor rendered --laws wall
# Section 7b: the band windows (wall band / ground band); 90/90 is the paper's full band.
for bands in 90/90 90/45 90/30 90/60 30/30 60/30 30/45; do
  run "canyon-rendered-bands-${bands/\//-}" --world canyon --sensor rendered \
    --wall-band "${bands%/*}deg" --ground-band "${bands#*/}deg"
done
for world in canyon terrain; do
  for sensor in ideal rendered; do
    run "$world-$sensor-bands-90-90" --world "$world" --sensor "$sensor" --wall-band 90deg --ground-band 90deg
    run "$world-$sensor-bands-90-90-noise" --world "$world" --sensor "$sensor" --wall-band 90deg \
      --ground-band 90deg --flow-noise-rel 0.116
  done
done
run canyon-rendered-wall-only-bands-90 --world canyon --sensor rendered --laws wall --wall-band 90deg
# Section 9b: the windowed coupled flight over seeds, flow, image and gyro noise.
for seed in 1 2 3 4 5; do
  nice "$exe" sim --controller 3d --world canyon --sensor rendered --duration 60s --seed "$seed" \
    --flow-noise-rel 0.116 --image-noise 2 --gyro-noise 0.005 --no-progress \
    --out "$out/canyon-rendered-noise-seed$seed" > /dev/null
done
run canyon-rendered-noise-170s --world canyon --sensor rendered --flow-noise-rel 0.116 --duration 170s
run canyon-rendered-start2 --world canyon --sensor rendered --start -90,1,1.5,0.2
run canyon-rendered-start3 --world canyon --sensor rendered --start -90,-1.5,0.7,-0.3
summary "$out"
# The two time-series figures of Section 9b (full vs windowed bands).
build=${1:-build}
cmake -S . -B "$build" -DWALLFLOW_DOC_SCRIPTS=ON >/dev/null
cmake --build "$build" --target paper3d_flight_plots
"$build/bin/paper3d_flight_plots" "$out" docs/img
for n in canyon-ideal canyon-rendered canyon-rendered-noise canyon-rendered-wall-only terrain-ideal \
    terrain-rendered; do
  cp "$out/$n/map.png" "docs/img/paper3d-$n.png"
done
