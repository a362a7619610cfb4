// `dvio nist FILE.dat...`: solve NIST StRD nonlinear regression problems from both of their
// start vectors with dvio's LM (factors/nist_factors.h, solvers/nist_problem.h) and print,
// per start, the parameters, the certified values, the digits of agreement and `rss: <value>`;
// with several files, a table of the digits per problem and start at the end.
// --options FILE.yaml overrides NistOptimizerOptions (solvers/optimizer.h keys).
#include <cstdio>

#include "app/commands.h"
#include "dvio/config/options_yaml.h"
#include "dvio/solvers/nist_problem.h"

namespace dvio::app {

void RegisterNistCommand(CLI::App& app) {
  auto paths = std::make_shared<std::vector<std::string>>();
  auto options_yaml = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("nist", "Solve NIST StRD nonlinear least-squares problems");
  cmd->add_option("file", *paths, "NIST StRD .dat file(s)")->required();
  cmd->add_option("--options", *options_yaml,
                  "YAML optimizer options over the NIST defaults (solvers/nist_problem.h)");
  AddPrintConfigFlag(cmd, [] {
    return OptionsToYaml(NistOptimizerOptions(), "dvio nist --options: the NIST defaults (solvers/nist_problem.h)");
  });
  cmd->callback([paths, options_yaml] {
    OptimizerOptions options = NistOptimizerOptions();
    if (!options_yaml->empty()) options = LoadOptimizerOptions(*options_yaml, options);
    struct Row {
      std::string name;
      NistResult r[2];
    };
    std::vector<Row> rows;
    for (const std::string& path : *paths) {
      const NistProblem p = ReadNistProblem(path);
      std::printf("nist: %s (%s), %d parameters, %d observations, certified rss %.10e\n",
                  p.name.c_str(), path.c_str(), static_cast<int>(p.certified.size()),
                  static_cast<int>(p.y.size()), p.certified_rss);
      Row row;
      row.name = p.name;
      for (int start = 0; start < 2; ++start) {
        const NistResult r = SolveNist(p, start, options);
        std::printf("start %d: %zu iterations, %s\n", start + 1, r.summary.iterations.size(),
                    r.summary.termination.c_str());
        for (int i = 0; i < r.parameters.size(); ++i) {
          std::printf("  b%d = %.10e   certified %.10e   lre %.1f\n", i + 1, r.parameters(i),
                      p.certified(i), LogRelativeError(r.parameters(i), p.certified(i)));
        }
        std::printf("rss: %.10e\n", r.rss);
        std::printf("  rss lre %.1f, min parameter lre %.1f\n", r.rss_lre, r.min_parameter_lre);
        row.r[start] = r;
      }
      rows.push_back(std::move(row));
    }
    if (rows.size() < 2) return;
    std::printf("| problem | start 1: params LRE | rss LRE | iterations | start 2: params LRE "
                "| rss LRE | iterations |\n|---|---|---|---|---|---|---|\n");
    for (const Row& row : rows) {
      std::printf("| %s | %.1f | %.1f | %zu | %.1f | %.1f | %zu |\n", row.name.c_str(),
                  row.r[0].min_parameter_lre, row.r[0].rss_lre, row.r[0].summary.iterations.size(),
                  row.r[1].min_parameter_lre, row.r[1].rss_lre, row.r[1].summary.iterations.size());
    }
  });
}

}  // namespace dvio::app
