// ASL and TUM trajectory readers/writers; see ground_truth.h for the formats.
#include "dvio/io/ground_truth.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "dvio/io/number_format.h"

namespace dvio {
namespace {

bool ExpectedColumns(TrajectoryFormat format, size_t n) {
  switch (format) {
    case TrajectoryFormat::kTum:
    case TrajectoryFormat::kAslPose:
      return n == 8;
    case TrajectoryFormat::kAslGroundTruth:
      return n == 17;
  }
  return false;
}

std::string ColumnHelp(TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kTum:
      return "8 whitespace-separated columns (t[s] tx ty tz qx qy qz qw)";
    case TrajectoryFormat::kAslPose:
      return "8 comma-separated columns (t[ns], p xyz, q wxyz)";
    case TrajectoryFormat::kAslGroundTruth:
      return "17 comma-separated columns (t[ns], p xyz, q wxyz, v xyz, b_w xyz, b_a xyz)";
  }
  return "";
}

std::ofstream OpenForWriting(const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  return out;
}

void Finish(std::ofstream& out, const std::string& path) {
  out.flush();
  if (!out) throw std::runtime_error(path + ": write failed");
}

std::string AslPoseColumns(const TrajectoryState& s) {
  const Eigen::Vector3d& p = s.T_w_b.translation();
  const Eigen::Quaterniond& q = s.T_w_b.rotation().quaternion();
  std::string line = std::to_string(s.t_ns);
  for (int i = 0; i < 3; ++i) line += "," + FormatDouble(p[i]);
  line += "," + FormatDouble(q.w()) + "," + FormatDouble(q.x()) + "," + FormatDouble(q.y()) + "," +
          FormatDouble(q.z());
  return line;
}

}  // namespace

const char* TrajectoryFormatName(TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kTum:
      return "tum";
    case TrajectoryFormat::kAslPose:
      return "asl_pose";
    case TrajectoryFormat::kAslGroundTruth:
      return "asl_groundtruth";
  }
  return "unknown";
}

bool Trajectory::HasVelocityAndBiases() const {
  if (states.empty()) return false;
  for (const TrajectoryState& s : states) {
    if (!s.v_w_b || !s.gyro_bias_rad_s || !s.accel_bias_m_s2) return false;
  }
  return true;
}

namespace {

TrajectoryFormat DetectFormat(TableReader& reader) {
  if (!reader.Next()) throw ParseError(reader.path(), 0, "no data rows (empty trajectory file)");
  const bool comma = reader.line().find(',') != std::string::npos;
  const size_t n = reader.fields().size();
  if (comma && n == 17) return TrajectoryFormat::kAslGroundTruth;
  if (comma && n == 8) return TrajectoryFormat::kAslPose;
  if (!comma && n == 8) return TrajectoryFormat::kTum;
  reader.Fail("cannot detect the trajectory format: first data row has " + std::to_string(n) +
              (comma ? " comma-separated" : " whitespace-separated") +
              " fields; expected TUM (8 whitespace-separated), ASL pose (8 comma-separated) or "
              "ASL ground truth (17 comma-separated)");
}

Delimiter DelimiterOf(TrajectoryFormat format) {
  return format == TrajectoryFormat::kTum ? Delimiter::kWhitespace : Delimiter::kComma;
}

Trajectory ReadRows(TableReader& reader, TrajectoryFormat format, const TrajectoryReadOptions& options,
                    ReadReport* report) {
  const bool tum = format == TrajectoryFormat::kTum;
  Trajectory trajectory;
  trajectory.format = format;
  auto& states = trajectory.states;
  while (reader.Next()) {
    const auto& f = reader.fields();
    if (!ExpectedColumns(format, f.size()) ||
        (tum && reader.line().find(',') != std::string::npos)) {
      HandleBadRow(reader, options.malformed,
                   std::string("expected ") + ColumnHelp(format) + ", got " + std::to_string(f.size()) +
                       " fields",
                   options.warn, report);
      continue;
    }
    TrajectoryState s;
    std::string why, warning;
    const bool time_ok = tum ? ParseTimestampSeconds(f[0], &s.t_ns, &why)
                             : ParseTimestampNs(f[0], options.timestamps, &s.t_ns, &why, &warning);
    if (!time_ok) {
      HandleBadRow(reader, options.malformed, why, options.warn, report);
      continue;
    }
    if (!warning.empty()) EmitWarning(options.warn, reader.Where(warning));
    double v[16];
    const int count = static_cast<int>(f.size()) - 1;
    int bad = -1, non_finite = -1;
    for (int i = 0; i < count && bad < 0; ++i) {
      if (!ParseDouble(f[i + 1], &v[i])) bad = i;
      else if (non_finite < 0 && !std::isfinite(v[i])) non_finite = i;
    }
    if (bad >= 0) {
      HandleBadRow(reader, options.malformed,
                   "column " + std::to_string(bad + 2) + " '" + std::string(f[bad + 1]) + "' is not a number",
                   options.warn, report);
      continue;
    }
    if (non_finite >= 0) {
      HandleBadRow(reader, options.non_finite,
                   "non-finite value '" + std::string(f[non_finite + 1]) + "' in column " +
                       std::to_string(non_finite + 2) + " at t_ns " + std::to_string(s.t_ns),
                   options.warn, report);
      continue;
    }
    // TUM: qx qy qz qw; ASL: qw qx qy qz.
    const Eigen::Quaterniond q = tum ? Eigen::Quaterniond(v[6], v[3], v[4], v[5])
                                     : Eigen::Quaterniond(v[3], v[4], v[5], v[6]);
    const double norm = q.norm();
    if (!(std::abs(norm - 1.0) <= options.quaternion_norm_tolerance)) {
      HandleBadRow(reader, options.malformed,
                   "quaternion norm " + FormatDouble(norm) + " is not 1 (tolerance " +
                       FormatDouble(options.quaternion_norm_tolerance) + ") at t_ns " +
                       std::to_string(s.t_ns),
                   options.warn, report);
      continue;
    }
    if (!states.empty() && s.t_ns <= states.back().t_ns) {
      HandleBadRow(reader, options.non_monotonic,
                   std::string(s.t_ns == states.back().t_ns ? "duplicate" : "decreasing") + " timestamp " +
                       std::string(f[0]) + " (t_ns " + std::to_string(s.t_ns) + ", previous " +
                       std::to_string(states.back().t_ns) + ")",
                   options.warn, report);
      continue;
    }
    s.T_w_b = SE3(q, Eigen::Vector3d(v[0], v[1], v[2]));  // SO3 normalizes q
    if (format == TrajectoryFormat::kAslGroundTruth) {
      s.v_w_b = Eigen::Vector3d(v[7], v[8], v[9]);
      s.gyro_bias_rad_s = Eigen::Vector3d(v[10], v[11], v[12]);
      s.accel_bias_m_s2 = Eigen::Vector3d(v[13], v[14], v[15]);
    }
    states.push_back(s);
    if (report != nullptr) ++report->rows_read;
  }
  if (states.empty()) throw ParseError(reader.path(), 0, "no trajectory states (empty file or only comments)");
  return trajectory;
}

}  // namespace

