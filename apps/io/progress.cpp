#include "apps/io/progress.h"

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <unistd.h>

namespace wallflow::loop {

ProgressBar::ProgressBar(std::string label, bool enabled)
    : label_(std::move(label)), enabled_(enabled), last_(std::chrono::steady_clock::now()) {}

ProgressBar::~ProgressBar() { Finish(); }

bool ProgressBar::StderrIsTerminal() { return ::isatty(STDERR_FILENO) == 1; }

void ProgressBar::Update(double fraction, const std::string& detail) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (drawn_ && now - last_ < std::chrono::milliseconds(200)) return;
  last_ = now;
  constexpr int kWidth = 30;
  fraction = std::clamp(fraction, 0.0, 1.0);
  const int filled = static_cast<int>(fraction * kWidth);
  char bar[kWidth + 1];
  for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '.';
  bar[kWidth] = '\0';
  std::fprintf(stderr, "\r\033[K%s [%s] %3d%%  %s", label_.c_str(), bar,
               static_cast<int>(fraction * 100.0), detail.c_str());
  std::fflush(stderr);
  drawn_ = true;
}

void ProgressBar::Finish() {
  if (enabled_ && drawn_) {
    std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
  }
  drawn_ = false;
}

namespace {
volatile std::sig_atomic_t g_sigint = 0;

/// Ctrl-C, and the signals batch schedulers and closed terminals send.
constexpr int kStopSignals[] = {SIGINT, SIGTERM, SIGHUP};

extern "C" void OnStopSignal(int signal_number) {
  g_sigint = 1;
  std::signal(signal_number, SIG_DFL);  // A second one kills as usual.
}
}  // namespace

void InstallSigintHandler() {
  g_sigint = 0;
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  for (const int s : kStopSignals) sigaction(s, &sa, nullptr);
}

void RestoreDefaultSignals() {
  for (const int s : kStopSignals) std::signal(s, SIG_DFL);
}

bool SigintRequested() { return g_sigint != 0; }
void SetSigintRequested(bool value) { g_sigint = value ? 1 : 0; }

}  // namespace wallflow::loop
