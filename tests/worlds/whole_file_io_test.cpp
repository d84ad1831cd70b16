// The in-memory assimp stream against assimp's default one (C FILE) on the
// same file: the same answers, positions and bytes for any sequence of reads
// and seeks, and the fall-backs of WholeFileIOSystem.
#include "worlds/whole_file_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace wallflow::worlds {
namespace {

namespace fs = std::filesystem;

fs::path WriteBytes(const std::string& name, const std::string& bytes) {
  const fs::path p = fs::temp_directory_path() /
                     ("wallflow_whole_file_io_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream(p, std::ios::binary) << bytes;
  return p;
}

std::string RandomBytes(std::size_t n, std::mt19937& rng) {
  std::string s(n, '\0');
  for (char& c : s) c = static_cast<char>(rng() & 0xFF);
  return s;
}

TEST(WholeFileIO, ReadsAndSeeksAsTheDefaultStreamDoes) {
  std::mt19937 rng(7);
  const std::string bytes = RandomBytes(1000, rng);
  const fs::path path = WriteBytes("diff.bin", bytes);
  Assimp::DefaultIOSystem default_io;
  WholeFileIOSystem ours;
  std::unique_ptr<Assimp::IOStream> a(default_io.Open(path.c_str(), "rb"));
  std::unique_ptr<Assimp::IOStream> b(ours.Open(path.c_str(), "rb"));
  ASSERT_TRUE(a && b);
  ASSERT_NE(dynamic_cast<BytesIOStream*>(b.get()), nullptr);
  EXPECT_EQ(a->FileSize(), b->FileSize());
  // Offsets as assimp passes them: size_t, a step back wrapping to a huge value.
  std::uniform_int_distribution<int> op(0, 3), origin(0, 2), step(-1200, 1200), size(1, 9),
      count(0, 40);
  for (int i = 0; i < 20000; ++i) {
    SCOPED_TRACE("operation " + std::to_string(i));
    if (op(rng) == 0) {
      const auto o = static_cast<aiOrigin>(origin(rng));
      const auto off = static_cast<std::size_t>(static_cast<std::ptrdiff_t>(step(rng)));
      ASSERT_EQ(a->Seek(off, o), b->Seek(off, o)) << "seek " << o << " by "
                                                  << static_cast<std::ptrdiff_t>(off);
    } else {
      const std::size_t s = size(rng), n = count(rng);
      std::vector<std::uint8_t> got_a(s * n + 1, 0xAB), got_b(s * n + 1, 0xAB);
      ASSERT_EQ(a->Read(got_a.data(), s, n), b->Read(got_b.data(), s, n)) << s << " x " << n;
      ASSERT_EQ(got_a, got_b);
    }
    ASSERT_EQ(a->Tell(), b->Tell());
  }
  fs::remove(path);
}

TEST(WholeFileIO, RefusesASeekBeforeTheStartAndKeepsItsPlace) {
  BytesIOStream s(std::vector<std::uint8_t>{1, 2, 3, 4, 5});
  ASSERT_EQ(s.Seek(3, aiOrigin_SET), AI_SUCCESS);
  EXPECT_EQ(s.Seek(static_cast<std::size_t>(-4), aiOrigin_CUR), AI_FAILURE);
  EXPECT_EQ(s.Seek(static_cast<std::size_t>(-6), aiOrigin_END), AI_FAILURE);
  EXPECT_EQ(s.Seek(static_cast<std::size_t>(-1), aiOrigin_SET), AI_FAILURE);
  EXPECT_EQ(s.Tell(), 3u);
  std::uint8_t got[2] = {0, 0};
  EXPECT_EQ(s.Read(got, 1, 2), 2u);
  EXPECT_EQ(got[0], 4);
  EXPECT_EQ(got[1], 5);
  EXPECT_EQ(s.Seek(100, aiOrigin_SET), AI_SUCCESS);  // past the end, as fseek
  EXPECT_EQ(s.Read(got, 1, 1), 0u);
  // Elements of no size: nothing read (assimp's default stream asserts instead).
  ASSERT_EQ(s.Seek(0, aiOrigin_SET), AI_SUCCESS);
  EXPECT_EQ(s.Read(got, 0, 2), 0u);
  EXPECT_EQ(s.Tell(), 0u);
}

TEST(WholeFileIO, LeavesLargeFilesMissingFilesAndWritesToTheDefaultStreams) {
  std::mt19937 rng(3);
  const std::string bytes = RandomBytes(64, rng);
  const fs::path path = WriteBytes("large.bin", bytes);
  WholeFileIOSystem small_limit(63);
  std::unique_ptr<Assimp::IOStream> big(small_limit.Open(path.c_str(), "rb"));
  ASSERT_TRUE(big);
  EXPECT_EQ(dynamic_cast<BytesIOStream*>(big.get()), nullptr);
  std::string got(64, '\0');
  EXPECT_EQ(big->Read(got.data(), 1, 64), 64u);
  EXPECT_EQ(got, bytes);

  WholeFileIOSystem io;
  EXPECT_EQ(io.Open((path.string() + ".missing").c_str(), "rb"), nullptr);
  std::unique_ptr<Assimp::IOStream> dir(io.Open(fs::temp_directory_path().c_str(), "rb"));
  EXPECT_EQ(dynamic_cast<BytesIOStream*>(dir.get()), nullptr);
  std::unique_ptr<Assimp::IOStream> out(io.Open(path.c_str(), "wb"));
  ASSERT_TRUE(out);
  EXPECT_EQ(dynamic_cast<BytesIOStream*>(out.get()), nullptr);
  EXPECT_EQ(out->Write("x", 1, 1), 1u);
  out.reset();
  EXPECT_EQ(fs::file_size(path), 1u);
  fs::remove(path);
}

}  // namespace
}  // namespace wallflow::worlds
