#pragma once
/// \file
/// Translational optic flow sampled on the horizontal circle of bearings.

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "control/frames.h"

namespace wallflow::control {

/// Equally spaced bearings on the circle, offset by half a step so that no sample
/// sits exactly on alpha = 0, pi/2, pi, 3pi/2 (where csc and tan in the paper's
/// equations (2) and (7) are singular): alpha_i = 2 pi (i + 1/2) / N.
/// N must be a positive multiple of 4 so that alpha + pi/2 and alpha + pi are
/// themselves samples (index shifts by N/4 and N/2).
class BearingGrid {
 public:
  /// Throws std::invalid_argument if count is not a positive multiple of 4.
  explicit BearingGrid(std::size_t count) : count_(count) {
    if (count == 0 || count % 4 != 0) {
      throw std::invalid_argument("bearing count must be a positive multiple of 4, got " +
                                  std::to_string(count));
    }
  }
  std::size_t size() const { return count_; }
  /// Bearing of sample i in radians, in (0, 2 pi).
  double alpha_rad(std::size_t i) const {
    return kTwoPi * (static_cast<double>(i) + 0.5) / static_cast<double>(count_);
  }
  /// Angular step 2 pi / N (the quadrature weight of each sample).
  double step_rad() const { return kTwoPi / static_cast<double>(count_); }
  /// Index of the sample a quarter turn (pi/2) anticlockwise of i.
  std::size_t quarter(std::size_t i) const { return (i + count_ / 4) % count_; }
  /// Index of the antipodal sample (alpha + pi).
  std::size_t antipode(std::size_t i) const { return (i + count_ / 2) % count_; }

 private:
  std::size_t count_;
};

/// Translational flow on the bearing grid: rad/s, anticlockwise positive.
/// valid[i] == 0 means "no flow measured" at bearing i (e.g. a textureless
/// surface), which is not the same as a measured flow of zero.
struct CircleFlow {
  explicit CircleFlow(std::size_t count)
      : grid(count), flow_rad_per_s(count, 0.0), valid(count, 1) {}
  BearingGrid grid;
  std::vector<double> flow_rad_per_s;
  std::vector<std::uint8_t> valid;

  std::size_t size() const { return grid.size(); }
  /// Fraction of samples that are valid, in [0, 1].
  double valid_fraction() const {
    std::size_t n = 0;
    for (auto v : valid) n += v ? 1 : 0;
    return static_cast<double>(n) / static_cast<double>(size());
  }
};

}  // namespace wallflow::control
