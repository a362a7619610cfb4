// `dvio posegraph` and `dvio nist` end to end: the last line is `objective: <value>`, every
// start prints `rss: <value>`, and bad input is one `error:` line with a non-zero exit.
// Needs the dvio binary ($DVIO_BIN_DIR, set by ctest); skipped otherwise.
#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

#include "tests/support/run_program.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

struct Output {
  int code = -1;
  std::vector<std::string> lines;
};

Output RunDvio(const std::string& args) {
  Output out;
  std::string text;
  out.code = testing::RunShell(testing::DvioProgram() + " " + args, &text);
  std::stringstream ss(text);
  for (std::string l; std::getline(ss, l);) out.lines.push_back(l);
  return out;
}

#define DVIO_REQUIRE_CLI()                                       \
  if (testing::DvioProgram().empty()) {                          \
    GTEST_SKIP() << "dvio binary not found (run through ctest)"; \
  }

TEST(Cli, PosegraphPrintsChi2AndObjectiveLast) {
  DVIO_REQUIRE_CLI();
  DVIO_REQUIRE_DATA(path, "posegraph/tinyGrid3D.g2o");
  for (const char* solver : {"cholmod", "dense", "ceres"}) {
    const Output o = RunDvio("posegraph --input " + path + " --solver " + solver + " --init chordal");
    ASSERT_EQ(o.code, 0) << solver;
    ASSERT_GE(o.lines.size(), 2u);
    EXPECT_EQ(o.lines.back().rfind("objective: ", 0), 0u) << o.lines.back();
    EXPECT_EQ(o.lines[o.lines.size() - 2].rfind("chi2: ", 0), 0u);
  }
}

TEST(Cli, BadInputIsOneErrorLineAndNonZeroExit) {
  DVIO_REQUIRE_CLI();
  const testing::TempDir dir;
  const std::string bad = dir.Write("bad.g2o", "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nEDGE_SE3:QUAT 0 1 1 0\n");
  for (const std::string& args :
       {"posegraph --input " + bad, std::string("posegraph --input /nonexistent.g2o"),
        "nist " + bad, std::string("nist /nonexistent.dat")}) {
    const Output o = RunDvio(args);
    EXPECT_NE(o.code, 0) << args;
    ASSERT_EQ(o.lines.size(), 1u) << args;
    EXPECT_EQ(o.lines[0].rfind("error: ", 0), 0u) << o.lines[0];
  }
}

TEST(Cli, NistPrintsRssPerStart) {
  DVIO_REQUIRE_CLI();
  DVIO_REQUIRE_DATA(path, "nist/Misra1a.dat");
  const Output o = RunDvio("nist " + path);
  ASSERT_EQ(o.code, 0);
  int rss_lines = 0;
  for (const auto& l : o.lines) rss_lines += l.rfind("rss: ", 0) == 0;
  EXPECT_EQ(rss_lines, 2);
}

}  // namespace
}  // namespace dvio
