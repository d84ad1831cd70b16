#!/usr/bin/env bash
# Regenerates the figures and numbers of docs/paper-3d.md (a few minutes on 2 cores).
# Usage: docs/scripts/paper3d.sh [build-dir]   (run from the repository root)
#   paper3d_analysis: single-plane analysis and analytic flights
#   paper3d_worlds:   flights in the built-in canyon and terrain
# (CMake targets of docs/scripts/CMakeLists.txt, built with -DWALLFLOW_DOC_SCRIPTS=ON)
set -euo pipefail
build=${1:-build-paper3d}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DWALLFLOW_BENCHMARKS=OFF -DBUILD_TESTING=OFF \
  -DWALLFLOW_DOC_SCRIPTS=ON >/dev/null
cmake --build "$build" --target paper3d_analysis paper3d_worlds
mkdir -p docs/img
"$build/bin/paper3d_analysis" docs/img   # "$build/bin/paper3d_analysis" docs/img windows: Section 5's windowed part only
"$build/bin/paper3d_worlds" docs/img
