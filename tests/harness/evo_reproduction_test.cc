// Reproduces evo's `evo_ape tum gt est -va` figures for the VINS-Mono EuRoC trajectories
// (../shared/data/estimates/vins_mono/evo_ape_reference.csv) to 1e-5 m.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "dvio/benchmarks/harness/evaluation.h"
#include "dvio/io/text_parsing.h"
#include "tests/support/test_data.h"

namespace dvio {
namespace {

TEST(EvoReproduction, VinsMonoApeMatchesEvoTo1e5) {
  DVIO_REQUIRE_DATA(reference, "estimates/vins_mono/evo_ape_reference.csv");
  DVIO_REQUIRE_DATA(gt_dir, "euroc/groundtruth");
  DVIO_REQUIRE_DATA(est_dir, "estimates/vins_mono");
  const std::map<std::string, std::string> gt_file = {
      {"MH_01", "MH_01_easy"},   {"MH_02", "MH_02_easy"},   {"MH_03", "MH_03_medium"}, {"MH_05", "MH_05_difficult"},
      {"V1_01", "V1_01_easy"},   {"V1_02", "V1_02_medium"}, {"V2_01", "V2_01_easy"},   {"V2_02", "V2_02_medium"}};
  TableReader reader(reference, Delimiter::kComma);
  bool header_seen = false;
  int sequences = 0;
  double max_error = 0.0;
  while (reader.Next()) {
    const auto& f = reader.fields();
    if (!header_seen) {  // "sequence,algorithm,rmse_m,..."
      header_seen = true;
      ASSERT_EQ(f[0], "sequence");
      continue;
    }
    ASSERT_GE(f.size(), 8u) << reader.Where("bad reference row");
    const std::string seq(f[0]);
    ASSERT_TRUE(gt_file.count(seq)) << seq;
    double expected[6];
    for (int i = 0; i < 6; ++i) ASSERT_TRUE(ParseDouble(f[2 + i], &expected[i]));
    const Trajectory gt = ReadTrajectory(gt_dir + "/" + gt_file.at(seq) + ".txt");
    const Trajectory est = ReadTrajectory(est_dir + "/" + seq + ".tum");
    const EvaluationResult r = EvaluateTrajectory(gt, est, {});
    const double got[6] = {r.ate_m.rmse, r.ate_m.mean, r.ate_m.median, r.ate_m.std, r.ate_m.max, r.ate_m.min};
    const char* names[6] = {"rmse", "mean", "median", "std", "max", "min"};
    for (int i = 0; i < 6; ++i) {
      EXPECT_NEAR(got[i], expected[i], 1e-5) << seq << " " << names[i];
      max_error = std::max(max_error, std::abs(got[i] - expected[i]));
    }
    std::printf("%s: pairs %zu rmse %.9f (evo %.9f)\n", seq.c_str(), r.num_pairs, r.ate_m.rmse, expected[0]);
    ++sequences;
  }
  EXPECT_EQ(sequences, 8);
  std::printf("evo reproduction: max |dvio - evo| over %d sequences x 6 statistics = %.3e m\n", sequences, max_error);
}

}  // namespace
}  // namespace dvio
