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
summary() { docs/scripts/paper3d_flights.sh --summary "$1"; }  # one summary for both scripts
if [[ "${1:-}" == "--summary" ]]; then summary "$2"; exit 0; fi
exe=${1:-build}/bin/wallflow
out=${2:-runs/paper3d-windows}
mkdir -p "$out"
run() {  # name, then sim options
  local name=$1; shift
  [[ -f "$out/$name/summary.json" ]] && return 0  # done in an earlier, interrupted call
  nice "$exe" sim --controller 3d --duration 60s --seed 11 --no-progress --out "$out/$name" "$@" > /dev/null
}
pair() {  # sensor, "wall/ground" bands[, name suffix, extra options]: d = 0.7 and 1.5 m in
          # the canyon, 1 m in the 12 m canyon
  local sensor=$1 bands=$2 suffix=${3:-} d
  shift 2; [[ $# -gt 0 ]] && shift
  local b="--wall-band ${bands%/*}deg --ground-band ${bands#*/}deg" tag=${bands/\//-}$suffix
  for d in 0.7 1.5; do
    run "canyon-d$d-$sensor-$tag" --world canyon --sensor "$sensor" --distance "$d" --altitude "$d" $b "$@"
  done
  run "canyon-wide-$sensor-$tag" --world docs/scripts/paper3d_canyon_wide.yaml --laws both --sensor "$sensor" $b "$@"
}
for sensor in ideal rendered; do
  for bands in 45/30 90/90; do pair "$sensor" "$bands"; done
done
# Neighbouring window pairs (is another pair better everywhere?): 30/30, 60/30, 45/45.
for sensor in ideal rendered; do
  for bands in 30/30 60/30 45/45; do
    [[ $sensor == rendered && $bands == 45/45 ]] && continue
    pair "$sensor" "$bands"
  done
done
# With 11.6 % flow noise (the paper's noisy 2D run), rendered, the default and 30/30.
for bands in 45/30 30/30; do pair rendered "$bands" -noise --flow-noise-rel 0.116; done
summary "$out"
