#include "worlds/whole_file_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <limits>

namespace wallflow::worlds {

std::size_t BytesIOStream::Read(void* buffer, std::size_t size, std::size_t count) {
  // As fread: up to size * count bytes are copied and consumed, a trailing
  // partial element included; the count of whole elements is returned.
  if (size == 0 || count == 0 || position_ >= bytes_.size()) return 0;
  const std::size_t left = bytes_.size() - position_;
  const std::size_t wanted = count > left / size ? left : size * count;
  std::memcpy(buffer, bytes_.data() + position_, wanted);
  position_ += wanted;
  return wanted / size;
}

aiReturn BytesIOStream::Seek(std::size_t offset, aiOrigin origin) {
  std::size_t base = 0;
  switch (origin) {
    case aiOrigin_SET: base = 0; break;
    case aiOrigin_CUR: base = position_; break;
    case aiOrigin_END: base = bytes_.size(); break;
    default: return AI_FAILURE;
  }
  // fseek takes a signed offset; assimp passes it as size_t, so a step back
  // arrives as a huge unsigned value (unsigned negation gives its length).
  if (static_cast<std::ptrdiff_t>(offset) < 0) {
    const std::size_t back = std::size_t{0} - offset;
    if (back > base) return AI_FAILURE;
    position_ = base - back;
  } else {
    if (offset > static_cast<std::size_t>(std::numeric_limits<std::ptrdiff_t>::max()) - base) {
      return AI_FAILURE;
    }
    position_ = base + offset;
  }
  return AI_SUCCESS;
}

namespace {

/// The whole file at `path` if it is a regular file of at most max_bytes and
/// reads without error; false otherwise (the caller falls back).
bool ReadWhole(const char* path, std::size_t max_bytes, std::vector<std::uint8_t>& bytes) {
  const int fd = ::open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  struct stat st {};
  bool ok = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size >= 0 &&
            static_cast<std::uintmax_t>(st.st_size) <= max_bytes;
  if (ok) {
    bytes.resize(static_cast<std::size_t>(st.st_size));
    std::size_t have = 0;
    while (ok && have < bytes.size()) {
      const ssize_t got = ::read(fd, bytes.data() + have, bytes.size() - have);
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) {
        ok = false;  // an error, or the file shrank while we read it
      } else {
        have += static_cast<std::size_t>(got);
      }
    }
  }
  ::close(fd);
  return ok;
}

}  // namespace

Assimp::IOStream* WholeFileIOSystem::Open(const char* path, const char* mode) {
  const bool reading = mode != nullptr && std::strchr(mode, 'r') != nullptr &&
                       std::strpbrk(mode, "wa+") == nullptr;
  std::vector<std::uint8_t> bytes;
  if (path != nullptr && reading && ReadWhole(path, max_bytes_, bytes)) {
    return new BytesIOStream(std::move(bytes));
  }
  return DefaultIOSystem::Open(path, mode);
}

}  // namespace wallflow::worlds
