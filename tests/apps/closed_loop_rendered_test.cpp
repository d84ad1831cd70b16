// The closed loop on the rendered sensor (render, flow, derotate, resample,
// control) as a library: bounded clearance in the corridor against its
// analytic two-wall equilibrium, agreement with the ideal sensor's command at
// matched poses, the robust preset's believed wall against the scene's nearest wall
// through textureless sections, and bit-identical trajectories on 1 and 2 threads.
#include "apps/sim/closed_loop.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <oneapi/tbb/global_control.h>
#include <random>
#include <vector>

#include "render/ideal_sensor.h"
#include "apps/sim/rendered_sensor.h"
#include "render/renderer.h"
#include "apps/run/sim_run.h"
#include "worlds/world.h"

namespace wallflow::loop {
namespace {

SimConfig RenderedConfig(const std::string& world, double duration_s) {
  SimConfig c;
  c.world = world;
  c.sensor = "rendered";
  c.duration_s = duration_s;
  return c;
}

TEST(ClosedLoopRendered, CorridorClearanceStaysWithinTheTwoWallBounds) {
  // The corridor is 2.5 m wide; with d = 1 m the paper's law in two walls
  // settles where the mu of both walls matches mu_r (closed form below; the
  // ideal-sensor test checks it to 5 mm). Through the camera the vehicle must
  // never come closer than the radius, never leave the band between the
  // equilibrium and the corridor's middle by more than kBand_m, and end
  // within kEnd_m of the equilibrium. The tolerances are the measured spread
  // of the rendered flight (flow error ~ a few % of |flow|, docs/closed-loop.md)
  // with a factor of ~2 headroom; a sensor sign error or a missing derotation
  // drives the vehicle into a wall within seconds.
  constexpr double kW = 2.5, kD = 1.0, kBand_m = 0.15, kEnd_m = 0.1;
  const double d_eq = ((kW + 2 * kD) - std::sqrt((kW + 2 * kD) * (kW + 2 * kD) - 4 * kW * kD)) / 2;
  const worlds::World world = worlds::MakeBuiltinWorld("corridor");
  ClosedLoop2D loop(world, RenderedConfig("corridor", 30.0));
  double min_c = 1e9, max_c = 0, last_c = 0;
  for (std::int64_t k = 0; k < loop.steps_total(); ++k) {
    const StepRecord r = loop.Step();
    ASSERT_FALSE(r.collision) << "t=" << r.t_s;
    min_c = std::min(min_c, r.clearance_m);
    max_c = std::max(max_c, r.clearance_m);
    last_c = r.clearance_m;
  }
  EXPECT_EQ(loop.collisions(), 0);
  EXPECT_GT(min_c, d_eq - kBand_m);
  EXPECT_LT(max_c, kW / 2 + 1e-9);
  EXPECT_NEAR(last_c, d_eq, kEnd_m);
}

TEST(ClosedLoopRendered, CommandAgreesWithTheIdealSensorAtMatchedPoses) {
  // At each pose, the rendered sensor measures the motion from X0 to X1 (one
  // 20 Hz step at 0.5 m/s, turning at 0.3 rad/s, so derotation matters); the
  // ideal sensor gives the exact translational flow at the midpoint. The same
  // controller turns both into q. Measured on these 9 poses (dis-fast,
  // cylinder:360x48:60): |dq| is 0.05-0.09 rad/s at most poses and up to
  // 0.62 rad/s at one (the flow error is not white: DIS errs smoothly over a
  // patch, docs/vision-accuracy.md, which the fit of q does not average out).
  // Bounds: the median |dq| below kMedianTol = 0.12 rad/s (a quarter of the
  // largest |q| here), every |dq| below kMaxTol = 0.8 rad/s, and the sign of q
  // the same wherever the ideal |q| exceeds kMedianTol. A sign error in the
  // derotation or the resampling breaks all three.
  constexpr double kMedianTol = 0.12, kMaxTol = 0.8;
  std::vector<double> dq;
  const worlds::World world = worlds::MakeBuiltinWorld("corner_room");
  SimConfig c = RenderedConfig("corner_room", 1.0);
  ClosedLoop2D loop(world, c);  // For its scene (built from the world).
  const render::Scene& scene = loop.scene();
  RenderedSensorParams rp;
  rp.circle.bearings = c.bearings;
  rp.camera = c.camera;
  rp.flow_method = c.flow_method;
  RenderedSensor2D rendered(scene, rp);
  render::IdealSensor2D ideal(scene, render::IdealSensorParams{c.bearings, 0.0, 0.0});
  control::WallLaw2DParams fp;
  fp.mu_ref_per_s = c.speed_m_per_s / c.distance_m;
  fp.side = control::WallSide::kLeft;
  const control::WallLaw2D law(fp);

  const double dt = 1.0 / c.rate_hz;
  const Eigen::Vector3d v(c.speed_m_per_s, 0, 0), w(0, 0, 0.3);
  const Eigen::Vector3d s(world.start.p_WB.x(), world.start.p_WB.y(), world.start.yaw_rad);
  int compared = 0;
  double max_q = 0;
  for (double dx : {-0.4, 0.0, 0.4}) {
    for (double dyaw : {-0.3, 0.0, 0.3}) {
      const Eigen::Isometry3d X0 =
          render::BodyPose(Eigen::Vector3d(s.x() + dx, s.y(), c.height_m), s.z() + dyaw);
      const Eigen::Isometry3d X1 = RenderedSensor2D::MovedPose(X0, v, w, dt);
      const RenderedMeasurement m = rendered.Measure(X0, X1, w, dt);
      const Eigen::Isometry3d Xmid = RenderedSensor2D::MovedPose(X0, v, w, dt / 2);
      std::mt19937_64 rng(1);
      const render::IdealMeasurement truth = ideal.Measure(Xmid.linear(), Xmid.translation(), v, rng);
      const auto qi = law.Update(truth.flow);
      const auto qr = law.Update(m.flow, kRenderedSensorAntipodePolicy);
      ASSERT_TRUE(qr.flow_available);
      EXPECT_NEAR(qr.q, qi.q, kMaxTol) << "dx=" << dx << " dyaw=" << dyaw;
      if (std::abs(qi.q) > kMedianTol) {
        EXPECT_GT(qr.q * qi.q, 0.0) << "dx=" << dx << " dyaw=" << dyaw;
      }
      dq.push_back(std::abs(qr.q - qi.q));
      max_q = std::max(max_q, std::abs(qi.q));
      ++compared;
    }
  }
  EXPECT_EQ(compared, 9);
  std::sort(dq.begin(), dq.end());
  EXPECT_LT(dq[dq.size() / 2], kMedianTol);
  EXPECT_GT(max_q, 2 * kMedianTol);  // The poses do command turns, so the bounds mean something.
}

std::vector<StepRecord> Fly(int threads, std::int64_t steps) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  const worlds::World world = worlds::MakeBuiltinWorld("corner_room");
  SimConfig c = RenderedConfig("corner_room", 60.0);
  c.gyro_noise_rad_per_s = 0.01;
  c.image_noise_grey_levels = 2.0;
  c.seed = 7;
  ClosedLoop2D loop(world, c);
  std::vector<StepRecord> out;
  for (std::int64_t k = 0; k < steps; ++k) out.push_back(loop.Step());
  return out;
}

TEST(ClosedLoopRendered, SameSeedSameTrajectoryOnOneAndTwoThreads) {
  const auto a = Fly(1, 120), b = Fly(2, 120);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].p_WB, b[i].p_WB) << "step " << i;  // Bit-identical.
    ASSERT_EQ(a[i].yaw_rad, b[i].yaw_rad) << "step " << i;
    ASSERT_EQ(a[i].command.q, b[i].command.q) << "step " << i;
  }
}

