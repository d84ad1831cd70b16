#pragma once
/// \file
/// A progress bar on stderr when it is a terminal; silent when piped.

#include <chrono>
#include <string>

namespace wallflow::loop {

/// Draws "[#####.....]  45%  label" on stderr, at most every 0.2 s of wall
/// time, only when stderr is a terminal (or when forced, for tests).
class ProgressBar {
 public:
  explicit ProgressBar(std::string label, bool enabled = StderrIsTerminal());
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  /// fraction in [0, 1]; detail is appended (e.g. "1234 s of 3600 s").
  void Update(double fraction, const std::string& detail = "");
  /// Clears the bar line.
  void Finish();
  bool enabled() const { return enabled_; }

  static bool StderrIsTerminal();

 private:
  std::string label_;
  bool enabled_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point last_;
};

/// Installs a handler for SIGINT, SIGTERM and SIGHUP that sets a flag instead
/// of killing the process, so long runs stop cleanly (outputs written,
/// "interrupted": true); a second signal of the same kind kills as usual.
void InstallSigintHandler();
/// Puts back the default action (termination) of those signals, for commands
/// that poll the flag only while loading.
void RestoreDefaultSignals();
/// True once SIGINT, SIGTERM or SIGHUP arrived after InstallSigintHandler().
bool SigintRequested();
/// Test hook: sets or clears the flag without a signal.
void SetSigintRequested(bool value);

}  // namespace wallflow::loop
