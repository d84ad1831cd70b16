// `wallflow video` through the binary: a short run on the GoPro clip writes its
// three outputs; bad inputs exit non-zero with one line naming the file (and
// line), and leave no output folder behind.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "apps/io/video_reader.h"
#include "cli_harness.h"

namespace wallflow::testing {
namespace {

using ::testing::HasSubstr;

const std::string kSrc = WALLFLOW_SOURCE_DIR;
const std::string kVideo = kSrc + "/data/gopro/karma.mp4";
const std::string kGyro = kSrc + "/data/gopro/karma-gyro.csv";
const std::string kCamera = "kb:" + kSrc + "/data/cameras/gopro_hero5_wide_854x480.yaml";

class VideoCli : public CliTest {
 protected:
  std::string Args(const std::string& video, const std::string& camera, const std::string& gyro,
                   const std::string& extra = "--time-offset 0") const {
    return "video --video '" + video + "' --camera '" + camera + "' --gyro '" + gyro + "' " + extra;
  }
};

TEST_F(VideoCli, ShortRunWritesCommandsSummaryAndOverlay) {
  const std::string out = Out("run");
  const auto r = Run(Args(kVideo, kCamera, kGyro, "--time-offset 0.01 --max-frames 6 --out '" + out + "'"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = Slurp(out + "/commands.csv");
  EXPECT_EQ(CountLines(csv), 6u);  // Header + 5 pairs.
  EXPECT_THAT(csv, HasSubstr("t,dt,q,yaw_rate,mu,theta_r"));
  EXPECT_THAT(Slurp(out + "/summary.json"), HasSubstr("\"offset_s\": 0.01"));
  loop::VideoReader overlay(out + "/overlay.mp4");
  int frames = 0;
  while (overlay.Next()) ++frames;
  EXPECT_EQ(frames, 5);
  EXPECT_EQ(overlay.width(), 854);
}

TEST_F(VideoCli, BadVideoFile) {
  const std::string junk = Write("junk.mp4", "this is not a video\n");
  ExpectFailure(Args(junk, kCamera, kGyro), {"junk.mp4", "not a video"});
  ExpectFailure(Args(Out("missing.mp4"), kCamera, kGyro), {"missing.mp4", "no such video file"});
}

TEST_F(VideoCli, GyroCsvWithABadRowNamesFileAndLine) {
  const std::string g = Write("bad.csv", "t_s,c0,c1,c2\n0,0,0,0\n0.01,0,zero,0\n");
  ExpectFailure(Args(kVideo, kCamera, g), {"bad.csv:3", "column 3"});
}

TEST_F(VideoCli, GyroCsvWithNonMonotonicTime) {
  const std::string g = Write("back.csv", "0,0,0,0\n0.02,0,0,0\n0.01,0,0,0\n");
  ExpectFailure(Args(kVideo, kCamera, g), {"back.csv:3", "not after"});
}

TEST_F(VideoCli, GyroLogNotCoveringTheVideo) {
  const std::string g = Write("short.csv", "0,0,0,0\n0.02,0,0,0\n");
  ExpectFailure(Args(kVideo, kCamera, g), {"short.csv", "does not cover"});
  ExpectFailure(Args(kVideo, kCamera, kGyro, "--time-offset 100"), {"karma-gyro.csv", "does not cover"});
  // Auto offset: found before any flow is computed (this would take ~40 s otherwise).
  ExpectFailure(Args(kVideo, kCamera, g, "--time-offset auto"), {"short.csv", "does not cover"});
}

TEST_F(VideoCli, CameraOfAnotherSize) {
  ExpectFailure(Args(kVideo, "pinhole:640x480:90", kGyro), {"pinhole:640x480:90", "karma.mp4", "854x480"});
}

TEST_F(VideoCli, BadOptions) {
  ExpectFailure(Args(kVideo, kCamera, kGyro, "--gyro-axes x,x,z"), {"--gyro-axes"});
  ExpectFailure(Args(kVideo, kCamera, kGyro, "--time-offset soon"), {"--time-offset"});
  ExpectFailure(Args(kVideo, kCamera, kGyro, "--bearings 10"), {"--bearings"});
  ExpectFailure(Args(kVideo, kCamera, kGyro, "--flow nosuch"), {"nosuch"});
}

}  // namespace
}  // namespace wallflow::testing
