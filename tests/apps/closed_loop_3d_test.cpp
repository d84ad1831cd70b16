// The ideal sphere sensor against the analytic flow of a plane, and 3D closed-loop
// flights in the built-in "plane", "canyon" and "terrain" worlds.
#include "apps/sim/closed_loop_3d.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "render/ideal_sphere_sensor.h"
#include "control/single_plane.h"
#include "worlds/world.h"

namespace wallflow::loop {
namespace {

render::Scene SceneOf(const std::string& name) {
  worlds::World w = worlds::MakeBuiltinWorld(name);
  return render::Scene(std::move(w.meshes), std::move(w.materials));
}

TEST(IdealSphereSensor, GroundPlaneFlowMatchesTheAnalyticPlaneInBothFrames) {
  // Ray-cast ranges and directions are single precision (relative ~1e-7, a few 1e-6
  // after Embree's intersection arithmetic); the quad is finite (500 m half-extent),
  // so compare only the rays whose analytic range is below 100 m.
  const render::Scene scene = SceneOf("plane");
  const control::Vehicle3DState s{Eigen::Vector3d(1.0, 2.0, 1.5), 0.7, 0.2};
  const Eigen::Matrix3d R_WB = control::Vehicle3D::Orientation_WB(s);
  for (const Eigen::Matrix3d& R_BS : {Eigen::Matrix3d(Eigen::Matrix3d::Identity()), control::PitchFrame_R_BP()}) {
    render::IdealSphereSensorParams p;
    p.n_azimuth = 32;
    p.n_elevation = 16;
    p.R_BS = R_BS;
    const render::IdealSphereSensor sensor(scene, p);
    std::mt19937_64 rng(1);
    const render::IdealSphereMeasurement m = sensor.Measure(R_WB, s.p_W, Eigen::Vector3d(2.0, 0, 0), rng);
    const Eigen::Vector3d n_S = (R_WB * R_BS).transpose() * Eigen::Vector3d(0, 0, -1);
    const control::SphereFlow ref = control::PlaneSphereFlow(sensor.grid(), n_S, 1.5, R_BS.transpose() * Eigen::Vector3d(2.0, 0, 0));
    int compared = 0;
    for (std::size_t k = 0; k < ref.flow_B.size(); ++k) {
      const Eigen::Vector3d g = sensor.grid().ray_B(k % 32, k / 32);
      const double ng = n_S.dot(g);
      if (ng < 1.5 / 100.0) continue;  // beyond 100 m or pointing away
      EXPECT_LT((m.flow.flow_B[k] - ref.flow_B[k]).norm(), 1e-5 * ref.flow_B[k].norm() + 1e-9) << k;
      ++compared;
    }
    EXPECT_GT(compared, 150);
  }
}

ClosedLoop3DOptions Options(double duration_s) {
  ClosedLoop3DOptions o;
  o.n_azimuth = 32;
  o.n_elevation = 16;
  o.duration_s = duration_s;
  o.wall.mu_ref_per_s = 1.0;  // 1 m at 1 m/s
  o.wall.steering_gain_per_s = 0.5;
  o.terrain.plane.mu_ref_per_s = 1.0;
  o.terrain.plane.steering_gain_per_s = 0.5;
  return o;
}

TEST(ClosedLoop3D, TerrainWorldKeepsTheAltitudeWithinBounds) {
  // Rolling terrain (slopes to ~0.75): the pitch law alone, heading held along +x.
  // Bound: no collision, altitude above the ground within [0.5, 2] m after the first
  // 10 s for 1 m desired.
  const render::Scene scene = SceneOf("terrain");
  const worlds::World w = worlds::MakeBuiltinWorld("terrain");
  ClosedLoop3DOptions o = Options(60.0);
  o.steer_yaw = false;
  const ClosedLoop3DResult r = RunClosedLoop3D(scene, {w.start.p_WB, w.start.yaw_rad, 0.0}, o);
  EXPECT_EQ(r.collisions, 0u);
  for (const auto& f : r.samples) {
    if (f.t_s < 10) continue;
    EXPECT_GT(f.altitude_m, 0.5) << "t=" << f.t_s;
    EXPECT_LT(f.altitude_m, 2.0) << "t=" << f.t_s;
  }
}

TEST(ClosedLoop3D, CanyonFlightIsCollisionFree) {
  // 6 m wide canyon with a floor and an open top: both laws. Bound: no collision in
  // 60 s, flying along the canyon (x grows by at least half the path length).
  const render::Scene scene = SceneOf("canyon");
  const worlds::World w = worlds::MakeBuiltinWorld("canyon");
  const ClosedLoop3DResult r = RunClosedLoop3D(scene, {w.start.p_WB, w.start.yaw_rad, 0.0}, Options(60.0));
  EXPECT_EQ(r.collisions, 0u);
  EXPECT_GT(r.samples.back().state.p_W.x() - w.start.p_WB.x(), 30.0);
  EXPECT_GT(r.min_clearance_m, 0.2);
}

TEST(ClosedLoop3D, RejectsBadOptions) {
  const render::Scene scene = SceneOf("plane");
  ClosedLoop3DOptions o = Options(1.0);
  o.dt_s = 0;
  EXPECT_THROW(RunClosedLoop3D(scene, {}, o), std::invalid_argument);
  o = Options(1.0);
  o.noise_sigma_rad_per_s = -1;
  EXPECT_THROW(RunClosedLoop3D(scene, {}, o), std::invalid_argument);
}

}  // namespace
}  // namespace wallflow::loop
