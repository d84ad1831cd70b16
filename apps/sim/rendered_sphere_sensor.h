#pragma once
/// \file
/// The rendered 3D optic-flow sensor: an (equirect by default) camera rendered
/// by render::Renderer at each step, dense flow by vision::CameraFlow, derotation
/// with a simulated gyro, and resampling onto the SphereGrid of the body frame B
/// (wall law) and of the pitch frame P (terrain law). The camera, flow and gyro
/// pieces are those of the 2D rendered sensor (apps/sim/rendered_sensor.h,
/// RenderedSensor2D), called, not copied; only the circle is replaced by the
/// two sphere grids (vision::SphereResampler).
///
/// Missing samples. A grid sample whose bilinear taps lack valid flow
/// (textureless surface, forward-backward inconsistent, outside the image) is
/// invalid ("no flow measured"), which WallFollower3D's usable set handles. The
/// sky is the exception: the empty sky is textureless in the image, so the
/// validity mask drops it, but every open-topped world (canyon, terrain) then
/// has no complete elevation band anywhere and the 3D law would be blind. The
/// sky is at infinite range, so its derotated flow is zero by the model (the
/// paper's phi = 0 "otherwise", what the ideal sphere sensor returns for escaped
/// rays). With `sky_is_zero_flow` a sample whose taps all see the sky (the
/// renderer's depth +inf in the frame the flow lives on; a real system would use
/// a sky segmenter, which the flat sky makes trivial) is a valid zero.
///
/// Gaps. The 3D law integrates only complete elevation bands (docs/paper-3d.md,
/// Section 4), and real dense flow leaves scattered holes: the top edges of walls
/// against the sky (occlusion) and distant walls seen at grazing angles (mip-mapped
/// to no texture), each of which costs its azimuth's band and, through the
/// quarter-turn rule, three more. So, per grid column (one azimuth, all elevations), a run of at most
/// `max_gap_fraction` x n_elevation invalid samples with valid samples at both ends
/// (or one end, at a pole) is filled by linear interpolation in elevation between
/// them, projected onto each sample's tangent plane, and marked valid. This is an
/// approximation (it breaks the band rule's exactness for one plane); the agreement
/// with the ideal sensor is measured in tests/apps/closed_loop_3d_rendered_test.cpp.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "apps/sim/closed_loop_3d.h"
#include "apps/sim/rendered_sensor.h"
#include "control/sphere_flow.h"
#include "render/scene.h"
#include "vision/resampling.h"
#include "vision/validity.h"

