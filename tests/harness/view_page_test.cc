// `dvio view` as a user meets it: the page a run folder gives opens in headless Chromium
// (Debian `chromium`) from file:// without network, without console or script errors, and a
// screenshot shows the trajectory's error colors where the page says its lowest- and
// highest-error poses are (the page writes their screen positions and colors into
// <pre id="probe">). The run is made here with a known error: the estimate drifts away from
// the ground truth linearly in time, so the first pose is blue (small) and the last red.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <sstream>

#include "dvio/benchmarks/harness/run_outputs.h"
#include "dvio/io/ground_truth.h"
#include "tests/support/temp_dir.h"
#include "tests/support/run_program.h"

using ::dvio::testing::RunShell;

namespace dvio {
namespace {

namespace fs = std::filesystem;

std::string Chromium(const std::string& profile) {
  // The flags this machine needs (no sandbox as root, no GPU, no network services).
  return "timeout 120 chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
         "--disable-background-networking --disable-component-update --disable-sync --use-angle=swiftshader "
         "--enable-unsafe-swiftshader --enable-logging=stderr --v=0 --window-size=900,700 --user-data-dir='" +
         profile + "' ";
}

TEST(ViewPage, LoadsOfflineWithoutErrorsAndShowsErrorColors) {
  const char* bin = std::getenv("DVIO_BIN_DIR");
  const std::string dvio = std::string(bin ? bin : "") + "/dvio";
  if (!bin || !fs::exists(dvio)) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  std::string out;
  ASSERT_EQ(RunShell("command -v chromium", &out), 0) << "chromium missing: bash scripts/install_deps.sh";
  testing::TempDir dir;
  // Ground truth: a 2 m circle; estimate: the same with a z drift of 1 mm per pose.
  std::vector<TrajectoryState> gt, est;
  for (int i = 0; i < 200; ++i) {
    TrajectoryState s;
    s.t_ns = 1'000'000'000'000LL + i * 50'000'000LL;
    const double a = 2 * M_PI * i / 200.0;
    s.T_w_b = SE3(SO3::Exp(Eigen::Vector3d(0, 0, a)), Eigen::Vector3d(2 * std::cos(a), 2 * std::sin(a), 1.0));
    gt.push_back(s);
    s.T_w_b = SE3(s.T_w_b.rotation(), s.T_w_b.translation() + Eigen::Vector3d(0, 0, 0.001 * i));
    est.push_back(s);
  }
  WriteTumTrajectory(dir.Path("gt.txt"), gt);
  {
    RunOutputs run(dir.Path("run"), RunInfo{"test", "0", "x", "", {}});
    std::vector<Eigen::Vector3d> map;
    std::vector<uint8_t> grey;
    for (size_t i = 0; i < est.size(); ++i) {
      run.WriteFrame(est[i].t_ns, est[i].T_w_b);
      if (i % 20 == 0) run.WriteKeyframe(est[i].t_ns, est[i].T_w_b);
      map.push_back(Eigen::Vector3d(3 * std::cos(0.1 * i), 3 * std::sin(0.1 * i), 0.01 * (i % 50)));
      grey.push_back(static_cast<uint8_t>(i % 256));
    }
    run.WriteMap(map, grey);
    run.Finish("ok");
  }
  const std::string page = dir.Path("page.html");
  ASSERT_EQ(RunShell(dvio + " view '" + dir.Path("run") + "' --gt '" + dir.Path("gt.txt") + "' --align none --out '" +
                      page + "'",
                  &out),
            0)
      << out;
  EXPECT_NE(out.find("view: 200 poses, 10 keyframes, 200 map points"), std::string::npos) << out;
  const uintmax_t bytes = fs::file_size(page);
  EXPECT_GT(bytes, 500'000u);  // three.js is inlined
  std::ifstream in(page);
  std::stringstream html;
  html << in.rdbuf();
  // Self-contained: no script, stylesheet or image is loaded from anywhere.
  EXPECT_EQ(html.str().find("<script src"), std::string::npos);
  EXPECT_EQ(html.str().find("<link"), std::string::npos);

  // 1) The DOM after load: title set by the page's last statement, the probe, no errors.
  ASSERT_EQ(RunShell(Chromium(dir.Path("profile1")) + "--dump-dom 'file://" + page + "'", &out), 0) << out;
  EXPECT_NE(out.find("<title>dvio view: ready</title>"), std::string::npos) << out.substr(0, 4000);
  for (const char* bad : {"Uncaught", "<title>dvio view: error", ":ERROR:CONSOLE", "CONSOLE(0)"}) {
    EXPECT_EQ(out.find(bad), std::string::npos) << bad << "\n" << out.substr(0, 4000);
  }
  const std::regex probe_re("\\{\"index\":(\\d+),\"x\":(-?\\d+),\"y\":(-?\\d+),\"rgb\":\\[(\\d+),(\\d+),(\\d+)\\]\\}");
  std::vector<std::array<int, 6>> probes;
  for (auto it = std::sregex_iterator(out.begin(), out.end(), probe_re); it != std::sregex_iterator(); ++it) {
    probes.push_back({std::stoi((*it)[1]), std::stoi((*it)[2]), std::stoi((*it)[3]), std::stoi((*it)[4]),
                      std::stoi((*it)[5]), std::stoi((*it)[6])});
  }
  ASSERT_EQ(probes.size(), 2u) << out.substr(0, 4000);
  EXPECT_EQ(probes[0][0], 0);    // lowest error: the first pose
  EXPECT_EQ(probes[1][0], 199);  // highest: the last
  EXPECT_GT(probes[0][5], probes[0][3] + 100);  // blue
  EXPECT_GT(probes[1][3], probes[1][5] + 100);  // red

  // 2) The screenshot: at each probe position, within 4 px, a pixel of the probe's color.
  const std::string shot = dir.Path("shot.png");
  ASSERT_EQ(RunShell(Chromium(dir.Path("profile2")) + "--screenshot='" + shot + "' 'file://" + page + "'", &out), 0)
      << out;
  const cv::Mat img = cv::imread(shot, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty()) << out;
  ASSERT_EQ(img.cols, 900);
  for (const auto& p : probes) {
    int best = 1 << 30;
    for (int dy = -4; dy <= 4; ++dy) {
      for (int dx = -4; dx <= 4; ++dx) {
        const int x = p[1] + dx, y = p[2] + dy;
        if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
        const cv::Vec3b bgr = img.at<cv::Vec3b>(y, x);
        const int d = std::abs(bgr[2] - p[3]) + std::abs(bgr[1] - p[4]) + std::abs(bgr[0] - p[5]);
        best = std::min(best, d);
      }
    }
    EXPECT_LT(best, 40) << "pose " << p[0] << " at (" << p[1] << ", " << p[2] << ") expected rgb " << p[3] << " "
                        << p[4] << " " << p[5];
  }
  if (const char* keep = std::getenv("DVIO_KEEP_VIEW_SCREENSHOT"); keep != nullptr && *keep != '\0') {
    fs::copy_file(shot, keep, fs::copy_options::overwrite_existing);
  }
}

}  // namespace
}  // namespace dvio
