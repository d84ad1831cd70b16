// The MP4/QuickTime + GPMF telemetry reader (apps/io/telemetry.h) against
// files decoded by others: gpmf-parser's reference CSVs of the two GoPro clips
// (data/gopro, from /work/shared/data/gopro), on the originals and on copies
// remuxed by the ffmpeg binary (QuickTime, index first, a cut at a key frame);
// against hand-built MP4 boxes and GPMF entries whose values are known by
// construction; and on corrupt and truncated files.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "apps/io/gpmf.h"
#include "apps/io/mp4_boxes.h"
#include "apps/io/telemetry.h"

namespace wallflow::io {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kData = std::string(WALLFLOW_SOURCE_DIR) + "/data/gopro/";

using Row = std::array<double, 4>;

std::vector<Row> LoadCsv(const std::string& path) {
  std::ifstream f(path);
  EXPECT_TRUE(f.good()) << path;
  std::string line;
  std::getline(f, line);  // header
  std::vector<Row> rows;
  while (std::getline(f, line)) {
    Row r{};
    char comma;
    std::istringstream s(line);
    s >> r[0] >> comma >> r[1] >> comma >> r[2] >> comma >> r[3];
    rows.push_back(r);
  }
  return rows;
}

/// The reference rows the stream's samples match, the first at ref[first]
/// with the stream's times shifted by ref[first][0]: values to 1e-5, times to
/// 5 ms except in the stream's last payload (whose duration is a convention).
void ExpectMatchesReference(const TelemetryStream& s, const std::vector<Row>& ref, std::size_t first,
                            std::size_t last_payload_samples) {
  ASSERT_EQ(s.elements, 3u);
  ASSERT_LE(first + s.size(), ref.size());
  const double t0 = ref[first][0];
  std::size_t bad_values = 0, bad_times = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Row& r = ref[first + i];
    for (std::size_t k = 0; k < 3; ++k) bad_values += std::abs(s.value(i, k) - r[k + 1]) > 1e-5;
    if (i + last_payload_samples < s.size()) bad_times += std::abs(s.t_s[i] + t0 - r[0]) > 0.005;
  }
  EXPECT_EQ(bad_values, 0u) << s.key;
  EXPECT_EQ(bad_times, 0u) << s.key;
}

/// Samples of a stream in the track's last payload (timed by convention).
std::size_t LastPayloadSamples(const TelemetryStream& s, const std::string& file) {
  const Mp4File mp4 = ReadMp4(FileSource(file));
  for (const Mp4Track& t : mp4.tracks) {
    if (t.format != "gpmd") continue;
    const Mp4Sample& last = t.samples.back();
    const double start = static_cast<double>(last.decode_time - t.samples.front().decode_time) / t.timescale;
    return static_cast<std::size_t>(std::count_if(s.t_s.begin(), s.t_s.end(), [&](double x) { return x >= start - 1e-9; }));
  }
  ADD_FAILURE() << file << ": no gpmd track";
  return 0;
}

/// The reference row where the stream's first samples appear (a cut copy).
std::size_t FindStart(const TelemetryStream& s, const std::vector<Row>& ref) {
  for (std::size_t i = 0; i + 8 < ref.size(); ++i) {
    bool same = true;
    for (std::size_t j = 0; j < 8 && same; ++j) {
      for (std::size_t k = 0; k < 3; ++k) same = same && std::abs(ref[i + j][k + 1] - s.value(j, k)) <= 1e-5;
    }
    if (same) return i;
  }
  ADD_FAILURE() << s.key << ": the first samples are nowhere in the reference";
  return 0;
}

