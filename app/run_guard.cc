#include "app/run_guard.h"

#include <signal.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "app/commands.h"
#include "dvio/benchmarks/harness/run_outputs.h"

namespace dvio::app {
namespace {

namespace fs = std::filesystem;

// The one piece of process state a signal handler can touch (async-signal-safe): which
// signal asked the run to stop (0: none). Not a tunable; set only by the handler.
volatile std::sig_atomic_t g_stop_signal = 0;

extern "C" void OnStopSignal(int signal_number) { g_stop_signal = signal_number; }

class SignalScope {
 public:
  SignalScope() {
    struct sigaction action {};
    action.sa_handler = OnStopSignal;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESETHAND;  // the second signal gets the default action: exit now
    sigaction(SIGINT, &action, &old_int_);
    sigaction(SIGTERM, &action, &old_term_);
  }
  ~SignalScope() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  SignalScope(const SignalScope&) = delete;
  SignalScope& operator=(const SignalScope&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

// Whether DIR/summary.yaml was written by this process (RunOutputs got as far as starting).
bool SummaryIsOurs(const std::string& dir) {
  const RunStatus status = ReadRunStatus(dir);
  return status.has_summary && status.pid == static_cast<int64_t>(getpid());
}

int64_t Count(const std::string& dir, const std::string& name) {
  try {
    const YAML::Node root = YAML::LoadFile(dir + "/summary.yaml");
    return root["counts"][name].as<int64_t>(-1);
  } catch (const std::exception&) {
    return -1;
  }
}

void WriteNeverStartedSummary(const std::string& dir, const std::string& command_line, const std::string& error) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir, ec)) return;  // nothing to mark; the error is on stderr
  ClearRunFolder(dir);
  RunInfo info;
  info.command = command_line;
  info.version = Version();
  info.git_revision = GitRevision();
  RunOutputs outputs(dir, info);  // fresh, empty trajectory/keyframes/timing
  outputs.Finish("failed", error);
}

}  // namespace

bool StopRequested() { return g_stop_signal != 0; }

void RunGuarded(const std::string& out_dir, const std::string& command_line, const std::function<void()>& body) {
  g_stop_signal = 0;
  SignalScope signals;
  try {
    body();
  } catch (const ExitRequest&) {
    throw;
  } catch (const std::exception& e) {
    try {
      if (SummaryIsOurs(out_dir)) {
        UpdateRunSummary(out_dir, "aborted", e.what());
      } else {
        WriteNeverStartedSummary(out_dir, command_line, e.what());
      }
    } catch (const std::exception& inner) {
      std::fprintf(stderr, "warning: could not record the error in %s/summary.yaml: %s\n", out_dir.c_str(),
                   inner.what());
    }
    throw;
  }
  if (g_stop_signal != 0) {
    const int sig = g_stop_signal;
    const std::string name = sig == SIGINT ? "SIGINT" : "SIGTERM";
    if (SummaryIsOurs(out_dir)) {
      UpdateRunSummary(out_dir, "interrupted", "stopped by " + name + " after the current frame; every output written",
                       {{"signal", name}});
    }
    std::fprintf(stderr, "run: interrupted by %s; outputs written to %s\n", name.c_str(), out_dir.c_str());
    throw ExitRequest{128 + sig};
  }
  if (SummaryIsOurs(out_dir) && Count(out_dir, "frames_with_pose") == 0) {
    const std::string why = ReadRunStatus(out_dir).message;
    UpdateRunSummary(out_dir, "no_pose", "the run gave no frame a pose" + (why.empty() ? std::string() : ": " + why));
    std::fprintf(stderr, "run: no frame got a pose (exit code 3)\n");
    throw ExitRequest{3};
  }
}

}  // namespace dvio::app
