// Closed-loop sweeps of the 3D laws on analytic scenes (ideal flow from exact
// ranges): convergence to wall-parallel flight from a spread of headings and tilts,
// terrain clearance over slopes and a sinusoid, and a wall with the ground below.
// Labelled slow (tens of seconds under the sanitizers); the unit tests keep one
// short flight each.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "control/single_plane.h"
#include "control/terrain_follower.h"
#include "tests/control/wall_ground_spans.h"

namespace wallflow::control {
namespace {

AnalyticScene3D FlatGround() {
  AnalyticScene3D s;
  s.planes.push_back({Eigen::Vector3d(0, 0, -1), 0.0});
  return s;
}

// The paper's scenario in closed loop: a level vehicle, a plane whose normal is tilted
// by psi out of the horizontal, heading steered by q, distance regulated.
FlightLog3D FlyAtTiltedWall(double theta0, double psi, double d0, double duration_s,
                            DistanceMeasure measure) {
  AnalyticScene3D scene;
  scene.planes.push_back({Eigen::Vector3d(0, std::cos(psi), std::sin(psi)), d0});
  FlightOptions3D o;
  o.n_azimuth = 32;
  o.n_elevation = 16;
  o.duration_s = duration_s;
  o.dt_s = 0.02;
  o.wall.mu_ref_per_s = 1.0;  // 1 m at 1 m/s
  o.wall.gain_k_s = 1.0;
  o.wall.steering_gain_per_s = 0.5;
  o.wall.distance_measure = measure;
  return FlyAnalytic(scene, Vehicle3DState{Eigen::Vector3d::Zero(), theta0, 0.0}, o);
}

TEST(WallFollower3DSweep, ClosedLoopConvergesToWallParallelFlightFromASpreadOfHeadings) {
  // After 25 s (about 25 distance-time constants of the regulation) the heading is
  // parallel to the plane's horizontal trace and the distance is the desired one:
  // 1 m along the normal with the paper's mu (kTotal), 1 m in the yaw plane, i.e.
  // cos(psi) m along the normal, with kInPlane.
  constexpr double kHeadingTol_rad = 0.02, kDistanceTol_m = 0.03;
  for (const DistanceMeasure measure : {DistanceMeasure::kTotal, DistanceMeasure::kInPlane}) {
  for (double psi : {0.0, 0.5}) {
    const double desired_m = measure == DistanceMeasure::kTotal ? 1.0 : std::cos(psi);
    for (double theta0 = -3.0; theta0 < 3.1; theta0 += 0.5) {
      const FlightLog3D log = FlyAtTiltedWall(theta0, psi, 2.0, 25.0, measure);
      ASSERT_FALSE(log.collided) << "theta0=" << theta0 << " psi=" << psi;
      const FlightSample3D& end = log.samples.back();
      // Parallel: yaw = 0 (plane left) or pi (plane right), i.e. sin(yaw) = 0.
      EXPECT_LT(std::abs(std::sin(end.state.yaw_rad)), kHeadingTol_rad)
          << "theta0=" << theta0 << " psi=" << psi << " yaw=" << end.state.yaw_rad;
      EXPECT_NEAR(end.clearance_m, desired_m, kDistanceTol_m) << "theta0=" << theta0 << " psi=" << psi;
    }
  }
  }
}

FlightLog3D FlyTerrain(const AnalyticScene3D& scene, double h0, double pitch0) {
  FlightOptions3D o;
  o.n_azimuth = 32;
  o.n_elevation = 16;
  o.duration_s = 40.0;
  o.steer_yaw = false;
  o.steer_pitch = true;
  o.terrain.plane.mu_ref_per_s = 1.0;  // 1 m at 1 m/s
  o.terrain.plane.steering_gain_per_s = 0.5;
  return FlyAnalytic(scene, Vehicle3DState{Eigen::Vector3d(0, 0, h0), 0.0, pitch0}, o);
}

// Clearance range over the second half of a flight.
std::pair<double, double> LateClearance(const FlightLog3D& log) {
  double lo = 1e9, hi = -1e9;
  const double t_end = log.samples.back().t_s;
  for (const auto& f : log.samples) {
    if (f.t_s < t_end / 2) continue;
    lo = std::min(lo, f.clearance_m);
    hi = std::max(hi, f.clearance_m);
  }
  return {lo, hi};
}

TEST(TerrainFollowerSweep, HoldsTheDesiredHeightOverFlatAndSlopedGround) {
  // A plane is the exact model: the height converges to mu_r-defined 1 m.
  constexpr double kTol_m = 0.01;
  for (double slope : {0.0, 0.2, -0.3}) {
    AnalyticScene3D scene;
    scene.planes.push_back({Eigen::Vector3d(slope, 0, -1).normalized(), 0.0});
    for (double pitch0 : {-0.3, 0.0, 0.4}) {
      const FlightLog3D log = FlyTerrain(scene, 2.0, pitch0);
      ASSERT_FALSE(log.collided) << slope << " " << pitch0;
      const auto [lo, hi] = LateClearance(log);
      EXPECT_NEAR(lo, 1.0, kTol_m) << "slope=" << slope << " pitch0=" << pitch0;
      EXPECT_NEAR(hi, 1.0, kTol_m) << "slope=" << slope << " pitch0=" << pitch0;
      // Flying parallel to the slope: pitch = atan(slope).
      EXPECT_NEAR(log.samples.back().state.pitch_rad, std::atan(slope), 0.01);
    }
  }
}

TEST(TerrainFollowerSweep, KeepsClearanceWithinBoundsOverUndulatingGround) {
  // z = 0.5 sin(2 pi x / 10): slopes up to 0.31. The law sees a locally planar ground,
  // so it lags the undulation; measured late clearance [0.92, 1.09] m for 1 m desired.
  // Bound: within 20 % of the desired height, and never a collision.
  AnalyticScene3D scene;
  scene.sinusoid = true;
  scene.sinusoid_amplitude_m = 0.5;
  scene.sinusoid_wavelength_m = 10.0;
  const FlightLog3D log = FlyTerrain(scene, 2.0, 0.0);
  ASSERT_FALSE(log.collided);
  const auto [lo, hi] = LateClearance(log);
  EXPECT_GT(lo, 0.8);
  EXPECT_LT(hi, 1.2);
  EXPECT_GT(hi - lo, 0.02) << "the undulation should show in the clearance";
}

TEST(WallTerrainFollowerSweep, FollowsAWallAndTheGroundBelowItAtOnce) {
  // Wall y = 2 on the left and ground z = 0; desired 2 m from the wall, 1 m above the
  // ground. Where rays see both surfaces their contributions do not add (the nearer
  // hides the farther), which couples the two laws: measured steady state 1.32 m from
  // the wall and 0.81 m above the ground (docs/paper-3d.md). Bound: no collision, both
  // clearances steady within 0.02 m and within 40 % of the desired values.
  AnalyticScene3D scene = FlatGround();
  scene.planes.push_back({Eigen::Vector3d(0, 1, 0), 2.0});
  FlightOptions3D o;
  o.n_azimuth = 32;
  o.n_elevation = 16;
  o.duration_s = 60.0;
  o.steer_yaw = true;
  o.steer_pitch = true;
  o.wall.mu_ref_per_s = 0.5;
  o.wall.steering_gain_per_s = 0.5;
  o.terrain.plane.mu_ref_per_s = 1.0;
  o.terrain.plane.steering_gain_per_s = 0.5;
  const FlightLog3D log = FlyAnalytic(scene, Vehicle3DState{Eigen::Vector3d(0, 0, 1.0), 0.0, 0.0}, o);
  ASSERT_FALSE(log.collided);
  const WallGroundSpans sp = SpansFrom(log, 30.0, 2.0);
  const double wlo = sp.wall_lo, whi = sp.wall_hi, glo = sp.ground_lo, ghi = sp.ground_hi;
  EXPECT_LT(whi - wlo, 0.02);
  EXPECT_LT(ghi - glo, 0.02);
  EXPECT_NEAR(0.5 * (wlo + whi), 2.0, 0.8);
  EXPECT_NEAR(0.5 * (glo + ghi), 1.0, 0.4);
  EXPECT_LT(std::abs(std::sin(log.samples.back().state.yaw_rad)), 0.01);  // parallel to the wall
}

}  // namespace
}  // namespace wallflow::control