TEST(Telemetry, OriginalClipsEqualTheReferenceCsvsSampleForSample) {
  for (const std::string clip : {"karma", "max-heromode"}) {
    const Telemetry t = ReadTelemetry(kData + clip + ".mp4");
    for (const auto& [key, file] : {std::pair{"GYRO", "-gyro.csv"}, std::pair{"ACCL", "-accl.csv"}}) {
      const TelemetryStream* s = t.Find(key);
      ASSERT_NE(s, nullptr) << clip << " " << key;
      const std::vector<Row> ref = LoadCsv(kData + clip + file);
      EXPECT_EQ(s->size(), ref.size()) << clip << " " << key;
      // The reference times the last payload by its stts duration too: all rows agree.
      ExpectMatchesReference(*s, ref, 0, 0);
    }
  }
}

TEST(Telemetry, StreamPropertiesOfTheTwoCameras) {
  const Telemetry karma = ReadTelemetry(kData + "karma.mp4");
  EXPECT_EQ(karma.device, "Camera");
  EXPECT_EQ(karma.payloads, 13u);
  const TelemetryStream* g = karma.Find("GYRO");
  ASSERT_NE(g, nullptr);
  EXPECT_EQ(g->name, "Gyroscope (z,x,y)");
  EXPECT_EQ(g->units, "rad/s");
  EXPECT_EQ(g->size(), 4795u);
  // README.txt: ~369 Hz over the clip's 13 payloads; 392 per 1.001 s payload inside.
  EXPECT_NEAR(g->rate_hz, 397.0, 1.0);
  EXPECT_EQ(CameraAxesOf(*g), "z,y,-x");  // z up; x_G left = y_C; y_G back = -x_C.
  EXPECT_EQ(karma.Find("CORI"), nullptr);
  EXPECT_EQ(karma.Find("ACCL")->units, "m/s\u00b2");

  const Telemetry max = ReadTelemetry(kData + "max-heromode.mp4");
  EXPECT_EQ(max.device, "GoPro Max");
  const TelemetryStream* mg = max.Find("GYRO");
  ASSERT_NE(mg, nullptr);
  EXPECT_EQ(mg->orin, "XzY");
  EXPECT_EQ(CameraAxesOf(*mg), "y,-z,-x");
  const TelemetryStream* cori = max.Find("CORI");
  ASSERT_NE(cori, nullptr);
  EXPECT_EQ(cori->elements, 4u);
  EXPECT_EQ(cori->size(), 316u);  // README.txt: 316 per-frame quaternions.
  for (std::size_t i = 0; i < cori->size(); ++i) {
    double n2 = 0;
    for (std::size_t k = 0; k < 4; ++k) n2 += cori->value(i, k) * cori->value(i, k);
    ASSERT_NEAR(std::sqrt(n2), 1.0, 2e-3) << i;  // Unit quaternions after SCAL 32767.
  }
  ASSERT_NE(max.Find("IORI"), nullptr);
  ASSERT_NE(max.Find("GRAV"), nullptr);
  // Gravity: the accelerometer's mean, mapped into C by ORIN, points up (z_C).
  const TelemetryStream* a = max.Find("ACCL");
  const vision::GyroAxisMap m = vision::GyroAxisMap::Parse(*CameraAxesOf(*a));
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < a->size(); ++i) mean += Eigen::Vector3d(a->value(i, 0), a->value(i, 1), a->value(i, 2));
  const Eigen::Vector3d up_C = m.M_C_raw * mean / static_cast<double>(a->size());
  EXPECT_GT(up_C.z(), 9.0);
}

/// Copies of the clips remuxed by the ffmpeg binary into a scratch folder.
class Remuxed : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("wallflow_remux_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    ASSERT_EQ(std::system("ffmpeg -version > /dev/null 2>&1"), 0) << "the ffmpeg binary is needed";
  }
  void TearDown() override { fs::remove_all(dir_); }
  /// ffmpeg -i CLIP ARGS OUT, video and GPMF tracks stream-copied.
  std::string Remux(const std::string& clip, const std::string& pre, const std::string& args,
                    const std::string& name) {
    const std::string out = (dir_ / name).string();
    const std::string cmd = "ffmpeg -v error -y " + pre + " -i '" + kData + clip + ".mp4' -map 0:v -map 0:d -c copy " +
                            args + " '" + out + "' > /dev/null 2>&1";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    return out;
  }
  fs::path dir_;
};


