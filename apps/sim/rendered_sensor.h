#pragma once
/// \file
/// The rendered 2D optic-flow sensor: render the camera image at two poses,
/// estimate dense flow, derotate with a (simulated) gyro, resample onto the
/// circle of bearings. Same output type as the ideal sensor
/// (render/ideal_sensor.h), so every controller runs on either.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "control/circle_flow.h"
#include "control/wall_law_2d.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "vision/noise.h"
#include "vision/panorama.h"
#include "vision/resampling.h"

namespace wallflow::loop {

/// How kappa should treat a bearing pair with one member unmeasured when the
/// flow comes from this sensor: kOneSided. In the paper's Section 3 setting (a
/// single wall, sparse flow), of every antipodal pair exactly one ray can meet
/// the wall; the other escapes and its flow is zero by the model (eq. (1) sums
/// a zero), not missing. A camera sees the empty sky as textureless, so the
/// literal kRequireBoth would discard every pair of the single wall and leave
/// the controller blind in the paper's own scenario, while kOneSided
/// reproduces the paper's kappa exactly there. The price: where the
/// unmeasured member is a textureless surface close by (the `gaps` world) the
/// one-sided kappa lacks that surface's flow. docs/vision-accuracy.md measures both.
inline constexpr control::AntipodePolicy kRenderedSensorAntipodePolicy =
    control::AntipodePolicy::kOneSided;

struct RenderedSensorParams {
  /// Camera spec (vision/camera_model.h) and its placement in the body.
  std::string camera = "cylinder:360x48:60";
  Eigen::Matrix3d R_BC = Eigen::Matrix3d::Identity();
  /// Flow method (vision::FlowMethodNames()) and its OpenCV threads.
  std::string flow_method = "dis-fast";  /// Default: docs/vision-accuracy.md, "Choosing".
  int flow_threads = 1;
  /// Changes to the DIS presets for this sensor (every dis-* method): the finest
  /// estimate at half resolution, raw intensities (no patch mean normalisation: a
  /// rendered frame pair has no exposure change, and a brightness ramp then carries
  /// the displacement), two refinement iterations. docs/vision-accuracy.md, "The
  /// rendered 2D sensor's DIS".
  vision::DisOverrides dis{.finest_scale = 1, .variational_refinement_iter = 2,
                           .mean_normalization = 0};
  /// Flow is estimated on the rows the circle reads plus this many above and below
  /// (DIS's context); < 0: on the whole image.
  int flow_row_margin_px = 14;
  /// Texture judged for the horizontal (azimuthal) displacement the circle reads;
  /// noise_grey_levels is the renderer's, 0 (only 8-bit rounding), to which the
  /// constructor adds image_noise_grey_levels.
  vision::CameraFlowParams camera_flow = [] {
    vision::CameraFlowParams p;
    p.validity.noise_grey_levels = 0.0;
    p.validity.aperture = vision::TextureAperture::kHorizontal;
    p.validity.max_flow_sd_rel = 0.1;
    return p;
  }();
  vision::CircleResamplerParams circle{80, 0.0, 1, 1, 0.75, 0.5};
  double image_noise_grey_levels = 0.0;          ///< Sensor noise on each rendered frame (>= 0).
  double gyro_noise_rad_per_s = 0.0;             ///< Per axis, per reading (>= 0).
  Eigen::Vector3d gyro_bias_rad_per_s = Eigen::Vector3d::Zero();
  std::uint64_t seed = 1;                        ///< Seeds the image and gyro noise.
  render::RenderOptions render;
};

/// One measurement and what went into it.
struct RenderedMeasurement {
  control::CircleFlow flow{4};
  vision::PixelFlow pixel_flow;      ///< Estimated, not derotated (pixels per frame).
  render::RenderedFrame frame0, frame1;
  Eigen::Vector3d gyro_w_WB_B = Eigen::Vector3d::Zero();  ///< What the gyro reported (rad/s).
  double flow_ms = 0.0, resample_ms = 0.0, render_ms = 0.0;
};

/// Renders, estimates, derotates and resamples. Holds a reference to the scene
/// (which must outlive it). Not thread-safe (the flow estimator and the noise
/// sources carry state); deterministic for fixed params and call sequence.
class RenderedSensor2D {
 public:
  /// Throws std::invalid_argument on a bad camera spec, flow method or params.
  RenderedSensor2D(const render::Scene& scene, const RenderedSensorParams& params);
  ~RenderedSensor2D();
  RenderedSensor2D(RenderedSensor2D&&) noexcept;
  RenderedSensor2D& operator=(RenderedSensor2D&&) = delete;
  RenderedSensor2D(const RenderedSensor2D&) = delete;
  RenderedSensor2D& operator=(const RenderedSensor2D&) = delete;

