#!/bin/sh
# Cycles vs wallflow on corner_room, 512x256 equirect (docs/performance.md,
# "Rendering vs Cycles"). Needs Debian's blender (benchmark only, not a build
# dependency) and render_bench built with -DWALLFLOW_BENCHMARKS=ON.
#   bench/cycles/run.sh BUILD_DIR [FRAMES]
set -eu
build=${1:?usage: run.sh BUILD_DIR [FRAMES]}
frames=${2:-10}
here=$(cd "$(dirname "$0")" && pwd)
out=$(mktemp -d)
"$build/bin/render_bench" --export_obj="$out"
for threads in 1 2; do
  for bounces in 0 4; do
    /usr/bin/time -f "CYCLES process wall %e s user %U s sys %S s (threads $threads bounces $bounces)" \
      blender -b --factory-startup -t "$threads" -P "$here/render_cycles.py" -- "$out" "$frames" "$bounces" \
      2>&1 | grep CYCLES
  done
done
# wallflow in the same session: CPU time is the whole process's (both threads).
"$build/bin/render_bench" --benchmark_filter='^BM_(RawEmbree|Depth|Render|RenderInto|FrameAndFlow|FrameAndFlowInto)/width:512/' \
  --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
rm -rf "$out"
