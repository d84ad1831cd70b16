// Dense flow estimators: the name registry, the input guards, and accuracy on a
// real, independently made benchmark pair (Middlebury RubberWhale, whose ground
// truth came from hidden fluorescent texture, Baker et al. IJCV 2011).
#include "tests/vision/method_test_name.h"
#include "vision/flow_estimator.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "vision/flow_metrics.h"

namespace wallflow::vision {
namespace {

constexpr double kPi = 3.14159265358979323846;

const std::string kDir = std::string(WALLFLOW_SOURCE_DIR) + "/data/middlebury/RubberWhale/";

struct Pair {
  cv::Mat grey0, grey1, truth;
};

const Pair& RubberWhale() {
  static const Pair pair = [] {
    Pair p;
    p.grey0 = cv::imread(kDir + "frame10.png", cv::IMREAD_GRAYSCALE);
    p.grey1 = cv::imread(kDir + "frame11.png", cv::IMREAD_GRAYSCALE);
    p.truth = cv::readOpticalFlow(kDir + "flow10.flo");
    return p;
  }();
  return pair;
}

TEST(FlowEstimator, UnknownNameListsKnownOnes) {
  try {
    MakeFlowEstimator("lucas-kanade");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("lucas-kanade"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("dis-fast"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("deepflow"));
  }
}

TEST(FlowEstimator, EveryNameMakesAnEstimator) {
  for (const auto& name : FlowMethodNames()) {
    auto est = MakeFlowEstimator(name);
    EXPECT_EQ(est->name(), name);
  }
}

TEST(FlowEstimator, RejectsTooSmallMismatchedAndColourImages) {
  auto est = MakeFlowEstimator("dis-ultrafast");
  const cv::Mat tiny(8, 8, CV_8UC1, cv::Scalar(0));
  EXPECT_THAT([&] { est->Estimate(tiny, tiny); },
              ::testing::ThrowsMessage<std::invalid_argument>(::testing::HasSubstr("too small")));
  const cv::Mat a(64, 64, CV_8UC1, cv::Scalar(0)), b(64, 32, CV_8UC1, cv::Scalar(0));
  EXPECT_THAT([&] { est->Estimate(a, b); },
              ::testing::ThrowsMessage<std::invalid_argument>(::testing::HasSubstr("differ")));
  // OpenCV 4.6's PCAFlow corrupts its heap on 48-row images: refused up front.
  const cv::Mat band(48, 450, CV_8UC1, cv::Scalar(0));
  EXPECT_THAT([&] { MakeFlowEstimator("pcaflow")->Estimate(band, band); },
              ::testing::ThrowsMessage<std::invalid_argument>(::testing::HasSubstr(">= 64")));
  const cv::Mat colour(64, 64, CV_8UC3, cv::Scalar(0, 0, 0));
  EXPECT_THAT([&] { est->Estimate(colour, colour); },
              ::testing::ThrowsMessage<std::invalid_argument>(::testing::HasSubstr("grey")));
}

// One instance reused across image sizes (the trap that crashed DIS): the
// estimator recreates its OpenCV object, so a known shift is recovered at
// every size in turn, including a small one after a large one.
TEST(FlowEstimator, ReuseAcrossSizesRecoversAShift) {
  auto est = MakeFlowEstimator("dis-fast");
  const Pair& p = RubberWhale();
  for (int side : {256, 48, 128, 48}) {
    cv::Mat crop = p.grey0(cv::Rect(100, 100, side + 2, side));
    cv::Mat g0 = crop(cv::Rect(2, 0, side, side)).clone();
    cv::Mat g1 = crop(cv::Rect(0, 0, side, side)).clone();  // content moves 2 px right
    const PixelFlow f = est->Estimate(g0, g1);
    const cv::Scalar mean = cv::mean(f.flow_px_per_frame);
    // Away from the borders, where the new column appears, DIS recovers an
    // integer translation to a small fraction of a pixel on this texture.
    constexpr double kShiftTol_px = 0.25;
    EXPECT_NEAR(mean[0], 2.0, kShiftTol_px) << "side=" << side;
    EXPECT_NEAR(mean[1], 0.0, kShiftTol_px) << "side=" << side;
  }
}

TEST(FlowEstimator, SameInputSameBits) {
  const Pair& p = RubberWhale();
  for (int threads : {1, 2}) {
    auto a = MakeFlowEstimator("dis-medium", {threads});
    auto b = MakeFlowEstimator("dis-medium", {threads});
    const cv::Mat fa = a->Estimate(p.grey0, p.grey1).flow_px_per_frame;
    const cv::Mat fb = b->Estimate(p.grey0, p.grey1).flow_px_per_frame;
    EXPECT_EQ(cv::norm(fa, fb, cv::NORM_INF), 0.0) << "threads=" << threads;
  }
}

// The overrides reach OpenCV's DIS and the scale the texture test uses; the other
// methods match at full resolution; out-of-range overrides are refused.
TEST(DisOverrides, AppliedAndReportedAsTheTextureScale) {
  const TextureScale preset = MakeFlowEstimator("dis-fast")->texture_scale();
  EXPECT_EQ(preset.level, 2);  // OpenCV's PRESET_FAST
  EXPECT_EQ(preset.patch_px, 8);
  EXPECT_TRUE(preset.zero_mean);
  const TextureScale changed =
      MakeFlowEstimator("dis-fast", {}, DisOverrides{1, 12, 6, 2, 0})->texture_scale();
  EXPECT_EQ(changed.level, 1);
  EXPECT_EQ(changed.patch_px, 12);
  EXPECT_FALSE(changed.zero_mean);
  const TextureScale other = MakeFlowEstimator("farneback", {}, DisOverrides{1, 12, 6, 2, 0})->texture_scale();
  EXPECT_EQ(other.level, 0);
  EXPECT_FALSE(other.zero_mean);
  EXPECT_THROW(MakeFlowEstimator("dis-fast", {}, DisOverrides{9, -1, -1, -1, -1}), std::invalid_argument);
  EXPECT_THROW(MakeFlowEstimator("dis-fast", {}, DisOverrides{-1, 8, 9, -1, -1}), std::invalid_argument);
  EXPECT_THROW(MakeFlowEstimator("dis-fast", {}, DisOverrides{-1, -1, -1, -1, 2}), std::invalid_argument);
}

// A brightness ramp (0.6 grey levels per pixel) under a weak texture (amplitude 2,
// period 40 px), shifted by exactly 1.3 px (both frames drawn from the closed form).
// Mean-normalised patches discard the ramp, i.e. most of what the patch knows about a
// horizontal shift, and DIS at half resolution then underestimates it (measured: mean
// 0.84 px, RMS error 0.47 px); matching raw intensities recovers it (1.31 px, 0.03 px).
TEST(DisOverrides, RawIntensitiesTrackAShiftedBrightnessRamp) {
  constexpr double kShift = 1.3;
  const auto draw = [](double d) {
    cv::Mat m(48, 256, CV_8UC1);
    for (int r = 0; r < m.rows; ++r) {
      for (int c = 0; c < m.cols; ++c) {
        const double x = c - d;
        m.at<std::uint8_t>(r, c) = cv::saturate_cast<std::uint8_t>(
            40.0 + 0.6 * x + 2.0 * std::sin(2 * kPi * x / 40.0) * std::cos(2 * kPi * r / 52.0));
      }
    }
    return m;
  };
  const cv::Mat g0 = draw(0.0), g1 = draw(kShift);
  const auto rms_error = [&](int mean_normalization) {
    auto est = MakeFlowEstimator("dis-fast", {}, DisOverrides{1, -1, -1, 2, mean_normalization});
    const cv::Mat u = est->Estimate(g0, g1).flow_px_per_frame(cv::Rect(24, 8, 208, 32));
    double sq = 0;
    for (int r = 0; r < u.rows; ++r)
      for (int c = 0; c < u.cols; ++c) sq += std::pow(u.at<cv::Vec2f>(r, c)[0] - kShift, 2);
    return std::sqrt(sq / double(u.total()));
  };
  EXPECT_LT(rms_error(0), 0.06);
  EXPECT_GT(rms_error(1), 0.2);
}

// Published limits of OpenCV's own accuracy tests on this pair (RMS endpoint
// error over the known pixels, opencv_contrib optflow/video test_OF_accuracy):
// DIS ultrafast 0.86 px, fast 0.74, medium 0.49. The fast methods run on the
// full 584x388 pair here; the slow ones are in flow_estimator_slow_test.cpp.
struct Limit {
  const char* method;
  double rms_epe_limit_px;
};

class MiddleburyFast : public ::testing::TestWithParam<Limit> {};

TEST_P(MiddleburyFast, RmsEndpointErrorWithinPublishedLimit) {
  const Pair& p = RubberWhale();
  ASSERT_FALSE(p.grey0.empty()) << kDir;
  ASSERT_FALSE(p.truth.empty()) << kDir;
  auto est = MakeFlowEstimator(GetParam().method);
  const PixelFlow f = est->Estimate(p.grey0, p.grey1);
  const EndpointError e = ComputeEndpointError(f.flow_px_per_frame, p.truth);
  EXPECT_GT(e.count, 0.9 * p.truth.total()) << "most pixels have known truth";
  EXPECT_LE(e.rms_px, GetParam().rms_epe_limit_px) << GetParam().method << " mean " << e.mean_px;
}

INSTANTIATE_TEST_SUITE_P(Opencv, MiddleburyFast,
                         ::testing::Values(Limit{"dis-ultrafast", 0.86}, Limit{"dis-fast", 0.74},
                                           Limit{"dis-medium", 0.49}),
                         [](const auto& param_info) {
                           return testing::MethodTestName(param_info.param.method);
                         });

}  // namespace
}  // namespace wallflow::vision