TEST(ClosedLoopRendered, MissingFlowOffFeedsZerosWhereTheMaskRemovesSamples) {
  // In `gaps` the textureless sections leave bearings without flow. With the
  // mask on they reach the controller as invalid; off, as valid zeros.
  const worlds::World world = worlds::MakeBuiltinWorld("gaps");
  for (bool on : {true, false}) {
    SimConfig c = RenderedConfig("gaps", 5.0);
    c.missing_flow = on;
    ClosedLoop2D loop(world, c);
    double min_valid = 1.0;
    for (int k = 0; k < 60; ++k) {
      loop.Step();
      min_valid = std::min(min_valid, loop.last_flow().valid_fraction());
      for (std::size_t i = 0; i < loop.last_flow().size(); ++i) {
        if (!loop.last_rendered()->flow.valid[i]) {
          ASSERT_EQ(loop.last_flow().valid[i], on ? 0 : 1);
          if (!on) {
            ASSERT_EQ(loop.last_flow().flow_rad_per_s[i], 0.0);
          }
        }
      }
    }
    if (on) {
      EXPECT_LT(min_valid, 1.0);  // The mask does remove samples here.
    } else {
      EXPECT_EQ(min_valid, 1.0);
    }
  }
}


// The truth a belief is judged against: the scene's nearest wall at a pose (its heading
// in the paper's convention from the clearance field's gradient, NearestWall) and its
// distance (the clearance).
struct TrueWall {
  bool valid = false;
  double theta_rad = 0, d_m = 0;
};
TrueWall TrueWallAt(const render::Scene& scene, const Eigen::Vector3d& p_WB, double yaw_rad) {
  const double d = scene.Clearance(p_WB);
  const WallGeometry g = NearestWall(scene, p_WB.head<2>(), p_WB.z(), yaw_rad, d);
  return {g.valid, g.theta_rad, d};
}

