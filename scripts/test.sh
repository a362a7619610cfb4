#!/usr/bin/env bash
# Builds dvio (Release, warnings as errors) and runs the whole GoogleTest suite with CTest.
# Tests that need ../shared/data (or $DVIO_DATA_DIR) skip with a message when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${DVIO_BUILD_DIR:-build}
JOBS=${DVIO_JOBS:-$(nproc)}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DDVIO_WERROR=ON
cmake --build "$BUILD_DIR" -j"$JOBS"
ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$JOBS" --timeout 600
