#pragma once
/// \file
/// The paper's reference environment: one infinite planar wall (EQUATIONS.md, Sections 2-3).
///
/// theta is the vehicle's heading relative to the wall, radians, anticlockwise
/// positive (so theta_dot equals the yaw rate). theta = 0: moving parallel to the
/// wall with the wall on the left (at bearing pi/2); theta in (0, pi): approaching.
/// The rays that hit the wall are those with sin(alpha + theta) > 0; the range along
/// bearing alpha is d / sin(alpha + theta), and the translational flow is
/// v sin(alpha) / range.

#include "control/circle_flow.h"

namespace wallflow::control {

/// Translational flow phi(alpha; theta, mu) at bearing alpha_rad for the single
/// infinite wall: mu sin(alpha) sin(alpha + theta) where sin(alpha + theta) > 0
/// (the ray hits the wall), 0 otherwise (the ray escapes: a valid zero, not missing).
/// mu_per_s = v / d in 1/s. Angles in radians, any value (wrapped internally).
/// Result in rad/s, anticlockwise positive.
double SingleWallFlow(double alpha_rad, double theta_rad, double mu_per_s);

/// The ideal sensor's measurement of the single wall on `grid`: flow from
/// SingleWallFlow at every bearing, every sample valid.
CircleFlow SingleWallCircleFlow(const BearingGrid& grid, double theta_rad, double mu_per_s);

/// Normalised extended flow of the single wall, lambda(alpha; theta) =
/// sin(alpha) sin(alpha + theta) (the paper's eq. (4)), dimensionless.
double SingleWallLambda(double alpha_rad, double theta_rad);

}  // namespace wallflow::control