// The percentile q in [0, 1] of v (v copied and sorted).
double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

TEST(ClosedLoopRendered, TheBeliefFollowsTheTrueWallThroughTheTexturelessSections) {
  // gaps with image and gyro noise, the robust preset (the rendered default), 60 s from
  // the start: along the south wall into its textureless section (x in [5, 10]), round
  // the corner, up the east wall and its section. The belief each command used is
  // judged against the scene's nearest wall at the pose of that measurement (the pose
  // the step started from), on the steps where that wall is one straight wall: more
  // than 2 m from every other wall of the 16 m x 10 m room (kCornerClear_m), so the
  // truth is unambiguous. Bounds: the belief's measured heading error is 1-3 deg
  // (docs/closed-loop.md, "The wall estimator"), its distance 10-20 % long (the
  // rendered mu is biased low, so v / mu overestimates d); kThetaMedian/kTheta90 and
  // the distance ratio leave a factor ~2 over the flight without gap filling. Through the
  // sections, where what the gap filling leaves unmeasured is steered on the belief, the
  // same bounds must hold (the dead reckoning on the gyro). Measured: median 2.6 deg,
  // 90th percentile 7.2 deg, distance ratio 1.09 (with `--gap-fill 0` 1.5 deg, 4.0 deg,
  // 1.15: across the long sections the filled plane is extrapolated from grazing edges,
  // docs/closed-loop.md); with the last fit as the belief and no gap filling
  // (`--belief-filter off --belief-min-coverage 0 --gap-fill 0`) 5.3 and 11.9 deg,
  // outside both heading bounds.
  constexpr double kThetaMedian_deg = 4.0, kTheta90_deg = 10.0, kCornerClear_m = 2.0;
  constexpr double kRatioLo = 0.95, kRatioHi = 1.35;
  SimConfig c = RenderedConfig("gaps", 60.0);
  c.image_noise_grey_levels = 2.0;
  c.gyro_noise_rad_per_s = 0.005;
  const worlds::World world = worlds::MakeBuiltinWorld("gaps");
  ClosedLoop2D loop(world, c);
  Eigen::Vector3d p_WB(loop.start_pose().x(), loop.start_pose().y(), c.height_m);
  double yaw = loop.start_pose().z(), min_clearance = 1e9;
  std::vector<double> theta_err_deg, ratio;
  int blind = 0;
  for (std::int64_t k = 0; k < loop.steps_total(); ++k) {
    const StepRecord r = loop.Step();
    const double x = p_WB.x(), y = p_WB.y();
    const double walls[] = {x, 16.0 - x, y, 10.0 - y};
    const double nearest = *std::min_element(std::begin(walls), std::end(walls));
    int near_walls = 0;
    for (double w : walls) near_walls += w < kCornerClear_m ? 1 : 0;
    const TrueWall truth = TrueWallAt(loop.scene(), p_WB, yaw);
    if (r.belief.valid && truth.valid && near_walls <= 1 && nearest < kCornerClear_m) {
      theta_err_deg.push_back(
          std::abs(std::remainder(r.belief.theta_rad - truth.theta_rad, 2 * kPi)) * 180 / kPi);
      ratio.push_back(c.speed_m_per_s / r.belief.mu_per_s / truth.d_m);
      blind += r.command.held ? 1 : 0;
    }
    min_clearance = std::min(min_clearance, r.clearance_m);
    p_WB = r.p_WB;
    yaw = r.yaw_rad;
  }
  std::printf("%zu steps compared (%d blind): heading error median %.2f deg, 90th %.2f deg; "
              "believed / true distance median %.3f\n",
              theta_err_deg.size(), blind, Percentile(theta_err_deg, 0.5),
              Percentile(theta_err_deg, 0.9), Percentile(ratio, 0.5));
  ASSERT_GT(theta_err_deg.size(), 300u);
  EXPECT_GT(blind, 40) << "the flight must cross a section with nothing usable";
  EXPECT_LT(Percentile(theta_err_deg, 0.5), kThetaMedian_deg);
  EXPECT_LT(Percentile(theta_err_deg, 0.9), kTheta90_deg);
  EXPECT_GT(Percentile(ratio, 0.5), kRatioLo);
  EXPECT_LT(Percentile(ratio, 0.5), kRatioHi);
  EXPECT_EQ(loop.collisions(), 0);
  EXPECT_GT(min_clearance, 0.4);
}
}  // namespace

}  // namespace wallflow::loop
