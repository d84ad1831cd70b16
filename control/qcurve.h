#pragma once
/// \file
/// q(theta) curves for the single infinite wall (the paper's Figures 2 and 4):
/// masks from bearing ranges, equilibria and their stability, basins of attraction.

#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

#include "control/circle_flow.h"
#include "control/wall_law_2d.h"

namespace wallflow::control {

/// 1 at every bearing of `grid` inside one of `ranges_rad` (pairs lower, upper in
/// radians, closed), 0 elsewhere. A range may wrap through 0 (e.g. 350deg:10deg);
/// a range of width >= 2 pi covers the whole circle. Throws std::invalid_argument on
/// a non-finite bound.
std::vector<std::uint8_t> MaskFromRanges(const BearingGrid& grid,
                                         const std::vector<std::pair<double, double>>& ranges_rad);

/// A zero of q(theta).
struct Equilibrium {
  double theta_rad;  ///< in [0, 2 pi)
  double slope;      ///< dq/dtheta at theta_rad (central difference), 1/s per rad
  bool stable;       ///< slope < 0 (theta_dot = q)
};

/// Zeros of q_of_theta on [0, 2 pi): sign changes on a uniform scan of n_scan points
/// (>= 8), each refined by Brent's method to ~1e-13 rad. Zeros that touch without a
/// sign change (double roots) are not reported; a sign change across a jump (|q| at
/// the refined point not small) is not an equilibrium and is dropped. Sorted by theta.
/// Throws std::invalid_argument if n_scan < 8.
std::vector<Equilibrium> FindEquilibria(const std::function<double(double)>& q_of_theta,
                                        int n_scan = 3600);

/// Open interval of headings that flow to theta_r: bounded by the nearest unstable
/// equilibria below and above theta_r (wrapped into [0, 2 pi)), so lower_rad <=
/// theta_r <= upper_rad and the interval may extend below 0 or past 2 pi (e.g.
/// (5pi/6, 13pi/6) for theta_r = 3pi/2, (-pi, pi) for theta_r = 0). With no unstable
/// equilibrium the basin is the whole circle, (theta_r - pi, theta_r + pi).
/// Throws std::invalid_argument if no stable equilibrium lies within 1e-6 rad of theta_r.
struct Basin {
  double lower_rad, upper_rad;
};
Basin BasinOfAttraction(const std::vector<Equilibrium>& eq, double theta_ref_rad);

/// Options for the single-wall q and E (the paper's literal form by default).
struct SingleWallQOptions {
  DerivativeForm derivative_form = DerivativeForm::kPaperTan;
  double tan_regularization = 0.1;  ///< eps of kRegularizedTan
};

/// Raw q (unit gain: the integral as written, by quadrature over `grid`) for the
/// single wall at heading theta_rad against reference theta_ref_rad, with the exact
/// normalised flow lambda = sin a sin(a + theta) (mu = 1, no estimation).
/// `flow_mask` (size grid.size(), or empty for the full circle) marks the bearings
/// where lambda is present; lambda is antipodally symmetric, so a bearing counts as
/// present if it or its antipode is marked. Full mask: eq (7); otherwise the
/// Section 3 form. Throws std::invalid_argument on a mask of the wrong size.
double QForSingleWall(const BearingGrid& grid, double theta_rad, double theta_ref_rad,
                      const std::vector<std::uint8_t>& flow_mask,
                      const SingleWallQOptions& options = {});

/// The matching cost E (eq (8) / Section 3 form) under the same conventions.
double CostForSingleWall(const BearingGrid& grid, double theta_rad, double theta_ref_rad,
                         const std::vector<std::uint8_t>& flow_mask,
                         const SingleWallQOptions& options = {});

}  // namespace wallflow::control
