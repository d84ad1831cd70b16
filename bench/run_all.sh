#!/usr/bin/env bash
# Runs every benchmark program in build/bin and keeps the JSON under docs/bench/raw/.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p docs/bench/raw
for b in build/bin/*_bench; do
  [[ -x $b ]] || continue
  name=$(basename "$b")
  echo "== $name"
  "$b" --benchmark_out="docs/bench/raw/$name.json" --benchmark_out_format=json "$@"
done
