#pragma once
/// \file
/// Translational optic flow sampled on an azimuth x elevation grid of the sphere.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "control/frames.h"

namespace wallflow::control {

/// Azimuth x elevation grid in the body frame (see control/frames.h):
/// alpha_i = 2 pi (i + 1/2) / n_azimuth (anticlockwise from +x_B, half-step offset
/// as on the circle), beta_j = -pi/2 + pi (j + 1/2) / n_elevation (j = 0 lowest).
/// n_azimuth must be a positive multiple of 4 (quarter-turn and antipode shifts
/// are index shifts); n_elevation must be positive. The antipode of (alpha_i,
/// beta_j) is (alpha_i + pi, -beta_j) = (antipode_azimuth(i), n_elevation-1-j).
class SphereGrid {
 public:
  SphereGrid(std::size_t n_azimuth, std::size_t n_elevation)
      : n_az_(n_azimuth), n_el_(n_elevation) {
    if (n_azimuth == 0 || n_azimuth % 4 != 0) {
      throw std::invalid_argument("azimuth count must be a positive multiple of 4, got " +
                                  std::to_string(n_azimuth));
    }
    if (n_elevation == 0) throw std::invalid_argument("elevation count must be positive");
  }
  std::size_t n_azimuth() const { return n_az_; }
  std::size_t n_elevation() const { return n_el_; }
  std::size_t size() const { return n_az_ * n_el_; }
  double alpha_rad(std::size_t i) const {
    return kTwoPi * (static_cast<double>(i) + 0.5) / static_cast<double>(n_az_);
  }
  double beta_rad(std::size_t j) const {
    return -kPi / 2 + kPi * (static_cast<double>(j) + 0.5) / static_cast<double>(n_el_);
  }
  double azimuth_step_rad() const { return kTwoPi / static_cast<double>(n_az_); }
  double elevation_step_rad() const { return kPi / static_cast<double>(n_el_); }
  /// Flat index of sample (azimuth i, elevation j).
  std::size_t index(std::size_t i, std::size_t j) const { return j * n_az_ + i; }
  std::size_t antipode_azimuth(std::size_t i) const { return (i + n_az_ / 2) % n_az_; }
  std::size_t quarter_azimuth(std::size_t i) const { return (i + n_az_ / 4) % n_az_; }
  /// Unit ray of sample (i, j) in the body frame.
  Eigen::Vector3d ray_B(std::size_t i, std::size_t j) const {
    return RayFromAzimuthElevation(alpha_rad(i), beta_rad(j));
  }

 private:
  std::size_t n_az_, n_el_;
};

/// Translational flow on the sphere: at each sample the time derivative of the
/// unit direction to a world-fixed point, a tangent vector in the body frame,
/// rad/s (for translation v_B and range r: -(v_B - (v_B . g) g) / r). valid == 0
/// means no flow measured there.
struct SphereFlow {
  SphereFlow(std::size_t n_azimuth, std::size_t n_elevation)
      : grid(n_azimuth, n_elevation),
        flow_B(grid.size(), Eigen::Vector3d::Zero()),
        valid(grid.size(), 1) {}
  SphereGrid grid;
  std::vector<Eigen::Vector3d> flow_B;
  std::vector<std::uint8_t> valid;
};

}  // namespace wallflow::control
