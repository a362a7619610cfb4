// The `dvio` program's subcommands. Each lives in app/<name>_command.cc and registers
// itself with one function declared here; main.cc calls them all. A command reports
// failure by throwing (std::exception with a one-line message that names the file, line or
// option at fault); main prints it as `error: ...` and exits non-zero.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <functional>
#include <stdexcept>
#include <string>

namespace dvio::app {

// Thrown by a command that has already printed its own diagnostics and wants exit code `code`.
struct ExitRequest {
  int code;
};

void RegisterPosegraphCommand(CLI::App& app);
void RegisterNistCommand(CLI::App& app);
void RegisterImuCommand(CLI::App& app);
void RegisterEvalCommand(CLI::App& app);
void RegisterBenchCommand(CLI::App& app);
void RegisterConvertCommand(CLI::App& app);
void RegisterCorruptCommand(CLI::App& app);
void RegisterSynthCommand(CLI::App& app);
void RegisterBackendReplayCommand(CLI::App& app);
void RegisterRunCommand(CLI::App& app);
void RegisterViewCommand(CLI::App& app);

// `--print-config`: prints `text()` (the documented YAML of every option the command's
// --config / --options file takes, with the defaults; config/options_yaml.h) and exits 0,
// before the required options are checked.
inline void AddPrintConfigFlag(CLI::App* cmd, std::function<std::string()> text) {
  cmd->add_flag_callback(
         "--print-config",
         [text] {
           std::fputs(text().c_str(), stdout);
           throw CLI::Success();
         },
         "print every option of the options file (key, default, unit, rule) and exit")
      ->trigger_on_parse();
}

// The build's version string and git revision, for summary.yaml and --version.
const char* Version();
const char* GitRevision();

}  // namespace dvio::app
