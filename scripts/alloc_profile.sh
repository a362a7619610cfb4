#!/usr/bin/env bash
# Heap allocation calls per frame, by pipeline stage (issue 14: "no per-frame heap allocation
# in the hot path; measure allocations per frame").
#
#   scripts/alloc_profile.sh DATASET/mav0 OUT_DIR [--mode vio|vo] [--seconds "10 20"] [-- dvio run args]
#
# Runs `dvio run` twice under heaptrack (Debian package heaptrack), cut at the two durations,
# and prints the difference per frame by stage (scripts/alloc_profile.py: steady state, start-up
# excluded), e.g. `| tracking | 55.7 | ...` and a last line `allocations_per_frame: <value>`
# (the map.ply written once after the last frame is listed apart, not in that total).
# Heaptrack slows the run 2-3x; the counts do not depend on speed (offline mode is
# deterministic). Uses build/bin/dvio (DVIO_BIN overrides).
set -euo pipefail
cd "$(dirname "$0")/.."
usage() { sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit "${1:-1}"; }
[ $# -ge 2 ] || usage
case "$1" in -h|--help) usage 0 ;; esac
DATASET=$1; OUT=$2; shift 2
MODE=vio; SECONDS_PAIR="10 20"; EXTRA=()
while [ $# -gt 0 ]; do
  case "$1" in
    --mode) MODE=$2; shift ;;
    --seconds) SECONDS_PAIR=$2; shift ;;
    --) shift; EXTRA=("$@"); break ;;
    -h|--help) usage 0 ;;
    *) echo "alloc_profile: unknown argument '$1'" >&2; usage ;;
  esac
  shift
done
command -v heaptrack > /dev/null && command -v heaptrack_print > /dev/null \
  || { echo "alloc_profile: needs heaptrack (scripts/install_deps.sh installs it)" >&2; exit 1; }
DVIO=${DVIO_BIN:-build/bin/dvio}
[ -x "$DVIO" ] || { echo "alloc_profile: no $DVIO (build first)" >&2; exit 1; }
read -r S1 S2 <<< "$SECONDS_PAIR"
mkdir -p "$OUT"
args=()
for s in $S1 $S2; do
  run="$OUT/run_${s}s"
  rm -rf "$run"
  heaptrack -o "$OUT/heap_${s}s" "$DVIO" run --mode "$MODE" --dataset "$DATASET" --duration "$s" \
    --out "$run" "${EXTRA[@]}" > "$OUT/heaptrack_${s}s.log" 2>&1 \
    || { echo "alloc_profile: run of ${s} s failed (see $OUT/heaptrack_${s}s.log)" >&2; exit 1; }
  heaptrack_print "$OUT/heap_${s}s.zst" --flamegraph-cost-type allocations \
    -F "$OUT/stacks_${s}s.txt" > /dev/null 2>&1
  frames=$(($(wc -l < "$run/frames.csv") - 1))
  args+=("$OUT/stacks_${s}s.txt" "$frames")
done
python3 scripts/alloc_profile.py "${args[@]}" | tee "$OUT/alloc_profile.md"
