#!/usr/bin/env bash
# The window checks of docs/paper-3d.md Section 9b ("The 45 / 30 deg windows elsewhere"):
# the coupled flight (both laws, 60 s, seed 11) at desired distance = altitude 0.7 m and
# 1.5 m in the built-in canyon (6 m wide), and at 1 m in a canyon 12 m wide
# (docs/scripts/paper3d_canyon_wide.yaml), with the sim's windows 45 / 30 deg and the
# paper's full bands 90 / 90 deg, on the ideal and the rendered sensor. Prints each
# run's bands after 10 s. Every run starts at the world's start (1 m from the left wall,
# 1 m up). Rendered runs one at a time (15-30 s CPU each).
# A run whose summary.json exists is kept (re-running resumes).
# Usage: docs/scripts/paper3d_windows.sh [BUILD_DIR] [OUT]   (defaults: build, runs/paper3d-windows)
#        docs/scripts/paper3d_windows.sh --summary OUT
set -euo pipefail
cd "$(dirname "$0")/../.."
summary() {
python3 - "$1" <<'PY'
import csv, json, math, pathlib, sys
root = pathlib.Path(sys.argv[1])
for d in sorted(p for p in root.iterdir() if (p / "summary.json").exists()):
    s = json.loads((d / "summary.json").read_text())
    rows = list(csv.DictReader(open(d / "trajectory.csv")))
    half = 6.0 if "wide" in d.name else 3.0  # the canyon's half-width (m)
    late = [r for r in rows if float(r["t"]) >= 10.0]
    alt = [float(r["altitude"]) for r in late if math.isfinite(float(r["altitude"]))]
    wall = [half - abs(float(r["y"])) for r in late]
    x = [float(r["x"]) for r in rows]
    txt = f"{d.name:40s} coll {s['collisions']}  flown {s['sim_time_s']:5.1f} s  min clearance {s['min_clearance_m']:.2f} m"
    if alt: txt += f"  altitude [{min(alt):.2f}, {max(alt):.2f}] mean {sum(alt)/len(alt):.2f} m"
    if wall: txt += f"  nearer wall [{min(wall):.2f}, {max(wall):.2f}] mean {sum(wall)/len(wall):.2f} m"
    txt += f"  x {x[0]:.0f} -> {x[-1]:.0f} m"
    print(txt)
PY
}
if [[ "${1:-}" == "--summary" ]]; then summary "$2"; exit 0; fi
exe=${1:-build}/bin/wallflow
out=${2:-runs/paper3d-windows}
mkdir -p "$out"
run() {  # name, then sim options
  local name=$1; shift
  [[ -f "$out/$name/summary.json" ]] && return 0  # done in an earlier, interrupted call
  nice "$exe" sim --controller 3d --duration 60s --seed 11 --no-progress --out "$out/$name" "$@" > /dev/null
}
for sensor in ideal rendered; do
  for bands in 45/30 90/90; do
    b="--wall-band ${bands%/*}deg --ground-band ${bands#*/}deg"
    tag=${bands/\//-}
    for d in 0.7 1.5; do
      run "canyon-d$d-$sensor-$tag" --world canyon --sensor "$sensor" --distance "$d" --altitude "$d" $b
    done
    run "canyon-wide-$sensor-$tag" --world docs/scripts/paper3d_canyon_wide.yaml --laws both --sensor "$sensor" $b
  done
done
# Neighbouring window pairs (is another pair better everywhere?): 30/30, 60/30, 45/45.
for sensor in ideal rendered; do
  for bands in 30/30 60/30 45/45; do
    [[ $sensor == rendered && $bands == 45/45 ]] && continue
    b="--wall-band ${bands%/*}deg --ground-band ${bands#*/}deg"
    tag=${bands/\//-}
    for d in 0.7 1.5; do
      run "canyon-d$d-$sensor-$tag" --world canyon --sensor "$sensor" --distance "$d" --altitude "$d" $b
    done
    run "canyon-wide-$sensor-$tag" --world docs/scripts/paper3d_canyon_wide.yaml --laws both --sensor "$sensor" $b
  done
done
summary "$out"
