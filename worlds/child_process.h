#pragma once
/// \file
/// Work that may crash, hang or exhaust memory on hostile input (a third-party
/// importer on a user's file), run in a forked child process so that the
/// caller gets an error instead: the child's bytes come back through a pipe,
/// and its crash, its overrun of a deadline or of a memory limit, or the
/// caller's interruption become std::runtime_error naming `who`.

#include <cstddef>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>

namespace wallflow::worlds {

struct ChildLimits {
  /// Wall-clock deadline for the child, seconds; it is killed when it passes.
  double timeout_s = 120.0;
  /// How far the child may grow its address space beyond the parent's at the
  /// fork (RLIMIT_AS), bytes; 0 for no limit. Not applied under
  /// AddressSanitizer, whose shadow memory needs the address space.
  std::size_t memory_bytes = 0;
};

/// What RunInChild throws when the child itself failed: it crashed or exited
/// without an answer (what() says which). `last_words` is the last line the
/// child printed on stderr ("" if none), quoted in what() too; a sanitizer's
/// report ends with "SUMMARY: ...Sanitizer: ..." (tests/fuzz/fuzz_mesh.cpp).
class ChildFailure : public std::runtime_error {
 public:
  ChildFailure(const std::string& what, std::string last_words)
      : std::runtime_error(what), last_words_(std::move(last_words)) {}
  const std::string& last_words() const { return last_words_; }

 private:
  std::string last_words_;
};

/// Runs `work` in a forked child and returns the string it returned. A
/// std::exception thrown by `work` is rethrown here as std::runtime_error with
/// the same message (std::bad_alloc as "who: out of memory ..."). If the child
/// dies by a signal or exits without an answer (ChildFailure), outlives
/// limits.timeout_s, or `interrupted` (polled every 50 ms, may be empty)
/// returns true, the child is killed and reaped and std::runtime_error names
/// `who` and the cause. What the child prints on stderr is not passed on. The
/// child runs only the calling thread and leaves with _exit (no atexit
/// handlers, no flush of the parent's buffered output).
std::string RunInChild(const std::function<std::string()>& work, const ChildLimits& limits,
                       const std::function<bool()>& interrupted, const std::string& who);

/// Half the physical memory of this machine, bytes: the default memory limit
/// for importers (0 if the system does not say).
std::size_t HalfPhysicalMemory();

}  // namespace wallflow::worlds
