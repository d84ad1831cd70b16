// `wallflow telemetry` through the binary: the CSVs it writes for the MAX clip
// are gpmf-parser's reference CSVs (data/gopro, layout and values), plus
// cori.csv and telemetry.json; bad inputs exit non-zero with one line naming
// the file and the byte, and leave no output folder.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_harness.h"

namespace wallflow::testing {
namespace {

using ::testing::HasSubstr;

const std::string kData = std::string(WALLFLOW_SOURCE_DIR) + "/data/gopro/";

/// Rows of a CSV as numbers (header dropped).
std::vector<std::vector<double>> Rows(const std::string& text) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<double> r;
    std::istringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) r.push_back(std::stod(cell));
    rows.push_back(r);
  }
  return rows;
}

class TelemetryCli : public CliTest {};

TEST_F(TelemetryCli, MaxClipWritesTheReferenceCsvsCoriAndJson) {
  const std::string out = Out("run");
  const auto r = Run("telemetry --video '" + kData + "max-heromode.mp4' --out '" + out + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const std::string s : {"gyro", "accl"}) {
    const std::string got = Slurp(out + "/" + s + ".csv"), want = Slurp(kData + "max-heromode-" + s + ".csv");
    EXPECT_EQ(got.substr(0, got.find('\n')), "t_s,c0,c1,c2");
    const auto g = Rows(got), w = Rows(want);
    ASSERT_EQ(g.size(), w.size()) << s;
    std::size_t bad = 0;
    for (std::size_t i = 0; i < g.size(); ++i) {
      ASSERT_EQ(g[i].size(), 4u);
      bad += std::abs(g[i][0] - w[i][0]) > 0.005;
      for (std::size_t k = 1; k < 4; ++k) bad += std::abs(g[i][k] - w[i][k]) > 1e-5;
    }
    EXPECT_EQ(bad, 0u) << s;
  }
  const std::string cori = Slurp(out + "/cori.csv");
  EXPECT_EQ(cori.substr(0, cori.find('\n')), "t_s,w,x,y,z");
  EXPECT_EQ(CountLines(cori), 317u);  // Header + 316 quaternions.
  const auto j = nlohmann::json::parse(Slurp(out + "/telemetry.json"));
  EXPECT_EQ(j["device"], "GoPro Max");
  EXPECT_EQ(j["streams"]["GYRO"]["orin"], "XzY");
  EXPECT_EQ(j["streams"]["GYRO"]["units"], "rad/s");
  EXPECT_EQ(j["streams"]["GYRO"]["samples"], 2082);
  EXPECT_NEAR(j["streams"]["GYRO"]["rate_hz"].get<double>(), 197.5, 1.0);
}

TEST_F(TelemetryCli, BadFilesFailOnOneLineWithoutAnOutputFolder) {
  std::ifstream in(kData + "karma.mp4", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string cut = Write("cut.mp4", bytes.substr(0, 1000000));
  ExpectFailure("telemetry --video '" + cut + "'", {cut, "byte 20", "'mdat'"});
  const std::string csv = kData + "karma-gyro.csv";
  ExpectFailure("telemetry --video '" + csv + "'", {csv, "byte 0"});
  ExpectFailure("telemetry --video '" + Out("missing.mp4") + "'", {"missing.mp4", "cannot open"});
}

}  // namespace
}  // namespace wallflow::testing
