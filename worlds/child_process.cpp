#include "worlds/child_process.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#ifdef __linux__
#include <sys/prctl.h>
#endif

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <chrono>
#include <csignal>
#include <cstring>
#include <new>
#include <stdexcept>

namespace wallflow::worlds {
namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif

// The child's answer: one tag byte, then the payload.
constexpr char kAnswer = 'O';       // payload: work()'s string
constexpr char kError = 'E';        // payload: the exception's message
constexpr char kOutOfMemory = 'M';  // no payload

void WriteAll(int fd, const char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t k = ::write(fd, p, n);
    if (k < 0) {
      if (errno == EINTR) continue;
      ::_exit(4);
    }
    p += k;
    n -= static_cast<std::size_t>(k);
  }
}

/// This process's address-space size, bytes (/proc/self/statm); 0 if unknown.
std::size_t MappedBytes() {
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (!f) return 0;
  unsigned long pages = 0;
  const bool ok = std::fscanf(f, "%lu", &pages) == 1;
  std::fclose(f);
  const long page = ::sysconf(_SC_PAGESIZE);
  return ok && page > 0 ? pages * static_cast<std::size_t>(page) : 0;
}

[[noreturn]] void ChildMain(const std::function<std::string()>& work, const ChildLimits& limits,
                            int fd, int err_fd) {
  // Ctrl-C reaches the whole process group: the parent sees it and kills us.
  std::signal(SIGINT, SIG_IGN);
  std::signal(SIGHUP, SIG_IGN);
  std::signal(SIGTERM, SIG_DFL);
  // A crash kills the child at once, for the parent to report: not through the
  // handlers the parent installed (a fuzzer's or a sanitizer's would write
  // their report and artifacts from the child, a Python host's trace back).
  for (const int sig : {SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGABRT, SIGTRAP}) std::signal(sig, SIG_DFL);
#ifdef __linux__
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlive a parent killed by SIGKILL
#endif
  // What libraries print (assimp's "ai_assert failure in ..." before it
  // aborts) goes to the parent through err_fd, not to the user's terminal
  // ahead of the parent's one-line error; stdout is discarded.
  ::dup2(err_fd, STDERR_FILENO);
  ::close(err_fd);
  if (const int null = ::open("/dev/null", O_WRONLY); null >= 0) {
    ::dup2(null, STDOUT_FILENO);
    ::close(null);
  }
  if (limits.memory_bytes > 0 && !kAddressSanitizer) {
    // On top of what the parent had mapped when it forked (a Python process or
    // a long run may already hold gigabytes the child never touches).
    const std::size_t limit = MappedBytes() + limits.memory_bytes;
    const rlimit rl{limit, limit};
    ::setrlimit(RLIMIT_AS, &rl);
  }
  char tag = kAnswer;
  std::string payload;
  try {
    payload = work();
  } catch (const std::bad_alloc&) {
    tag = kOutOfMemory;
    payload.clear();
  } catch (const std::exception& e) {
    tag = kError;
    payload = e.what();
  } catch (...) {
    tag = kError;
    payload = "unknown error";
  }
  WriteAll(fd, &tag, 1);
  WriteAll(fd, payload.data(), payload.size());
  ::close(fd);
  ::_exit(0);
}

std::string Gib(std::size_t bytes) {
  return std::to_string(static_cast<double>(bytes) / double(1ull << 30)).substr(0, 4) + " GiB";
}

/// The last non-blank line of what the child printed, for the error message
/// ("" if none): at most 300 bytes, control characters as spaces.
std::string LastLine(const std::string& printed) {
  const std::size_t last = printed.find_last_not_of(" \t\r\n");
  if (last == std::string::npos) return "";
  const std::size_t newline = printed.find_last_of('\n', last);
  const std::size_t first = newline == std::string::npos ? 0 : newline + 1;
  std::string line = printed.substr(first, std::min<std::size_t>(last + 1 - first, 300));
  for (char& c : line) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = ' ';
  }
  return line;
}

std::string Seconds(double s) {
  std::string t = std::to_string(s);
  t.erase(t.find_last_not_of('0') + 1);
  if (!t.empty() && t.back() == '.') t.pop_back();
  return t;
}

/// Waits for the child to end, up to `deadline`; kills it after. Returns its status.
int Reap(pid_t pid, std::chrono::steady_clock::time_point deadline) {
  int status = 0;
  for (;;) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) return status;
    if (r < 0 && errno != EINTR) return 0;
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      return status;
    }
    ::usleep(2000);
  }
}

}  // namespace

std::size_t HalfPhysicalMemory() {
  const long pages = ::sysconf(_SC_PHYS_PAGES);
  const long page = ::sysconf(_SC_PAGESIZE);
  if (pages <= 0 || page <= 0) return 0;
  return static_cast<std::size_t>(pages) * static_cast<std::size_t>(page) / 2;
}

