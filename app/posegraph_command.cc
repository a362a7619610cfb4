// `dvio posegraph`: placeholder until the solver lands (replaced by the solvers work).
#include "app/commands.h"

namespace dvio::app {
void RegisterPosegraphCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("posegraph", "Optimize a g2o pose graph");
  cmd->callback([] { throw std::runtime_error("posegraph: not implemented yet"); });
}
}  // namespace dvio::app
