#pragma once
/// \file
/// Pixel flow (pixels per frame) -> angular flow (rad/s) on the circle and the
/// sphere, through the camera model, with derotation done exactly in ray space.
///
/// Each resampler precomputes, once, where every sample sits in the image and
/// its bilinear taps; per frame it gathers the flow at those taps (one remap),
/// follows each sample's ray to the ray at pixel + flow, rotates that back by
/// the gyro's rotation over the frame (R_C0C1, vision/derotation.h) and turns
/// the displacement into a rate.
///
/// Bilinear and validity-aware: a sample's flow is the weighted mean over its
/// valid taps only, and the sample is valid only if the valid taps carry at
/// least `min_support` of the bilinear weight. Taps outside the image count as
/// invalid.
///
/// The circle's elevation band. CircleFlow is the azimuth rate d(alpha)/dt of
/// world points (control/frames.h). For a body moving horizontally, every
/// point of a vertical surface has d(alpha)/dt equal to that of the point on
/// the horizon below or above it: azimuth depends only on the point's
/// horizontal offset, which is the same for the whole vertical line. So
/// averaging d(alpha)/dt (not the tangent flow dg/dt . e_alpha, which shrinks
/// as cos(beta)) over a band of elevations is exact for vertical walls, the
/// paper's 2D world, as long as the band stays on the wall; rotation other than
/// yaw must have been removed (derotation does that). It is not valid where the
/// band sees a floor, a ceiling or sloped terrain (their azimuth rate changes
/// with elevation), or with vertical velocity: use a zero band (one row at the
/// horizon) or the SphereFlow there.

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Core>

#include "control/circle_flow.h"
#include "control/sphere_flow.h"
#include "vision/camera_model.h"
#include "vision/flow_field.h"

namespace wallflow::vision {

/// Parameters of CircleResampler.
struct CircleResamplerParams {
  std::size_t bearings = 64;          ///< N, a positive multiple of 4 (control::BearingGrid).
  double band_half_height_rad = 0.0;  ///< Elevation band [-h, h] averaged per bearing; 0: horizon only.
  int band_rows = 1;                  ///< Elevations sampled in the band (>= 1; spread evenly over [-h, h]).
  int azimuth_subsamples = 1;         ///< Azimuths per bearing, spread evenly over its cell (>= 1).
  double min_support = 0.75;          ///< Valid bilinear weight needed per sample, (0, 1].
  double min_band_fraction = 0.5;     ///< Valid samples needed per bearing, (0, 1].
};

/// The row timing of a rolling-shutter sensor, for CircleResampler::Resample.
/// Image row y (pixels, continuous, 0 at the top edge) is exposed at the
/// frame's time plus (y / height - 1/2) readout_s: the frame's time is that of
/// its middle row. A sample seen at uv in frame 0 and at uv + f in frame 1 thus
/// spans [t0 + s0, t1 + s1], s0 = shift(uv.y), s1 = shift(uv.y + f.y) (the end
/// row clamped to the image: never beyond half a readout from the pair), and the
/// body turned by rate_B(s0, dt + s1) (rad/s, its mean over [t0 + a, t0 + b]
/// for rate_B(a, b)) over that span's length. readout_s = 0 is a global
/// shutter.
struct RollingShutter {
  double readout_s = 0.0;
  std::function<Eigen::Vector3d(double a_s, double b_s)> rate_B;
};

/// Precomputed bilinear taps of one image point.
struct BilinearTaps {
  std::array<int, 4> index{0, 0, 0, 0};  ///< Flat pixel indices (row * width + col).
  std::array<float, 4> weight{0, 0, 0, 0};
  Eigen::Vector2d uv{0, 0};              ///< The point itself, pixels.
  bool in_view = false;                  ///< The camera sees this point at all.
};

/// Pixel flow -> control::CircleFlow (rad/s, anticlockwise positive, body frame).
/// Value type; the precomputed map is const.
class CircleResampler {
 public:
  /// Throws std::invalid_argument on bad params (naming the field and value).
  CircleResampler(const CameraRig& rig, const CircleResamplerParams& params);

  /// flow: pixels from frame 0 to frame 1, taken dt_s apart (> 0, seconds);
  /// w_WB_B: the gyro's body rate over the interval (rad/s), removed exactly;
  /// pass zero when the flow is already derotated. Bearings the camera does not
  /// see, or sees without enough valid flow, are invalid.
  /// Throws std::invalid_argument on a flow of the wrong size or dt_s <= 0.
  control::CircleFlow Resample(const PixelFlow& flow, double dt_s,
                               const Eigen::Vector3d& w_WB_B = Eigen::Vector3d::Zero()) const;

  /// As above for a rolling-shutter sensor: each sample is derotated with the
  /// body's rotation over its own span (RollingShutter) and its azimuth change
  /// divided by that span's length. The circle's rates are then those at the
  /// middle row's time. Throws std::invalid_argument, as above, and for a
  /// readout_s that is negative, not finite or not below dt_s, or no rate_B.
  control::CircleFlow Resample(const PixelFlow& flow, double dt_s, const RollingShutter& shutter) const;

  const CircleResamplerParams& params() const { return params_; }
  /// Where sample k of bearing i sits in the image (k over band rows x subsamples).
  const BilinearTaps& taps(std::size_t bearing, std::size_t k) const {
    return taps_[bearing * per_bearing_ + k];
  }
  std::size_t samples_per_bearing() const { return per_bearing_; }

 private:
  CameraRig rig_;
  CircleResamplerParams params_;
  std::size_t per_bearing_ = 1;
  std::vector<BilinearTaps> taps_;
  std::vector<double> alpha0_rad_;  ///< Exact azimuth of each sample's ray.

  /// The circle from the flow; span(uv, f, &R_BC0C1, &length_s) gives each
  /// sample's rotation (C1 rays to B0) and span length.
  template <typename Span>
  control::CircleFlow ResampleWith(const PixelFlow& flow, double dt_s, const Span& span) const;
};

/// Parameters of SphereResampler.
struct SphereResamplerParams {
  std::size_t n_azimuth = 32;    ///< Positive multiple of 4 (control::SphereGrid).
  std::size_t n_elevation = 16;  ///< Positive.
  double min_support = 0.75;     ///< Valid bilinear weight needed, (0, 1].
};

/// Pixel flow -> control::SphereFlow: at each grid ray the tangent vector (body
/// frame, rad/s) of the great-circle motion from the ray to the derotated ray
/// at pixel + flow, with length angle / dt. Value type.
class SphereResampler {
 public:
  SphereResampler(const CameraRig& rig, const SphereResamplerParams& params);
  control::SphereFlow Resample(const PixelFlow& flow, double dt_s,
                               const Eigen::Vector3d& w_WB_B = Eigen::Vector3d::Zero()) const;
  const SphereResamplerParams& params() const { return params_; }

 private:
  CameraRig rig_;
  SphereResamplerParams params_;
  std::vector<BilinearTaps> taps_;
};

/// Bilinear taps of image point uv (pixels; pixel centres at integer + 0.5)
/// for a width x height image; columns wrap when `wraps`. Taps outside the
/// image get weight 0.
BilinearTaps MakeBilinearTaps(const Eigen::Vector2d& uv, int width, int height, bool wraps);

}  // namespace wallflow::vision
