#pragma once
/// \file
/// Test helper: the range of the clearances to a wall at y = wall_y_m (on the left) and
/// to the ground z = 0 over the samples of an analytic 3D flight from t0_s on.

#include <algorithm>

#include "control/terrain_follower.h"

namespace wallflow::control {

struct WallGroundSpans {
  double wall_lo = 1e9, wall_hi = -1e9;      ///< wall_y_m - y (m)
  double ground_lo = 1e9, ground_hi = -1e9;  ///< z (m)
};

inline WallGroundSpans SpansFrom(const FlightLog3D& log, double t0_s, double wall_y_m) {
  WallGroundSpans s;
  for (const auto& f : log.samples) {
    if (f.t_s < t0_s) continue;
    const double wall = wall_y_m - f.state.p_W.y(), ground = f.state.p_W.z();
    s.wall_lo = std::min(s.wall_lo, wall), s.wall_hi = std::max(s.wall_hi, wall);
    s.ground_lo = std::min(s.ground_lo, ground), s.ground_hi = std::max(s.ground_hi, ground);
  }
  return s;
}

}  // namespace wallflow::control
