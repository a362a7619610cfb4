// The System driven through RunSource (vio/runner.h), the way `dvio run` drives it: frames
// reach the sink once each, in time order, with consecutive ids; the run-folder sink and
// the in-memory sink see the same poses; a stop request ends the run cleanly.
#include "dvio/vio/system.h"

#include <gtest/gtest.h>

#include <fstream>

#include "dvio/vio/run_folder_sink.h"
#include "dvio/vio/runner.h"
#include "dvio/vio/sensor_source.h"
#include "tests/vio/test_sequence.h"

namespace dvio {
namespace {

SystemOptions SmallOptions() {
  SystemOptions o;
  o.pinhole_width = 376;
  o.pinhole_height = 240;
  o.frontend.pyramid_levels = 4;
  o.frontend.candidates_per_keyframe = 800;
  o.frontend.tracker.num_levels = 4;
  o.frontend.initializer.num_levels = 3;
  o.frontend.initializer.num_points = 800;
  o.frontend.selector.target_points = 800;
  return o;
}

TEST(SystemTest, SinksSeeEveryFrameOnceInOrderAndAgree) {
  testing::TempDir dir;
  const std::string mav0 = testing::WriteTestRoomSequence(dir, 40);
  MemorySink memory;
  {
    EurocSource source(mav0);
    System system(SmallOptions(), source.camera(), {}, &memory);
    size_t progress_calls = 0;
    RunLoopOptions loop;
    loop.progress = [&](size_t done, size_t total) {
      ++progress_calls;
      EXPECT_EQ(done, progress_calls);
      EXPECT_EQ(total, 40u);
    };
    const RunSummary s = RunSource(source, system, loop);
    EXPECT_EQ(progress_calls, 40u);
    EXPECT_EQ(s.counts.at("frames"), 40);
    EXPECT_EQ(s.results.at("initialized"), "true");
  }
  ASSERT_EQ(memory.frames.size(), 40u);
  int with_pose = 0;
  for (size_t i = 0; i < memory.frames.size(); ++i) {
    EXPECT_EQ(memory.frames[i].id, i);
    EXPECT_EQ(memory.frames[i].t_ns, testing::kTestT0 + static_cast<int64_t>(i) * 50'000'000LL);
    EXPECT_NE(memory.frames[i].origin.find("cam0/data.csv:" + std::to_string(i + 2)), std::string::npos)
        << memory.frames[i].origin;
    with_pose += memory.frames[i].has_pose ? 1 : 0;
  }
  EXPECT_EQ(memory.summary.counts.at("frames_with_pose"), with_pose);
  EXPECT_GT(with_pose, 30);
  EXPECT_FALSE(memory.map.empty());

  // The run folder gets the same poses (deterministic; the same loop).
  {
    EurocSource source(mav0);
    RunFolderSink folder(dir.Path("out"), RunInfo{}, "{}");
    System system(SmallOptions(), source.camera(), {}, &folder);
    RunSource(source, system);
  }
  std::ifstream traj(dir.Path("out/trajectory.txt"));
  std::string line;
  size_t k = 0;
  while (std::getline(traj, line)) {
    if (line.empty() || line[0] == '#') continue;
    while (k < memory.frames.size() && !memory.frames[k].has_pose) ++k;
    ASSERT_LT(k, memory.frames.size());
    std::istringstream in(line);
    double t, x, y, z;
    in >> t >> x >> y >> z;
    EXPECT_NEAR(t, 1e-9 * static_cast<double>(memory.frames[k].t_ns), 1e-6);
    EXPECT_NEAR(x, memory.frames[k].T_w_b.translation().x(), 1e-6);
    EXPECT_NEAR(z, memory.frames[k].T_w_b.translation().z(), 1e-6);
    ++k;
  }
  while (k < memory.frames.size() && !memory.frames[k].has_pose) ++k;
  EXPECT_EQ(k, memory.frames.size());
}

TEST(SystemTest, StopRequestFinishesCleanly) {
  testing::TempDir dir;
  const std::string mav0 = testing::WriteTestRoomSequence(dir, 12);
  EurocSource source(mav0);
  MemorySink memory;
  System system(SmallOptions(), source.camera(), {}, &memory);
  size_t images = 0;
  RunLoopOptions loop;
  loop.progress = [&](size_t done, size_t) { images = done; };
  loop.stop_requested = [&]() { return images >= 5; };
  const RunSummary s = RunSource(source, system, loop);
  EXPECT_EQ(s.counts.at("frames"), 5);
  EXPECT_EQ(memory.frames.size(), 5u);
  ASSERT_TRUE(s.results.count("ended_early"));
  EXPECT_NE(s.results.at("ended_early").find("after 5 images"), std::string::npos);
}

TEST(SystemTest, RejectsUnknownModeAndBadSize) {
  SystemOptions o;
  o.mode = "slam";
  EXPECT_THROW(ValidateSystemOptions(o), std::invalid_argument);
  o = SystemOptions();
  o.pinhole_width = 0;
  EXPECT_THROW(ValidateSystemOptions(o), std::invalid_argument);
}

}  // namespace
}  // namespace dvio
