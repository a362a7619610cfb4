#!/usr/bin/env bash
# Builds the io text-parser libFuzzer targets with clang (libFuzzer + ASan + UBSan) and
# runs each for a bounded time. Usage: tests/io/fuzz/run_fuzzers.sh [SECONDS_PER_TARGET=60]
# Build products and corpora go to build-fuzz/ (override with DVIO_FUZZ_DIR). Prints per
# target the executions run and whether a crash was found (crash-* files are kept there).
# DVIO_FUZZ_TARGETS="imu_csv_fuzz ..." selects targets.
set -euo pipefail
seconds="${1:-60}"
root="$(cd "$(dirname "$0")/../../.." && pwd)"
out="${DVIO_FUZZ_DIR:-$root/build-fuzz}"
mkdir -p "$out/include"
ln -sfn "$root" "$out/include/dvio"  # headers are included as "dvio/<folder>/..."
flags=(-std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
       -I"$root" -I"$out/include" -isystem /usr/include/eigen3)
sources=("$root"/io/text_parsing.cc "$root"/io/number_format.cc "$root"/io/imu_data.cc
         "$root"/io/ground_truth.cc "$root"/io/calibration.cc "$root"/io/rig_calibration.cc
         "$root"/graph/so3.cc "$root"/graph/se3.cc)
libs=(-lyaml-cpp -lurdfdom_model)
status=0
for target in ${DVIO_FUZZ_TARGETS:-number_fuzz imu_csv_fuzz trajectory_fuzz calibration_fuzz}; do
  echo "== $target: building"
  clang++ "${flags[@]}" "$root/tests/io/fuzz/$target.cc" "${sources[@]}" "${libs[@]}" -o "$out/$target"
  corpus="$out/corpus_$target"
  mkdir -p "$corpus"
  # Seeds: the real formats (if the shared data is there) plus small hand-written rows.
  data="$root/../shared/data/euroc"
  case "$target" in
    imu_csv_fuzz) [ -f "$data/V1_02_medium_imu_excerpt/mav0/imu0/data.csv" ] && head -20 "$data/V1_02_medium_imu_excerpt/mav0/imu0/data.csv" > "$corpus/seed_imu.csv"
                  printf '1,0,0,0,0,0,9.8\n1.4E+018,nan,0,0,0,0,1\n' > "$corpus/seed_bad.csv" ;;
    trajectory_fuzz) [ -f "$data/groundtruth/V1_02_medium.csv" ] && head -20 "$data/groundtruth/V1_02_medium.csv" > "$corpus/seed_asl.csv"
                     [ -f "$data/groundtruth/V1_01_easy.txt" ] && head -20 "$data/groundtruth/V1_01_easy.txt" > "$corpus/seed_tum.txt" ;;
    calibration_fuzz) for f in cam0_sensor.yaml imu0_sensor.yaml dso_camera.txt; do
                        [ -f "$data/calibration/$f" ] && cp "$data/calibration/$f" "$corpus/seed_$f"; done ;;
    number_fuzz) printf '1403715274.30214' > "$corpus/seed1"; printf '1.40363657975856E+018' > "$corpus/seed2" ;;
  esac
  log="$out/$target.log"
  echo "== $target: fuzzing for ${seconds}s"
  if (cd "$out" && "./$target" -max_total_time="$seconds" -max_len=4096 -timeout=10 -rss_limit_mb=2048 \
        -artifact_prefix="$out/$target-" "$corpus" > "$log" 2>&1); then
    result="no crash"
  else
    result="CRASH (see $log and $out/$target-crash-*)"
    status=1
  fi
  execs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -Eo '[0-9]+$' || true)
  [ -z "$execs" ] && execs=$(grep -Eo '^#[0-9]+' "$log" | tail -1 | tr -d '#')
  echo "$target: executions ${execs:-unknown}, $result"
done
exit $status