TEST_F(Remuxed, QuickTimeIndexFirstAndCutCopiesMatchTheReference) {
  struct Case {
    const char* name;
    const char* pre;
    const char* args;
    bool cut;
  };
  const Case cases[] = {{"mov", "", "-f mov", false},
                        {"faststart", "", "-f mov -movflags +faststart", false},
                        {"cut", "-ss 4", "-f mov", true}};
  for (const std::string clip : {"karma", "max-heromode"}) {
    for (const Case& c : cases) {
      SCOPED_TRACE(clip + " " + c.name);
      const std::string path = Remux(clip, c.pre, c.args, clip + "-" + c.name + ".mov");
      const Mp4File mp4 = ReadMp4(FileSource(path));
      const Mp4Track* gpmd = nullptr;
      for (const Mp4Track& t : mp4.tracks) gpmd = t.format == "gpmd" ? &t : gpmd;
      ASSERT_NE(gpmd, nullptr);
      // The copies are what they claim: the index before the media with faststart, after it otherwise.
      EXPECT_EQ(mp4.moov_offset < gpmd->samples.front().offset, std::string(c.name) == "faststart");
      const Telemetry t = ReadTelemetry(path);
      for (const auto& [key, file] : {std::pair{"GYRO", "-gyro.csv"}, std::pair{"ACCL", "-accl.csv"}}) {
        const TelemetryStream* s = t.Find(key);
        ASSERT_NE(s, nullptr) << key;
        const std::vector<Row> ref = LoadCsv(kData + clip + file);
        const std::size_t first = c.cut ? FindStart(*s, ref) : 0;
        if (c.cut) {
          EXPECT_GT(first, 0u);
          EXPECT_LT(s->size(), ref.size());
          // The cut's edit list presents its first payload (original time ref[first][0])
          // so that movie time 0 is the cut point, 4 s into the original.
          EXPECT_NEAR(ref[first][0] - t.presentation_start_s, 4.0, 1.0 / 29.97) << key;
        } else {
          EXPECT_EQ(s->size(), ref.size()) << key;
        }
        ExpectMatchesReference(*s, ref, first, LastPayloadSamples(*s, path));
      }
    }
  }
}

TEST_F(Remuxed, AClipWithoutTelemetrySaysToPassGyro) {
  const std::string out = (dir_ / "video_only.mp4").string();
  ASSERT_EQ(std::system(("ffmpeg -v error -y -i '" + kData + "karma.mp4' -map 0:v -c copy '" + out +
                         "' > /dev/null 2>&1").c_str()), 0);
  try {
    ReadTelemetry(out);
    FAIL() << "no error";
  } catch (const NoTelemetryError& e) {
    EXPECT_THAT(e.what(), HasSubstr(out));
    EXPECT_THAT(e.what(), HasSubstr("pass --gyro FILE"));
  }
}

// ---- Hand-built files: the values are known by construction. ----

struct Bytes {
  std::vector<std::uint8_t> b;
  Bytes& U8(std::uint8_t v) { b.push_back(v); return *this; }
  Bytes& U16(std::uint16_t v) { return U8(static_cast<std::uint8_t>(v >> 8)).U8(static_cast<std::uint8_t>(v)); }
  Bytes& U32(std::uint32_t v) { return U16(static_cast<std::uint16_t>(v >> 16)).U16(static_cast<std::uint16_t>(v)); }
  Bytes& U64(std::uint64_t v) { return U32(static_cast<std::uint32_t>(v >> 32)).U32(static_cast<std::uint32_t>(v)); }
  Bytes& Code(const char* c) { for (int i = 0; i < 4; ++i) U8(static_cast<std::uint8_t>(c[i])); return *this; }
  Bytes& Add(const Bytes& o) { b.insert(b.end(), o.b.begin(), o.b.end()); return *this; }
};

