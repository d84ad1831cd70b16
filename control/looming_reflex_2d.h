#pragma once
/// \file
/// The looming reflex: a fourth, optional part of the 2D controller
/// (control/wall_controller_2d.h). The paper's law integrates flow over the whole
/// circle, where a surface dead ahead contributes almost nothing: translational
/// flow vanishes at the focus of expansion. Near it the flow still grows with the
/// surface's nearness. For a plane at distance D along the heading, a point at
/// bearing a has flow
///     phi(a) = v sin(a) cos(a) / D,
/// so L(a) = phi(a) / (sin a cos a) = v / D, the inverse time to contact (the
/// looming cue of insect vision), at every bearing that sees the plane. The reflex
/// takes the median of L over the bearings a few tens of degrees either side of
/// the heading and, when it exceeds mu_ref / trigger_distance_ratio (a surface
/// closer ahead than that fraction of the desired wall distance), turns away, to
/// the side whose sector looms less, at least at yaw_rate_per_mu * mu_ref.
/// A parallel wall at distance d gives L(a) = v tan(a) / d: at the desired
/// distance it stays below the trigger within the sector (tan 30 deg = 0.58).
/// Stateless.

#include <cstddef>

#include "control/circle_flow.h"
#include "control/wall_law_2d.h"

namespace wallflow::control {

struct LoomingReflex2DParams {
  bool enabled = false;
  /// The sector either side of the heading, degrees: bearings with
  /// sector_min_deg <= |a| <= sector_max_deg. Near 0 the flow is too small to
  /// divide by; beyond about 35 deg a wall at the desired distance looms.
  double sector_min_deg = 10.0;
  double sector_max_deg = 30.0;
  /// Trigger when the looming L exceeds mu_ref / trigger_distance_ratio: 1 = a
  /// surface ahead nearer than the desired wall distance. > 0.
  double trigger_distance_ratio = 1.0;
  /// The turn, as a multiple of mu_ref (1/s): 3 turns a vehicle at the desired
  /// distance's speed on a circle of a third of that distance. > 0.
  double yaw_rate_per_mu = 3.0;
  /// Fewest valid bearings in the two sectors together for an estimate.
  std::size_t min_valid_bearings = 3;
};

struct Looming2D {
  bool measured = false;     ///< enough valid bearings in the sectors
  double looming_per_s = 0;  ///< median L over both sectors, 1/s
  double left_per_s = 0;     ///< median L over the left sector (a > 0), 0 if none
  double right_per_s = 0;    ///< the same on the right (a < 0)
};

/// L over the sectors of `flow` (translational, rad/s).
Looming2D MeasureLooming(const CircleFlow& flow, const LoomingReflex2DParams& params);

class LoomingReflex2D {
 public:
  /// Throws std::invalid_argument naming the first bad parameter and its value.
  explicit LoomingReflex2D(const LoomingReflex2DParams& params);

  /// `command` (the law's) unchanged unless enabled and the looming exceeds the
  /// trigger for mu_ref_per_s; then its yaw rate turns away from the side that looms
  /// more (from `wall_side` when the two sectors' medians are within 5 %) at least at yaw_rate_per_mu *
  /// mu_ref, within max_yaw_rate_rad_per_s, and Command2D::reflex is set.
  Command2D Apply(const CircleFlow& flow, double mu_ref_per_s, double max_yaw_rate_rad_per_s,
                  WallSide wall_side, Command2D command) const;

  const LoomingReflex2DParams& params() const { return params_; }

 private:
  LoomingReflex2DParams params_;
};

}  // namespace wallflow::control
