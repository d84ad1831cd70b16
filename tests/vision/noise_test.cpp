// Seeded noise sources: the right spread (sample statistics against sigma),
// the same bits for the same seed, and invalid samples left alone.
#include "vision/noise.h"

#include <gtest/gtest.h>

#include <cmath>

namespace wallflow::vision {
namespace {

// Sample std of n Gaussian draws has relative standard error 1/sqrt(2n); with
// n = 40000, 5 standard errors is 1.8 %.
constexpr double kStdRelTol = 0.018;

TEST(ImageNoise, SpreadAndDeterminism) {
  const cv::Mat grey(200, 200, CV_8UC1, cv::Scalar(128));
  ImageNoise a(5.0, 42), b(5.0, 42), c(5.0, 43);
  const cv::Mat na = a.Apply(grey), nb = b.Apply(grey), nc = c.Apply(grey);
  EXPECT_EQ(cv::norm(na, nb, cv::NORM_INF), 0.0) << "same seed, same bits";
  EXPECT_GT(cv::norm(na, nc, cv::NORM_INF), 0.0) << "another seed, another draw";
  cv::Scalar mean, std;
  cv::meanStdDev(na, mean, std);
  // Rounding to integers adds variance 1/12.
  EXPECT_NEAR(std[0], std::sqrt(25.0 + 1.0 / 12.0), kStdRelTol * 5.0);
  EXPECT_NEAR(mean[0], 128.0, 5.0 * 5.0 / 200.0);
  EXPECT_EQ(cv::norm(ImageNoise(0.0, 1).Apply(grey), grey, cv::NORM_INF), 0.0);
  EXPECT_THROW(ImageNoise(-1.0, 1), std::invalid_argument);
}

TEST(CircleFlowNoise, RelativeSigmaAndInvalidUntouched) {
  control::CircleFlow f(40000);
  for (std::size_t i = 0; i < f.size(); ++i) f.flow_rad_per_s[i] = (i % 2) ? 0.3 : -0.1;  // mean |flow| 0.2
  f.valid[7] = 0;
  f.flow_rad_per_s[7] = 99.0;
  auto noise = CircleFlowNoise::Relative(0.1, 5);
  const control::CircleFlow n = noise.Apply(f);
  EXPECT_EQ(n.flow_rad_per_s[7], 99.0);
  EXPECT_EQ(n.valid[7], 0);
  double sq = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (!f.valid[i]) continue;
    const double d = n.flow_rad_per_s[i] - f.flow_rad_per_s[i];
    sq += d * d;
    ++count;
  }
  const double mean_abs = (0.3 * (f.size() / 2) + 0.1 * (f.size() / 2 - 1)) / double(count);
  EXPECT_NEAR(std::sqrt(sq / count), 0.1 * mean_abs, kStdRelTol * 0.1 * mean_abs);
}

TEST(GyroModel, BiasAndNoise) {
  const Eigen::Vector3d bias(0.01, -0.02, 0.005);
  GyroModel g(0.003, bias, 9);
  const Eigen::Vector3d w(0.1, 0.2, 0.3);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  const int n = 20000;
  for (int k = 0; k < n; ++k) sum += g.Measure(w);
  // Mean of n draws: standard error 0.003 / sqrt(n) = 2.1e-5; 5 of them.
  EXPECT_LT((sum / n - (w + bias)).cwiseAbs().maxCoeff(), 5 * 0.003 / std::sqrt(double(n)));
  EXPECT_EQ(GyroModel(0.0, Eigen::Vector3d::Zero(), 1).Measure(w), w);
}

}  // namespace
}  // namespace wallflow::vision