Bytes Box(const char* type, const Bytes& body) {
  Bytes out;
  out.U32(static_cast<std::uint32_t>(8 + body.b.size())).Code(type).Add(body);
  return out;
}

Bytes FullBox(const char* type, std::uint8_t version, const Bytes& body) {
  Bytes v;
  v.U8(version).U8(0).U16(0).Add(body);
  return Box(type, v);
}

/// A GPMF entry: key, type, structure size, repeat, data padded to 4 bytes.
Bytes Klv(const char* key, char type, std::uint8_t size, std::uint16_t repeat, const Bytes& data) {
  Bytes out;
  out.Code(key).U8(static_cast<std::uint8_t>(type)).U8(size).U16(repeat).Add(data);
  while (out.b.size() % 4) out.U8(0);
  return out;
}

Bytes Text(const std::string& s) {
  Bytes b;
  for (char c : s) b.U8(static_cast<std::uint8_t>(c));
  return b;
}

/// Payload j: a device "Test cam" with a GYRO stream of n samples, stored
/// (v, -v, 2v) with v = 100 j + i, SCAL 100.
Bytes GyroPayload(int j, int n) {
  Bytes samples;
  for (int i = 0; i < n; ++i) {
    const int v = 100 * j + i;
    samples.U16(static_cast<std::uint16_t>(v)).U16(static_cast<std::uint16_t>(-v)).U16(static_cast<std::uint16_t>(2 * v));
  }
  Bytes strm;
  strm.Add(Klv("STNM", 'c', 1, 17, Text("Gyroscope (z,x,y)")))
      .Add(Klv("SIUN", 'c', 5, 1, Text("rad/s")))
      .Add(Klv("SCAL", 's', 2, 1, Bytes().U16(100)))
      .Add(Klv("GYRO", 's', 6, static_cast<std::uint16_t>(n), samples));
  Bytes devc;
  devc.Add(Klv("DVNM", 'c', 1, 8, Text("Test cam"))).Add(Klv("STRM", 0, 1, static_cast<std::uint16_t>(strm.b.size()), strm));
  return Klv("DEVC", 0, 1, static_cast<std::uint16_t>(devc.b.size()), devc);
}

constexpr int kSamples[] = {4, 5, 4, 6};
constexpr std::uint32_t kDurations[] = {1000, 1000, 1000, 500};  // ms

