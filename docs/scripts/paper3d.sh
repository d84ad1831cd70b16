#!/usr/bin/env bash
# Regenerates the figures and numbers of docs/paper-3d.md (a few minutes on 2 cores).
# Usage: docs/scripts/paper3d.sh [build-dir]   (run from the repository root)
#   paper3d_analysis: single-plane analysis and analytic flights (needs wallflow::control)
#   paper3d_worlds:   flights in the built-in canyon and terrain (needs wallflow::run)
set -euo pipefail
build=${1:-build-paper3d}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DWALLFLOW_BENCHMARKS=OFF -DBUILD_TESTING=OFF >/dev/null
cmake --build "$build" --target wallflow_control wallflow_loop
cv="$(pkg-config --libs opencv4)"
flags="-std=c++20 -O2 -I. -I/usr/include/eigen3 -isystem /usr/include/opencv4"
g++ $flags docs/scripts/paper3d_analysis.cpp "$build/control/libwallflow_control.a" $cv \
  -lfmt -o "$build/paper3d_analysis"
g++ $flags docs/scripts/paper3d_worlds.cpp "$build/apps/libwallflow_loop.a" \
  "$build/worlds/libwallflow_worlds.a" "$build/render/libwallflow_render.a" \
  "$build/vision/libwallflow_vision.a" "$build/control/libwallflow_control.a" \
  $cv -lembree3 -lassimp -lfmt -lyaml-cpp -ltbb -o "$build/paper3d_worlds"
mkdir -p docs/img
"$build/paper3d_analysis" docs/img   # "$build/paper3d_analysis" docs/img windows: Section 5's windowed part only
"$build/paper3d_worlds" docs/img
