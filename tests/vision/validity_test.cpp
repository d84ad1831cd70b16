// Validity tests: texture judged at the flow's scale against closed forms of the
// least-squares displacement bound, flatness, and forward-backward consistency.
#include "vision/validity.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace wallflow::vision {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// 128 + a sin(2 pi x / period) (vertical stripes; along y if vertical_gradient).
cv::Mat Stripes(int w, int h, double a, double period, bool vertical_gradient = false) {
  cv::Mat m(h, w, CV_8UC1);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const double t = vertical_gradient ? r : c;
      m.at<std::uint8_t>(r, c) = cv::saturate_cast<std::uint8_t>(128.0 + a * std::sin(2 * kPi * t / period));
    }
  }
  return m;
}

// Vertical stripes of period 16 and amplitude 40 at full resolution, 8 px patches:
// the smoothed central difference is 40 cos(.) sin(2 pi / 16), whose square averages
// to exactly half its peak over 8 consecutive pixels, so Sxx = 64 x 40^2 sin^2(pi/8) / 2
// and sd = sqrt(noise^2 + 1/12) / sqrt(Sxx). The vertical displacement is undetermined
// (kBoth: infinite), the horizontal one is not (kHorizontal). 8-bit rounding of the
// stripes moves the energy by well under 1 %.
TEST(PredictedFlowSd, StripesMatchTheLeastSquaresBound) {
  const cv::Mat img = Stripes(96, 48, 40.0, 16.0);
  ValidityParams p;
  p.noise_grey_levels = 1.0;
  p.min_local_snr = 0.0;
  p.aperture = TextureAperture::kHorizontal;
  const TextureScale full{0, 8, false};
  const double sxx = 64.0 * 40.0 * 40.0 * std::pow(std::sin(kPi / 8), 2) / 2.0;
  const double expected = std::sqrt(1.0 + 1.0 / 12.0) / std::sqrt(sxx);
  const cv::Mat sd = PredictedFlowSd(img, p, full);
  for (int c = 16; c < 80; c += 5) EXPECT_NEAR(sd.at<float>(24, c), expected, 0.01 * expected) << c;
  p.aperture = TextureAperture::kBoth;
  EXPECT_TRUE(std::isinf(PredictedFlowSd(img, p, full).at<float>(24, 40)));
  // Horizontal stripes carry nothing about the horizontal displacement.
  p.aperture = TextureAperture::kHorizontal;
  EXPECT_TRUE(std::isinf(PredictedFlowSd(Stripes(96, 48, 40.0, 16.0, true), p, full).at<float>(24, 40)));
}

// At pyramid level 1 the image is averaged over 2 x 2 pixels: a sinusoid of period 32
// keeps cos(pi / 32) of its amplitude and has period 16 there; the noise of the level
// is noise / 2 plus the rounding; the level's sd is scaled back by 2.
TEST(PredictedFlowSd, LevelAveragesNoiseAndScalesBackToFullResolution) {
  const cv::Mat img = Stripes(192, 48, 40.0, 32.0);
  ValidityParams p;
  p.noise_grey_levels = 2.0;
  p.min_local_snr = 0.0;
  p.aperture = TextureAperture::kHorizontal;
  const double a = 40.0 * std::cos(kPi / 32);
  const double sxx = 64.0 * a * a * std::pow(std::sin(kPi / 8), 2) / 2.0;
  const double expected = 2.0 * std::sqrt(1.0 + 1.0 / 12.0) / std::sqrt(sxx);
  const cv::Mat sd = PredictedFlowSd(img, p, TextureScale{1, 8, false});
  ASSERT_EQ(sd.size(), img.size());
  for (int c = 32; c < 160; c += 7) EXPECT_NEAR(sd.at<float>(24, c), expected, 0.02 * expected) << c;
}

// A ramp of one grey level per pixel: raw matching has Sxx = 64 (sd = sqrt(1/12) / 8
// without sensor noise); mean-normalised matching subtracts the patch's mean gradient
// and is left with nothing (the cause of DIS's failures on coarse textures).
TEST(PredictedFlowSd, ZeroMeanMatchingSeesNothingInARamp) {
  cv::Mat ramp(48, 200, CV_8UC1);
  for (int c = 0; c < 200; ++c) ramp.col(c).setTo(20 + c);
  ValidityParams p;
  p.noise_grey_levels = 0.0;
  p.aperture = TextureAperture::kHorizontal;
  const double expected = std::sqrt(1.0 / 12.0) / 8.0;
  EXPECT_NEAR(PredictedFlowSd(ramp, p, TextureScale{0, 8, false}).at<float>(24, 100), expected, 1e-4);
  EXPECT_GT(PredictedFlowSd(ramp, p, TextureScale{0, 8, true}).at<float>(24, 100), 100 * expected);
}

// Left half textured, right half flat: a patch of 8 level pixels reaches 4 of them
// (8 full-resolution pixels at level 1) into the flat half, and without the flatness
// test those pixels would pass; with it, no flat pixel beyond the 3 x 3 neighbourhood
// of the edge (2 level pixels plus the gradient's support) does.
TEST(TextureMask, FlatPixelsBesideTextureAreInvalid) {
  cv::Mat img = Stripes(128, 32, 40.0, 8.0);
  img.colRange(64, 128).setTo(128);
  ValidityParams p;
  p.noise_grey_levels = 0.0;
  p.aperture = TextureAperture::kHorizontal;
  const TextureScale level1{1, 8, false};
  ValidityParams no_flat = p;
  no_flat.min_local_snr = 0.0;
  const cv::Mat loose = TextureMask(img, no_flat, level1), mask = TextureMask(img, p, level1);
  EXPECT_GT(cv::countNonZero(loose.colRange(70, 128)), 0);
  EXPECT_EQ(cv::countNonZero(mask.colRange(70, 128)), 0);
  EXPECT_EQ(cv::countNonZero(mask.colRange(8, 56)), 48 * 32);
  // Flat everywhere: nothing.
  EXPECT_EQ(cv::countNonZero(TextureMask(cv::Mat(32, 64, CV_8UC1, cv::Scalar(90)), p, level1)), 0);
}

