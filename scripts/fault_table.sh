#!/usr/bin/env bash
# The fault table (issue 17) on an ASL sequence with ground truth: for each fault of
# `dvio corrupt` (and the clean sequence), `dvio run` in each mode, then `dvio eval`
# (vo: Sim(3), vio: SE(3); --per-segment too when the run wrote segments.csv). Prints a
# markdown table: fault, mode, exit code, completion, ATE, per-segment ATE next to the clean
# run's ATE over the same time spans (the clean trajectory evaluated with the faulty run's
# segments.csv), first log line about a skip / loss / warning / error / IMU gap. Runs one at a time
# under nice (~1 min per run on a 30 s EuRoC-replay segment).
# Columns "before / during / after": both trajectories evaluated on the time spans before
# the fault's first t0_ns, inside it, and after its last t1_ns (faults.yaml), each span
# aligned on its own. --reuse: keep the runs of an earlier call (OUT_DIR/r_*.rc), evaluate again.
# Usage: scripts/fault_table.sh SEQ_DIR(with mav0/) OUT_DIR [--at SECONDS=10] [--modes "vo vio"] [--faults "f1 f2"] [--reuse]
set -uo pipefail
seq="$1"; out="$2"; shift 2
at=10; modes="vo vio"; reuse=0
faults="drop_frames blackout noise_frames brightness_jump missing_images truncated_images imu_gap_50ms imu_gap_1s nan_imu swapped_timestamps duplicated_timestamps"
while [ $# -gt 0 ]; do
  case "$1" in
    --at) at="$2"; shift 2 ;;
    --modes) modes="$2"; shift 2 ;;
    --faults) faults="$2"; shift 2 ;;
    --reuse) reuse=1; shift ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
root="$(cd "$(dirname "$0")/.." && pwd)"
dvio="${DVIO:-$root/build/bin/dvio}"
gt="$seq/mav0/state_groundtruth_estimate0/data.csv"
mkdir -p "$out"
echo "| fault | mode | exit | completion | ATE [m] | per-segment ATE [m] (clean run over the same spans) | ATE before / during / after the fault [m] (clean) | log line |"
echo "|---|---|---|---|---|---|---|---|"
# "s<k> <ATE of the run's segment k> (<ATE of the clean run over the same time span>)" per
# segment of segments.csv FILE: EST is aligned per segment, the clean trajectory too
# (segments matched by number; n/a: fewer than 3 poses of it in the span).
per_segment() {  # per_segment EST CLEAN_EST SEGMENTS ALIGN [NAMES]
  "$dvio" eval --gt "$gt" --est "$1" --align "$4" --segments "$3" 2>/dev/null | grep -E '^segment_' > "$out/.a"
  "$dvio" eval --gt "$gt" --est "$2" --align "$4" --segments "$3" 2>/dev/null | grep -E '^segment_' > "$out/.b"
  awk -v names="${5:-}" 'function ate(line,   x, i) { split(line, x, " ");
      for (i = 1; i < length(x); i++) if (x[i] == "ate_rmse_m") return x[i + 1]; return "n/a" }
    { k = $1; sub(/^segment_/, "", k); sub(/:$/, "", k) }
    FNR == NR { a[k] = ate($0); order[++n] = k; next }
    { b[k] = ate($0); if (!(k in a)) { a[k] = "none"; order[++n] = k } }
    END { split(names, nm, ","); for (i = 1; i <= n; i++) { k = order[i]; label = (k + 1) in nm ? nm[k + 1] : "s" k;
            printf "%s %s (%s); ", label, a[k], (k in b) ? b[k] : "none" } }' "$out/.a" "$out/.b"
}
# Spans around the fault(s) of faults.yaml: before the first t0_ns, during, after the
# last t1_ns (a segments.csv for `dvio eval --segments`); none when nothing follows it.
fault_spans() {  # fault_spans FAULTS_YAML OUT_CSV
  local t0 t1
  t0=$(grep -Eo 't0_ns: *[0-9]+' "$1" | grep -Eo '[0-9]+$' | sort -n | head -1)
  t1=$(grep -Eo 't1_ns: *[0-9]+' "$1" | grep -Eo '[0-9]+$' | sort -n | tail -1)
  [ -n "$t0" ] && [ -n "$t1" ] || return 1
  printf 'segment,first_frame_id,first_t_ns,cause,loss_t_ns\n0,0,0,before,-1\n1,0,%s,during,-1\n2,0,%s,after,-1\n' \
    "$t0" "$((t1 + 1))" > "$2"
}
for fault in clean $faults; do
  data="$seq"
  if [ "$fault" != clean ]; then
    data="$out/c_$fault"
    [ -f "$data/mav0/faults.yaml" ] || nice "$dvio" corrupt --dataset "$seq" --out "$data" --fault "$fault" --at "$at" > "$out/c_$fault.log" 2>&1
  fi
  for mode in $modes; do
    run="$out/r_${mode}_$fault"
    align=se3; [ "$mode" = vo ] && align=sim3
    if [ "$reuse" = 1 ] && [ -f "$run.rc" ]; then
      rc=$(cat "$run.rc")
    else
      nice "$dvio" run --dataset "$data/mav0" --mode "$mode" --no-progress --out "$run" > "$run.out" 2>&1
      rc=$?
      echo "$rc" > "$run.rc"
    fi
    ev=$("$dvio" eval --gt "$gt" --est "$run/trajectory.txt" --align "$align" 2>&1)
    ate=$(echo "$ev" | grep -Eo '^ate_rmse_m: *[^ ]+' | awk '{print $2}')
    completion=$(echo "$ev" | grep -Eo '^completion: *[^ ]+' | awk '{print $2}')
    seg=""
    if [ -f "$run/segments.csv" ] && [ "$fault" != clean ]; then
      seg=$(per_segment "$run/trajectory.txt" "$out/r_${mode}_clean/trajectory.txt" "$run/segments.csv" "$align")
    fi
    spans=""
    if [ "$fault" != clean ] && fault_spans "$data/mav0/faults.yaml" "$out/spans_$fault.csv"; then
      spans=$(per_segment "$run/trajectory.txt" "$out/r_${mode}_clean/trajectory.txt" "$out/spans_$fault.csv" "$align" \
              before,during,after)
    fi
    line=$(grep -m1 -E 'skipped|lost|warning|error|no IMU factor' "$run/log.txt" 2>/dev/null | sed "s#$out/##g; s#$seq/##g" | cut -c1-160)
    echo "| $fault | $mode | $rc | ${completion:-?} | ${ate:-?} | ${seg} | ${spans} | ${line} |"
  done
done
