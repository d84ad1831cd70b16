#pragma once
/// \file
/// An assimp IOSystem that reads each file it opens whole, into memory, once,
/// and serves the importer's reads and seeks from there. assimp's own streams
/// are C FILEs, and some of its readers seek before every few bytes they read
/// (the ASCII PLY reader: 180,000 read and 90,000 lseek system calls for a
/// 3 KB file), each seek dropping the FILE's buffer. Files larger than
/// `max_bytes`, and anything that is not a regular file, are left to assimp's
/// default streams.

#include <assimp/DefaultIOSystem.h>
#include <assimp/IOStream.hpp>

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace wallflow::worlds {

/// A read-only stream over bytes it owns that reads and seeks as assimp's
/// default stream (fread, fseek, ftell) does on the same file opened for
/// reading: a read consumes a trailing partial element too; any position at or
/// past the end may be set (reads there return nothing); a position before
/// the start is refused and leaves the position where it was.
class BytesIOStream : public Assimp::IOStream {
 public:
  explicit BytesIOStream(std::vector<std::uint8_t> bytes) : bytes_(std::move(bytes)) {}

  std::size_t Read(void* buffer, std::size_t size, std::size_t count) override;
  std::size_t Write(const void*, std::size_t, std::size_t) override { return 0; }
  aiReturn Seek(std::size_t offset, aiOrigin origin) override;
  std::size_t Tell() const override { return position_; }
  std::size_t FileSize() const override { return bytes_.size(); }
  void Flush() override {}

 private:
  std::vector<std::uint8_t> bytes_;
  std::size_t position_ = 0;
};

class WholeFileIOSystem : public Assimp::DefaultIOSystem {
 public:
  static constexpr std::size_t kDefaultMaxBytes = std::size_t{256} << 20;
  explicit WholeFileIOSystem(std::size_t max_bytes = kDefaultMaxBytes) : max_bytes_(max_bytes) {}

  /// A BytesIOStream for a regular file of at most max_bytes opened for
  /// reading; otherwise what DefaultIOSystem::Open gives (nullptr if the file
  /// cannot be opened).
  Assimp::IOStream* Open(const char* path, const char* mode = "rb") override;

 private:
  std::size_t max_bytes_;
};

}  // namespace wallflow::worlds
