// Sweeps at scale as a user runs them, with the real programs: `dvio synth` renders a small
// EuRoC-replay sequence, `dvio bench --emit-jobs` writes the jobs, GNU parallel (Debian
// `parallel`) runs two of them locally, `dvio bench --collect` reports the third as missing,
// the Slurm array script's body runs it with SLURM_ARRAY_TASK_ID set, and the collected
// table then equals the one a direct `dvio bench --repeats 3` gives for the same runs
// (accuracy columns; timing differs from run to run). Also scripts/download_euroc.sh
// against a file:// mirror holding the zipped sequence. Needs DVIO_BIN_DIR (ctest).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "dvio/io/text_parsing.h"
#include "tests/support/temp_dir.h"
#include "tests/support/run_program.h"

using ::dvio::testing::RunShell;

namespace dvio {
namespace {

namespace fs = std::filesystem;

std::string Dvio() {
  const char* bin = std::getenv("DVIO_BIN_DIR");
  const std::string path = std::string(bin ? bin : "") + "/dvio";
  return bin && fs::exists(path) ? path : std::string();
}

bool HaveTool(const std::string& tool) {
  std::string out;
  return RunShell("command -v " + tool, &out) == 0;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// bench_summary.csv as rows of named fields.
std::vector<std::map<std::string, std::string>> ReadCsv(const std::string& path) {
  TableReader reader(path, Delimiter::kComma);
  std::vector<std::string> names;
  std::vector<std::map<std::string, std::string>> rows;
  while (reader.Next()) {
    std::vector<std::string> f(reader.fields().begin(), reader.fields().end());
    if (names.empty()) {
      names = f;
      continue;
    }
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < names.size() && i < f.size(); ++i) row[names[i]] = f[i];
    rows.push_back(row);
  }
  return rows;
}

TEST(BenchSweep, ParallelAndSlurmJobsCollectToTheDirectTable) {
  const std::string dvio = Dvio();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  ASSERT_TRUE(HaveTool("parallel")) << "GNU parallel missing: bash scripts/install_deps.sh (Debian package parallel)";
  testing::TempDir dir;
  std::string out;
  // 2.5 s of the built-in flight after takeoff, 376x240: VO initializes after ~19 frames.
  ASSERT_EQ(RunShell(dvio + " synth --camera-downscale 2 --start 3 --duration 2.5 --threads 2 --out '" +
                    dir.Path("data/V1_01_tiny") + "'",
                &out),
            0)
      << out;
  // --mode vo: this 2.5 s sequence is too short for the visual-inertial alignment (vio, the
  // default with imu0, needs 3 s of tracking); the sweep plumbing is what is tested here.
  const std::string run_args =
      " --run-arg=--mode=vo --run-arg=--width=256 --run-arg=--height=160 --run-arg=--no-progress --no-plots";
  ASSERT_EQ(RunShell(dvio + " bench --dataset '" + dir.Path("data/V1_01_tiny") + "' --repeats 3 --emit-jobs '" +
                    dir.Path("sweep") + "'" + run_args,
                &out),
            0)
      << out;
  EXPECT_NE(out.find("jobs: 3"), std::string::npos) << out;
  for (const char* f : {"plan.yaml", "jobs.tsv", "jobs/0000.sh", "jobs/0002.sh", "run_parallel.sh",
                        "slurm_array.sbatch"}) {
    EXPECT_TRUE(fs::exists(dir.Path(std::string("sweep/") + f))) << f;
  }
  EXPECT_NE(ReadFile(dir.Path("sweep/slurm_array.sbatch")).find("#SBATCH --array=0-2"), std::string::npos);
  // GNU parallel runs jobs 0 and 1 on this machine.
  ASSERT_EQ(RunShell("cd '" + dir.Path("sweep") + "' && parallel --will-cite --jobs 2 bash {} ::: jobs/0000.sh jobs/0001.sh",
                &out),
            0)
      << out;
  // Collect now finds job 2 missing: the table has 2 of 3 runs, the exit status says so.
  EXPECT_EQ(RunShell(dvio + " bench --collect '" + dir.Path("sweep") + "'", &out), 1) << out;
  EXPECT_NE(out.find("missing: job 2"), std::string::npos) << out;
  EXPECT_NE(out.find("2 finished, 1 missing, 0 failed of 3 jobs"), std::string::npos) << out;
  // The Slurm array task 2, run the way sbatch would (the script body with the task id set).
  ASSERT_EQ(RunShell("SLURM_ARRAY_TASK_ID=2 bash '" + dir.Path("sweep/slurm_array.sbatch") + "'", &out), 0) << out;
  ASSERT_EQ(RunShell(dvio + " bench --collect '" + dir.Path("sweep") + "'", &out), 0) << out;
  EXPECT_NE(out.find("3 finished, 0 missing, 0 failed of 3 jobs"), std::string::npos) << out;
  // Without a task id the script refuses to guess.
  EXPECT_NE(RunShell("env -u SLURM_ARRAY_TASK_ID bash '" + dir.Path("sweep/slurm_array.sbatch") + "'", &out), 0);

  // The direct bench over the same sequence and arguments.
  ASSERT_EQ(RunShell(dvio + " bench --dataset '" + dir.Path("data/V1_01_tiny") + "' --repeats 3 --no-progress --out '" +
                    dir.Path("direct") + "'" + run_args,
                &out),
            0)
      << out;
  const auto collected = ReadCsv(dir.Path("sweep/bench_summary.csv"));
  const auto direct = ReadCsv(dir.Path("direct/bench_summary.csv"));
  ASSERT_EQ(collected.size(), 1u);
  ASSERT_EQ(direct.size(), 1u);
  for (const char* column : {"sequence", "config", "runs", "runs_ok", "align", "ate_median_m", "ate_min_m", "ate_max_m",
                             "ate_rot_median_deg", "rpe_frame_median_m", "scale_error_median_pct", "completion_median",
                             "path_length_median_m"}) {
    EXPECT_EQ(collected[0].at(column), direct[0].at(column)) << column;
  }
  EXPECT_EQ(direct[0].at("runs_ok"), "3");
  EXPECT_EQ(direct[0].at("align"), "sim3");  // a vo run: Sim(3) from the run's mode
  EXPECT_FALSE(direct[0].at("ate_median_m").empty());
  EXPECT_LT(std::stod(direct[0].at("ate_median_m")), 0.05);  // 1.2 m of path
}

TEST(DownloadEuroc, FileMirrorResumeChecksumsAndUnpack) {
  const std::string dvio = Dvio();
  if (dvio.empty()) GTEST_SKIP() << "DVIO_BIN_DIR/dvio not built (run through ctest)";
  for (const char* tool : {"zip", "unzip", "curl", "sha256sum"}) {
    ASSERT_TRUE(HaveTool(tool)) << tool << " missing: bash scripts/install_deps.sh";
  }
  const std::string script = std::string(DVIO_SOURCE_DIR) + "/scripts/download_euroc.sh";
  testing::TempDir dir;
  std::string out;
  ASSERT_EQ(RunShell(dvio + " synth --camera-downscale 4 --duration 0.5 --threads 2 --out '" + dir.Path("src") + "'", &out),
            0)
      << out;
  // The mirror: the EuRoC layout, the zip holding mav0/ at its top, and a SHA256SUMS.
  const std::string zip_dir = dir.Path("mirror/vicon_room1/V1_01_easy");
  fs::create_directories(zip_dir);
  ASSERT_EQ(RunShell("cd '" + dir.Path("src") + "' && zip -qr '" + zip_dir + "/V1_01_easy.zip' mav0", &out), 0) << out;
  ASSERT_EQ(RunShell("cd '" + dir.Path("mirror") + "' && sha256sum vicon_room1/V1_01_easy/V1_01_easy.zip > SHA256SUMS", &out),
            0);
  const std::string mirror = " --mirror 'file://" + dir.Path("mirror") + "' ";
  // An interrupted download: the first 3000 bytes are already there.
  fs::create_directories(dir.Path("euroc/.downloads"));
  ASSERT_EQ(RunShell("head -c 3000 '" + zip_dir + "/V1_01_easy.zip' > '" + dir.Path("euroc/.downloads/V1_01_easy.zip.part") +
                    "'",
                &out),
            0);
  ASSERT_EQ(RunShell("bash '" + script + "' --sequences V1_01_easy" + mirror + "'" + dir.Path("euroc") + "'", &out), 0) << out;
  EXPECT_NE(out.find("Resuming transfer from byte position 3000"), std::string::npos) << out;
  EXPECT_NE(out.find("SHA-256 ok"), std::string::npos) << out;
  EXPECT_EQ(ReadFile(dir.Path("euroc/V1_01_easy/mav0/cam0/data.csv")), ReadFile(dir.Path("src/mav0/cam0/data.csv")));
  EXPECT_EQ(RunShell("diff -r '" + dir.Path("src/mav0") + "' '" + dir.Path("euroc/V1_01_easy/mav0") + "'", &out), 0) << out;
  EXPECT_FALSE(fs::exists(dir.Path("euroc/V1_01_easy.partial")));
  // Idempotent: a second run skips the unpacked sequence.
  ASSERT_EQ(RunShell("bash '" + script + "' --sequences V1_01_easy" + mirror + "'" + dir.Path("euroc") + "'", &out), 0) << out;
  EXPECT_NE(out.find("already unpacked"), std::string::npos) << out;
  // A corrupted mirror file fails its checksum, is deleted, and nothing is unpacked.
  ASSERT_EQ(RunShell("printf 'x' >> '" + zip_dir + "/V1_01_easy.zip'", &out), 0);
  fs::remove_all(dir.Path("euroc/V1_01_easy"));
  EXPECT_EQ(RunShell("bash '" + script + "' --sequences V1_01_easy --keep-zips" + mirror + "'" + dir.Path("euroc") + "'",
                &out),
            1)
      << out;
  EXPECT_NE(out.find("SHA-256 mismatch"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir.Path("euroc/V1_01_easy")));
  EXPECT_FALSE(fs::exists(dir.Path("euroc/.downloads/V1_01_easy.zip")));
  // Unknown sequences are refused by name.
  EXPECT_EQ(RunShell("bash '" + script + "' --sequences V9_09" + mirror + "'" + dir.Path("euroc") + "'", &out), 2);
  EXPECT_NE(out.find("unknown sequence 'V9_09'"), std::string::npos) << out;
}

}  // namespace
}  // namespace dvio
