#!/usr/bin/env bash
# The main job on the embedded default, no download needed:
#   1. builds dvio (Release),
#   2. generates the default EuRoC-replay sequence once (`dvio synth`: the built-in 10 s
#      procedural flight through the textured room, 752x480 at 20 Hz, IMU at 200 Hz) and
#      caches it in build/default_sequence (delete it to regenerate),
#   3. runs the pipeline on it (`dvio run --mode vio`: camera + IMU, metric) into out/default,
#   4. evaluates the final trajectory (trajectory_final.txt, every frame from the final
#      keyframe poses; lines prefixed final_), then the online trajectory (trajectory.txt)
#      against the sequence's ground truth (`dvio eval`, SE(3) alignment: no scale correction;
#      the printed scale_error_pct is from a Sim(3) fit) with a plot in out/default/eval.png.
#      The last line is the online trajectory's `ate_rmse_m: <value>`.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${DVIO_BUILD_DIR:-build}
JOBS=${DVIO_JOBS:-$(nproc)}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD_DIR" -j"$JOBS" --target dvio
DVIO="$BUILD_DIR/bin/dvio"

SEQ="$BUILD_DIR/default_sequence"
if [ ! -f "$SEQ/.complete" ]; then
  echo "== generating the default sequence (once) into $SEQ"
  rm -rf "$SEQ.tmp" "$SEQ"
  "$DVIO" synth --seed 1 --out "$SEQ.tmp"
  touch "$SEQ.tmp/.complete"
  mv "$SEQ.tmp" "$SEQ"
fi

OUT=${DVIO_OUT:-out/default}
echo "== dvio run --mode vio on $SEQ/mav0 -> $OUT"
"$DVIO" run --dataset "$SEQ/mav0" --mode vio --out "$OUT"
if [ -f "$OUT/trajectory_final.txt" ]; then
  echo "== dvio eval (SE(3)) of the final trajectory (trajectory_final.txt: every frame from the final keyframe poses)"
  "$DVIO" eval --gt "$SEQ/mav0/state_groundtruth_estimate0/data.csv" --est "$OUT/trajectory_final.txt" \
    --align se3 | sed 's/^/final_/'
fi
echo "== dvio eval (SE(3)) of the online trajectory (trajectory.txt)"
"$DVIO" eval --gt "$SEQ/mav0/state_groundtruth_estimate0/data.csv" --est "$OUT/trajectory.txt" \
  --align se3 --plot "$OUT/eval.png" --json "$OUT/eval.json"