/// A GPMF track of four payloads. moov_first: moov before mdat, two chunks of
/// two payloads each addressed by co64, and an edit list with a 0.5 s empty
/// edit; else mdat first, one chunk of four by stco, no edit list.
std::vector<std::uint8_t> SyntheticMp4(bool moov_first) {
  std::vector<Bytes> payloads;
  for (int j = 0; j < 4; ++j) payloads.push_back(GyroPayload(j, kSamples[j]));
  auto moov_for = [&](std::uint64_t mdat_body) {
    Bytes stts, stsz, stsc, chunks;
    stts.U32(4);
    for (std::uint32_t d : kDurations) stts.U32(1).U32(d);
    stsz.U32(0).U32(4);
    for (const Bytes& p : payloads) stsz.U32(static_cast<std::uint32_t>(p.b.size()));
    if (moov_first) {
      stsc.U32(1).U32(1).U32(2).U32(1);
      chunks.U32(2).U64(mdat_body).U64(mdat_body + payloads[0].b.size() + payloads[1].b.size());
    } else {
      stsc.U32(1).U32(1).U32(4).U32(1);
      chunks.U32(1).U32(static_cast<std::uint32_t>(mdat_body));
    }
    Bytes stsd;
    stsd.U32(1).Add(Box("gpmd", Bytes().U32(0).U16(0).U16(1)));
    Bytes stbl;
    stbl.Add(FullBox("stsd", 0, stsd)).Add(FullBox("stts", 0, stts)).Add(FullBox("stsc", 0, stsc))
        .Add(FullBox("stsz", 0, stsz)).Add(FullBox(moov_first ? "co64" : "stco", 0, chunks));
    Bytes mdia;
    mdia.Add(FullBox("mdhd", 0, Bytes().U32(0).U32(0).U32(1000).U32(3500).U32(0)))
        .Add(FullBox("hdlr", 0, Bytes().Code("mhlr").Code("meta").U32(0).U32(0).U32(0).U8(0)))
        .Add(Box("minf", Box("stbl", stbl)));
    Bytes trak;
    trak.Add(FullBox("tkhd", 0, Bytes().U32(0).U32(0).U32(7).U32(0).U32(3500)));
    if (moov_first) {
      Bytes elst;
      elst.U32(2).U32(500).U32(0xFFFFFFFFu).U32(0x10000).U32(3500).U32(0).U32(0x10000);
      trak.Add(Box("edts", FullBox("elst", 0, elst)));
    }
    trak.Add(Box("mdia", mdia));
    Bytes moov;
    moov.Add(FullBox("mvhd", 0, Bytes().U32(0).U32(0).U32(1000).U32(3500))).Add(Box("trak", trak));
    return Box("moov", moov);
  };
  Bytes mdat_body;
  for (const Bytes& p : payloads) mdat_body.Add(p);
  const Bytes mdat = Box("mdat", mdat_body);
  const Bytes ftyp = Box("ftyp", Bytes().Code("qt  ").U32(0));
  Bytes file;
  if (moov_first) {
    const std::size_t moov_size = moov_for(0).b.size();
    file.Add(ftyp).Add(moov_for(ftyp.b.size() + moov_size + 8)).Add(mdat);
  } else {
    file.Add(ftyp).Add(mdat).Add(moov_for(ftyp.b.size() + 8));
  }
  return file.b;
}

TEST(Telemetry, HandBuiltTracksSeveralPayloadsPerChunkCo64AndEditList) {
  for (const bool moov_first : {true, false}) {
    SCOPED_TRACE(moov_first ? "moov first, co64, 2 per chunk, elst" : "mdat first, stco, 4 per chunk");
    const std::vector<std::uint8_t> bytes = SyntheticMp4(moov_first);
    const Telemetry t = ReadTelemetry(MemorySource(bytes, "synthetic.mov"));
    EXPECT_EQ(t.device, "Test cam");
    EXPECT_EQ(t.payloads, 4u);
    EXPECT_DOUBLE_EQ(t.duration_s, 3.5);
    EXPECT_DOUBLE_EQ(t.presentation_start_s, moov_first ? 0.5 : 0.0);
    const TelemetryStream* g = t.Find("GYRO");
    ASSERT_NE(g, nullptr);
    EXPECT_EQ(g->size(), 19u);
    EXPECT_EQ(CameraAxesOf(*g), "z,y,-x");
    std::size_t k = 0;
    double start = 0;
    for (int j = 0; j < 4; ++j) {
      for (int i = 0; i < kSamples[j]; ++i, ++k) {
        const double v = (100 * j + i) / 100.0;
        EXPECT_DOUBLE_EQ(g->t_s[k], start + i * (kDurations[j] / 1000.0) / kSamples[j]) << k;
        EXPECT_DOUBLE_EQ(g->value(k, 0), v) << k;
        EXPECT_DOUBLE_EQ(g->value(k, 1), -v) << k;
        EXPECT_DOUBLE_EQ(g->value(k, 2), 2 * v) << k;
      }
      start += kDurations[j] / 1000.0;
    }
    // 14 samples over the first three payloads' 3 s.
    EXPECT_DOUBLE_EQ(g->rate_hz, 13.0 / 3.0);
  }
}

