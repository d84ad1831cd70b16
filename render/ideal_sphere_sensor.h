#pragma once
/// \file
/// The ideal 3D optic-flow sensor: exact translational flow on an azimuth x
/// elevation sphere grid (control/sphere_flow.h) from ray-cast ranges, the 3D
/// counterpart of the paper's 80-point simulator, with optional Gaussian noise.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <random>
#include <span>
#include <vector>

#include "control/sphere_flow.h"
#include "render/scene.h"

namespace wallflow::render {

struct IdealSphereSensorParams {
  std::size_t n_azimuth = 64;           ///< positive multiple of 4
  std::size_t n_elevation = 32;         ///< positive
  /// R_BS: the integration frame S of the grid in the body (identity: the wall
  /// follower's frame; control::PitchFrame_R_BP(): the terrain follower's).
  Eigen::Matrix3d R_BS = Eigen::Matrix3d::Identity();
  double noise_sigma_rad_per_s = 0.0;   ///< Gaussian, per vector component (>= 0)
  double noise_rel = 0.0;               ///< sigma as a fraction of the mean |flow| (>= 0)
};

/// One measurement and what it saw.
struct IdealSphereMeasurement {
  control::SphereFlow flow{4, 1};  ///< grid and vectors in S
  std::vector<float> ranges_m;     ///< per sample, +inf where the ray escaped
  double noise_sigma_rad_per_s = 0.0;  ///< the sigma actually applied
  /// Scratch reused by MeasureInto (world directions, hits): no per-step allocation.
  std::vector<Eigen::Vector3f> scratch_dirs_W;
  std::vector<std::optional<render::Hit>> scratch_hits;
};

/// Adds Gaussian noise to the valid samples of `flow` (vectors in the grid's frame):
/// per component, projected onto the tangent plane at the sample's ray, sigma =
/// sigma_rad_per_s, or rel times the mean |flow| over the valid samples with nonzero
/// flow when rel > 0, drawn from rng in sample order. rays: the grid's unit rays in
/// sample order if precomputed (empty: computed here). Returns the sigma applied.
double AddSphereFlowNoise(control::SphereFlow& flow, double sigma_rad_per_s, double rel,
                          std::mt19937_64& rng, std::span<const Eigen::Vector3d> rays = {});

/// For every grid sample the body ray R_BS ray_S(a_i, b_j), rotated into the world
/// by R_WB from p_WB, is cast; the flow is -(v - (v.g) g) / r in S (vision/
/// motion_field.h TranslationalFlow, v = R_SB v_WB_B). A ray meeting a textureless
/// material is invalid (flow 0, valid 0); a ray that escapes is a valid zero (the
/// paper's phi = 0 "otherwise"), which the band integral needs. Noise: Gaussian on
/// each component of the valid samples, projected onto the tangent plane, sigma =
/// noise_sigma_rad_per_s or noise_rel times the mean |flow| over the valid samples
/// with nonzero flow, drawn from `rng` in sample order. Holds a reference to the
/// scene, which must outlive it. Thread-compatible (const Measure).
class IdealSphereSensor {
 public:
  /// Throws std::invalid_argument on a bad grid, a non-rotation R_BS, or negative /
  /// non-finite noise, or both noise kinds set.
  IdealSphereSensor(const render::Scene& scene, const IdealSphereSensorParams& params);

  const IdealSphereSensorParams& params() const { return params_; }
  const control::SphereGrid& grid() const { return grid_; }

  /// R_WB body orientation, p_WB body origin (m), v_WB_B body velocity in B (m/s).
  IdealSphereMeasurement Measure(const Eigen::Matrix3d& R_WB, const Eigen::Vector3d& p_WB,
                                 const Eigen::Vector3d& v_WB_B, std::mt19937_64& rng) const;
  /// The same into `out`, reusing its buffers (same bits as Measure).
  void MeasureInto(const Eigen::Matrix3d& R_WB, const Eigen::Vector3d& p_WB,
                   const Eigen::Vector3d& v_WB_B, std::mt19937_64& rng,
                   IdealSphereMeasurement* out) const;
  /// a.MeasureInto(.., out_a) then b.MeasureInto(.., out_b) with both grids' rays
  /// cast in one call (same bits; the noise of a drawn before b's). a and b must
  /// share the scene.
  static void MeasureBoth(const IdealSphereSensor& a, const IdealSphereSensor& b,
                          const Eigen::Matrix3d& R_WB, const Eigen::Vector3d& p_WB,
                          const Eigen::Vector3d& v_WB_B, std::mt19937_64& rng,
                          IdealSphereMeasurement* out_a, IdealSphereMeasurement* out_b);

 private:
  const render::Scene* scene_;
  IdealSphereSensorParams params_;
  control::SphereGrid grid_;
  void Prepare(IdealSphereMeasurement* m) const;
  void Directions_W(const Eigen::Matrix3d& R_WB, Eigen::Vector3f* dirs_W) const;
  /// Ranges (and textureless validity) of the rays dirs_W[0, n) into m.
  void Cast(const Eigen::Vector3d& p_WB, std::span<const Eigen::Vector3f> dirs_W,
            std::span<float> ranges_m, std::span<std::uint8_t> valid,
            std::vector<std::optional<render::Hit>>* hits) const;
  void FlowAndNoise(const Eigen::Vector3d& v_WB_B, std::mt19937_64& rng,
                    IdealSphereMeasurement* m) const;

  std::vector<Eigen::Vector3d> rays_S_;
  std::vector<std::uint8_t> textureless_mesh_;
  bool any_textureless_ = false;
};

}  // namespace wallflow::render
