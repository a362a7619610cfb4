// ATE/RPE/scale/completion; definitions and references in evaluation.h.
#include "dvio/benchmarks/harness/evaluation.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "dvio/io/text_parsing.h"

namespace dvio {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

double AngleDeg(const SO3& R) { return R.Log().norm() * kRadToDeg; }

// Nearest index in sorted `t` to `query` (first of equals), and its |dt|.
size_t Nearest(const std::vector<int64_t>& t, int64_t query, int64_t* dt) {
  const auto it = std::lower_bound(t.begin(), t.end(), query);
  size_t j = static_cast<size_t>(it - t.begin());
  if (j == t.size()) {
    j = t.size() - 1;
  } else if (j > 0 && query - t[j - 1] <= t[j] - query) {
    j = j - 1;
  }
  *dt = t[j] > query ? t[j] - query : query - t[j];
  return j;
}

}  // namespace

ErrorStats ComputeStats(std::vector<double> values) {
  ErrorStats s;
  s.count = values.size();
  if (values.empty()) return s;
  double sum = 0, sum_sq = 0;
  for (double v : values) {
    sum += v;
    sum_sq += v * v;
  }
  const double n = static_cast<double>(values.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  double var = 0;
  for (double v : values) var += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(var / n);
  std::sort(values.begin(), values.end());
  s.min = values.front();
  s.max = values.back();
  const size_t mid = values.size() / 2;
  s.median = values.size() % 2 == 1 ? values[mid] : 0.5 * (values[mid - 1] + values[mid]);
  return s;
}

Association AssociateByTime(const std::vector<int64_t>& gt_t_ns, const std::vector<int64_t>& est_t_ns,
                            int64_t max_dt_ns) {
  Association a;
  if (gt_t_ns.empty() || est_t_ns.empty()) return a;
  // evo: the shorter trajectory drives (est if equal sizes: "snd_longer" is strict).
  const bool est_longer = est_t_ns.size() > gt_t_ns.size();
  const auto& short_t = est_longer ? gt_t_ns : est_t_ns;
  const auto& long_t = est_longer ? est_t_ns : gt_t_ns;
  for (size_t i = 0; i < short_t.size(); ++i) {
    int64_t dt = 0;
    const size_t j = Nearest(long_t, short_t[i], &dt);
    if (dt <= max_dt_ns) {
      a.gt_index.push_back(est_longer ? i : j);
      a.est_index.push_back(est_longer ? j : i);
    }
  }
  return a;
}

EvaluationResult EvaluateTrajectory(const Trajectory& gt, const Trajectory& est, const EvaluationOptions& options) {
  EvaluationResult r;
  r.num_gt = gt.states.size();
  r.num_est = est.states.size();
  r.align = options.align;
  std::vector<int64_t> gt_t, est_t;
  for (const auto& s : gt.states) gt_t.push_back(s.t_ns);
  for (const auto& s : est.states) est_t.push_back(s.t_ns);
  const Association a = AssociateByTime(gt_t, est_t, options.max_dt_ns);
  r.num_pairs = a.gt_index.size();
  if (r.num_pairs == 0) {
    throw std::invalid_argument("no estimate pose is within max_dt " + std::to_string(options.max_dt_ns * 1e-9) +
                                " s of a ground-truth pose (gt " + std::to_string(gt_t.front() * 1e-9) + " to " +
                                std::to_string(gt_t.back() * 1e-9) + " s, estimate " +
                                std::to_string(est_t.front() * 1e-9) + " to " + std::to_string(est_t.back() * 1e-9) +
                                " s): wrong files or time units?");
  }
  std::vector<SE3> G, P;
  std::vector<Eigen::Vector3d> pg, pe;
  for (size_t k = 0; k < r.num_pairs; ++k) {
    G.push_back(gt.states[a.gt_index[k]].T_w_b);
    P.push_back(est.states[a.est_index[k]].T_w_b);
    pg.push_back(G.back().translation());
    pe.push_back(P.back().translation());
    r.t_s.push_back(static_cast<double>(gt.states[a.gt_index[k]].t_ns) * 1e-9);
  }
  r.alignment = AlignPositions(pe, pg, options.align, options.align_num_poses);
  if (r.num_pairs >= 3) {
    try {
      r.sim3_scale = AlignPositions(pe, pg, AlignMode::kSim3).scale;
    } catch (const std::invalid_argument&) {
      r.sim3_scale = 0.0;  // degenerate (all estimates identical): scale unobservable
    }
  }
  r.scale_error_pct = 100.0 * std::abs(1.0 - r.sim3_scale);

  std::vector<double> rot_errors;
  for (size_t k = 0; k < r.num_pairs; ++k) {
    const SE3 aligned = r.alignment.Apply(P[k]);
    r.p_gt.push_back(pg[k]);
    r.p_est_aligned.push_back(aligned.translation());
    r.ate_errors_m.push_back((pg[k] - aligned.translation()).norm());
    rot_errors.push_back(AngleDeg(G[k].rotation().inverse() * aligned.rotation()));
  }
  r.ate_m = ComputeStats(r.ate_errors_m);
  r.ate_rot_deg = ComputeStats(rot_errors);

  // Per-frame RPE; the estimate is scaled by the alignment scale (1 unless sim3).
  auto scaled = [&](const SE3& T) { return SE3(T.rotation(), r.alignment.scale * T.translation()); };
  std::vector<double> rpe_t, rpe_r;
  for (size_t k = 0; k + 1 < r.num_pairs; ++k) {
    const SE3 E = (G[k].inverse() * G[k + 1]).inverse() * (scaled(P[k]).inverse() * scaled(P[k + 1]));
    rpe_t.push_back(E.translation().norm());
    rpe_r.push_back(AngleDeg(E.rotation()));
  }
  r.rpe_frame_m = ComputeStats(rpe_t);
  r.rpe_frame_deg = ComputeStats(rpe_r);

  // Segment RPE over gt path length.
  std::vector<double> dist(r.num_pairs, 0.0);
  for (size_t k = 1; k < r.num_pairs; ++k) dist[k] = dist[k - 1] + (pg[k] - pg[k - 1]).norm();
  r.gt_path_length_m = dist.back();
  std::vector<double> lengths = options.rpe_segment_lengths_m;
  if (lengths.empty() && r.gt_path_length_m > 0) {
    for (double f : {0.1, 0.2, 0.3, 0.4, 0.5}) lengths.push_back(f * r.gt_path_length_m);
  }
  for (double d : lengths) {
    RpeSegment seg;
    seg.length_m = d;
    std::vector<double> et, ep, er;
    size_t j = 0;
    for (size_t i = 0; i < r.num_pairs; ++i) {
      j = std::max(j, i + 1);
      while (j < r.num_pairs && dist[j] - dist[i] < d) ++j;
      if (j >= r.num_pairs) break;
      const SE3 E = (G[i].inverse() * G[j]).inverse() * (scaled(P[i]).inverse() * scaled(P[j]));
      et.push_back(E.translation().norm());
      ep.push_back(d > 0 ? 100.0 * E.translation().norm() / d : 0.0);
      er.push_back(AngleDeg(E.rotation()));
    }
    seg.translation_m = ComputeStats(et);
    seg.translation_pct = ComputeStats(ep);
    seg.rotation_deg = ComputeStats(er);
    r.rpe_segments.push_back(seg);
  }

  // Completion over the gt span.
  const double span_s = static_cast<double>(gt_t.back() - gt_t.front()) * 1e-9;
  if (span_s > 0) {
    double covered = 0;
    for (size_t k = 1; k < r.num_pairs; ++k) {
      const double gap = r.t_s[k] - r.t_s[k - 1];
      if (gap <= options.completion_max_gap_s) covered += gap;
    }
    r.completion = std::clamp(covered / span_s, 0.0, 1.0);
  } else {
    r.completion = 1.0;
  }
  return r;
}

std::vector<SegmentStart> ReadSegments(const std::string& path) {
  TableReader reader(path, Delimiter::kComma);
  std::vector<SegmentStart> out;
  bool header = false;
  while (reader.Next()) {
    const auto& f = reader.fields();
    if (!header) {
      if (f.size() < 5 || Trim(f[0]) != "segment" || Trim(f[2]) != "first_t_ns") {
        reader.Fail("expected the header 'segment,first_frame_id,first_t_ns,cause,loss_t_ns'");
      }
      header = true;
      continue;
    }
    if (f.size() != 5) reader.Fail("expected 5 fields, got " + std::to_string(f.size()));
    auto integer = [&](size_t i, const char* what) {
      const std::string token(Trim(f[i]));
      size_t used = 0;
      long long v = 0;
      try {
        v = std::stoll(token, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (token.empty() || used != token.size()) reader.Fail(std::string(what) + " '" + token + "' is not an integer");
      return static_cast<int64_t>(v);
    };
    SegmentStart seg;
    seg.segment = static_cast<int>(integer(0, "segment"));
    const int64_t frame = integer(1, "first_frame_id");
    if (frame < 0) reader.Fail("first_frame_id must be >= 0");
    seg.first_frame_id = static_cast<uint64_t>(frame);
    seg.first_t_ns = integer(2, "first_t_ns");
    seg.cause = std::string(Trim(f[3]));
    seg.loss_t_ns = integer(4, "loss_t_ns");
    if (!out.empty() && (seg.segment <= out.back().segment || seg.first_t_ns <= out.back().first_t_ns)) {
      reader.Fail("segments must be in increasing segment and first_t_ns order");
    }
    out.push_back(seg);
  }
  if (!header) throw ParseError(path, 0, "empty file (no header)");
  return out;
}

SegmentedEvaluation EvaluatePerSegment(const Trajectory& gt, const Trajectory& est,
                                       const std::vector<SegmentStart>& segments, const EvaluationOptions& options) {
  SegmentedEvaluation out;
  // Segment k holds the poses with first_t_ns[k] <= t < first_t_ns[k+1]; poses before the
  // first row (none in a dvio run) form a segment of their own (-1).
  std::vector<int64_t> starts;
  for (const SegmentStart& s : segments) starts.push_back(s.first_t_ns);
  std::vector<Trajectory> parts;
  std::vector<int> ids;
  int current = -2;
  for (const TrajectoryState& x : est.states) {
    const size_t k = static_cast<size_t>(std::upper_bound(starts.begin(), starts.end(), x.t_ns) - starts.begin());
    const int id = k == 0 ? -1 : segments[k - 1].segment;
    if (id != current) {
      parts.emplace_back();
      parts.back().format = est.format;
      ids.push_back(id);
      current = id;
    }
    parts.back().states.push_back(x);
  }
  Trajectory aligned;
  aligned.format = est.format;
  for (size_t i = 0; i < parts.size(); ++i) {
    SegmentEvaluation e;
    e.segment = ids[i];
    e.num_est = parts[i].states.size();
    e.first_t_ns = parts[i].states.front().t_ns;
    e.last_t_ns = parts[i].states.back().t_ns;
    try {
      e.result = EvaluateTrajectory(gt, parts[i], options);
      if (e.result.num_pairs < 3) throw std::invalid_argument("fewer than 3 associated poses");
      e.evaluated = true;
    } catch (const std::invalid_argument& ex) {
      e.not_evaluated = ex.what();
    }
    if (e.evaluated) {
      ++out.num_evaluated;
      for (const TrajectoryState& x : parts[i].states) {
        TrajectoryState y = x;
        y.T_w_b = e.result.alignment.Apply(x.T_w_b);
        aligned.states.push_back(y);
      }
    }
    out.segments.push_back(std::move(e));
  }
  if (aligned.states.empty()) throw std::invalid_argument("no segment of the estimate can be evaluated");
  EvaluationOptions combined_options = options;
  combined_options.align = AlignMode::kNone;
  combined_options.align_num_poses = -1;
  out.combined = EvaluateTrajectory(gt, aligned, combined_options);
  out.combined.align = options.align;
  return out;
}

Trajectory ToSensorFrame(const Trajectory& body, const SE3& T_b_s) {
  Trajectory out;
  out.format = body.format;
  out.states.reserve(body.states.size());
  for (const TrajectoryState& b : body.states) {
    TrajectoryState s;
    s.t_ns = b.t_ns;
    s.T_w_b = b.T_w_b * T_b_s;
    out.states.push_back(s);
  }
  return out;
}

}  // namespace dvio
