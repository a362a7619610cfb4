// EuRoC ASL IMU csv reader/writer; see imu_data.h.
#include "dvio/io/imu_data.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "dvio/io/number_format.h"

namespace dvio {

namespace {

std::vector<ImuSample> ReadImuRows(TableReader& reader, const ImuReadOptions& options, ReadReport* report) {
  std::vector<ImuSample> samples;
  while (reader.Next()) {
    const auto& f = reader.fields();
    if (f.size() != 7) {
      HandleBadRow(reader, options.malformed,
                   "expected 7 comma-separated columns (t_ns, gyro xyz, accel xyz), got " +
                       std::to_string(f.size()),
                   options.warn, report);
      continue;
    }
    ImuSample s;
    std::string why, warning;
    if (!ParseTimestampNs(f[0], options.timestamps, &s.t_ns, &why, &warning)) {
      HandleBadRow(reader, options.malformed, why, options.warn, report);
      continue;
    }
    if (!warning.empty()) EmitWarning(options.warn, reader.Where(warning));
    double v[6];
    int bad_column = -1;
    for (int i = 0; i < 6 && bad_column < 0; ++i) {
      if (!ParseDouble(f[i + 1], &v[i])) bad_column = i + 1;
    }
    if (bad_column >= 0) {
      HandleBadRow(reader, options.malformed,
                   "column " + std::to_string(bad_column + 1) + " '" + std::string(f[bad_column]) +
                       "' is not a number",
                   options.warn, report);
      continue;
    }
    int non_finite = -1;
    for (int i = 0; i < 6 && non_finite < 0; ++i) {
      if (!std::isfinite(v[i])) non_finite = i;
    }
    if (non_finite >= 0) {
      HandleBadRow(reader, options.non_finite,
                   "non-finite value '" + std::string(f[non_finite + 1]) + "' in column " +
                       std::to_string(non_finite + 2) + " at t_ns " + std::to_string(s.t_ns),
                   options.warn, report);
      continue;
    }
    if (!samples.empty() && s.t_ns <= samples.back().t_ns) {
      HandleBadRow(reader, options.non_monotonic,
                   std::string(s.t_ns == samples.back().t_ns ? "duplicate" : "decreasing") +
                       " timestamp " + std::to_string(s.t_ns) + " (previous " +
                       std::to_string(samples.back().t_ns) + ")",
                   options.warn, report);
      continue;
    }
    if (options.max_gap_ns > 0 && !samples.empty() && s.t_ns - samples.back().t_ns > options.max_gap_ns) {
      reader.Fail("gap of " + std::to_string(s.t_ns - samples.back().t_ns) + " ns between t_ns " +
                  std::to_string(samples.back().t_ns) + " and " + std::to_string(s.t_ns) +
                  " exceeds max_gap_ns " + std::to_string(options.max_gap_ns));
    }
    s.gyro_rad_s = Eigen::Vector3d(v[0], v[1], v[2]);
    s.accel_m_s2 = Eigen::Vector3d(v[3], v[4], v[5]);
    samples.push_back(s);
    if (report != nullptr) ++report->rows_read;
  }
  if (samples.empty()) throw ParseError(reader.path(), 0, "no IMU samples (empty file or only comments)");
  return samples;
}

}  // namespace

std::vector<ImuSample> ReadImuCsv(const std::string& path, const ImuReadOptions& options,
                                  ReadReport* report) {
  TableReader reader(path, Delimiter::kComma);
  return ReadImuRows(reader, options, report);
}

std::vector<ImuSample> ReadImuCsv(std::istream& in, const std::string& name, const ImuReadOptions& options,
                                  ReadReport* report) {
  TableReader reader(in, name, Delimiter::kComma);
  return ReadImuRows(reader, options, report);
}

void WriteImuCsv(const std::string& path, const std::vector<ImuSample>& samples) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
         "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";
  for (const ImuSample& s : samples) {
    out << s.t_ns;
    for (int i = 0; i < 3; ++i) out << ',' << FormatDouble(s.gyro_rad_s[i]);
    for (int i = 0; i < 3; ++i) out << ',' << FormatDouble(s.accel_m_s2[i]);
    out << '\n';
  }
  out.flush();
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace dvio
