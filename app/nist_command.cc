// `dvio nist FILE.dat`: solve a NIST StRD nonlinear regression problem from both of its
// start vectors with dvio's LM (factors/nist_factors.h, solvers/nist_problem.h) and print,
// per start, the parameters, the certified values, the digits of agreement and `rss: <value>`.
#include <cstdio>

#include "app/commands.h"
#include "dvio/solvers/nist_problem.h"

namespace dvio::app {

void RegisterNistCommand(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("nist", "Solve a NIST StRD nonlinear least-squares problem");
  cmd->add_option("file", *path, "NIST StRD .dat file")->required();
  cmd->callback([path] {
    const NistProblem p = ReadNistProblem(*path);
    std::printf("nist: %s (%s), %d parameters, %d observations, certified rss %.10e\n",
                p.name.c_str(), path->c_str(), static_cast<int>(p.certified.size()),
                static_cast<int>(p.y.size()), p.certified_rss);
    for (int start = 0; start < 2; ++start) {
      const NistResult r = SolveNist(p, start);
      std::printf("start %d: %zu iterations, %s\n", start + 1, r.summary.iterations.size(),
                  r.summary.termination.c_str());
      for (int i = 0; i < r.parameters.size(); ++i) {
        std::printf("  b%d = %.10e   certified %.10e   lre %.1f\n", i + 1, r.parameters(i),
                    p.certified(i), LogRelativeError(r.parameters(i), p.certified(i)));
      }
      std::printf("rss: %.10e\n", r.rss);
      std::printf("  rss lre %.1f, min parameter lre %.1f\n", r.rss_lre, r.min_parameter_lre);
    }
  });
}

}  // namespace dvio::app
