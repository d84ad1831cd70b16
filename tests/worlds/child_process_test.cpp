// Work run in a child process: its answer comes back whole, and its crash,
// hang, exception or the caller's interruption become errors in the parent,
// which goes on running.

#include "worlds/child_process.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <thread>

namespace wallflow::worlds {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string Fails(const std::function<std::string()>& work, ChildLimits limits = {},
                  const std::function<bool()>& interrupted = nullptr) {
  try {
    RunInChild(work, limits, interrupted, "some/file.ply");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error";
  return "";
}

TEST(RunInChild, ReturnsTheChildsBytesWhole) {
  // 3 MB with every byte value: larger than a pipe's buffer, so parent and
  // child must stream.
  std::string expected(3 << 20, '\0');
  for (std::size_t i = 0; i < expected.size(); ++i) expected[i] = static_cast<char>(i * 131 % 251);
  EXPECT_EQ(RunInChild([&] { return expected; }, {}, nullptr, "x"), expected);
  EXPECT_EQ(RunInChild([] { return std::string(); }, {}, nullptr, "x"), "");
}

TEST(RunInChild, WorkDoneInTheChildLeavesTheParentsMemoryAlone) {
  int counter = 1;
  RunInChild([&] { counter = 2; return std::string(); }, {}, nullptr, "x");
  EXPECT_EQ(counter, 1);
}

TEST(RunInChild, AnExceptionInTheChildIsRethrownWithItsMessage) {
  EXPECT_EQ(Fails([]() -> std::string { throw std::runtime_error("some/file.ply: line 3: bad"); }),
            "some/file.ply: line 3: bad");
}

TEST(RunInChild, ACrashInTheChildIsAnErrorNamingTheFileAndTheSignal) {
  const std::string what = Fails([]() -> std::string {
    std::raise(SIGSEGV);
    return "unreachable";
  });
  EXPECT_THAT(what, AllOf(HasSubstr("some/file.ply"), HasSubstr("crashed"),
                          HasSubstr("signal " + std::to_string(SIGSEGV))));
}

// The parent's crash handler (a fuzzer's, a sanitizer's, a Python host's) does
// not run in the child: it would report from there, or, as this one, exit as if
// nothing had crashed.
TEST(RunInChild, TheParentsCrashHandlersDoNotRunInTheChild) {
  struct sigaction mine {}, before {};
  mine.sa_handler = [](int) { ::_exit(42); };
  sigemptyset(&mine.sa_mask);
  ASSERT_EQ(::sigaction(SIGBUS, &mine, &before), 0);
  const std::string what = Fails([]() -> std::string {
    std::raise(SIGBUS);
    return "unreachable";
  });
  ::sigaction(SIGBUS, &before, nullptr);
  EXPECT_THAT(what, AllOf(HasSubstr("crashed"), HasSubstr("signal " + std::to_string(SIGBUS))));
}

// What the child prints (assimp's "ai_assert failure in ..." before its
// abort) never reaches the terminal ahead of the parent's one line; the last
// line of it is quoted in the error when the child crashed.
TEST(RunInChild, WhatTheChildPrintsIsQuotedInTheErrorNotPrinted) {
  ::testing::internal::CaptureStderr();
  const std::string answer = RunInChild(
      [] {
        std::fprintf(stderr, "a library's chatter\n");
        std::fflush(stderr);
        return std::string("ok");
      },
      {}, nullptr, "x");
  const std::string what = Fails([]() -> std::string {
    std::fprintf(stderr, "first line\nai_assert failure in Triangulate.cpp(238): numOut\n\n");
    std::fflush(stderr);
    std::abort();
  });
  const std::string printed = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(answer, "ok");
  EXPECT_EQ(printed, "");
  EXPECT_THAT(what, AllOf(HasSubstr("crashed (signal " + std::to_string(SIGABRT)),
                          HasSubstr("(it said: ai_assert failure in Triangulate.cpp(238): numOut)")));
  EXPECT_EQ(what.find("first line"), std::string::npos) << what;
  // The same words, apart from the message, for a caller that looks for them.
  try {
    RunInChild([]() -> std::string {
      std::fprintf(stderr, "SUMMARY: UndefinedBehaviorSanitizer: undefined-behavior x.cpp:1:2\n");
      std::fflush(stderr);
      ::_exit(1);
    }, {}, nullptr, "x");
    ADD_FAILURE() << "no error";
  } catch (const ChildFailure& e) {
    EXPECT_EQ(e.last_words(), "SUMMARY: UndefinedBehaviorSanitizer: undefined-behavior x.cpp:1:2");
    EXPECT_THAT(e.what(), HasSubstr("without an answer (exit status 1)"));
  }
  // An error of the work's own is not a ChildFailure, whatever it says.
  EXPECT_THROW(
      {
        try {
          RunInChild([]() -> std::string { throw std::runtime_error("SUMMARY: AddressSanitizer"); },
                     {}, nullptr, "x");
        } catch (const ChildFailure&) {
          ADD_FAILURE() << "a ChildFailure";
        }
      },
      std::runtime_error);
}

TEST(RunInChild, AChildThatExitsWithoutAnAnswerIsAnError) {
  EXPECT_THAT(Fails([]() -> std::string { ::_exit(7); }),
              AllOf(HasSubstr("some/file.ply"), HasSubstr("without an answer"), HasSubstr("7")));
}

TEST(RunInChild, AChildThatSpinsIsKilledAtItsDeadline) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string what = Fails(
      []() -> std::string {
        for (volatile bool forever = true; forever;) {
        }
        return "";
      },
      ChildLimits{.timeout_s = 0.3});
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_THAT(what, AllOf(HasSubstr("some/file.ply"), HasSubstr("not read within 0.3 s")));
  EXPECT_GE(waited, 0.3);
  EXPECT_LT(waited, 10.0);  // a generous bound: the deadline, not the spin, ends it
}

TEST(RunInChild, InterruptionKillsTheChildAndSaysSo) {
  std::atomic<int> polls{0};
  const std::string what = Fails(
      []() -> std::string {
        ::sleep(60);
        return "";
      },
      {}, [&] { return ++polls > 3; });
  EXPECT_EQ(what, "interrupted while loading some/file.ply");
}

TEST(RunInChild, AnAllocationBeyondTheMemoryLimitIsAnOutOfMemoryError) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "the memory limit is not applied under AddressSanitizer";
#endif
  const std::string what = Fails(
      []() -> std::string {
        std::string big(std::size_t{4} << 30, 'x');  // 4 GiB against a 1 GiB limit
        return big.substr(0, 1);
      },
      ChildLimits{.memory_bytes = std::size_t{1} << 30});
  EXPECT_THAT(what, AllOf(HasSubstr("some/file.ply"), HasSubstr("out of memory"),
                          HasSubstr("memory limit 1.00 GiB")));
}

TEST(RunInChild, NonPositiveTimeoutIsRefused) {
  EXPECT_THROW(RunInChild([] { return std::string(); }, ChildLimits{.timeout_s = 0}, nullptr, "x"),
               std::invalid_argument);
}

}  // namespace
}  // namespace wallflow::worlds
