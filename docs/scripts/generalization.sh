#!/usr/bin/env bash
# The generalisation benchmark (docs/generalization.md): the TEST seeds of the
# generated worlds, ideal and rendered sensor at today's defaults, then the
# contacts classified from the ground truth (docs/scripts/classify_contacts.py).
#
#   docs/scripts/generalization.sh [OUT]            # full: 100 test worlds per family
#   ROOMS=30 HALLS=10 BASINS=5 CANYONS=5 HILLS=5 docs/scripts/generalization.sh OUT
#
# Runs under nice with JOBS (default 2) flights at once; resumes a stopped run
# (wallflow bench skips completed flights). Seeds 1001..1000+N of each family.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/generalization}
WALLFLOW=${WALLFLOW:-build/bin/wallflow}
JOBS=${JOBS:-2}
ROOMS=${ROOMS:-100} HALLS=${HALLS:-100} BASINS=${BASINS:-100} CANYONS=${CANYONS:-100} HILLS=${HILLS:-100}
mkdir -p "$OUT/sweeps"
last() { echo $((1000 + $1)); }
sed -e "s/gen:rooms:1001..1100/gen:rooms:1001..$(last "$ROOMS")/" \
    -e "s/gen:halls:1001..1100/gen:halls:1001..$(last "$HALLS")/" \
    data/configs/gen_2d_test.yaml > "$OUT/sweeps/2d.yaml"
sed -e "s/gen:basins:1001..1100/gen:basins:1001..$(last "$BASINS")/" \
    -e "s/gen:canyons:1001..1100/gen:canyons:1001..$(last "$CANYONS")/" \
    -e "s/gen:hills:1001..1100/gen:hills:1001..$(last "$HILLS")/" \
    data/configs/gen_3d_test.yaml > "$OUT/sweeps/3d.yaml"
if [[ "${SKIP_2D:-0}" != 1 ]]; then
  nice "$WALLFLOW" bench "$OUT/sweeps/2d.yaml" --jobs "$JOBS" --out "$OUT/2d" --no-progress
fi
if [[ "${SKIP_3D:-0}" != 1 ]]; then
  nice "$WALLFLOW" bench "$OUT/sweeps/3d.yaml" --jobs "$JOBS" --out "$OUT/3d" --no-progress
fi
python3 docs/scripts/classify_contacts.py --wallflow "$WALLFLOW" "$OUT" > "$OUT/tables.md"
echo "$OUT/tables.md"
