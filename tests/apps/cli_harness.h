#pragma once
/// \file
/// What the end-to-end tests of the `wallflow` binary share: a scratch folder per
/// test, running the binary with its output captured, the one-line-error check,
/// and starting a run in a child process to interrupt it with SIGINT.
/// Needs WALLFLOW_EXE (defined for every *_e2e_test.cpp by tests/CMakeLists.txt).

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

namespace wallflow::testing {

namespace fs = std::filesystem;

inline std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

inline std::size_t CountLines(const std::string& s) {
  return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n'));
}

struct CliResult {
  int exit_code;
  std::string out, err;
};

/// What became of a run interrupted by RunAndInterrupt.
struct Interrupted {
  bool started = false;   ///< its staging folder appeared within 10 s
  bool exited = false;    ///< it exited normally (not killed by the signal)
  int exit_code = -1;
};

/// A fixture with a fresh scratch folder dir_ per test, removed afterwards.
class CliTest : public ::testing::Test {
 protected:
  using Result = CliResult;

  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("wallflow_e2e_" + std::to_string(::getpid()) + "_" +
                                        info->test_suite_name() + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// Runs `wallflow ARGS` (a shell word list) with no standard input.
  CliResult Run(const std::string& args) const {
    const std::string cmd = std::string("'") + WALLFLOW_EXE + "' " + args + " > '" +
                            (dir_ / "stdout").string() + "' 2> '" + (dir_ / "stderr").string() +
                            "' < /dev/null";
    const int status = std::system(cmd.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, Slurp(dir_ / "stdout"),
            Slurp(dir_ / "stderr")};
  }
  std::string Out(const std::string& name) const { return (dir_ / name).string(); }
  std::string Write(const std::string& name, const std::string& text) const {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }

  /// Expects a failure: non-zero exit, exactly one line on stderr containing every
  /// culprit string, and neither the output folder nor its staging folder left.
  void ExpectFailure(const std::string& args, const std::vector<std::string>& culprits) const {
    const fs::path out = dir_ / "out_bad";
    const CliResult r = Run(args + " --out '" + out.string() + "'");
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_EQ(CountLines(r.err), 1u) << args << "\n" << r.err;
    for (const auto& c : culprits) EXPECT_THAT(r.err, ::testing::HasSubstr(c)) << args;
    EXPECT_FALSE(fs::exists(out)) << args;
    for (const auto& e : fs::directory_iterator(dir_)) {
      EXPECT_EQ(e.path().filename().string().find(".out_bad"), std::string::npos)
          << "staging folder left: " << e.path();
    }
  }

  /// Starts `wallflow ARGS --out dir_/out_name` in a child, waits until its staging
  /// folder (.out_name.partial*) exists, lets it run settle_ms more, sends
  /// `signal` (SIGINT unless given) and waits for it to exit.
  Interrupted RunAndInterrupt(std::vector<std::string> args, const std::string& out_name,
                              int settle_ms, int signal = SIGINT) const {
    args.insert(args.begin(), WALLFLOW_EXE);
    args.push_back("--out");
    args.push_back((dir_ / out_name).string());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    Interrupted result;
    const pid_t pid = ::fork();
    if (pid < 0) return result;
    if (pid == 0) {
      const int devnull = ::open("/dev/null", O_WRONLY);
      ::dup2(devnull, 1);
      ::dup2(devnull, 2);
      ::execv(WALLFLOW_EXE, argv.data());
      ::_exit(127);
    }
    const std::string staging = "." + out_name + ".partial";
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!result.started && std::chrono::steady_clock::now() < deadline) {
      for (const auto& e : fs::directory_iterator(dir_)) {
        if (e.path().filename().string().rfind(staging, 0) == 0) result.started = true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(settle_ms));
    ::kill(pid, signal);
    int status = 0;
    ::waitpid(pid, &status, 0);
    result.exited = WIFEXITED(status);
    result.exit_code = result.exited ? WEXITSTATUS(status) : -1;
    return result;
  }

  fs::path dir_;
};

}  // namespace wallflow::testing
