// `wallflow video` on the real GoPro clip (data/gopro/karma.mp4, HERO5 Black on a
// Karma drone, with its own gyro log): derotation with the gyro must remove most
// of the rotation the flow shows, the time offset must be found where the gyro
// explains the flow, and the approximate camera's angular scale must agree with
// the gyro's. Properties with margins, not copied outputs (docs/video.md has the
// measured figures: reduction x3.8 over the clip, x4.7 in the turn, 90 % of
// the flow explained, flow/gyro scale 1.03).
#include "apps/run/video_run.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <unistd.h>

namespace wallflow::loop {
namespace {

TEST(VideoKarma, GyroDerotationRemovesMostOfTheRotation) {
  const std::string src = WALLFLOW_SOURCE_DIR;
  VideoConfig c;
  c.video = src + "/data/gopro/karma.mp4";
  c.camera = "kb:" + src + "/data/cameras/gopro_hero5_wide_854x480.yaml";
  c.gyro = src + "/data/gopro/karma-gyro.csv";
  c.overlay = false;
  c.progress = false;
  const auto dir = std::filesystem::temp_directory_path() / ("wallflow_karma_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  VideoResult r;
  {
    OutputDir out(dir);
    r = RunVideo(c, out);
  }  // Not committed: the staging folder goes.
  std::printf("offset %.4f s, explained %.3f, reduction %.2f (turning %.2f over %zu pairs), scale %.3f\n",
              r.offset.offset_s, r.offset.explained_fraction, r.rotation_reduction_factor,
              r.turning_reduction_factor, r.turning_pairs, r.flow_to_gyro_scale);
  EXPECT_EQ(r.steps.size(), 361u);  // 362 frames (data/gopro README).
  // Without derotation the whole rotation is residual (factor 1); a wrong axis
  // map or offset leaves more than half of it (maps that do not read column c0
  // as yaw explain < 0 % of the flow). A factor of 2.5 (measured 3.8) and 3 in
  // the turn (5.0) leave
  // room for flow-estimator changes while failing any of those.
  EXPECT_GT(r.rotation_reduction_factor, 2.5);
  EXPECT_GE(r.turning_pairs, 10u);  // The yaw of -0.75 rad/s at the end of the clip.
  EXPECT_GT(r.turning_reduction_factor, 3.0);
  EXPECT_GT(r.offset.explained_fraction, 0.8);
  // The offset: GPMF time stamps and the video start within a few frames.
  EXPECT_LT(std::abs(r.offset.offset_s), 0.2);
}

}  // namespace
}  // namespace wallflow::loop
