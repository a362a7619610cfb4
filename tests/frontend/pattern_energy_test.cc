// The pattern energy kernel (frontend/pattern_energy.h): the AVX2 lanes and the portable
// lanes give the same bits as the original per-pixel loop (PyramidLevel::Inside with border
// 0, InterpolateIntensity, the branch form of the Huber energy, summed in pattern order), on
// random images, sub-pixel centres, rotated pattern offsets, both Huber branches and
// footprints that leave the image.
#include "dvio/frontend/pattern_energy.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace dvio {
namespace {

// A level of random (I, dI/dx, dI/dy) in [lo, hi), drawn from *rng in pixel order.
PyramidLevel RandomLevel(int width, int height, float lo, float hi, std::mt19937* rng) {
  std::uniform_real_distribution<float> intensity(lo, hi);
  PyramidLevel level;
  level.width = width;
  level.height = height;
  level.data.resize(static_cast<size_t>(width) * height);
  for (Eigen::Vector3f& v : level.data) {
    const float i = intensity(*rng), gx = intensity(*rng), gy = intensity(*rng);
    v = Eigen::Vector3f(i, gx, gy);
  }
  return level;
}

// Kernel arguments over `level` with pattern offsets (ox, oy); ref and huber left to the caller.
PatternEnergyArgs ArgsOn(const PyramidLevel& level, const double* ox, const double* oy) {
  PatternEnergyArgs a;
  a.image = level.data[0].data();
  a.width = level.width;
  a.height = level.height;
  a.ox = ox;
  a.oy = oy;
  return a;
}

double OriginalLoop(const PyramidLevel& level, double ux, double uy, const double* ox, const double* oy,
                    const double* ref, double kh) {
  double e = 0.0;
  for (int k = 0; k < kPatternSize; ++k) {
    const double px = ux + ox[k], py = uy + oy[k];
    if (!level.Inside(static_cast<float>(px), static_cast<float>(py), 0.f)) return kPatternOutsideEnergy;
    const double r = level.InterpolateIntensity(static_cast<float>(px), static_cast<float>(py)) - ref[k];
    const double ar = std::abs(r);
    e += ar <= kh ? r * r : kh * (2 * ar - kh);
  }
  return e;
}

TEST(PatternEnergyTest, LanesEqualTheOriginalLoopBitForBit) {
  std::mt19937 rng(7);
  const PyramidLevel level = RandomLevel(97, 61, 0.f, 255.f, &rng);
  std::uniform_real_distribution<double> centre_x(-3.0, level.width + 2.0), centre_y(-3.0, level.height + 2.0);
  std::uniform_real_distribution<double> angle(-0.4, 0.4), scale(0.8, 1.25), ref_noise(-40.0, 40.0);
  int outside = 0, inside = 0, huber_linear = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const double c = std::cos(angle(rng)) * scale(rng), s = std::sin(angle(rng)) * scale(rng);
    double ox[kPatternSize], oy[kPatternSize], ref[kPatternSize];
    const double ux = centre_x(rng), uy = centre_y(rng);
    for (int k = 0; k < kPatternSize; ++k) {
      ox[k] = c * kResidualPattern[k][0] - s * kResidualPattern[k][1];
      oy[k] = s * kResidualPattern[k][0] + c * kResidualPattern[k][1];
      ref[k] = 127.0 + ref_noise(rng);
    }
    PatternEnergyArgs a = ArgsOn(level, ox, oy);
    a.ref = ref;
    a.huber = trial % 2 ? 9.0 : 60.0;
    const double expected = OriginalLoop(level, ux, uy, ox, oy, ref, a.huber);
    ASSERT_EQ(PatternHuberEnergyPortable(a, ux, uy), expected) << "trial " << trial;
    ASSERT_EQ(PatternHuberEnergyAvx2(a, ux, uy), expected) << "trial " << trial;
    ASSERT_EQ(PatternHuberEnergy(a, ux, uy), expected) << "trial " << trial;
    // The line entry point (the trace's search): each centre's value, in order, the last
    // ones clamped to the line's end (as the trace's u_min + min(i step, dist) dir).
    {
      const Eigen::Vector2d u0(ux, uy), dir = Eigen::Vector2d(c, s).normalized();
      const double step = 0.7, dist = 2.3;
      double be[5] = {-1.0, -1.0, -1.0, -1.0, -1.0};
      PatternHuberEnergiesOnLine(a, u0.x(), u0.y(), dir.x(), dir.y(), step, dist, 5, be);
      for (int j = 0; j < 5; ++j) {
        const Eigen::Vector2d u = u0 + std::min(j * step, dist) * dir;
        ASSERT_EQ(be[j], OriginalLoop(level, u.x(), u.y(), ox, oy, ref, a.huber)) << "trial " << trial << " centre " << j;
      }
    }
    if (expected == kPatternOutsideEnergy) {
      ++outside;
      continue;
    }
    ++inside;
    huber_linear += expected > 8 * a.huber * a.huber / 2;
    // Without the inside test (the caller checked the footprint) the value is the same.
    a.check_inside = false;
    ASSERT_EQ(PatternHuberEnergyAvx2(a, ux, uy), expected) << "trial " << trial;
    ASSERT_EQ(PatternHuberEnergyPortable(a, ux, uy), expected) << "trial " << trial;
  }
  EXPECT_GT(outside, 1000);
  EXPECT_GT(inside, 10000);
  EXPECT_GT(huber_linear, 1000);
  if (!PatternEnergyAvx2Available()) GTEST_SKIP() << "no AVX2 on this CPU: only the portable kernel was checked";
}

