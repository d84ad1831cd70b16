#!/usr/bin/env bash
# Regenerates the figures and numbers of docs/paper-3d.md (about a minute on 2 cores).
# Usage: docs/scripts/paper3d.sh [build-dir]   (run from the repository root)
set -euo pipefail
build=${1:-build-paper3d}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DWALLFLOW_BENCHMARKS=OFF -DBUILD_TESTING=OFF >/dev/null
cmake --build "$build" --target wallflow_control
g++ -std=c++20 -O2 -I. -I/usr/include/eigen3 $(pkg-config --cflags opencv4) \
  docs/scripts/paper3d_analysis.cpp "$build/control/libwallflow_control.a" \
  -lopencv_imgcodecs -lopencv_imgproc -lopencv_core -o "$build/paper3d_analysis"
mkdir -p docs/img
"$build/paper3d_analysis" docs/img
