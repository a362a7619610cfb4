// dvio: one program, one subcommand per job (`dvio --help` lists them).
#include <exception>
#include <iostream>

#include "app/commands.h"
#include "dvio_revision.h"  // generated at build time (cmake/DvioRevision.cmake)

namespace dvio::app {
const char* Version() { return DVIO_VERSION; }
const char* GitRevision() { return DVIO_GIT_REVISION; }
}  // namespace dvio::app

int main(int argc, char** argv) {
  CLI::App app{"dvio: direct visual-inertial odometry research framework"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(dvio::app::Version()) + " (" +
                                        dvio::app::GitRevision() + ")");
  // Each line registers one subcommand (app/<name>_command.cc). Keep them sorted.
  dvio::app::RegisterBackendReplayCommand(app);
  dvio::app::RegisterBenchCommand(app);
  dvio::app::RegisterConvertCommand(app);
  dvio::app::RegisterCorruptCommand(app);
  dvio::app::RegisterEvalCommand(app);
  dvio::app::RegisterImuCommand(app);
  dvio::app::RegisterNistCommand(app);
  dvio::app::RegisterPosegraphCommand(app);
  dvio::app::RegisterRunCommand(app);
  dvio::app::RegisterSynthCommand(app);
  dvio::app::RegisterViewCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const dvio::app::ExitRequest& request) {
    return request.code;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
