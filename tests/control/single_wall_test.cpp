// Tests of the single-infinite-wall model against planar geometry (ray casting by
// hand and finite differences of bearings), and of the paper's key identity.
#include "control/single_wall.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "control/wall_law_2d.h"

namespace wallflow::control {
namespace {

constexpr double kPi = std::numbers::pi;

// Independent reference: the vehicle at the origin with yaw = theta, wall on the
// line y = d (so theta = 0 is parallel with the wall on the left). Cast the ray at
// bearing alpha, find the wall point, move the vehicle forward by v dt and measure
// how the bearing of that fixed point changed (central difference).
double FlowByGeometry(double alpha, double theta, double d, double v) {
  const double dir = theta + alpha;  // ray direction in the world
  if (!(std::sin(dir) > 1e-12)) return 0.0;
  const double range = d / std::sin(dir);
  const double px = range * std::cos(dir), py = range * std::sin(dir);
  auto bearing_at = [&](double t) {
    const double x = v * t * std::cos(theta), y = v * t * std::sin(theta);
    return std::atan2(py - y, px - x) - theta;
  };
  constexpr double kDt = 1e-6;
  return std::remainder(bearing_at(kDt) - bearing_at(-kDt), 2 * kPi) / (2 * kDt);
}

TEST(SingleWall, FlowMatchesRayCastGeometry) {
  // Central difference of a smooth bearing: truncation ~ (v dt / range)^2 ~ 1e-12,
  // rounding ~ 1e-16 / 1e-6 = 1e-10 relative to a flow of order v/d.
  constexpr double kTol_rad_per_s = 2e-8;
  for (double d : {0.5, 1.0, 3.0}) {
    for (double v : {0.3, 1.0}) {
      for (int t = 0; t < 24; ++t) {
        const double theta = 2 * kPi * (t + 0.3) / 24;
        for (int k = 0; k < 80; ++k) {
          const double alpha = 2 * kPi * (k + 0.5) / 80;
          const double ref = FlowByGeometry(alpha, theta, d, v);
          // Skip grazing rays whose hit point is very far: the difference quotient
          // degrades there, and the wall-membership test is what is being checked.
          if (std::abs(std::sin(theta + alpha)) < 0.05) continue;
          EXPECT_NEAR(SingleWallFlow(alpha, theta, v / d), ref, kTol_rad_per_s * v / d)
              << "alpha=" << alpha << " theta=" << theta << " d=" << d << " v=" << v;
        }
      }
    }
  }
}

TEST(SingleWall, ParallelWithWallOnLeftHasPositiveFlowOnTheLeft) {
  // Moving forward, a point on the left falls behind: its bearing grows
  // (anticlockwise positive); rays to the right escape and measure zero.
  EXPECT_NEAR(SingleWallFlow(kPi / 2, 0.0, 2.0), 2.0, 1e-15);
  EXPECT_EQ(SingleWallFlow(3 * kPi / 2, 0.0, 2.0), 0.0);
}

TEST(SingleWall, KappaIsTheFullCirclePattern) {
  // One of alpha, alpha + pi hits the wall (both give mu sin a sin(a + theta)), the
  // other escapes with zero flow, so kappa equals the closed form everywhere.
  constexpr double kTol = 1e-14;
  const BearingGrid grid(80);
  for (double theta : {0.0, 0.4, 2.0, 3.5, 5.9}) {
    for (auto policy : {AntipodePolicy::kRequireBoth, AntipodePolicy::kOneSided}) {
      const ExtendedFlow k = Kappa(SingleWallCircleFlow(grid, theta, 1.7), policy);
      for (std::size_t i = 0; i < grid.size(); ++i) {
        const double a = grid.alpha_rad(i);
        EXPECT_NEAR(k.kappa[i], 1.7 * std::sin(a) * std::sin(a + theta), kTol) << "i=" << i;
        EXPECT_EQ(k.valid[i], 1);
        EXPECT_EQ(k.kappa[i], k.kappa[grid.antipode(i)]) << "bitwise antipodal symmetry";
      }
    }
  }
}

TEST(SingleWall, KeyIdentityMatchesFiniteDifferences) {
  // d lambda / d theta = lambda(a + pi/2) tan a. Central differences with step 1e-5:
  // truncation h^2/6 ~ 2e-11, rounding 1e-16/1e-5 = 1e-11. Bearings within 1e-3 of
  // pi/2, 3pi/2 are skipped (tan there multiplies the rounding of lambda(a + pi/2)).
  constexpr double kStep = 1e-5;
  constexpr double kTol = 1e-9;
  for (int t = 0; t < 37; ++t) {
    const double theta = 2 * kPi * t / 37 - 0.3;
    for (int k = 0; k < 500; ++k) {
      const double a = 2 * kPi * (k + 0.37) / 500;
      if (std::abs(std::cos(a)) < 1e-3) continue;
      const double fd =
          (SingleWallLambda(a, theta + kStep) - SingleWallLambda(a, theta - kStep)) / (2 * kStep);
      const double identity = SingleWallLambda(a + kPi / 2, theta) * std::tan(a);
      EXPECT_NEAR(identity, fd, kTol) << "a=" << a << " theta=" << theta;
    }
  }
}

}  // namespace
}  // namespace wallflow::control
