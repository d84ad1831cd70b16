// Flow on camera images: continuity across a panorama's seam, the fisheye
// image circle, textureless images give invalid samples, a static textured
// scene gives valid zeros.
#include "vision/panorama.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "vision/resampling.h"

namespace wallflow::vision {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// A seamless random texture: white noise blurred with wrap-around columns.
cv::Mat SeamlessTexture(int width, int height, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> d(0, 255);
  cv::Mat noise(height, width, CV_8UC1);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) noise.at<std::uint8_t>(r, c) = std::uint8_t(d(rng));
  cv::Mat padded = PadSeam(noise, 8), blurred;
  cv::GaussianBlur(padded, blurred, cv::Size(0, 0), 1.5, 1.5, cv::BORDER_REFLECT101);
  cv::Mat out;
  cv::normalize(CropSeam(blurred, 8), out, 0, 255, cv::NORM_MINMAX);
  return out;
}

/// Columns rolled right by k: content seen at column c is seen at c + k.
cv::Mat Roll(const cv::Mat& image, int k) {
  cv::Mat out(image.size(), image.type());
  for (int c = 0; c < image.cols; ++c) {
    image.col(c).copyTo(out.col((c + k) % image.cols));
  }
  return out;
}

TEST(PadSeam, CopiesColumnsFromTheOtherSideAndCropsBack) {
  cv::Mat img(2, 5, CV_8UC1);
  for (int c = 0; c < 5; ++c) img.col(c).setTo(c);
  const cv::Mat p = PadSeam(img, 2);
  ASSERT_EQ(p.cols, 9);
  const int expected[9] = {3, 4, 0, 1, 2, 3, 4, 0, 1};
  for (int c = 0; c < 9; ++c) EXPECT_EQ(p.at<std::uint8_t>(1, c), expected[c]) << c;
  EXPECT_EQ(cv::norm(CropSeam(p, 2), img, cv::NORM_INF), 0.0);
  EXPECT_THROW(PadSeam(img, 6), std::invalid_argument);
}

// A panorama rolled by k = 12 columns moves uniformly by k, across the seam too.
// DIS on this texture recovers an integer shift to a few hundredths of a pixel;
// 0.25 px leaves room for its patch boundary effects but would catch a seam
// (without padding the columns at the seam see new content and err by pixels).
TEST(CameraFlow, SeamIsContinuous) {
  const CameraModel cam = CameraModel::Parse("equirect:256x128");
  const cv::Mat g0 = SeamlessTexture(256, 128, 7);
  const int k = 12;
  const cv::Mat g1 = Roll(g0, k);
  CameraFlow flow(cam, MakeFlowEstimator("dis-fast"));
  const PixelFlow f = flow.Estimate(g0, g1);
  constexpr double kShiftTol_px = 0.25;
  int seam_checked = 0;
  for (int r = 8; r < 120; ++r) {
    for (int c = 0; c < 256; ++c) {
      const cv::Vec2f v = f.flow_px_per_frame.at<cv::Vec2f>(r, c);
      ASSERT_NEAR(v[0], k, kShiftTol_px) << r << "," << c;
      ASSERT_NEAR(v[1], 0.0, kShiftTol_px) << r << "," << c;
      if (c < 4 || c >= 252) ++seam_checked;
    }
  }
  EXPECT_GT(seam_checked, 0);
  // Without padding, the columns whose content leaves across the seam (the last
  // k, moving right) are visibly wrong: the test above can fail.
  CameraFlowParams no_pad;
  no_pad.seam_pad_px = 0;
  const PixelFlow bad = CameraFlow(cam, MakeFlowEstimator("dis-fast"), no_pad).Estimate(g0, g1);
  double worst = 0.0;
  for (int r = 8; r < 120; ++r) {
    for (int c = 256 - k; c < 256; ++c) {
      worst = std::max(worst, std::abs(double(bad.flow_px_per_frame.at<cv::Vec2f>(r, c)[0]) - k));
    }
  }
  EXPECT_GT(worst, kShiftTol_px);
  // Through the resampler: uniform -k columns of azimuth per frame at every bearing.
  const control::CircleFlow circle = CircleResampler(CameraRig{cam}, {}).Resample(f, 0.05);
  const double expected = -k * (2.0 * kPi / 256.0) / 0.05;
  for (std::size_t i = 0; i < circle.size(); ++i) {
    ASSERT_TRUE(circle.valid[i]) << i;
    EXPECT_NEAR(circle.flow_rad_per_s[i], expected, kShiftTol_px * (2.0 * kPi / 256.0) / 0.05) << i;
  }
}

// A textureless image (flat grey with 1 grey level of sensor noise) is "no flow
// measured" everywhere, never zero flow.
TEST(CameraFlow, TexturelessGivesInvalidSamples) {
  const CameraModel cam = CameraModel::Parse("cylinder:360x48:60");
  cv::Mat g0(48, 360, CV_8UC1, cv::Scalar(128)), g1 = g0.clone();
  cv::randn(g0, 128, 1);
  cv::randn(g1, 128, 1);
  CameraFlow flow(cam, MakeFlowEstimator("dis-ultrafast"));
  const PixelFlow f = flow.Estimate(g0, g1);
  EXPECT_EQ(cv::countNonZero(f.valid), 0);
  const control::CircleFlow circle = CircleResampler(CameraRig{cam}, {}).Resample(f, 0.05);
  EXPECT_EQ(circle.valid_fraction(), 0.0);
}

