// How `dvio run` owns its run folder and ends (issue 19), around the command's body:
//   * SIGINT / SIGTERM: the first one asks the run to stop after the current frame
//     (StopRequested(), polled by the per-frame loop), every output is written, summary.yaml
//     says "interrupted" and the program exits 130 (SIGINT) or 143 (SIGTERM); the handler
//     resets itself (SA_RESETHAND), so a second signal ends the process at once.
//   * an exception: summary.yaml (written by RunOutputs, "aborted", with the counts so far)
//     gets the exception's text as its message; if the run never got to create its outputs
//     (the dataset failed to open), the earlier run's files are removed and a summary saying
//     "failed" with the error is written, so no folder ever shows a previous run's "ok".
//   * a run that finished but gave no frame a pose: exit_status "no_pose", exit code 3.
// Exit codes: 0 ok, 1 error, 3 no pose, 130 SIGINT, 143 SIGTERM.
#pragma once

#include <functional>
#include <string>

namespace dvio::app {

// True once SIGINT or SIGTERM arrived while RunGuarded was active.
bool StopRequested();

// Runs `body` (which writes the run folder `out_dir` through RunOutputs) as described
// above. Returns normally only for exit code 0; otherwise throws ExitRequest (after writing
// the summary) or rethrows the body's exception (main prints it, exit 1).
void RunGuarded(const std::string& out_dir, const std::string& command_line, const std::function<void()>& body);

}  // namespace dvio::app
