// Mip-mapped textures and the baked procedural tile, against hand-computed
// texel averages and the noise's defining properties.
#include "render/texture.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>
#include <opencv2/core.hpp>

namespace wallflow::render {
namespace {

// Float arithmetic on values in [0, 1]: a few ulps.
constexpr float kTol = 1e-6f;

cv::Mat Checker(int n, int square) {
  cv::Mat img(n, n, CV_8UC3);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c)
      img.at<cv::Vec3b>(r, c) = ((r / square + c / square) % 2) ? cv::Vec3b(255, 255, 255) : cv::Vec3b(0, 0, 0);
  return img;
}

TEST(MipTexture, BilinearAtTexelCentresReturnsTexels) {
  cv::Mat img(4, 8, CV_8UC3);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 8; ++c) img.at<cv::Vec3b>(r, c) = cv::Vec3b(c * 30, r * 60, 7);
  const MipTexture t(img);
  EXPECT_EQ(t.width(), 8);
  EXPECT_EQ(t.height(), 4);
  EXPECT_EQ(t.num_levels(), 4);  // 8x4, 4x2, 2x1, 1x1
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 8; ++c) {
      // Texel (c, r) centre: s = (c + 0.5) / 8, t = 1 - (r + 0.5) / 4 (t = 1 is the top row).
      const Eigen::Vector3f v = t.Sample((c + 0.5f) / 8, 1.0f - (r + 0.5f) / 4, 1.0f);
      EXPECT_NEAR(v[0], c * 30 / 255.0f, kTol);
      EXPECT_NEAR(v[1], r * 60 / 255.0f, kTol);
      EXPECT_NEAR(v[2], 7 / 255.0f, kTol);
    }
  }
  // Halfway between texel centres (0,0) and (1,0): the mean of the two.
  EXPECT_NEAR(t.Sample(1.0f / 8, 1.0f - 0.5f / 4, 1.0f)[0], 15 / 255.0f, kTol);
  // Repeat addressing: one period to the left is the same point.
  EXPECT_NEAR(t.Sample(-1.0f + 3.5f / 8, 0.5f, 1.0f)[0], t.Sample(3.5f / 8, 0.5f, 1.0f)[0], kTol);
}

TEST(MipTexture, PyramidLevelsAreBoxAverages) {
  const MipTexture t(Checker(16, 1));
  // Level 1 of a one-texel checkerboard: every 2x2 block averages to 0.5.
  for (float s : {0.1f, 0.33f, 0.8f}) {
    EXPECT_NEAR(t.SampleLevel(s, 0.4f, 1)[0], 0.5f, kTol);
  }
  // A footprint of the whole texture samples the 1x1 level: the mean.
  EXPECT_NEAR(t.Sample(0.3f, 0.7f, 1000.0f)[1], 0.5f, kTol);
  // Between levels the sample blends linearly, with the level of detail linear in
  // the footprint between powers of two: 3 texels is level 1.5.
  const MipTexture ramp(Checker(16, 4));
  const float s = 0.03f, tt = 0.97f;
  const float l1 = ramp.SampleLevel(s, tt, 1)[0], l2 = ramp.SampleLevel(s, tt, 2)[0];
  EXPECT_NEAR(ramp.Sample(s, tt, 3.0f)[0], 0.5f * (l1 + l2), 1e-5f);
  // Exactly at a power of two: that level alone.
  EXPECT_NEAR(ramp.Sample(s, tt, 4.0f)[0], ramp.SampleLevel(s, tt, 2)[0], 1e-6f);
}

