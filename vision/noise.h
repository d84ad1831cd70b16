#pragma once
/// \file
/// Seeded noise sources for benchmarks: image sensor noise, flow noise, gyro
/// noise and bias. Each owns a std::mt19937_64 seeded explicitly, so a run is a
/// function of its seeds; each draw advances the generator (move or copy a
/// source to fork its stream). Zero sigma leaves the input unchanged and draws nothing.

#include <cstdint>
#include <random>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "control/circle_flow.h"
#include "vision/flow_field.h"

namespace wallflow::vision {

/// Additive Gaussian noise on 8-bit grey pixel values, rounded and clamped to [0, 255].
class ImageNoise {
 public:
  /// sigma_grey_levels >= 0 (8-bit levels). Throws std::invalid_argument otherwise.
  ImageNoise(double sigma_grey_levels, std::uint64_t seed);
  /// A noisy copy of grey (CV_8UC1).
  cv::Mat Apply(const cv::Mat& grey);

 private:
  double sigma_;
  std::mt19937_64 rng_;
};

/// Additive Gaussian noise on dense pixel flow, each component, pixels per frame.
class PixelFlowNoise {
 public:
  PixelFlowNoise(double sigma_px_per_frame, std::uint64_t seed);
  PixelFlow Apply(const PixelFlow& flow);

 private:
  double sigma_;
  std::mt19937_64 rng_;
};

/// Additive Gaussian noise on the valid samples of a CircleFlow, rad/s: either
/// absolute (sigma_rad_per_s) or relative to the mean |flow| of the valid
/// samples of each measurement (sigma = fraction * mean |flow|, the paper's
/// 0.003 vs 0.0258 is a fraction of about 0.116). Invalid samples stay invalid.
class CircleFlowNoise {
 public:
  static CircleFlowNoise Absolute(double sigma_rad_per_s, std::uint64_t seed);
  static CircleFlowNoise Relative(double fraction_of_mean, std::uint64_t seed);
  control::CircleFlow Apply(const control::CircleFlow& flow);

 private:
  CircleFlowNoise(double sigma, bool relative, std::uint64_t seed);
  double sigma_;
  bool relative_;
  std::mt19937_64 rng_;
};

/// A gyro: reports w_WB_B + bias_B + white noise (each axis, rad/s).
class GyroModel {
 public:
  /// sigma_rad_per_s >= 0 per axis and per reading; bias_rad_per_s constant, body frame.
  GyroModel(double sigma_rad_per_s, const Eigen::Vector3d& bias_rad_per_s, std::uint64_t seed);
  Eigen::Vector3d Measure(const Eigen::Vector3d& w_WB_B);

 private:
  double sigma_;
  Eigen::Vector3d bias_;
  std::mt19937_64 rng_;
};

}  // namespace wallflow::vision
