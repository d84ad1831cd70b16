// `wallflow video`'s flow pass runs frame pairs on several workers while the main
// thread decodes: the result must not depend on how many (each pair's flow depends on
// its two frames only, and the results are kept in pair order). And the decoding
// thread of PrefetchedVideoReader gives the frames VideoReader gives.
#include "apps/run/video_run.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <unistd.h>

#include "apps/io/video_reader.h"

namespace wallflow::loop {
namespace {

const std::string kClip = std::string(WALLFLOW_SOURCE_DIR) + "/data/gopro/max-heromode.mp4";

VideoResult RunWith(int workers) {
  VideoConfig c;
  c.video = kClip;
  c.overlay = false;
  c.progress = false;
  c.max_frames = 14;
  c.time_offset_s = 0.0;
  c.flow_workers = workers;
  const auto dir = std::filesystem::temp_directory_path() /
                   ("wallflow_workers_" + std::to_string(::getpid()) + "_" + std::to_string(workers));
  std::filesystem::remove_all(dir);
  OutputDir out(dir);
  return RunVideo(c, out);  // Not committed: the staging folder goes.
}

TEST(VideoWorkers, OutputDoesNotDependOnTheNumberOfWorkers) {
  const VideoResult one = RunWith(1), three = RunWith(3);
  ASSERT_EQ(one.steps.size(), 13u);
  ASSERT_EQ(three.steps.size(), one.steps.size());
  for (std::size_t k = 0; k < one.steps.size(); ++k) {
    const VideoStep &a = one.steps[k], &b = three.steps[k];
    EXPECT_EQ(a.t_s, b.t_s);
    EXPECT_EQ(a.flow_w_C, b.flow_w_C) << k;  // Bit for bit.
    EXPECT_EQ(a.command.q, b.command.q) << k;
    ASSERT_EQ(a.circle_rad_per_s.size(), b.circle_rad_per_s.size());
    EXPECT_EQ(0, std::memcmp(a.circle_rad_per_s.data(), b.circle_rad_per_s.data(),
                             a.circle_rad_per_s.size() * sizeof(float)))
        << k;
  }
}

TEST(PrefetchedVideoReader, SameFramesAsTheReader) {
  VideoReader plain(kClip);
  PrefetchedVideoReader ahead(kClip, /*with_bgr=*/true, 3);
  int n = 0;
  for (; n < 40; ++n) {
    std::optional<VideoFrame> a = plain.Next(), b = ahead.Next();
    ASSERT_TRUE(a && b);
    EXPECT_EQ(a->index, b->index);
    EXPECT_EQ(a->t_s, b->t_s);
    EXPECT_EQ(cv::norm(a->bgr, b->bgr, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(a->grey, b->grey, cv::NORM_INF), 0.0);
  }
  // Destroyed with frames still queued: the decoding thread stops.
  VideoReader grey_only(kClip, /*with_bgr=*/false);
  const std::optional<VideoFrame> g = grey_only.Next();
  ASSERT_TRUE(g);
  EXPECT_TRUE(g->bgr.empty());
  EXPECT_EQ(g->grey.cols, 848);
  EXPECT_THROW(PrefetchedVideoReader("/nonexistent.mp4", true, 2), std::runtime_error);
}

}  // namespace
}  // namespace wallflow::loop
