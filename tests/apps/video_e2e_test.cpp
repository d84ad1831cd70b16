// `wallflow video` through the binary: a short run on the GoPro clip writes its
// three outputs; bad inputs exit non-zero with one line naming the file (and
// line), and leave no output folder behind.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "apps/io/video_reader.h"
#include "apps/run/video_run.h"
#include "vision/camera_model.h"
#include "cli_harness.h"

namespace wallflow::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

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
  const std::string circle = Slurp(out + "/circle.csv");
  EXPECT_EQ(CountLines(circle), 6u);
  EXPECT_THAT(circle, HasSubstr("t,b2.25,b6.75,"));  // 80 bearings, 4.5 degrees apart.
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
  ExpectFailure(Args(kVideo, kCamera, kGyro, "--level sideways"), {"--level"});
  ExpectFailure(Args(kVideo, kCamera, kGyro, "--derotation spin"), {"--derotation"});
  ExpectFailure(Args(kVideo, kCamera, kGyro, "--rolling-shutter slow"), {"--rolling-shutter"});
  ExpectFailure(Args(kVideo, kCamera, kGyro, "--rolling-shutter -0.01"), {"--rolling-shutter", "[0, 1) s"});
  // karma is 29.97 fps: a readout longer than the frame interval is not a rolling shutter.
  ExpectFailure(Args(kVideo, kCamera, kGyro, "--rolling-shutter 0.04"), {"--rolling-shutter", "frame interval"});
  // karma's HERO5 records no orientations: asked for, they are an error naming the option.
  ExpectFailure(Args(kVideo, kCamera, kGyro, "--derotation stabilised"), {"--derotation stabilised", "CORI"});
}


// The readout: from the shipped HERO5 calibration (gyroflow's 16.68 ms) with gyro
// derotation, none for a camera file without one, and off when asked.
TEST_F(VideoCli, RollingShutterReadoutFromTheCameraFile) {
  const auto readout = [&](const std::string& extra) {
    const std::string out = Out("rs" + std::to_string(std::hash<std::string>{}(extra)));
    const auto r = Run("video --video '" + kVideo + "' --time-offset 0 --max-frames 4 --no-overlay " + extra +
                       " --out '" + out + "'");
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return nlohmann::json::parse(Slurp(out + "/summary.json"))["rolling_shutter"];
  };
  const auto shipped = readout("");
  EXPECT_EQ(shipped["readout_s"], 0.01668333);
  EXPECT_EQ(shipped["source"], "camera file frame_readout_s");
  // At offset 0 the first pair's top rows were exposed before the log's first sample.
  EXPECT_EQ(shipped["pairs_not_covered"], 1);
  EXPECT_EQ(readout("--rolling-shutter off")["readout_s"], 0.0);
  EXPECT_EQ(readout("--rolling-shutter 0.01")["readout_s"], 0.01);
  EXPECT_THAT(readout("--camera '" + kCamera + "'")["source"].get<std::string>(), HasSubstr("readout unknown"));
}