// The same textured image twice: every sample valid, flow zero. DIS on two
// identical images returns its initial (zero) flow to well under 0.01 px; in
// rad/s that is 0.01 px * (2 pi / 360) / 0.05 s.
TEST(CameraFlow, StaticTexturedSceneGivesValidZeros) {
  const CameraModel cam = CameraModel::Parse("cylinder:360x48:60");
  const cv::Mat g = SeamlessTexture(360, 48, 11);
  for (const char* method : {"dis-ultrafast", "dis-fast", "farneback"}) {
    CameraFlow flow(cam, MakeFlowEstimator(method));
    const PixelFlow f = flow.Estimate(g, g);
    EXPECT_GT(cv::countNonZero(f.valid), 0.95 * f.valid.total()) << method;
    const control::CircleFlow circle = CircleResampler(CameraRig{cam}, {}).Resample(f, 0.05);
    const double tol = 0.01 * (2.0 * kPi / 360.0) / 0.05;
    for (std::size_t i = 0; i < circle.size(); ++i) {
      ASSERT_TRUE(circle.valid[i]) << method << " " << i;
      EXPECT_NEAR(circle.flow_rad_per_s[i], 0.0, tol) << method << " " << i;
    }
  }
}

// A row band: flow is estimated on rows [12, 36) only and recovers the roll there
// (content rolled 3 columns right), across the seam too; every other row is invalid
// with zero flow. Bands outside the image or thinner than the estimator's minimum
// are refused.
TEST(CameraFlow, RowBandEstimatesOnlyItsRows) {
  const CameraModel cam = CameraModel::Parse("cylinder:360x48:60");
  const cv::Mat g0 = SeamlessTexture(360, 48, 5);
  const cv::Mat g1 = Roll(g0, 3);
  CameraFlowParams p;
  p.row_begin = 12;
  p.row_end = 36;
  CameraFlow flow(cam, MakeFlowEstimator("dis-fast", {}, DisOverrides{1, -1, -1, 2, 0}), p);
  EXPECT_EQ(flow.rows(), std::make_pair(12, 36));
  const PixelFlow f = flow.Estimate(g0, g1);
  ASSERT_EQ(f.flow_px_per_frame.size(), cv::Size(360, 48));
  EXPECT_EQ(cv::countNonZero(f.valid.rowRange(0, 12)), 0);
  EXPECT_EQ(cv::countNonZero(f.valid.rowRange(36, 48)), 0);
  EXPECT_EQ(cv::norm(f.flow_px_per_frame.rowRange(0, 12), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::countNonZero(f.valid.rowRange(12, 36)), 0.95 * 24 * 360);
  for (int r = 16; r < 32; ++r) {
    for (int c = 0; c < 360; ++c) {
      ASSERT_NEAR(f.flow_px_per_frame.at<cv::Vec2f>(r, c)[0], 3.0, 0.25) << r << "," << c;
    }
  }
  p.row_end = 49;
  EXPECT_THROW(CameraFlow(cam, MakeFlowEstimator("dis-fast"), p), std::invalid_argument);
  p.row_begin = 20;
  p.row_end = 30;
  EXPECT_THROW(CameraFlow(cam, MakeFlowEstimator("dis-fast"), p), std::invalid_argument);
}

// A 180-degree equidistant fisheye in a square image: the image circle fills
// pi/4 of the pixels (to within the pixels cut by the rim, ~ 4 / side).
TEST(ImageCircleMask, CoversTheImageCircle) {
  const CameraModel cam = CameraModel::Parse("fisheye:200x200:180:equidistant");
  const cv::Mat mask = ImageCircleMask(cam, 0);
  EXPECT_NEAR(cv::countNonZero(mask) / double(mask.total()), kPi / 4, 4.0 / 200);
  EXPECT_EQ(mask.at<std::uint8_t>(0, 0), 0);
  EXPECT_EQ(mask.at<std::uint8_t>(100, 100), 255);
  const cv::Mat eroded = ImageCircleMask(cam, 3);
  EXPECT_LT(cv::countNonZero(eroded), cv::countNonZero(mask));
  // A full panorama loses nothing.
  EXPECT_EQ(cv::countNonZero(ImageCircleMask(CameraModel::Parse("equirect:64x32"), 3)), 64 * 32);
}

TEST(CameraFlow, RejectsImagesOfTheWrongSize) {
  CameraFlow flow(CameraModel::Parse("equirect:64x32"), MakeFlowEstimator("dis-fast"));
  const cv::Mat g(30, 64, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(flow.Estimate(g, g), std::invalid_argument);
}

}  // namespace
}  // namespace wallflow::vision
