// Presenting an EvaluationResult: the text block `dvio eval` prints, a JSON file, and
// PNG plots through scripts/plot_trajectory.py (Debian's /usr/bin/python3 with numpy and
// matplotlib, installed by scripts/install_deps.sh).
#pragma once

#include <string>

#include "dvio/benchmarks/harness/evaluation.h"

namespace dvio {

// Human-readable statistics, one "key: value" per line; the LAST line is always
// "ate_rmse_m: <value>" (the contract for `dvio eval`).
std::string FormatEvaluation(const EvaluationResult& result, const EvaluationOptions& options);
// Per-segment evaluation: `segments: <n>`, `segments_evaluated: <m>`, one `segment_<id>:`
// line per segment (poses, time span, pairs, its alignment scale, ATE rmse, scale error,
// or why it was not evaluated), then FormatEvaluation of the combined result with
// `align: <mode> per segment` (last line `ate_rmse_m:` over every evaluated pose).
std::string FormatSegmentedEvaluation(const SegmentedEvaluation& result, const EvaluationOptions& options);

// JSON with the options, counts, alignment, every statistic and the RPE segments.
// Throws std::runtime_error on I/O failure.
void WriteEvaluationJson(const std::string& path, const EvaluationResult& result, const EvaluationOptions& options,
                         const std::string& gt_path, const std::string& est_path);

// Per associated pair: t_s, gt xyz, aligned estimate xyz, ATE error (CSV for the plot script).
void WriteAlignedPairsCsv(const std::string& path, const EvaluationResult& result);

// Where the plot script is: $DVIO_PLOT_SCRIPT, else <exe dir>/../share/dvio/scripts/
// plot_trajectory.py (an installed dvio: `cmake --install`), else scripts/plot_trajectory.py
// in the nearest ancestor of the executable's folder (the build tree), else
// ./scripts/plot_trajectory.py. Empty if none exists.
std::string FindPlotScript();

// Writes the pairs CSV next to `png_path` (png_path + ".pairs.csv") and runs the plot
// script ($DVIO_PYTHON or /usr/bin/python3) to produce one PNG with a top view, a 3D
// view, the error over time and the per-axis positions. Throws std::runtime_error with
// the script's exit status if it fails.
void PlotEvaluation(const std::string& png_path, const EvaluationResult& result, const std::string& title);

}  // namespace dvio