TEST(MipTexture, RejectsEmptyAndUnsupportedImages) {
  EXPECT_THROW(MipTexture(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(MipTexture(cv::Mat(4, 4, CV_16UC1)), std::invalid_argument);
}

TEST(ProceduralTexture, NoiseIsPeriodicAndDeterministic) {
  for (double x : {0.013, 0.5, 0.77}) {
    for (double y : {0.2, 0.901}) {
      EXPECT_FLOAT_EQ(ProceduralNoise(x, y, 3), ProceduralNoise(x + 1.0, y, 3));
      EXPECT_FLOAT_EQ(ProceduralNoise(x, y, 3), ProceduralNoise(x, y - 2.0, 3));
      EXPECT_EQ(ProceduralNoise(x, y, 3), ProceduralNoise(x, y, 3));
    }
  }
  EXPECT_NE(ProceduralNoise(0.3, 0.3, 1), ProceduralNoise(0.3, 0.3, 2));
}

TEST(ProceduralTexture, TileHasContrastAtEveryScaleAndFiltersToTheMean) {
  ProceduralTexture p;
  p.enabled = true;
  p.feature_size_m = 0.25;
  p.seed = 9;
  const ProceduralTile tile(p);
  EXPECT_DOUBLE_EQ(tile.period_m(), 2.0);
  // Statistics over the tile at level 0: mean 0.55, sd ~0.2 (clipping trims it a little).
  const int n = ProceduralTile::kResolution;
  double sum = 0, sum2 = 0, fine = 0;
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      const double u = (c + 0.5) / n * tile.period_m(), v = (r + 0.5) / n * tile.period_m();
      const double g = tile.Sample(u, v, 0.0)[0];
      sum += g;
      sum2 += g * g;
      // Contrast at the finest octave (cells of 4 texels): neighbours 2 texels apart differ.
      const double g2 = tile.Sample(u + 2.0 * tile.period_m() / n, v, 0.0)[0];
      fine += std::abs(g2 - g);
    }
  }
  const double count = double(n) * n;
  const double mean = sum / count, sd = std::sqrt(sum2 / count - mean * mean);
  EXPECT_NEAR(mean, 0.55, 0.01);
  EXPECT_GT(sd, 0.17);
  EXPECT_GT(fine / count, 0.03) << "finest octave too weak for flow";
  // A footprint much wider than the period returns the tile mean everywhere: no shimmer.
  for (double u : {0.1, 7.3, -3.0}) {
    EXPECT_NEAR(tile.Sample(u, 0.37 * u, 100.0)[0], mean, 1e-4);
  }
}

TEST(ProceduralTexture, RejectsNonPositiveFeatureSize) {
  ProceduralTexture p;
  p.feature_size_m = 0.0;
  EXPECT_THROW(ProceduralTile{p}, std::invalid_argument);
}

// The one-channel fast path of Sample must give the bits of the generic
// three-channel path on the same image replicated in B, G and R.
TEST(MipTexture, GreyFastPathMatchesThreeChannelPath) {
  cv::Mat grey(37, 53, CV_32FC1);
  for (int r = 0; r < grey.rows; ++r) {
    for (int c = 0; c < grey.cols; ++c) grey.at<float>(r, c) = static_cast<float>((r * 31 + c * 17) % 97) / 96.0f;
  }
  cv::Mat bgr;
  cv::merge(std::vector<cv::Mat>{grey, grey, grey}, bgr);
  const MipTexture one = MipTexture::FromFloat(grey), three = MipTexture::FromFloat(bgr);
  for (float footprint : {0.0f, 0.7f, 1.0f, 1.3f, 2.0f, 3.0f, 5.5f, 17.0f, 1e6f}) {
    for (int k = 0; k < 50; ++k) {
      const float s = -1.3f + 0.137f * k, t = 2.1f - 0.093f * k;
      const Eigen::Vector3f a = one.Sample(s, t, footprint), b = three.Sample(s, t, footprint);
      EXPECT_EQ(a[0], b[0]) << "footprint " << footprint << " s " << s << " t " << t;
      EXPECT_EQ(a[2], b[2]);
    }
  }
}

// The batch sampler the renderer uses gives Sample's bits lane by lane.
TEST(MipTexture, SampleGreyMatchesSample) {
  cv::Mat grey(64, 48, CV_32FC1);
  for (int r = 0; r < grey.rows; ++r) {
    for (int c = 0; c < grey.cols; ++c) grey.at<float>(r, c) = static_cast<float>((r * 13 + c * 29) % 89) / 88.0f;
  }
  const MipTexture tex = MipTexture::FromFloat(grey);
  std::vector<float> s, t, footprint;
  for (int k = 0; k < 200; ++k) {
    s.push_back(-2.3f + 0.0371f * k);
    t.push_back(1.7f - 0.0213f * k);
    footprint.push_back(k % 9 == 0 ? 0.0f : 0.25f * static_cast<float>(k % 40));
  }
  std::vector<float> out(s.size());
  tex.SampleGrey(s.data(), t.data(), footprint.data(), static_cast<int>(s.size()), out.data());
  for (std::size_t k = 0; k < s.size(); ++k) {
    EXPECT_EQ(out[k], tex.Sample(s[k], t[k], footprint[k])[0]) << k;
  }
  const MipTexture colour = MipTexture::FromFloat(cv::Mat(4, 4, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5)));
  EXPECT_THROW(colour.SampleGrey(s.data(), t.data(), footprint.data(), 1, out.data()), std::logic_error);
}

}  // namespace
}  // namespace wallflow::render
