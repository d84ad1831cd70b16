#include "vision/noise.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace wallflow::vision {
namespace {
double CheckSigma(double sigma, const char* what) {
  if (!(sigma >= 0.0) || !std::isfinite(sigma)) {
    throw std::invalid_argument(std::string(what) + " must be finite and >= 0, got " +
                                std::to_string(sigma));
  }
  return sigma;
}
}  // namespace

ImageNoise::ImageNoise(double sigma_grey_levels, std::uint64_t seed)
    : sigma_(CheckSigma(sigma_grey_levels, "image noise sigma (grey levels)")), rng_(seed) {}

cv::Mat ImageNoise::Apply(const cv::Mat& grey) {
  if (grey.type() != CV_8UC1) throw std::invalid_argument("image noise: image must be CV_8UC1");
  cv::Mat out = grey.clone();
  if (sigma_ == 0.0) return out;
  std::normal_distribution<double> n(0.0, sigma_);
  for (int r = 0; r < out.rows; ++r) {
    auto* p = out.ptr<std::uint8_t>(r);
    for (int c = 0; c < out.cols; ++c) {
      p[c] = std::uint8_t(std::clamp(std::lround(p[c] + n(rng_)), 0L, 255L));
    }
  }
  return out;
}

PixelFlowNoise::PixelFlowNoise(double sigma_px_per_frame, std::uint64_t seed)
    : sigma_(CheckSigma(sigma_px_per_frame, "flow noise sigma (px/frame)")), rng_(seed) {}

PixelFlow PixelFlowNoise::Apply(const PixelFlow& flow) {
  PixelFlow out{flow.flow_px_per_frame.clone(), flow.valid.clone()};
  if (sigma_ == 0.0) return out;
  std::normal_distribution<double> n(0.0, sigma_);
  for (int r = 0; r < out.height(); ++r) {
    auto* f = out.flow_px_per_frame.ptr<cv::Vec2f>(r);
    for (int c = 0; c < out.width(); ++c) {
      f[c][0] += float(n(rng_));
      f[c][1] += float(n(rng_));
    }
  }
  return out;
}

CircleFlowNoise::CircleFlowNoise(double sigma, bool relative, std::uint64_t seed)
    : sigma_(CheckSigma(sigma, relative ? "relative flow noise" : "flow noise sigma (rad/s)")),
      relative_(relative),
      rng_(seed) {}

CircleFlowNoise CircleFlowNoise::Absolute(double sigma_rad_per_s, std::uint64_t seed) {
  return CircleFlowNoise(sigma_rad_per_s, false, seed);
}
CircleFlowNoise CircleFlowNoise::Relative(double fraction_of_mean, std::uint64_t seed) {
  return CircleFlowNoise(fraction_of_mean, true, seed);
}

control::CircleFlow CircleFlowNoise::Apply(const control::CircleFlow& flow) {
  control::CircleFlow out = flow;
  double sigma = sigma_;
  if (relative_) {
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < flow.size(); ++i) {
      if (!flow.valid[i]) continue;
      sum += std::abs(flow.flow_rad_per_s[i]);
      ++n;
    }
    sigma = n > 0 ? sigma_ * sum / double(n) : 0.0;
  }
  if (sigma == 0.0) return out;
  std::normal_distribution<double> d(0.0, sigma);
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out.valid[i]) out.flow_rad_per_s[i] += d(rng_);
  }
  return out;
}

GyroModel::GyroModel(double sigma_rad_per_s, const Eigen::Vector3d& bias_rad_per_s,
                     std::uint64_t seed)
    : sigma_(CheckSigma(sigma_rad_per_s, "gyro noise sigma (rad/s)")),
      bias_(bias_rad_per_s),
      rng_(seed) {
  if (!bias_.allFinite()) throw std::invalid_argument("gyro bias must be finite");
}

Eigen::Vector3d GyroModel::Measure(const Eigen::Vector3d& w_WB_B) {
  Eigen::Vector3d w = w_WB_B + bias_;
  if (sigma_ == 0.0) return w;
  std::normal_distribution<double> n(0.0, sigma_);
  for (int k = 0; k < 3; ++k) w[k] += n(rng_);
  return w;
}

}  // namespace wallflow::vision