TEST(Gpmf, EveryTypeDecodesAsTheReadmeDefines) {
  const float f = 1.5f;
  const double d = -2.25;
  Bytes strm;
  strm.Add(Klv("TB_b", 'b', 1, 2, Bytes().U8(0xFB).U8(7)))                       // -5, 7
      .Add(Klv("TB_B", 'B', 1, 1, Bytes().U8(250)))
      .Add(Klv("TB_s", 's', 2, 1, Bytes().U16(static_cast<std::uint16_t>(-1234))))
      .Add(Klv("TB_S", 'S', 2, 1, Bytes().U16(60000)))
      .Add(Klv("TB_l", 'l', 4, 1, Bytes().U32(static_cast<std::uint32_t>(-100000))))
      .Add(Klv("TB_L", 'L', 4, 1, Bytes().U32(4000000000u)))
      .Add(Klv("TB_f", 'f', 4, 1, Bytes().U32(std::bit_cast<std::uint32_t>(f))))
      .Add(Klv("TB_d", 'd', 8, 1, Bytes().U64(std::bit_cast<std::uint64_t>(d))))
      .Add(Klv("TB_j", 'j', 8, 1, Bytes().U64(static_cast<std::uint64_t>(-7))))
      .Add(Klv("TB_J", 'J', 8, 1, Bytes().U64((1ull << 40) + 3)))
      .Add(Klv("TB_q", 'q', 4, 1, Bytes().U32(0xFFFF8000u)))            // -0.5 in Q15.16
      .Add(Klv("TB_Q", 'Q', 8, 1, Bytes().U64(0x0000000140000000ull)))  // 1.25 in Q31.32
      .Add(Klv("TB_c", 'c', 1, 3, Text("ab ")))
      .Add(Klv("TYPE", 'c', 1, 6, Text("sf[2]B")))
      .Add(Klv("TB_?", '?', 11, 2,
               Bytes().U16(3).U32(std::bit_cast<std::uint32_t>(f)).U32(std::bit_cast<std::uint32_t>(-f)).U8(9)
                   .U16(static_cast<std::uint16_t>(-4)).U32(0).U32(0).U8(255)));
  const Bytes payload = Klv("STRM", 0, 4, static_cast<std::uint16_t>(strm.b.size() / 4), strm);
  const std::vector<GpmfEntry> top = ParseGpmf(payload.b, 1000, "x");
  ASSERT_EQ(top.size(), 1u);
  EXPECT_EQ(top[0].offset, 1000u);
  const auto& e = top[0].children;
  ASSERT_EQ(e.size(), 15u);
  // 32-bit alignment: each entry starts where the previous one's padded data ends.
  EXPECT_EQ(e[0].offset, 1008u);
  EXPECT_EQ(e[1].offset, 1008u + 12);
  const std::vector<std::vector<double>> want = {
      {-5, 7}, {250}, {-1234}, {60000}, {-100000}, {4e9}, {1.5}, {-2.25}, {-7}, {1099511627779.0}, {-0.5}, {1.25},
      {97, 98, 32}};
  for (std::size_t i = 0; i < want.size(); ++i) {
    std::size_t per = 0;
    EXPECT_EQ(GpmfNumbers(e[i], "x", &per), want[i]) << e[i].key;
  }
  EXPECT_EQ(GpmfString(e[12]), "ab");
  std::size_t per = 0;
  EXPECT_EQ(GpmfNumbers(e[14], "x", &per, GpmfString(e[13])),
            (std::vector<double>{3, 1.5, -1.5, 9, -4, 0, 0, 255}));
  EXPECT_EQ(per, 4u);
  EXPECT_THROW(GpmfNumbers(e[14], "x", &per, "sfB"), GpmfError);  // 7 bytes, not 11.
  EXPECT_THROW(GpmfNumbers(e[14], "x", &per), GpmfError);         // '?' without TYPE.
}

// ---- Corrupt and truncated files: one line naming the byte and the box or key. ----

