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
#include <array>
#include <optional>
#include <string>

namespace wallflow::vision {

enum class Projection {
  kEquirect,      ///< equirect:WxH, full sphere.
  kCylinder,      ///< cylinder:WxH:VFOV, 360 degrees around; rows linear in tan(beta).
  kEquidistant,   ///< fisheye:WxH:FOV:equidistant, r = f theta.
  kEquisolid,     ///< fisheye:...:equisolid, r = 2 f sin(theta/2).
  kStereographic, ///< fisheye:...:stereographic, r = 2 f tan(theta/2).
  kOrthographic,  ///< fisheye:...:orthographic, r = f sin(theta).
  kKannalaBrandt, ///< kb:FILE, OpenCV fisheye calibration (fx fy cx cy k1..k4).
  kPinhole,       ///< pinhole:WxH:HFOV.
};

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

}  // namespace wallflow::vision
