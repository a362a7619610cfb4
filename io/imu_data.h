// IMU samples and the EuRoC ASL IMU csv (mav0/imu0/data.csv):
//   #timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y,w_RS_S_z,a_RS_S_x [m s^-2],a_RS_S_y,a_RS_S_z
// (Burri et al., "The EuRoC micro aerial vehicle datasets", IJRR 2016, sec. 3).
//
// Validation, each a ParseError "file:line: ..." by default, or a logged skip under the
// matching RowPolicy: wrong column count or unparsable number (malformed, includes
// trailing junk rows), NaN/inf value (non_finite), timestamp equal to or before the
// previous accepted one (non_monotonic), timestamp in floating-point notation as a
// spreadsheet writes it (refused unless timestamps.allow_float_notation), and a gap
// between consecutive samples longer than max_gap_ns (when > 0; always an error, since
// dropping samples cannot repair a gap).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "dvio/factors/imu_sample.h"
#include "dvio/io/text_parsing.h"

namespace dvio {

struct ImuReadOptions {
  RowPolicy malformed = RowPolicy::kError;      // unparsable row / wrong column count
  RowPolicy non_finite = RowPolicy::kError;     // NaN or inf in a value
  RowPolicy non_monotonic = RowPolicy::kError;  // duplicate or decreasing timestamp
  TimestampParseOptions timestamps;             // float-notation timestamps refused by default
  int64_t max_gap_ns = 0;                       // > 0: error on a larger gap [ns]; 0 = no check
  WarningSink warn;                             // where skip warnings go (default stderr)
};

// Reads an ASL IMU csv. Throws ParseError (file:line) per the options; an empty file
// (no data rows) is an error too.
std::vector<ImuSample> ReadImuCsv(const std::string& path, const ImuReadOptions& options = {},
                                  ReadReport* report = nullptr);
// The same from a stream (e.g. in-memory text); `name` stands for the file in messages.
std::vector<ImuSample> ReadImuCsv(std::istream& in, const std::string& name, const ImuReadOptions& options = {},
                                  ReadReport* report = nullptr);

// Writes the same format (EuRoC header, full double precision, integer ns) so that
// ReadImuCsv(WriteImuCsv(x)) == x bit for bit. Throws std::runtime_error on I/O failure.
void WriteImuCsv(const std::string& path, const std::vector<ImuSample>& samples);

}  // namespace dvio