  /// The second pose of a body at X_WB0 moving for dt_s with body velocity
  /// v_WB_B (m/s, in B0) and body rate w_WB_B (rad/s):
  /// R_WB1 = R_WB0 exp([w]x dt), p_WB1 = p_WB0 + R_WB0 v dt.
  static Eigen::Isometry3d MovedPose(const Eigen::Isometry3d& X_WB0, const Eigen::Vector3d& v_WB_B,
                                     const Eigen::Vector3d& w_WB_B, double dt_s);

  /// One measurement of the motion from X_WB0 to X_WB1 over dt_s > 0 seconds,
  /// derotated with the gyro's reading of the true rate w_WB_B.
  RenderedMeasurement Measure(const Eigen::Isometry3d& X_WB0, const Eigen::Isometry3d& X_WB1,
                              const Eigen::Vector3d& w_WB_B, double dt_s);

  /// Closed-loop use, one rendered frame per step: renders X_WB and, from the
  /// second call on, returns the flow from the previous frame to this one
  /// (w_WB_B the true body rate over the step, dt_s the step). nullopt on the first call.
  std::optional<RenderedMeasurement> Step(const Eigen::Isometry3d& X_WB,
                                          const Eigen::Vector3d& w_WB_B, double dt_s);

  /// Circle flow of already-estimated pixel flow (e.g. from image files):
  /// derotated with gyro_w_WB_B (as reported), dt_s between the frames.
  control::CircleFlow Resample(const vision::PixelFlow& flow, const Eigen::Vector3d& gyro_w_WB_B,
                               double dt_s) const;

  const RenderedSensorParams& params() const { return params_; }
  const vision::CameraRig& rig() const { return rig_; }
  const render::Renderer& renderer() const { return *renderer_; }
  vision::CameraFlow& camera_flow() { return *camera_flow_; }

 private:
  render::RenderedFrame RenderNoisy(const Eigen::Isometry3d& X_WB, double* ms);
  /// The flow between m's two frames, the gyro's reading of w_WB_B and the circle flow
  /// derotated with it, with their times.
  void EstimateFromFrames(const Eigen::Vector3d& w_WB_B, double dt_s, RenderedMeasurement* m);

  RenderedSensorParams params_;
  vision::CameraRig rig_;
  std::unique_ptr<render::Renderer> renderer_;
  std::unique_ptr<vision::CameraFlow> camera_flow_;
  std::unique_ptr<vision::CircleResampler> resampler_;
  std::unique_ptr<vision::ImageNoise> image_noise_;
  std::unique_ptr<vision::GyroModel> gyro_;
  std::optional<render::RenderedFrame> previous_;
};

/// Adds the rendered sensor's settings to a run's config JSON (summary.json), for
/// any config with these members (the 2D SimConfig and the 3D Sim3DConfig).
template <class Config>
void AddRenderedSensorJson(const Config& c, nlohmann::ordered_json& j) {
  j["camera"] = c.camera;
  j["flow_method"] = c.flow_method;
  j["flow_threads"] = c.flow_threads;
  j["image_noise_grey_levels"] = c.image_noise_grey_levels;
  j["gyro_noise_rad_per_s"] = c.gyro_noise_rad_per_s;
  j["gyro_bias_rad_per_s"] = {c.gyro_bias_rad_per_s.x(), c.gyro_bias_rad_per_s.y(),
                              c.gyro_bias_rad_per_s.z()};
}

}  // namespace wallflow::loop
