// `wallflow video` on the real stabilised clip (data/gopro/max-heromode.mp4, GoPro MAX
// in HERO mode with HyperSmooth and horizon levelling, walked beside a building) with
// no options: the telemetry's CORI and IORI give the rotation the image underwent, and
// derotating with it must remove most of the rotation the flow shows, where the gyro
// alone makes it worse (x0.8: the stabiliser removed the walking jitter the gyro
// measures). Properties with margins (docs/video.md has the measured figures:
// reduction x3.7, 93 % of the flow's rotation explained, flow/orientation scale 1.03).
#include "apps/run/video_run.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <unistd.h>

namespace wallflow::loop {
namespace {

TEST(VideoMax, StabiliserOrientationsDerotateTheImage) {
  VideoConfig c;
  c.video = std::string(WALLFLOW_SOURCE_DIR) + "/data/gopro/max-heromode.mp4";
  c.overlay = false;
  c.progress = false;
  const auto dir = std::filesystem::temp_directory_path() / ("wallflow_max_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  VideoResult r;
  {
    OutputDir out(dir);
    r = RunVideo(c, out);
  }  // Not committed: the staging folder goes.
  ASSERT_TRUE(r.image_orientation);
  const auto& o = *r.image_orientation;
  std::printf("reduction %.2f, orientation explains %.3f (best %.3f at %.4f s), scale %.3f; gyro explains %.3f\n",
              r.rotation_reduction_factor, o.explained_fraction, o.best_explained_fraction, o.best_offset_s,
              o.flow_to_orientation_scale, r.offset.explained_fraction);
  EXPECT_EQ(r.steps.size(), 314u);  // 315 frames (data/gopro README).
  EXPECT_EQ(r.derotation, "stabilised");
  EXPECT_EQ(o.pairs_not_covered, 0u);
  // The target is 1.5. Measured with wrong compositions: either quaternion inverted or
  // the camera's CORI alone 0.4 to 0.8; the product in the other order 3.4 (it differs
  // at second order only: video_stabilised_test's closed form tells the order); a
  // frame of timing error 5.4.
  EXPECT_GT(r.rotation_reduction_factor, 3.0);
  EXPECT_GT(o.explained_fraction, 0.85);
  // The per-frame quaternions are timed with the frames: the best offset within a frame
  // interval is near zero.
  EXPECT_LT(std::abs(o.best_offset_s - o.offset_s), 0.015);
  // The lens profile's angular scale against the orientation's.
  EXPECT_NEAR(o.flow_to_orientation_scale, 1.0, 0.1);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();

  // For its first 9.5 s the clip walks beside a building wall on the left, 2-3 m
  // away (seen in the frames; issue 15's target): the robust controller must keep the
  // wall on the left in >= 90 % of the pairs with flow, changing side at most 3 times.
  int with_flow = 0, left = 0, changes = 0;
  control::WallSide previous = control::WallSide::kAuto;
  for (const VideoStep& s : r.steps) {
    if (s.t_s > 9.5 || !s.command.flow_available) continue;
    ++with_flow;
    left += s.command.side == control::WallSide::kLeft ? 1 : 0;
    changes += previous != control::WallSide::kAuto && s.command.side != previous ? 1 : 0;
    previous = s.command.side;
  }
  std::printf("walk: %d pairs with flow, %d on the left, %d side changes\n", with_flow, left,
              changes);
  EXPECT_GT(with_flow, 200);
  EXPECT_GE(left, 0.9 * with_flow);
  EXPECT_LE(changes, 3);
}

}  // namespace
}  // namespace wallflow::loop
