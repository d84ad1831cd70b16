#pragma once
/// \file
/// Camera models: pixel <-> unit ray, both ways, for panoramic, fisheye and
/// pinhole cameras. Shared by the renderer (ray generation, true flow) and the
/// vision path (derotation, resampling): one implementation.
///
/// Camera frame C is FLU like the body: the optical axis is +x_C, +y_C points to
/// the image's left, +z_C up. With R_BC = identity a fisheye or pinhole camera
/// looks along the body's +x. Models defined in OpenCV's (right, down, forward)
/// frame (Kannala-Brandt) convert internally.
///
/// Pixel centres sit at integer + 0.5: pixel (col, row) covers
/// [col, col+1) x [row, row+1) and its centre is (col + 0.5, row + 0.5).
///
/// Panoramas follow the 360-video layout (DESIGN.md): for equirect WxH,
/// alpha = pi (1 - 2u/W), beta = pi (1/2 - v/H), so the centre column looks along
/// +x_C, columns to the right look right, the top row looks up.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string>

namespace wallflow::vision {

enum class Projection {
  kEquirect,      ///< equirect:WxH, full sphere.
  kCylinder,      ///< cylinder:WxH:VFOV, 360 degrees around; rows linear in tan(beta):
                  ///< v = H/2 - f tan(beta), f = (H/2) / tan(VFOV/2), VFOV in (0, 180).
  kEquidistant,   ///< fisheye:WxH:FOV:equidistant, r = f theta.
  kEquisolid,     ///< fisheye:...:equisolid, r = 2 f sin(theta/2).
  kStereographic, ///< fisheye:...:stereographic, r = 2 f tan(theta/2).
  kOrthographic,  ///< fisheye:...:orthographic, r = f sin(theta).
  kKannalaBrandt, ///< kb:FILE, OpenCV fisheye calibration (fx fy cx cy k1..k4).
  kPinhole,       ///< pinhole:WxH:HFOV.
};

// Spec details (angles in the spec are degrees, an optional "deg" suffix is
// accepted):
// - fisheye:WxH:FOV:MODEL. Principal point at the image centre (W/2, H/2); the
//   FOV circle has radius min(W, H)/2 pixels. FOV ranges: equidistant and
//   equisolid (0, 360]; stereographic (0, 360) (r grows without bound near 360);
//   orthographic (0, 180] (sin(theta) folds back beyond 90 degrees off axis).
// - pinhole:WxH:HFOV, HFOV in (0, 180), square pixels, principal point at centre.
// - kb:FILE, an OpenCV FileStorage YAML with camera_matrix (3x3, fx fy cx cy,
//   no skew), distortion_coefficients (k1..k4) and image_width / image_height.
//   theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8); the
//   field of view is where theta_d increases with theta (at most 180 degrees off axis).

class CameraModel {
 public:
  /// Parses a camera spec string (see Projection). Throws std::invalid_argument
  /// naming the spec and the offending part: an unknown model, a zero or absurd
  /// resolution (each side 1..16384), a field of view out of range.
  static CameraModel Parse(const std::string& spec);

  int width() const { return width_; }
  int height() const { return height_; }
  Projection projection() const { return projection_; }
  const std::string& spec() const { return spec_; }
  /// True for equirect and cylinder: column 0 and column W-1 are neighbours.
  bool wraps_horizontally() const;

  /// Unit ray in C through image point uv (pixels, continuous). nullopt where
  /// no ray maps there (outside a fisheye's image circle or field of view).
  std::optional<Eigen::Vector3d> PixelToRay(const Eigen::Vector2d& uv) const;

  /// Image point of a ray in C (need not be unit). nullopt when the ray is
  /// outside the field of view or the image.
  std::optional<Eigen::Vector2d> RayToPixel(const Eigen::Vector3d& ray_C) const;

  /// Jacobian d(uv)/d(ray_C) at a unit ray that RayToPixel maps; used to turn
  /// angular flow on the sphere into pixel flow and back.
  Eigen::Matrix<double, 2, 3> ProjectionJacobian(const Eigen::Vector3d& ray_C) const;

  /// Full field of view in radians: fisheye and pinhole horizontal (fisheye:
  /// across the image circle), cylinder vertical, kb twice the largest off-axis
  /// angle, equirect 2 pi.
  double fov_rad() const { return fov_rad_; }

 private:
  CameraModel() = default;
  Projection projection_ = Projection::kEquirect;
  std::string spec_;
  int width_ = 0;
  int height_ = 0;
  double fov_rad_ = 0.0;          ///< Full field of view (fisheye, pinhole: horizontal; cylinder: vertical).
  double focal_px_ = 0.0;         ///< f for fisheye/pinhole; for the cylinder, rows per unit tan(beta).
  Eigen::Vector2d principal_px_{0, 0};
  Eigen::Vector2d focal_xy_px_{0, 0};        ///< Kannala-Brandt fx, fy.
  std::array<double, 4> kb_k_{0, 0, 0, 0};   ///< Kannala-Brandt k1..k4.
};

/// A camera placed in the body: its model and the rotation R_BC taking camera
/// vectors into the body frame (ray_B = R_BC ray_C). Identity by default: a
/// panorama's centre column and a fisheye's optical axis look along body +x.
struct CameraRig {
  CameraModel model;
  Eigen::Matrix3d R_BC = Eigen::Matrix3d::Identity();
};

}  // namespace wallflow::vision