TrajectoryFormat DetectTrajectoryFormat(const std::string& path) {
  TableReader reader(path, Delimiter::kAuto);
  return DetectFormat(reader);
}

TrajectoryFormat DetectTrajectoryFormat(std::istream& in, const std::string& name) {
  TableReader reader(in, name, Delimiter::kAuto);
  return DetectFormat(reader);
}

Trajectory ReadTrajectory(const std::string& path, const TrajectoryReadOptions& options,
                          ReadReport* report) {
  return ReadTrajectoryAs(path, DetectTrajectoryFormat(path), options, report);
}

Trajectory ReadTrajectory(std::istream& in, const std::string& name, const TrajectoryReadOptions& options,
                          ReadReport* report) {
  const std::string text = ReadTextStream(in);
  std::istringstream first(text);
  const TrajectoryFormat format = DetectTrajectoryFormat(first, name);
  std::istringstream all(text);
  return ReadTrajectoryAs(all, name, format, options, report);
}

Trajectory ReadTrajectoryAs(const std::string& path, TrajectoryFormat format,
                            const TrajectoryReadOptions& options, ReadReport* report) {
  TableReader reader(path, DelimiterOf(format));
  return ReadRows(reader, format, options, report);
}

Trajectory ReadTrajectoryAs(std::istream& in, const std::string& name, TrajectoryFormat format,
                            const TrajectoryReadOptions& options, ReadReport* report) {
  TableReader reader(in, name, DelimiterOf(format));
  return ReadRows(reader, format, options, report);
}

char* FormatTumLineTo(char* first, char* last, int64_t t_ns, const SE3& T_w_b) {
  const Eigen::Vector3d& p = T_w_b.translation();
  const Eigen::Quaterniond& q = T_w_b.rotation().quaternion();
  char* end = FormatSecondsTo(first, last, t_ns);
  for (const double v : {p[0], p[1], p[2], q.x(), q.y(), q.z(), q.w()}) {
    *end++ = ' ';
    end = FormatDoubleTo(end, last, v);
  }
  return end;
}

std::string FormatTumLine(int64_t t_ns, const SE3& T_w_b) {
  // One buffer, one string (a line per frame; the piecewise concatenation allocated ~17 times).
  char buffer[kTumLineMax];  // 48 for the time, at most 25 per double
  return std::string(buffer, FormatTumLineTo(buffer, buffer + sizeof(buffer), t_ns, T_w_b));
}

void WriteTumTrajectory(const std::string& path, const std::vector<TrajectoryState>& states) {
  std::ofstream out = OpenForWriting(path);
  out << "# timestamp[s] tx ty tz qx qy qz qw\n";
  for (const TrajectoryState& s : states) out << FormatTumLine(s.t_ns, s.T_w_b) << '\n';
  Finish(out, path);
}

void WriteAslPoseCsv(const std::string& path, const std::vector<TrajectoryState>& states) {
  std::ofstream out = OpenForWriting(path);
  out << "#timestamp [ns], p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
         "q_RS_y [], q_RS_z []\n";
  for (const TrajectoryState& s : states) out << AslPoseColumns(s) << '\n';
  Finish(out, path);
}

void WriteAslGroundTruth(const std::string& path, const std::vector<TrajectoryState>& states) {
  for (const TrajectoryState& s : states) {
    if (!s.v_w_b || !s.gyro_bias_rad_s || !s.accel_bias_m_s2) {
      throw std::invalid_argument(path + ": state at t_ns " + std::to_string(s.t_ns) +
                                  " has no velocity or biases; ASL ground truth needs all three "
                                  "(use WriteAslPoseCsv or WriteTumTrajectory)");
    }
  }
  std::ofstream out = OpenForWriting(path);
  out << "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
         "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
         "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
         "b_a_RS_S_z [m s^-2]\n";
  for (const TrajectoryState& s : states) {
    std::string line = AslPoseColumns(s);
    for (const Eigen::Vector3d* vec : {&*s.v_w_b, &*s.gyro_bias_rad_s, &*s.accel_bias_m_s2}) {
      for (int i = 0; i < 3; ++i) line += "," + FormatDouble((*vec)[i]);
    }
    out << line << '\n';
  }
  Finish(out, path);
}

}  // namespace dvio
