#!/usr/bin/env bash
# The standard EuRoC-replay suite (issue 12): renders the ten 30 s segments of the frontend
# table (and, with --full, the four full-length sequences MH_01, MH_02, V1_01, V2_01 from
# rest, take-off included) once into OUT_DIR/data (cached: a segment with its .complete
# marker is not rendered again), then runs `dvio bench` over them in each mode and writes
# OUT_DIR/bench.md (both tables) with OUT_DIR/<mode>/bench.{md,csv,yaml}. Every later
# change to accuracy or speed is measured with it, so the numbers of different issues
# compare. Suites may share OUT_DIR/data (a lock per segment: each is rendered once).
# Needs the ground truth of ../shared/data/euroc/groundtruth (or DVIO_DATA_DIR).
#
#   scripts/replay_suite.sh OUT_DIR [--full] [--modes "vo vio"] [--only "V1_01_s4 MH_03_s20"]
#                           [--repeats N] [--render-threads N]
#
# Segment names: <sequence>_s<start seconds> = `dvio synth --trajectory GT --start S
# --duration 30` (default scene: hall for MH_*, room otherwise; seed 1). Uses build/bin/dvio
# (DVIO_BIN overrides); builds it if missing.
set -euo pipefail
cd "$(dirname "$0")/.."
usage() { sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit "${1:-1}"; }
[ $# -ge 1 ] || usage
case "$1" in -h|--help) usage 0 ;; esac
OUT=$1; shift
FULL=0; MODES="vo vio"; ONLY=""; REPEATS=1; THREADS=$(nproc)
while [ $# -gt 0 ]; do
  case "$1" in
    --full) FULL=1 ;;
    --modes) MODES=$2; shift ;;
    --only) ONLY=$2; shift ;;
    --repeats) REPEATS=$2; shift ;;
    --render-threads) THREADS=$2; shift ;;
    -h|--help) usage 0 ;;
    *) echo "replay_suite: unknown argument '$1'" >&2; usage ;;
  esac
  shift
done
DATA=${DVIO_DATA_DIR:-../shared/data}
GT=$DATA/euroc/groundtruth
[ -d "$GT" ] || { echo "replay_suite: no ground truth folder $GT (set DVIO_DATA_DIR)" >&2; exit 1; }
DVIO=${DVIO_BIN:-build/bin/dvio}
if [ ! -x "$DVIO" ]; then
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > /dev/null
  cmake --build build -j"$(nproc)" --target dvio
fi

SEGMENTS="V1_01:4 V1_01:35 V1_02:7.5 V1_02:40 MH_01:47.5 MH_01:90 MH_02:41.5 MH_02:80 V2_01:10 MH_03:20"
FULL_SEQS="MH_01 MH_02 V1_01 V2_01"
mkdir -p "$OUT/data"
render() {  # render NAME SEQUENCE START DURATION(empty: to the end)
  local name=$1 seq=$2 start=$3 duration=$4 dir="$OUT/data/$1"
  [ -f "$dir/.complete" ] && return 0
  # One renderer per segment: several suites (the lead's, helpers') may share OUT_DIR/data;
  # without the lock a second one would delete the first one's $dir.tmp and render it again.
  local lock
  exec {lock}>"$dir.lock"
  if ! flock -n "$lock"; then
    echo "== waiting for another replay_suite rendering $name"
    flock "$lock"
  fi
  if [ -f "$dir/.complete" ]; then exec {lock}>&-; return 0; fi
  local traj; traj=$(ls "$GT/${seq}"_*.txt | grep -v vicon | head -1)
  echo "== rendering $name ($seq from ${start} s${duration:+, $duration s})"
  rm -rf "$dir.tmp" "$dir"
  "$DVIO" synth --trajectory "$traj" --start "$start" ${duration:+--duration "$duration"} --seed 1 \
    --threads "$THREADS" --out "$dir.tmp" > "$OUT/data/$name.synth.log" 2>&1 \
    || { echo "replay_suite: rendering $name failed (see $OUT/data/$name.synth.log)" >&2; exit 1; }
  touch "$dir.tmp/.complete"
  mv "$dir.tmp" "$dir"
  exec {lock}>&-
}
selected=()
for spec in $SEGMENTS; do
  seq=${spec%%:*}; start=${spec##*:}; name=${seq}_s$start
  if [ -n "$ONLY" ] && [[ " $ONLY " != *" $name "* ]]; then continue; fi
  render "$name" "$seq" "$start" 30
  selected+=("$OUT/data/$name/mav0")
done
if [ "$FULL" = 1 ]; then
  for seq in $FULL_SEQS; do
    name=${seq}_full
    if [ -n "$ONLY" ] && [[ " $ONLY " != *" $name "* ]]; then continue; fi
    render "$name" "$seq" 0 ""
    selected+=("$OUT/data/$name/mav0")
  done
fi
[ ${#selected[@]} -gt 0 ] || { echo "replay_suite: --only selected nothing" >&2; exit 1; }

{
  echo "# dvio EuRoC-replay suite"
  echo
  echo "dvio $("$DVIO" --version 2>/dev/null | tail -1), $(date -u +%Y-%m-%dT%H:%M:%SZ), ${#selected[@]} sequences, modes: $MODES, repeats $REPEATS"
} > "$OUT/bench.md.tmp.$$"
for mode in $MODES; do
  echo "== dvio bench --mode $mode"
  "$DVIO" bench --dataset "${selected[@]}" --run-arg=--mode="$mode" --repeats "$REPEATS" --out "$OUT/$mode" \
    --no-published --no-progress
  { echo; echo "## mode $mode"; echo; cat "$OUT/$mode/bench.md"; } >> "$OUT/bench.md.tmp.$$"
done
mv "$OUT/bench.md.tmp.$$" "$OUT/bench.md"
echo "wrote: $OUT/bench.md"