std::string RunInChild(const std::function<std::string()>& work, const ChildLimits& limits,
                       const std::function<bool()>& interrupted, const std::string& who) {
  if (!(limits.timeout_s > 0.0)) {
    throw std::invalid_argument(who + ": child timeout must be positive");
  }
  int fds[2], errs[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    throw std::runtime_error(who + ": cannot create a pipe: " + std::strerror(errno));
  }
  // Non-blocking: the last read after the child ended must not wait on a
  // descendant that inherited the pipe.
  if (::pipe2(errs, O_CLOEXEC | O_NONBLOCK) != 0) {
    const int err = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw std::runtime_error(who + ": cannot create a pipe: " + std::strerror(err));
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    for (const int fd : {fds[0], fds[1], errs[0], errs[1]}) ::close(fd);
    throw std::runtime_error(who + ": cannot start a child process: " + std::strerror(err));
  }
  if (pid == 0) {
    ::close(fds[0]);
    ::close(errs[0]);
    ChildMain(work, limits, fds[1], errs[1]);
  }
  ::close(fds[1]);
  ::close(errs[1]);

  using Clock = std::chrono::steady_clock;
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(limits.timeout_s));
  const auto was_interrupted = [&] { return interrupted && interrupted(); };
  enum class End { kEndOfAnswer, kTimedOut, kInterrupted, kReadFailed } end;
  std::string bytes, printed;
  constexpr std::size_t kKeepPrinted = 1 << 16;  // the tail of what the child printed
  bool err_open = true;
  char buf[1 << 16];
  for (;;) {
    if (was_interrupted()) {
      end = End::kInterrupted;
      break;
    }
    if (Clock::now() > deadline) {
      end = End::kTimedOut;
      break;
    }
    pollfd p[2] = {{fds[0], POLLIN, 0}, {err_open ? errs[0] : -1, POLLIN, 0}};
    const int r = ::poll(p, 2, 50);
    if (r == 0 || (r < 0 && errno == EINTR)) continue;
    if (r > 0 && p[1].revents != 0) {
      const ssize_t k = ::read(errs[0], buf, sizeof buf);
      if (k > 0) {
        printed.append(buf, static_cast<std::size_t>(k));
        if (printed.size() > 2 * kKeepPrinted) printed.erase(0, printed.size() - kKeepPrinted);
      } else if (!(k < 0 && (errno == EINTR || errno == EAGAIN))) {
        err_open = false;  // closed (the child exited) or unreadable
      }
    }
    if (r > 0 && p[0].revents == 0) continue;
    const ssize_t k = r < 0 ? -1 : ::read(fds[0], buf, sizeof buf);
    if (k < 0 && errno == EINTR) continue;
    if (k < 0) {
      end = End::kReadFailed;
      break;
    }
    if (k == 0) {
      end = End::kEndOfAnswer;
      break;
    }
    bytes.append(buf, static_cast<std::size_t>(k));
  }
  ::close(fds[0]);
  if (end != End::kEndOfAnswer) ::kill(pid, SIGKILL);
  const int status = Reap(pid, Clock::now() + std::chrono::seconds(5));
  // The child has ended: the rest of what it printed is in the pipe.
  for (ssize_t k; err_open && (k = ::read(errs[0], buf, sizeof buf)) != 0;) {
    if (k < 0 && errno == EINTR) continue;
    if (k < 0) break;  // EAGAIN: nothing more without waiting
    printed.append(buf, static_cast<std::size_t>(k));
  }
  ::close(errs[0]);
  const std::string said = LastLine(printed);
  const std::string last_words = said.empty() ? "" : " (it said: " + said + ")";

  if (end == End::kInterrupted || (was_interrupted() && !WIFEXITED(status))) {
    throw std::runtime_error("interrupted while loading " + who);
  }
  if (end == End::kTimedOut) {
    throw std::runtime_error(who + ": not read within " + Seconds(limits.timeout_s) +
                             " s, the importer was stopped (a malformed file?)");
  }
  const std::string memory =
      limits.memory_bytes > 0 && !kAddressSanitizer ? " (memory limit " + Gib(limits.memory_bytes) + ")" : "";
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    throw ChildFailure(who + ": the importer crashed (signal " + std::to_string(sig) + ", " +
                           strsignal(sig) + ")" + memory + last_words +
                           "; the file is malformed or the importer cannot read it",
                       said);
  }
  if (end == End::kReadFailed || !WIFEXITED(status) || WEXITSTATUS(status) != 0 || bytes.empty()) {
    throw ChildFailure(who + ": the importer stopped without an answer (exit status " +
                           std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")" +
                           last_words,
                       said);
  }
  switch (bytes[0]) {
    case kAnswer:
      return bytes.substr(1);
    case kOutOfMemory:
      throw std::runtime_error(who + ": out of memory while reading" + memory);
    default:
      throw std::runtime_error(bytes.substr(1));
  }
}

}  // namespace wallflow::worlds
