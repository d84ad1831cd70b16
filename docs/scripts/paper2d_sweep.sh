#!/usr/bin/env bash
# Fig 7's seed sweep: the corner room with Gaussian flow noise of 11.6 % of the
# mean |flow|, one run per seed, collision counts in runs/paper2d/fig7_sweep.csv.
#   docs/scripts/paper2d_sweep.sh [WALLFLOW_BINARY]
# SWEEP_SEEDS (default 20) and SWEEP_DURATION (default 12h) size it.
set -euo pipefail
cd "$(dirname "$0")/../.."
W=${1:-build/bin/wallflow}
R=runs/paper2d
mkdir -p "$R"
SEEDS=${SWEEP_SEEDS:-20}
DUR=${SWEEP_DURATION:-12h}
sweep="$R/fig7_sweep.csv"
echo "seed,sim_time_s,collisions,contact_steps,min_clearance_m,mean_clearance_m,wall_time_s" > "$sweep"
for seed in $(seq 1 "$SEEDS"); do
  out="$R/fig7_seed$seed"
  rm -rf "$out"
  nice -n 15 "$W" sim --sensor ideal --world corner_room --duration "$DUR" --flow-noise-rel 0.116 --seed "$seed" \
    --out "$out" --no-progress --no-map --log-every 1200 > /dev/null
  python3 -c '
import json, sys
s = json.load(open(sys.argv[1]))
print("%s,%s,%d,%d,%.4f,%.4f,%.2f" % (sys.argv[2], s["sim_time_s"], s["collisions"],
      s["contact_steps"], s["min_clearance_m"], s["mean_clearance_m"], s["wall_time_s"]))
' "$out/summary.json" "$seed" >> "$sweep"
done
cat "$sweep"
