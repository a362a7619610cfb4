// dvio's conventions, decided once for the whole code base (DESIGN.md, "Conventions").
// tests/graph/conventions_test.cc checks each statement below numerically.
//
//  * Quaternions are Hamilton, stored in Eigen's order (x, y, z, w); files with w first
//    (EuRoC ASL) are converted at the I/O boundary.
//  * T_a_b maps coordinates in frame b to frame a: p_a = T_a_b * p_b. Likewise R_a_b, p_a_b,
//    v_w_b (velocity of b expressed in w). Frames: w world, b body (= IMU), c camera,
//    ref/cur in tracking, i/j for consecutive states.
//  * Right perturbation everywhere in the graph (the optimizer's retraction):
//      R <- R Exp(dtheta),  p <- p + R dp,  v <- v + dv,  b <- b + db.
//    Pose tangent order [dtheta, dp]. Every Jacobian is with respect to these coordinates.
//  * Time is int64_t nanoseconds (t_ns); seconds (dt_s) only inside maths.
//  * Keys are a letter and an index, printed `x12`: X(i) pose, V(i) velocity, B(i) bias,
//    L(i) landmark (graph/key.h).
#pragma once

#include <cstdint>

namespace dvio {

// Nanoseconds to seconds and back, the only place such a conversion is written.
constexpr double NsToSeconds(int64_t t_ns) { return static_cast<double>(t_ns) * 1e-9; }
constexpr int64_t SecondsToNs(double t_s) {
  return static_cast<int64_t>(t_s * 1e9 + (t_s >= 0 ? 0.5 : -0.5));
}

}  // namespace dvio