std::vector<std::uint8_t> ReadAll(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

std::string ErrorOf(const std::vector<std::uint8_t>& bytes) {
  try {
    ReadTelemetry(MemorySource(bytes, "clip.mp4"));
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    return m;
  }
  ADD_FAILURE() << "no error";
  return "";
}

TEST(Telemetry, TruncatedFilesNameTheByteAndTheBox) {
  const std::vector<std::uint8_t> karma = ReadAll(kData + "karma.mp4");
  const Mp4File mp4 = ReadMp4(MemorySource(karma));
  ASSERT_EQ(mp4.moov_offset, 4115984u);  // After mdat (offset 20): the index last.
  // Cut inside mdat: the mdat box at byte 20 overruns the file.
  std::vector<std::uint8_t> cut(karma.begin(), karma.begin() + 2000000);
  EXPECT_THAT(ErrorOf(cut), HasSubstr("clip.mp4: byte 20: box 'mdat': size 4115964 runs past the end"));
  // Cut inside moov.
  cut.assign(karma.begin(), karma.begin() + 4116200);
  EXPECT_THAT(ErrorOf(cut), HasSubstr("byte 4115984: box 'moov'"));
  // Only the first box.
  cut.assign(karma.begin(), karma.begin() + 20);
  EXPECT_THAT(ErrorOf(cut), HasSubstr("byte 20: no 'moov' box"));
  // Garbage.
  const std::vector<std::uint8_t> text = Text("t_s,c0,c1,c2\n0,1,2,3\n").b;
  EXPECT_THAT(ErrorOf(text), HasSubstr("clip.mp4: byte 0: box"));
  // The index first and the media cut short: the sample table points past the end.
  std::vector<std::uint8_t> synth = SyntheticMp4(true);
  synth.resize(synth.size() - 40);
  EXPECT_THAT(ErrorOf(synth), HasSubstr("box 'stbl': sample 4 (byte 781, 132 bytes) runs past the end of the file"));
}

TEST(Telemetry, CorruptEntriesNameTheByteAndTheKey) {
  std::vector<std::uint8_t> max = ReadAll(kData + "max-heromode.mp4");
  const Mp4File mp4 = ReadMp4(MemorySource(max));
  std::uint64_t payload = 0;
  for (const Mp4Track& t : mp4.tracks) payload = t.format == "gpmd" ? t.samples.front().offset : payload;
  ASSERT_GT(payload, 0u);
  // The first GYRO entry of the first payload claims 65535 samples.
  const std::string key = "GYRO";
  const auto it = std::search(max.begin() + static_cast<std::ptrdiff_t>(payload), max.end(), key.begin(), key.end());
  ASSERT_NE(it, max.end());
  const auto at = static_cast<std::size_t>(it - max.begin());
  max[at + 6] = 0xFF;
  max[at + 7] = 0xFF;
  EXPECT_THAT(ErrorOf(max), HasSubstr("clip.mp4: byte " + std::to_string(at) + ": key 'GYRO': 6 x 65535 bytes run past"));
  // An stsz that announces more samples than its box holds.
  std::vector<std::uint8_t> synth = SyntheticMp4(false);
  const std::string stsz = "stsz";
  const auto s = std::search(synth.begin(), synth.end(), stsz.begin(), stsz.end());
  ASSERT_NE(s, synth.end());
  synth[static_cast<std::size_t>(s - synth.begin()) + 4 + 4 + 4 + 3] = 200;  // sample_count 4 -> 200
  EXPECT_THAT(ErrorOf(synth), HasSubstr("box 'stsz': 200 sample size entries (4 bytes each) announced, 16 bytes left"));
  // Nesting deeper than kMaxGpmfDepth.
  Bytes deep = Klv("DVNM", 'c', 1, 1, Text("x"));
  for (int i = 0; i <= kMaxGpmfDepth; ++i) deep = Klv("DEVC", 0, 4, static_cast<std::uint16_t>(deep.b.size() / 4), deep);
  EXPECT_THROW(ParseGpmf(deep.b, 0, "x"), GpmfError);
}

}  // namespace
}  // namespace wallflow::io
