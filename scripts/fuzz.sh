#!/usr/bin/env bash
# Fuzzes every text reader (issue 17): builds the libFuzzer targets of tests/fuzz with clang
# (-fsanitize=fuzzer,address,undefined, -fno-sanitize-recover=undefined, -O1 -g) in
# build-fuzz/ (DVIO_FUZZ_DIR), then runs each, one at a time under nice, for RUNS
# executions (default 1000000) starting from the committed seed corpus
# tests/fuzz/corpus/<target>/ (copied: new inputs go to build-fuzz/corpus/<target>/, the
# committed seeds are never changed). Inputs are parsed from memory. Not run in CI.
# Prints one line per target: executions, exec/s, findings (crash/leak/timeout/oom files
# are kept as build-fuzz/<target>-*). Exit 1 if any target found something.
# Usage: scripts/fuzz.sh [RUNS]; DVIO_FUZZ_TARGETS="imu_csv g2o" selects targets;
# DVIO_FUZZ_SECONDS=S also stops each target after S seconds (fewer than RUNS then).
# -rss_limit_mb 4096: libFuzzer purges the allocator every second once RSS passes half the
# limit; with 2048 the ASan targets sat at 1036 MB after a few 10^5 runs and slowed down
# (system_options: 2,100/s at first, 40/s after 290,000 runs, with allocator purging and
# page faults over a third of its profile). The machine has 24 GB.
set -euo pipefail
runs="${1:-1000000}"
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${DVIO_FUZZ_DIR:-$root/build-fuzz}"
all="number imu_csv trajectory image_list g2o calibration urdf png_decoder dso_camera nist optimizer_options vo_options
     backend_options system_options synth_options"
targets="${DVIO_FUZZ_TARGETS:-$all}"
launcher=()
if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
mkdir -p "$out"
cmake -S "$root" -B "$out" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g -DNDEBUG" -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link" \
  -DDVIO_SANITIZE=ON -DDVIO_BUILD_FUZZERS=ON -DDVIO_BUILD_TESTS=OFF -DDVIO_BUILD_BENCHMARKS=OFF \
  -DDVIO_BUILD_APP=OFF -DDVIO_BUILD_PYTHON=OFF -DDVIO_INSTALL=OFF "${launcher[@]}" > "$out/configure.log"
build_targets=()
for t in $targets; do build_targets+=("${t}_fuzz"); done
nice cmake --build "$out" -j"${DVIO_JOBS:-2}" --target "${build_targets[@]}"
status=0
printf '%-18s %12s %10s %9s\n' target executions exec/s findings
for t in $targets; do
  corpus="$out/corpus/$t"
  mkdir -p "$corpus"
  log="$out/$t.log"
  rm -f "$out/$t"-crash-* "$out/$t"-leak-* "$out/$t"-timeout-* "$out/$t"-oom-*
  # -max_len 4096: every seed is at most a few KB; -timeout 10 s per input.
  if ! (cd "$out" && nice "./bin/${t}_fuzz" -runs="$runs" ${DVIO_FUZZ_SECONDS:+-max_total_time=$DVIO_FUZZ_SECONDS} \
          -max_len=4096 -timeout=10 -rss_limit_mb=4096 -print_final_stats=1 -artifact_prefix="$out/$t-" "$corpus" "$root/tests/fuzz/corpus/$t" > "$log" 2>&1); then
    status=1
  fi
  execs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -Eo '[0-9]+$' || echo "?")
  rate=$(grep -Eo 'stat::average_exec_per_sec: *[0-9]+' "$log" | grep -Eo '[0-9]+$' || echo "?")
  findings=$(find "$out" -maxdepth 1 -name "$t-*" -type f | wc -l)
  printf '%-18s %12s %10s %9s\n' "$t" "$execs" "$rate" "$findings"
  [ "$findings" -eq 0 ] || status=1
done
exit $status