// PatternSamples (the trace's Gauss-Newton samples) against PyramidLevel::Interpolate per
// pattern pixel, bit for bit in all three channels, and the same inside verdict as the
// original loop's Inside(x, y, 0); the footprints reach the last row and column.
TEST(PatternEnergyTest, SamplesEqualInterpolateBitForBit) {
  std::mt19937 rng(11);
  const PyramidLevel level = RandomLevel(53, 37, -300.f, 300.f, &rng);
  std::uniform_real_distribution<double> centre_x(-3.0, level.width + 2.0), centre_y(-3.0, level.height + 2.0);
  std::uniform_real_distribution<double> angle(-0.4, 0.4), scale(0.8, 1.25);
  int inside = 0, outside = 0, at_far_edge = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const double c = std::cos(angle(rng)) * scale(rng), s = std::sin(angle(rng)) * scale(rng);
    double ox[kPatternSize], oy[kPatternSize];
    for (int k = 0; k < kPatternSize; ++k) {
      ox[k] = c * kResidualPattern[k][0] - s * kResidualPattern[k][1];
      oy[k] = s * kResidualPattern[k][0] + c * kResidualPattern[k][1];
    }
    const double ux = centre_x(rng), uy = centre_y(rng);
    bool expect_inside = true;
    for (int k = 0; k < kPatternSize; ++k) {
      expect_inside = expect_inside && level.Inside(static_cast<float>(ux + ox[k]), static_cast<float>(uy + oy[k]), 0.f);
    }
    PatternEnergyArgs a = ArgsOn(level, ox, oy);
    float fast[kPatternSize][4], portable[kPatternSize][4];
    ASSERT_EQ(PatternSamples(a, ux, uy, fast), expect_inside) << "trial " << trial;
    ASSERT_EQ(PatternSamplesPortable(a, ux, uy, portable), expect_inside) << "trial " << trial;
    if (!expect_inside) {
      ++outside;
      continue;
    }
    ++inside;
    for (int k = 0; k < kPatternSize; ++k) {
      const float x = static_cast<float>(ux + ox[k]), y = static_cast<float>(uy + oy[k]);
      at_far_edge += static_cast<int>(y) == level.height - 2 || static_cast<int>(x) == level.width - 2;
      const Eigen::Vector3f v = level.Interpolate(x, y);
      for (int ch = 0; ch < 3; ++ch) {
        ASSERT_EQ(fast[k][ch], v[ch]) << "trial " << trial << " pixel " << k << " channel " << ch;
        ASSERT_EQ(portable[k][ch], v[ch]) << "trial " << trial << " pixel " << k << " channel " << ch;
      }
    }
  }
  EXPECT_GT(inside, 5000);
  EXPECT_GT(outside, 1000);
  EXPECT_GT(at_far_edge, 100);
  if (!PatternEnergyAvx2Available()) GTEST_SKIP() << "no AVX2 on this CPU: only the portable samples were checked";
}

}  // namespace
}  // namespace dvio
