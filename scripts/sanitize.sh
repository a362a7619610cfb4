#!/usr/bin/env bash
# The whole CTest suite under AddressSanitizer + UndefinedBehaviorSanitizer (issue 17).
# A second build in build-asan/ (override with DVIO_ASAN_BUILD_DIR): GCC, -O1 -g
# -fsanitize=address,undefined -fno-sanitize-recover=undefined (any UB report fails the
# test that triggered it), ccache when installed. -DNDEBUG is kept as in Release so the
# sanitized binaries run the same code paths as the tested ones.
# Not in this build: the Python module and the install/package tests (DVIO_BUILD_PYTHON=OFF,
# DVIO_INSTALL=OFF): an ASan extension only loads into an unsanitized python3 with
# LD_PRELOAD=libasan, and the package tests check the build system, not memory.
# LeakSanitizer is on (ASan's default on Linux x86_64). No suppressions.
# Warnings are not errors here (DVIO_WERROR=OFF): GCC 12 with -fsanitize=address at -O1 emits
# -Wmaybe-uninitialized inside Eigen's LDLT and libstdc++'s <regex>/<functional> headers
# (false positives GCC documents for sanitized builds); the normal build keeps -Werror.
# Usage: scripts/sanitize.sh [extra ctest args, e.g. -R io]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${DVIO_ASAN_BUILD_DIR:-build-asan}
JOBS=${DVIO_JOBS:-$(nproc)}
launcher=()
if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
start=$(date +%s)
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g -DNDEBUG" \
  -DDVIO_SANITIZE=ON -DDVIO_WERROR=OFF -DDVIO_BUILD_PYTHON=OFF -DDVIO_INSTALL=OFF "${launcher[@]}"
cmake --build "$BUILD_DIR" -j"$JOBS"
built=$(date +%s)
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
status=0
ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$JOBS" --timeout 1800 "$@" || status=$?
done=$(date +%s)
echo "sanitize: build $((built - start)) s, tests $((done - built)) s, exit $status"
exit $status
