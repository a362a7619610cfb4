#!/usr/bin/env bash
# The fault table (issue 17) on an ASL sequence with ground truth: for each fault of
# `dvio corrupt` (and the clean sequence), `dvio run` in each mode, then `dvio eval`
# (vo: Sim(3), vio: SE(3); --per-segment too when the run wrote segments.csv). Prints a
# markdown table: fault, mode, exit code, completion, ATE, per-segment ATE, first log line
# about a skip / loss / warning / error. Runs one at a time under nice (~1 min per run on a
# 30 s EuRoC-replay segment).
# Usage: scripts/fault_table.sh SEQ_DIR(with mav0/) OUT_DIR [--at SECONDS=10] [--modes "vo vio"] [--faults "f1 f2"]
set -uo pipefail
seq="$1"; out="$2"; shift 2
at=10; modes="vo vio"
faults="drop_frames blackout noise_frames brightness_jump missing_images truncated_images imu_gap_50ms imu_gap_1s nan_imu swapped_timestamps duplicated_timestamps"
while [ $# -gt 0 ]; do
  case "$1" in
    --at) at="$2"; shift 2 ;;
    --modes) modes="$2"; shift 2 ;;
    --faults) faults="$2"; shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
root="$(cd "$(dirname "$0")/.." && pwd)"
dvio="${DVIO:-$root/build/bin/dvio}"
gt="$seq/mav0/state_groundtruth_estimate0/data.csv"
mkdir -p "$out"
echo "| fault | mode | exit | completion | ATE [m] | per-segment ATE [m] | log line |"
echo "|---|---|---|---|---|---|---|"
for fault in clean $faults; do
  data="$seq"
  if [ "$fault" != clean ]; then
    data="$out/c_$fault"
    [ -f "$data/mav0/faults.yaml" ] || nice "$dvio" corrupt --dataset "$seq" --out "$data" --fault "$fault" --at "$at" > "$out/c_$fault.log" 2>&1
  fi
  for mode in $modes; do
    run="$out/r_${mode}_$fault"
    align=se3; [ "$mode" = vo ] && align=sim3
    nice "$dvio" run --dataset "$data/mav0" --mode "$mode" --no-progress --out "$run" > "$run.out" 2>&1
    rc=$?
    ev=$("$dvio" eval --gt "$gt" --est "$run/trajectory.txt" --align "$align" 2>&1)
    ate=$(echo "$ev" | grep -Eo '^ate_rmse_m: *[^ ]+' | awk '{print $2}')
    completion=$(echo "$ev" | grep -Eo '^completion: *[^ ]+' | awk '{print $2}')
    seg=""
    if [ -f "$run/segments.csv" ]; then
      seg=$("$dvio" eval --gt "$gt" --est "$run/trajectory.txt" --align "$align" --per-segment 2>&1 | grep -E '^segment|^ate_rmse_m' | tr '\n' ' ' | cut -c1-200)
    fi
    line=$(grep -m1 -E 'skipped|lost|warning|error' "$run/log.txt" 2>/dev/null | sed "s#$out/##g; s#$seq/##g" | cut -c1-160)
    echo "| $fault | $mode | $rc | ${completion:-?} | ${ate:-?} | ${seg} | ${line} |"
  done
done