// A checkerboard of 4 px squares is textured in both directions at full resolution.
TEST(TextureMask, CheckerboardPassesBothApertures) {
  cv::Mat checker(64, 64, CV_8UC1);
  for (int r = 0; r < 64; ++r)
    for (int c = 0; c < 64; ++c) checker.at<std::uint8_t>(r, c) = ((r / 4 + c / 4) % 2) ? 178 : 78;
  ValidityParams p;
  EXPECT_GT(cv::countNonZero(TextureMask(checker, p)), 0.9 * 64 * 64);
  p.aperture = TextureAperture::kHorizontal;
  EXPECT_GT(cv::countNonZero(TextureMask(checker, p)), 0.9 * 64 * 64);
}

// The relative bound: the stripes of the closed form above under noise of 20 grey
// levels, sd = sqrt(20^2 + 1/12) / sqrt(64 x 40^2 sin^2(pi/8) / 2) = 0.231 px, fail
// the absolute 0.1 px; they are textured where the measured displacement is long
// enough that sd <= rel |flow|, and only there; a NaN flow falls back to the
// absolute bound.
TEST(TextureMask, RelativeBoundAdmitsWeakTextureUnderLongDisplacements) {
  const cv::Mat img = Stripes(96, 48, 40.0, 16.0);
  ValidityParams p;
  p.noise_grey_levels = 20.0;
  p.min_local_snr = 0.0;
  p.aperture = TextureAperture::kHorizontal;
  const TextureScale patch8{0, 8, false};
  const cv::Mat sd = PredictedFlowSd(img, p, patch8);
  const cv::Rect inner(16, 8, 64, 32);
  double lo = 0, hi = 0;
  cv::minMaxLoc(sd(inner), &lo, &hi);
  ASSERT_NEAR(lo, 0.231, 0.005);
  ASSERT_NEAR(hi, 0.231, 0.005);
  EXPECT_EQ(cv::countNonZero(TextureMask(img, p, patch8)(inner)), 0);
  p.max_flow_sd_rel = 0.1;
  const auto flow = [&](float px) { return cv::Mat(img.size(), CV_32FC2, cv::Scalar(0.6 * px, 0.8 * px)); };
  // |flow| with 0.1 |flow| just above the largest sd: every inner pixel; just below the
  // smallest: none. Without a flow the mask is the absolute one.
  EXPECT_EQ(cv::countNonZero(TextureMask(img, p, patch8, flow(static_cast<float>(10.01 * hi)))(inner)),
            inner.area());
  EXPECT_EQ(cv::countNonZero(TextureMask(img, p, patch8, flow(static_cast<float>(9.99 * lo)))(inner)), 0);
  EXPECT_EQ(cv::countNonZero(TextureMask(img, p, patch8)(inner)), 0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(cv::countNonZero(TextureMask(img, p, patch8, flow(nan))(inner)), 0);
  EXPECT_THROW(TextureMask(img, p, patch8, cv::Mat(8, 8, CV_32FC2)), std::invalid_argument);
  p.max_flow_sd_rel = -0.1;
  EXPECT_THROW(TextureMask(img, p, patch8, flow(1.0f)), std::invalid_argument);
}

TEST(TextureMask, RejectsBadInput) {
  EXPECT_THROW(TextureMask(cv::Mat(8, 8, CV_8UC3), {}), std::invalid_argument);
  const cv::Mat g(8, 8, CV_8UC1, cv::Scalar(1));
  EXPECT_THROW(TextureMask(g, {}, TextureScale{-1, 8, false}), std::invalid_argument);
  EXPECT_THROW(TextureMask(g, {}, TextureScale{0, 1, false}), std::invalid_argument);
  ValidityParams p;
  p.noise_grey_levels = -1.0;
  EXPECT_THROW(TextureMask(g, p), std::invalid_argument);
  p = {};
  p.max_flow_sd_px = 0.0;
  EXPECT_THROW(TextureMask(g, p), std::invalid_argument);
  p = {};
  p.min_local_snr = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(TextureMask(g, p), std::invalid_argument);
}

// Uniform forward flow (2, 1) with backward (-2, -1) is consistent wherever the
// end point stays inside; a backward flow that does not cancel is not.
TEST(ForwardBackwardMask, ConsistentAndInconsistentFlows) {
  const cv::Mat fwd(32, 32, CV_32FC2, cv::Scalar(2.0f, 1.0f));
  const cv::Mat bwd(32, 32, CV_32FC2, cv::Scalar(-2.0f, -1.0f));
  const cv::Mat ok = ForwardBackwardMask(fwd, bwd, 0.1);
  // End point inside [0, 31]: columns c + 2 <= 31, rows r + 1 <= 31.
  EXPECT_EQ(cv::countNonZero(ok), 30 * 31);
  EXPECT_EQ(ok.at<std::uint8_t>(0, 0), 255);
  EXPECT_EQ(ok.at<std::uint8_t>(0, 31), 0);
  const cv::Mat wrong(32, 32, CV_32FC2, cv::Scalar(-1.0f, -1.0f));
  EXPECT_EQ(cv::countNonZero(ForwardBackwardMask(fwd, wrong, 0.5)), 0);
  EXPECT_EQ(cv::countNonZero(ForwardBackwardMask(fwd, wrong, 1.5)), 30 * 31);
}

}  // namespace
}  // namespace wallflow::vision