namespace wallflow::loop {

struct RenderedSphereSensorParams {
  /// Camera spec (vision/camera_model.h) and its placement in the body. The grid
  /// samples the camera does not see are invalid: a full-sphere camera is needed
  /// for complete bands.
  std::string camera = "equirect:256x128";
  Eigen::Matrix3d R_BC = Eigen::Matrix3d::Identity();
  std::string flow_method = "dis-fast";  ///< vision::FlowMethodNames(); as the 2D sensor
  int flow_threads = 1;                  ///< OpenCV threads of the flow estimator (>= 1)
  std::size_t n_azimuth = 64;            ///< sphere grid of B and of P (multiple of 4)
  std::size_t n_elevation = 32;
  double min_support = 0.75;             ///< valid bilinear weight per sample, (0, 1]
  /// DIS as the rendered 2D sensor runs it (half resolution, raw intensities: the
  /// rendered frame pair has no exposure change), without variational refinement.
  /// With OpenCV's preset (quarter resolution, mean-normalised patches) the texture
  /// test below called the low-contrast or dark near walls of the generated worlds
  /// textureless, and a wall that fills a quarter of the azimuths leaves no complete
  /// quarter-turn set of bands: no command at 11 of 30 poses of the development
  /// worlds where the ideal sensor had one (docs/paper-3d.md, "Generated worlds").
  vision::DisOverrides dis{.finest_scale = 1, .variational_refinement_iter = 0,
                           .mean_normalization = 0};
  /// The texture test (vision/validity.h), at the scale DIS matches (texture_scale
  /// unset: the estimator's), both components, 0.1 px without sensor noise (the
  /// constructor adds image_noise_grey_levels), flat pixels beside texture rejected.
  vision::ValidityParams validity{.noise_grey_levels = 0.0, .max_flow_sd_px = 0.1,
                                  .max_flow_sd_rel = 0.0, .min_local_snr = 4.0,
                                  .aperture = vision::TextureAperture::kBoth,
                                  .max_forward_backward_px = 0.0};
  std::optional<vision::TextureScale> texture_scale;
  bool sky_is_zero_flow = true;          ///< see the file comment
  double max_gap_fraction = 0.25;        ///< longest filled run / n_elevation, [0, 1); 0: none
  double image_noise_grey_levels = 0.0;  ///< Gaussian noise on each frame (>= 0)
  double gyro_noise_rad_per_s = 0.0;     ///< gyro white noise, per axis and reading (>= 0)
  Eigen::Vector3d gyro_bias_rad_per_s = Eigen::Vector3d::Zero();  ///< body frame
  std::uint64_t seed = 1;                ///< image and gyro noise
  /// Additive Gaussian noise on the resampled sphere flow (as the ideal sensor's),
  /// drawn from the loop's generator; at most one of the two, both >= 0.
  double flow_noise_rad_per_s = 0.0;
  double flow_noise_rel = 0.0;
};

/// The rendered sensor. Holds a reference to the scene (which must outlive it).
/// Not thread-safe (estimator and noise state); deterministic for fixed params and
/// call sequence, whatever the number of render threads.
class RenderedSphereSensor final : public SphereFlowSensor3D {
 public:
  /// Throws std::invalid_argument on a bad camera spec, flow method, grid or noise.
  RenderedSphereSensor(const render::Scene& scene, const RenderedSphereSensorParams& params);

  /// Closed-loop use (SphereFlowSensor3D): renders the pose and resamples the flow
  /// from the previous frame onto the grids requested, derotated with the gyro's
  /// reading of in.w_WB_B. The flow lives on the previous frame, so it describes the
  /// previous pose (one step of lag, as in the 2D loop). The first call primes the
  /// camera with a frame rendered one step back along +x_B at in.v_WB_B, no rotation.
  void Measure(const SphereSensorInput3D& in, std::mt19937_64& rng) override;
  const control::SphereFlow& flow_B() const override { return flow_B_; }
  const control::SphereFlow& flow_P() const override { return flow_P_; }

  /// One measurement of the motion from X_WB0 to X_WB1 over dt_s (> 0), the true
  /// body rate w_WB_B given to the gyro: both grids, at X_WB0. No flow noise.
  void MeasureBetween(const Eigen::Isometry3d& X_WB0, const Eigen::Isometry3d& X_WB1,
                      const Eigen::Vector3d& w_WB_B, double dt_s);

  /// The last image-level measurement (frames, pixel flow, gyro reading); null before
  /// the first flow.
  const RenderedMeasurement* last_image() const { return last_ ? &*last_ : nullptr; }
  const RenderedSphereSensorParams& params() const { return params_; }
  const control::SphereGrid& grid() const { return flow_B_.grid; }

 private:
  struct Grid {
    vision::SphereResampler resampler;
    std::vector<vision::BilinearTaps> taps;  ///< per grid sample, for the sky test
  };
  Grid MakeGrid(const Eigen::Matrix3d& R_BS) const;
  /// Resamples last_ onto the requested grids, with the sky rule.
  void Resample(bool want_B, bool want_P);

  RenderedSphereSensorParams params_;
  RenderedSensor2D camera_;  ///< render, CameraFlow, gyro (its circle output unused)
  vision::CameraRig rig_;
  Grid grid_B_, grid_P_;
  control::SphereFlow flow_B_, flow_P_;
  std::optional<RenderedMeasurement> last_;
  double last_dt_s_ = 0.0;
  bool primed_ = false;
};

}  // namespace wallflow::loop
