// Trajectories and ground truth: EuRoC ASL csv and TUM text, one common struct, format
// detected from the content.
//
// Formats (Burri et al. IJRR 2016; Sturm et al. IROS 2012, the TUM RGB-D benchmark):
//  * ASL ground truth, 17 comma-separated columns: t[ns], p_RS_R xyz [m], q_RS wxyz,
//    v_RS_R xyz [m/s], b_w xyz [rad/s], b_a xyz [m/s^2] (state_groundtruth_estimate0, gt0)
//  * ASL pose, 8 comma-separated columns: t[ns], p xyz, q wxyz (vicon0/leica-style)
//  * TUM, 8 whitespace-separated columns: t[s] tx ty tz qx qy qz qw (note: xyzw!)
// In all of them the pose is T_w_b: body (IMU, "S") frame in the world ("R") frame.
// TUM seconds are parsed as exact decimals to integer ns (no double round trip).
//
// Validation (ParseError "file:line: ..." by default, logged skip under RowPolicy::kSkip):
// wrong column count / unparsable number / trailing junk (malformed), NaN or inf
// (non_finite), duplicate or decreasing timestamps (non_monotonic), a quaternion whose
// norm is off 1 by more than quaternion_norm_tolerance (malformed; within it the
// quaternion is normalized), float-notation ns timestamps (see TimestampParseOptions).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dvio/graph/se3.h"
#include "dvio/io/text_parsing.h"

namespace dvio {

// One trajectory sample. Velocity and biases only where the source has them.
struct TrajectoryState {
  int64_t t_ns = 0;
  SE3 T_w_b;                                      // body in world
  std::optional<Eigen::Vector3d> v_w_b;           // velocity in world [m/s]
  std::optional<Eigen::Vector3d> gyro_bias_rad_s;   // b_w [rad/s]
  std::optional<Eigen::Vector3d> accel_bias_m_s2;   // b_a [m/s^2]
};

enum class TrajectoryFormat {
  kTum,             // t[s] tx ty tz qx qy qz qw
  kAslPose,         // t[ns],px,py,pz,qw,qx,qy,qz
  kAslGroundTruth,  // t[ns],p(3),q wxyz(4),v(3),b_w(3),b_a(3)
};
const char* TrajectoryFormatName(TrajectoryFormat format);

struct Trajectory {
  TrajectoryFormat format = TrajectoryFormat::kTum;  // what it was read from
  std::vector<TrajectoryState> states;               // strictly increasing t_ns
  bool HasVelocityAndBiases() const;                 // true if every state has all three
};

struct TrajectoryReadOptions {
  RowPolicy malformed = RowPolicy::kError;
  RowPolicy non_finite = RowPolicy::kError;
  RowPolicy non_monotonic = RowPolicy::kError;
  TimestampParseOptions timestamps;        // ASL ns timestamps
  double quaternion_norm_tolerance = 1e-2;  // | |q| - 1 | above this is a malformed row
  WarningSink warn;                         // skip warnings (default stderr)
};

// Detects the format from the first data row (commas and 8 or 17 columns: ASL; else 8
// whitespace columns: TUM). ParseError naming the row if it is none of them.
TrajectoryFormat DetectTrajectoryFormat(const std::string& path);

// Reads any supported format (detected). At least one state, else ParseError.
Trajectory ReadTrajectory(const std::string& path, const TrajectoryReadOptions& options = {},
                          ReadReport* report = nullptr);
// Reads a file that must be in `format` (ParseError on the first row that is not).
Trajectory ReadTrajectoryAs(const std::string& path, TrajectoryFormat format,
                            const TrajectoryReadOptions& options = {}, ReadReport* report = nullptr);
// The same three from a stream (e.g. in-memory text); `name` stands for the file in messages.
TrajectoryFormat DetectTrajectoryFormat(std::istream& in, const std::string& name);
Trajectory ReadTrajectory(std::istream& in, const std::string& name, const TrajectoryReadOptions& options = {},
                          ReadReport* report = nullptr);
Trajectory ReadTrajectoryAs(std::istream& in, const std::string& name, TrajectoryFormat format,
                            const TrajectoryReadOptions& options = {}, ReadReport* report = nullptr);

// One TUM line (no newline): exact seconds with 9 decimals, round-trip doubles.
std::string FormatTumLine(int64_t t_ns, const SE3& T_w_b);
// The same line into [first, last) (no trailing newline); returns its end. kTumLineMax chars
// always suffice (a per-frame writer's stack buffer: no string built).
inline constexpr size_t kTumLineMax = 320;
char* FormatTumLineTo(char* first, char* last, int64_t t_ns, const SE3& T_w_b);

// Writers (header comment line, round-trip precision). Throw std::runtime_error on I/O
// failure; WriteAslGroundTruth throws std::invalid_argument if a state lacks velocity
// or biases.
void WriteTumTrajectory(const std::string& path, const std::vector<TrajectoryState>& states);
void WriteAslPoseCsv(const std::string& path, const std::vector<TrajectoryState>& states);
void WriteAslGroundTruth(const std::string& path, const std::vector<TrajectoryState>& states);

}  // namespace dvio
