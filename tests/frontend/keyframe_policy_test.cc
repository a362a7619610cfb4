// Which keyframe leaves a full window (frontend/keyframe_policy.h DsoLeavingKeyframe).
#include <gtest/gtest.h>

#include <vector>

#include "dvio/frontend/keyframe_policy.h"

namespace dvio {
namespace {

WindowKeyframeInfo Kf(double x, int active, int immature, int visible) {
  WindowKeyframeInfo k;
  k.center = Eigen::Vector3d(x, 0.0, 0.0);
  k.num_active = active;
  k.num_immature = immature;
  k.num_active_visible = visible;
  return k;
}

constexpr double kMinVisible = 0.05;
constexpr bool kEvictEmpty = true;  // the rule under test (vo.evict_empty_keyframes)

// Six keyframes on a line, all holding points well in view: the distance score picks one; the
// newest (last) never leaves.
std::vector<WindowKeyframeInfo> FullWindow() {
  return {Kf(0.0, 300, 0, 200), Kf(1.0, 300, 0, 200), Kf(1.1, 300, 0, 200),
          Kf(2.0, 300, 0, 200), Kf(3.0, 300, 0, 200), Kf(3.5, 300, 500, 250)};
}

TEST(KeyframeDroppingTest, DistanceScoreKeepsTheWindowSpreadAndTheNewestStays) {
  const std::vector<WindowKeyframeInfo> w = FullWindow();
  const int leaving = DsoLeavingKeyframe(w, Eigen::Vector3d(3.6, 0, 0), kMinVisible, kEvictEmpty);
  // The score of i grows with its distance to the new keyframe and its closeness to the others:
  // compute it here independently from the definition and check the argmax.
  const double extent = 3.6;
  const double eps = 1e-3 * extent;
  int best = -1;
  double best_score = -1.0;
  for (int i = 0; i + 1 < static_cast<int>(w.size()); ++i) {
    double sum = 0.0;
    for (int j = 0; j < static_cast<int>(w.size()); ++j) {
      if (j != i) sum += 1.0 / (std::abs(w[i].center.x() - w[j].center.x()) + eps);
    }
    const double score = std::sqrt(std::abs(w[i].center.x() - 3.6) + eps) * sum;
    if (score > best_score) {
      best_score = score;
      best = i;
    }
  }
  EXPECT_EQ(leaving, best);
  EXPECT_NE(leaving, static_cast<int>(w.size()) - 1);
  // Not FIFO here: the pair at 1.0 / 1.1 is the crowded spot.
  EXPECT_TRUE(leaving == 1 || leaving == 2) << leaving;
}

TEST(KeyframeDroppingTest, AnEmptyKeyframeLeavesFirst) {
  std::vector<WindowKeyframeInfo> w = FullWindow();
  w[3] = Kf(2.0, 0, 0, 0);  // no active, no immature points: holds a slot for nothing
  EXPECT_EQ(DsoLeavingKeyframe(w, Eigen::Vector3d(3.6, 0, 0), kMinVisible, kEvictEmpty), 3);
  // The oldest of several.
  w[4] = Kf(3.0, 0, 0, 0);
  EXPECT_EQ(DsoLeavingKeyframe(w, Eigen::Vector3d(3.6, 0, 0), kMinVisible, kEvictEmpty), 3);
  // Off (vo.evict_empty_keyframes false, the default): DSO's rule as is, the empty ones are
  // skipped and the distance score decides among the others.
  const int off = DsoLeavingKeyframe(w, Eigen::Vector3d(3.6, 0, 0), kMinVisible, /*evict_empty=*/false);
  EXPECT_NE(off, 3);
  EXPECT_NE(off, 4);
}

TEST(KeyframeDroppingTest, AKeyframeWhoseCandidatesAreNotActivatedYetStays) {
  std::vector<WindowKeyframeInfo> w = FullWindow();
  w[0] = Kf(0.0, 0, 800, 0);  // only immature points: not empty, and not "out of view" either
  const int leaving = DsoLeavingKeyframe(w, Eigen::Vector3d(3.6, 0, 0), kMinVisible, kEvictEmpty);
  EXPECT_NE(leaving, 0);
  // The same keyframe without its candidates is empty and leaves.
  w[0] = Kf(0.0, 0, 0, 0);
  EXPECT_EQ(DsoLeavingKeyframe(w, Eigen::Vector3d(3.6, 0, 0), kMinVisible, kEvictEmpty), 0);
}

TEST(KeyframeDroppingTest, AKeyframeOutOfViewLeavesBeforeTheDistanceScore) {
  std::vector<WindowKeyframeInfo> w = FullWindow();
  w[2] = Kf(1.1, 300, 0, 10);  // 10 of 300 in view (< 5 %)
  w[4] = Kf(3.0, 300, 0, 12);
  EXPECT_EQ(DsoLeavingKeyframe(w, Eigen::Vector3d(3.6, 0, 0), kMinVisible, kEvictEmpty), 2);  // the oldest such
  // An empty keyframe newer than an out-of-view one: the older leaves (one pass, oldest first).
  w[4] = Kf(3.0, 0, 0, 0);
  EXPECT_EQ(DsoLeavingKeyframe(w, Eigen::Vector3d(3.6, 0, 0), kMinVisible, kEvictEmpty), 2);
}

TEST(KeyframeDroppingTest, NewestNeverLeavesEvenWhenEmpty) {
  std::vector<WindowKeyframeInfo> w = {Kf(0.0, 300, 0, 200), Kf(1.0, 300, 0, 200), Kf(1.05, 0, 0, 0)};
  EXPECT_NE(DsoLeavingKeyframe(w, Eigen::Vector3d(1.1, 0, 0), kMinVisible, kEvictEmpty), 2);
  EXPECT_EQ(DsoLeavingKeyframe({Kf(0.0, 1, 0, 1)}, Eigen::Vector3d(1, 0, 0), kMinVisible, kEvictEmpty), -1);
}

}  // namespace
}  // namespace dvio
