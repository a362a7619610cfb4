// Tracking health self-checks (frontend/tracking_health.h): each flag is raised exactly
// when its measure leaves its bound, and a new segment forgets the previous baseline.
#include "dvio/frontend/tracking_health.h"

#include <gtest/gtest.h>

#include <cmath>

namespace dvio {
namespace {

TrackingHealthOptions Small() {
  TrackingHealthOptions o;
  o.baseline_frames = 5;
  o.max_energy_ratio = 2.0;
  o.energy_persistence = 2;
  o.scale_window_keyframes = 3;
  o.max_window_scale = 0.2;
  o.max_depth_ratio = 3.0;
  return o;
}

TEST(TrackingHealth, EnergyFlagNeedsTheBaselineAndPersistence) {
  TrackingHealthMonitor m(Small());
  for (int k = 0; k < 4; ++k) {
    FrameHealth h;
    m.OnTracked(k == 3 ? 50.0 : 4.0 + k, 0.9, 2000, 2500, &h);
    EXPECT_TRUE(std::isnan(h.energy_ratio)) << "no baseline yet at frame " << k;
    EXPECT_EQ(h.flags, "");
  }
  FrameHealth h;
  m.OnTracked(5.0, 0.9, 2000, 2500, &h);  // baseline complete: median of {4, 5, 6, 50, 5} = 5
  EXPECT_DOUBLE_EQ(h.energy_ratio, 1.0);
  EXPECT_DOUBLE_EQ(h.active_fraction, 0.8);
  FrameHealth a, b, c;
  m.OnTracked(11.0, 0.9, 2000, 2500, &a);  // 2.2 > 2: first frame over the bound
  EXPECT_NEAR(a.energy_ratio, 2.2, 1e-12);
  EXPECT_EQ(a.flags, "");
  m.OnTracked(12.0, 0.9, 2000, 2500, &b);  // second consecutive: flagged
  EXPECT_EQ(b.flags, "energy");
  m.OnTracked(6.0, 0.9, 2000, 2500, &c);  // back under: the run restarts
  EXPECT_EQ(c.flags, "");
}

TEST(TrackingHealth, InliersAndStarvedMap) {
  TrackingHealthMonitor m(Small());
  FrameHealth h;
  m.OnTracked(4.0, 0.3, 100, 2500, &h);
  EXPECT_EQ(h.flags, "inliers|starved");
  FrameHealth ok;
  m.OnTracked(4.0, 0.5, 375, 2500, &ok);  // exactly at the bounds: not flagged
  EXPECT_EQ(ok.flags, "");
}

TEST(TrackingHealth, WindowScaleSumsTheLastKeyframes) {
  TrackingHealthMonitor m(Small());
  // The BA shrinks each keyframe baseline by 8 %: log(0.92) = -0.083 per keyframe; the sum
  // over the last 3 is -0.25 > 0.2 at the third keyframe.
  FrameHealth h1, h2, h3;
  m.OnKeyframe(1.0, 0.92, 0.0, &h1);
  m.OnKeyframe(1.0, 0.92, 0.0, &h2);
  EXPECT_NEAR(h2.window_scale, 2 * std::log(0.92), 1e-12);
  EXPECT_EQ(h2.flags, "");
  m.OnKeyframe(1.0, 0.92, 0.0, &h3);
  EXPECT_EQ(h3.flags, "window_scale");
  // Consistent keyframes push the old ones out of the window.
  FrameHealth h;
  for (int k = 0; k < 3; ++k) {
    h = FrameHealth();
    m.OnKeyframe(1.0, 1.0, 0.0, &h);
  }
  EXPECT_NEAR(h.window_scale, 0.0, 1e-12);
  EXPECT_EQ(h.flags, "");
  // A pure-rotation keyframe (no baseline) leaves the sum alone.
  FrameHealth r;
  m.OnKeyframe(0.0, 0.0, 0.0, &r);
  EXPECT_NEAR(r.window_scale, 0.0, 1e-12);
}

TEST(TrackingHealth, DepthRatioAgainstTheSegmentsFirstKeyframeAndReset) {
  TrackingHealthMonitor m(Small());
  FrameHealth h0, h1, h2;
  m.OnKeyframe(0.0, 0.0, 2.0, &h0);
  EXPECT_DOUBLE_EQ(h0.depth_ratio, 1.0);
  m.OnKeyframe(0.0, 0.0, 5.0, &h1);
  EXPECT_EQ(h1.flags, "");
  m.OnKeyframe(0.0, 0.0, 0.6, &h2);  // 0.3 < 1/3
  EXPECT_EQ(h2.flags, "depth");
  m.Reset();  // a new segment: its own first keyframe and baseline
  FrameHealth n;
  m.OnKeyframe(0.0, 0.0, 0.6, &n);
  EXPECT_DOUBLE_EQ(n.depth_ratio, 1.0);
  EXPECT_EQ(n.flags, "");
  FrameHealth t;
  m.OnTracked(100.0, 0.9, 2000, 2500, &t);
  EXPECT_TRUE(std::isnan(t.energy_ratio));
}

}  // namespace
}  // namespace dvio
