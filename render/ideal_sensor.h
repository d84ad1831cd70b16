#pragma once
/// \file
/// The ideal 2D optic-flow sensor (the paper's simulator): exact translational
/// flow at N equally spaced bearings of the body's horizontal plane, from
/// ray-cast ranges, with optional Gaussian noise.

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

#include "control/circle_flow.h"
#include "render/scene.h"

namespace wallflow::render {

/// Checks the flow-noise options shared by the ideal circle and sphere sensors:
/// sigma (rad/s) and rel (fraction of the mean |flow|) finite, >= 0, not both set.
/// Throws std::invalid_argument naming the option.
void ValidateFlowNoise(double sigma_rad_per_s, double rel);

struct IdealSensorParams {
  std::size_t bearings = 80;            ///< N, a positive multiple of 4.
  double noise_sigma_rad_per_s = 0.0;   ///< Absolute Gaussian noise (>= 0).
  double noise_rel = 0.0;               ///< Noise sigma as a fraction of the mean |flow| (>= 0).
};

/// One measurement with what it saw (for logging and tests).
struct IdealMeasurement {
  control::CircleFlow flow{4};  ///< Replaced by each measurement.
  std::vector<float> ranges_m;  ///< Per bearing; +inf where the ray escaped.
  double noise_sigma_rad_per_s = 0.0;  ///< The sigma actually applied.
};

/// Casts horizontal body rays ray_B(alpha_i, 0), alpha_i = 2 pi (i + 1/2) / N,
/// rotated into the world by R_WB from p_WB, and returns the translational flow
///   flow_i = d(alpha_i)/dt = AzimuthalRate(TranslationalFlow(ray_B, r_i, v_WB_B), alpha_i)
/// (vision/motion_field.h), which for v along +x_B is v sin(alpha_i) / r_i.
/// Rotation is not part of the output: the ideal sensor's derotation is exact.
/// A ray that meets a textureless material gives an invalid sample (flow 0,
/// valid 0); a ray that escapes gives a valid zero. Noise: Gaussian with sigma =
/// noise_sigma_rad_per_s, or noise_rel times the mean |flow| over the valid
/// samples of that measurement, added to the valid samples only, drawn from
/// `rng` in bearing order (deterministic for a seeded rng). Holds a reference
/// to the scene, which must outlive it.
class IdealSensor2D {
 public:
  /// Throws std::invalid_argument on a bad bearing count or negative/non-finite
  /// noise, or when both noise kinds are set.
  IdealSensor2D(const render::Scene& scene, const IdealSensorParams& params);

  const IdealSensorParams& params() const { return params_; }
  const control::BearingGrid& grid() const { return grid_; }

  /// R_WB body orientation, p_WB body origin (m), v_WB_B body velocity in B (m/s).
  IdealMeasurement Measure(const Eigen::Matrix3d& R_WB, const Eigen::Vector3d& p_WB,
                           const Eigen::Vector3d& v_WB_B, std::mt19937_64& rng) const;

 private:
  const render::Scene* scene_;
  IdealSensorParams params_;
  control::BearingGrid grid_;
  std::vector<Eigen::Vector3d> rays_B_;
  std::vector<std::uint8_t> textureless_mesh_;  ///< Per mesh: 1 if its material is textureless.
  bool any_textureless_ = false;
};

}  // namespace wallflow::render
