#!/usr/bin/env bash
# Flies the 2D closed loop for seeds 1..SEEDS, one after another, and prints a table of
# collisions and minimum clearance per seed (docs/closed-loop.md, "Targets").
#
# Usage: docs/scripts/closed_loop_seeds.sh WORLD SECONDS SEEDS [extra wallflow sim args]
#   e.g. docs/scripts/closed_loop_seeds.sh gaps 3600 10 --image-noise 2 --gyro-noise 0.005
#        docs/scripts/closed_loop_seeds.sh gaps 300 10 --missing-flow off
# Environment: WALLFLOW (default build/bin/wallflow), OUT (default
#   runs/closed-loop-seeds/WORLD-SECONDSs[-TAG]), TAG (a label for the folder name),
#   JOBS (seeds flown at once, default 1; each run is deterministic, so JOBS changes
#   only the wall time).
# Each seed writes OUT/seed-S/ (summary.json, trajectory.csv every 20th step, map.png);
# a seed that fails is reported as failed and the others still run. Exit status: 0 if
# every seed ran (whatever its collisions), 1 if any failed. A seed whose summary.json
# already exists with the same configuration is not flown again (re-run to resume).
set -uo pipefail
cd "$(dirname "$0")/../.."
if [ $# -lt 3 ]; then
  sed -n '2,15p' "$0" >&2
  exit 2
fi
world=$1 seconds=$2 seeds=$3
shift 3
case $seconds in ''|*[!0-9.]*) echo "SECONDS must be a number, got '$seconds'" >&2; exit 2;; esac
case $seeds in ''|*[!0-9]*|0) echo "SEEDS must be a positive integer, got '$seeds'" >&2; exit 2;; esac
exe=${WALLFLOW:-build/bin/wallflow}
[ -x "$exe" ] || { echo "no executable at $exe (set WALLFLOW)" >&2; exit 2; }
tag=${TAG:+-$TAG}
out=${OUT:-runs/closed-loop-seeds/$world-${seconds}s$tag}
mkdir -p "$out" || exit 2
echo "$exe sim --world $world --duration $seconds $* (seeds 1..$seeds) -> $out" >&2
jobs=${JOBS:-1}
case $jobs in ''|*[!0-9]*|0) echo "JOBS must be a positive integer, got '$jobs'" >&2; exit 2;; esac
# One seed: flown into $out/seed-S, its args recorded only once it succeeded.
fly() {
  local seed=$1 dir=$out/seed-$1 start
  local args=(sim --world "$world" --duration "$seconds" --seed "$seed" --no-progress --log-every 20 "${extra[@]}"
              --out "$dir")
  if [ -f "$dir/summary.json" ] && [ "$(cat "$dir/args" 2>/dev/null)" = "${args[*]}" ]; then
    echo "seed $seed: done before, kept" >&2
    return 0
  fi
  rm -rf "$dir"
  start=$(date +%s)
  if "$exe" "${args[@]}" > "$out/seed-$seed.log" 2>&1; then
    printf '%s' "${args[*]}" > "$dir/args"
    echo "seed $seed: $(( $(date +%s) - start )) s wall" >&2
  else
    echo "seed $seed: FAILED (see $out/seed-$seed.log)" >&2
    return 1
  fi
}
extra=("$@")
failed=0
running=0
for seed in $(seq 1 "$seeds"); do
  if [ "$running" -ge "$jobs" ]; then
    wait -n || failed=1
    running=$((running - 1))
  fi
  fly "$seed" &
  running=$((running + 1))
done
while [ "$running" -gt 0 ]; do
  wait -n || failed=1
  running=$((running - 1))
done
python3 - "$out" "$seeds" <<'PY'
import json, pathlib, sys
root, n = pathlib.Path(sys.argv[1]), int(sys.argv[2])
print("| seed | sim time (s) | collisions | min clearance (m) | mean clearance (m) | "
      "RMS dist. error (m) | steps/s (wall) |")
print("|---|---|---|---|---|---|---|")
total, worst, flown = 0, float("inf"), 0
for seed in range(1, n + 1):
    f = root / f"seed-{seed}" / "summary.json"
    if not f.exists():
        print(f"| {seed} | failed | | | | | |")
        continue
    s = json.loads(f.read_text())
    flown += 1
    total += s["collisions"]
    worst = min(worst, s["min_clearance_m"])
    note = " (interrupted)" if s.get("interrupted") else ""
    print(f"| {seed} | {s['sim_time_s']:.0f}{note} | {s['collisions']} | "
          f"{s['min_clearance_m']:.3f} | {s['mean_clearance_m']:.3f} | "
          f"{s['rms_distance_error_m']:.3f} | {s['steps_per_s']:.0f} |")
if flown:
    print(f"\n{flown} of {n} seeds flown: {total} collisions in all, min clearance {worst:.3f} m")
PY
exit $failed