TEST_F(VideoCli, EmbeddedTelemetryCameraAndAxesByDefault) {
  // No --camera, --gyro or --gyro-axes: the MAX clip's own GPMF track and settings choose.
  const std::string out = Out("run");
  const auto r = Run("video --video '" + kSrc + "/data/gopro/max-heromode.mp4' --time-offset 0 --max-frames 6 "
                     "--no-overlay --out '" + out + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(Slurp(out + "/summary.json"));
  EXPECT_THAT(j["camera"].get<std::string>(), HasSubstr("gopro_max_wide_hs_848x480.yaml"));
  EXPECT_THAT(j["gyro"].get<std::string>(), HasSubstr("embedded GPMF GYRO"));
  EXPECT_EQ(j["gyro_axes"], "y,-z,-x");  // ORIN "XzY".
  EXPECT_THAT(j["stabilisation"].get<std::string>(), HasSubstr("EISE"));
  // The file records the stabiliser's orientations: the image's own rotation derotates,
  // and the body is levelled by the image's gravity.
  EXPECT_EQ(j["derotation"], "stabilised");
  EXPECT_EQ(j["rolling_shutter"]["readout_s"], 0.0);  // The telemetry's SROT is not applied to warped rows.
  EXPECT_THAT(j["image_orientation"]["source"].get<std::string>(), HasSubstr("(CORI, IORI)"));
  EXPECT_EQ(j["image_orientation"]["samples"], 316);
  EXPECT_THAT(j["body_frame"].get<std::string>(), HasSubstr("(GRAV, IORI)"));
  EXPECT_THAT(r.err, Not(HasSubstr("warning: stabilised footage detected")));
  // Derotated by the flow instead, the stabilisation is a trust warning: on stderr, and
  // --strict fails on it.
  const auto strict = Run("video --video '" + kSrc + "/data/gopro/max-heromode.mp4' --time-offset 0 "
                          "--derotation vision --max-frames 4 --no-overlay --strict --out '" + Out("strict") + "'");
  EXPECT_THAT(strict.err, HasSubstr("warning: stabilised footage detected"));
  EXPECT_NE(strict.exit_code, 0);
  EXPECT_THAT(strict.err, HasSubstr("--strict"));
}

TEST_F(VideoCli, AShortGyroLogProcessesTheCoveredSpanAndSaysSo) {
  // karma's reference gyro up to 2 s only.
  std::istringstream in(Slurp(kGyro));
  std::string line, csv;
  while (std::getline(in, line)) {
    if (std::isdigit(static_cast<unsigned char>(line[0])) && std::stod(line) > 2.0) break;
    csv += line + "\n";
  }
  const std::string g = Write("two_seconds.csv", csv);
  const std::string out = Out("run");
  const auto r = Run(Args(kVideo, kCamera, g, "--time-offset 0.5 --max-frames 60 --no-overlay --out '" + out + "'"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("covers only video 0.000 .. 1.49"));
  const auto j = nlohmann::json::parse(Slurp(out + "/summary.json"));
  EXPECT_GE(j["span_s"][0].get<double>(), 0.0);
  EXPECT_LE(j["span_s"][1].get<double>(), 1.5 + 1e-9);
  EXPECT_GT(j["pairs"].get<int>(), 35);  // ~1.5 s at 29.97 fps.
}

TEST_F(VideoCli, TheLowRotationCutIsUnsynchronisableAndStrictFails) {
  // The first 4 s of max-heromode.mp4 (video and telemetry tracks, cut by the ffmpeg
  // binary): the camera barely turns (0.02 rad/s RMS of flow rotation), so no time
  // offset can be trusted; the orientations miss the last pair, which the gyro derotates.
  const std::string v = Out("cut.mov");
  ASSERT_EQ(std::system(("ffmpeg -v error -y -i '" + kSrc + "/data/gopro/max-heromode.mp4' -map 0:v -map 0:d " +
                         "-c copy -t 4 -f mov '" + v + "' > /dev/null 2>&1").c_str()),
            0);
  const auto r = Run("video --video '" + v + "' --no-overlay --no-progress --out '" + Out("run") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("time offset not synchronisable"));
  const auto strict = Run("video --video '" + v + "' --no-overlay --no-progress --strict --out '" +
                          Out("strict") + "'");
  EXPECT_NE(strict.exit_code, 0);
  EXPECT_THAT(strict.err, HasSubstr("--strict"));
}

TEST_F(VideoCli, NoTelemetryAndAutoGyroSaysToPassGyro) {
  const std::string v = Out("video_only.mp4");
  ASSERT_EQ(std::system(("ffmpeg -v error -y -i '" + kVideo + "' -map 0:v -c copy -frames:v 5 '" + v +
                         "' > /dev/null 2>&1").c_str()), 0);
  ExpectFailure("video --video '" + v + "' --camera '" + kCamera + "'", {"video_only.mp4", "pass --gyro FILE"});
  ExpectFailure("video --video '" + v + "' --gyro '" + kGyro + "'", {"--camera auto", "pass --camera SPEC"});
}

TEST(PickCamera, ShippedCalibrationsByModelSizeAndStabilisation) {
  std::string why;
  const std::string hs = loop::PickCamera("GoPro Max", "H19.03.01.30.00", true, 848, 480, &why);
  EXPECT_THAT(hs, HasSubstr("gopro_max_wide_hs_848x480.yaml"));
  EXPECT_THAT(loop::PickCamera("GoPro Max", "", false, 848, 480, &why), HasSubstr("gopro_max_wide_noeis_848x480"));
  const std::string h5 = loop::PickCamera("Camera", "HD5.02.02.00.00", false, 854, 480, &why);
  EXPECT_THAT(h5, HasSubstr("gopro_hero5_black_wide_854x480.yaml"));
  EXPECT_THROW(loop::PickCamera("GoPro Max", "", true, 1920, 1080, &why), std::invalid_argument);
  EXPECT_THROW(loop::PickCamera("Camera", "HD5.02", false, 848, 480, &why), std::invalid_argument);
  EXPECT_THROW(loop::PickCamera("GoPro Hero9", "H20.01", false, 854, 480, &why), std::invalid_argument);
  // The files are the published calibrations scaled by the width ratio: the MAX HyperSmooth
  // profile's fx 834.7142 px at 1920 wide is 368.665 px at 848; HERO5's 1755.1526 at 3840 is 390.339 at 854.
  const vision::CameraModel max = vision::CameraModel::Parse(hs);
  EXPECT_EQ(max.width(), 848);
  EXPECT_EQ(max.height(), 480);
  const vision::CameraModel hero5 = vision::CameraModel::Parse(h5);
  // A ray 10 degrees off axis horizontally lands ~ f theta_d(theta) from the principal point.
  const auto p = hero5.RayToPixel(Eigen::Vector3d(std::cos(0.1745329), -std::sin(0.1745329), 0.0));
  ASSERT_TRUE(p.has_value());
  const double th = 0.1745329, k1 = 0.042618654308968426, k2 = 0.03617019320982031, k3 = -0.03379912444944031,
               k4 = 0.012477433401766096;
  const double r = 1755.1525825593744 * 854.0 / 3840.0 *
                   th * (1 + k1 * th * th + k2 * std::pow(th, 4) + k3 * std::pow(th, 6) + k4 * std::pow(th, 8));
  EXPECT_NEAR(p->x() - 1926.4584812102041 * 854.0 / 3840.0, r, 1e-3);
}

}  // namespace
}  // namespace wallflow::testing
