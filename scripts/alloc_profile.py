#!/usr/bin/env python3
"""Heap allocations per frame, by pipeline stage, from two heaptrack runs (issue 14).

Plain Python 3 (no numpy): runs with the python3 on PATH or /usr/bin/python3.

    alloc_profile.py SHORT_STACKS FRAMES_SHORT LONG_STACKS FRAMES_LONG

SHORT/LONG_STACKS are heaptrack's collapsed stacks (`heaptrack_print RUN.zst
--flamegraph-cost-type allocations -F STACKS`) of the same run cut at two lengths
(`dvio run --duration`); the difference divided by the difference in frames is the
steady-state number of allocation calls per frame, without start-up (options, calibration,
first keyframes' buffers). scripts/alloc_profile.sh runs the whole measurement.

Each allocation's stack is attributed to the innermost frame that names a stage (the table
below, checked leaf to root), so an allocation inside the window BA's solver counts as
"window BA", one in a tracker's solver as "tracking".

Stages that run once at the end of a run (END_OF_RUN: the map.ply written after the last
frame) differ between the two runs only because the longer run's map is larger: they are
listed below the table, outside the per-frame total.
"""
import sys

# (substring of a stack frame, stage); the first match from the leaf wins.
STAGES = [
    ("CoarseTracker::SetReference", "tracker reference"),
    ("VisualOdometry::SetTrackerReference", "tracker reference"),
    ("MarginalizePhotometricKeyframe", "marginalization"),
    ("VisualOdometry::RemoveKeyframe", "marginalization"),
    ("RunPhotometricBA", "window BA"),
    ("BundleAdjustWindow", "window BA"),
    ("PixelSelector", "pixel selection"),
    ("ImmaturePoint", "trace immature points"),
    ("TraceImmature", "trace immature points"),
    ("CoarseTracker", "tracking"),
    ("MonocularInitializer", "initializer"),
    ("ImagePyramid", "pyramid"),
    ("ComputeGradients", "pyramid"),
    ("ImagePreprocessor", "preprocess"),
    ("Undistorter", "preprocess"),
    ("cv::imread", "preprocess (decode)"),
    ("png_", "preprocess (decode)"),
    ("ViInitializer", "visual-inertial alignment"),
    ("AlignVisualInertial", "visual-inertial alignment"),
    ("RefreshScale", "visual-inertial alignment"),
    ("SlidingWindowBackend", "backend"),
    ("ImuPreintegrat", "backend"),
    ("RunOutputs::WriteMap", "map.ply (once, at the end)"),
    ("RunFolderSink::OnMap", "map.ply (once, at the end)"),
    ("RunFolderSink", "outputs (run folder)"),
    ("EurocSource", "input (dataset reader)"),
    ("VisualOdometry::MakeKeyframe", "keyframe (other)"),
    ("VisualOdometry", "frontend (other)"),
    ("System::", "system (other)"),
]


# Once per run, after the last frame: not part of the per-frame total.
END_OF_RUN = {"map.ply (once, at the end)"}


def by_stage(path):
    totals = {}
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            line = line.rstrip("\n")
            if not line:
                continue
            stack, _, count = line.rpartition(" ")
            try:
                n = int(count)
            except ValueError:
                continue
            frames = [s for s in stack.split(";") if s]
            stage = "other"
            for frame in reversed(frames):
                hit = next((st for pat, st in STAGES if pat in frame), None)
                if hit:
                    stage = hit
                    break
            totals[stage] = totals.get(stage, 0) + n
    return totals


def main(argv):
    if len(argv) != 5:
        sys.stderr.write(__doc__)
        return 1
    short, n_short, long_, n_long = argv[1], int(argv[2]), argv[3], int(argv[4])
    if n_long <= n_short:
        sys.stderr.write("alloc_profile: the long run must have more frames than the short\n")
        return 1
    a, b = by_stage(short), by_stage(long_)
    frames = n_long - n_short
    rows = sorted(((b.get(s, 0) - a.get(s, 0)) / frames, s) for s in set(a) | set(b))
    rows.reverse()
    end_rows = [(r, s) for r, s in rows if s in END_OF_RUN]
    rows = [(r, s) for r, s in rows if s not in END_OF_RUN]
    total = sum(r for r, _ in rows)
    print(f"| stage | allocation calls per frame | share |")
    print(f"|---|---:|---:|")
    for r, s in rows:
        if abs(r) < 0.05:
            continue
        print(f"| {s} | {r:.1f} | {100 * r / total if total else 0:.1f} % |")
    print(f"| **total** | {total:.1f} | 100 % |")
    for r, s in end_rows:
        calls = r * frames
        print(f"not per frame, left out of the total: {s}: {calls:.0f} more calls in the "
              f"longer run ({r:.1f} per frame of the difference)")
    print(f"frames: {frames} (runs of {n_short} and {n_long} frames)")
    print(f"allocations_per_frame: {total:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
