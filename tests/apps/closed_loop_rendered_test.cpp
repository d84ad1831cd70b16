// The closed loop on the rendered sensor (render, flow, derotate, resample,
// control) as a library: bounded clearance in the corridor against its
// analytic two-wall equilibrium, agreement with the ideal sensor's command at
// matched poses, and bit-identical trajectories on 1 and 2 threads.
#include "apps/sim/closed_loop.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <oneapi/tbb/global_control.h>
#include <random>
#include <vector>

#include "render/ideal_sensor.h"
#include "apps/sim/rendered_sensor.h"
#include "render/renderer.h"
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

// Flies a whole run; its contacts and least clearance (the scene's, ground truth).
struct Flight {
  std::int64_t collisions = 0;
  double min_clearance_m = 1e9;
};
Flight FlyRun(const worlds::World& world, const SimConfig& c) {
  ClosedLoop2D loop(world, c);
  Flight f;
  for (std::int64_t k = 0; k < loop.steps_total(); ++k) {
    f.min_clearance_m = std::min(f.min_clearance_m, loop.Step().clearance_m);
  }
  f.collisions = loop.collisions();
  return f;
}

// Flies `fixed` and `before` through the world `fixed` names: the fix keeps more than
// margin_m from every wall (the scene's clearance, ground truth) and the loop before
// it reproduces the contact the fix was made for, so the test is not vacuous.
/// `c` without fix 5 (docs/closed-loop.md): the last fit as the belief, every fit taken,
/// straight on with no usable sample (the loop's defaults before it).
SimConfig WithoutFix5(SimConfig c) {
  c.belief_filter = false;
  c.belief_min_coverage = 0.0;
  c.no_data = control::NoDataAction::kStraight;
  return c;
}

void ExpectFixPassesWhereBeforeTouched(const SimConfig& fixed, const SimConfig& before,
                                       double margin_m) {
  const worlds::World world = worlds::MakeBuiltinWorld(fixed.world);
  const Flight f = FlyRun(world, fixed);
  EXPECT_EQ(f.collisions, 0);
  EXPECT_GT(f.min_clearance_m, margin_m);
  const Flight b = FlyRun(world, before);
  EXPECT_GE(b.collisions, 1) << "the loop before should reproduce the contact";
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
  control::WallFollower2DParams fp;
  fp.mu_ref_per_s = c.speed_m_per_s / c.distance_m;
  fp.side = control::WallSide::kLeft;
  control::WallFollower2DParams fr = fp;
  fr.antipode_policy = kRenderedSensorAntipodePolicy;
  const control::WallFollower2D follower_ideal(fp), follower_rendered(fr);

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
      const auto qi = follower_ideal.Update(truth.flow);
      const auto qr = follower_rendered.Update(m.flow);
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


TEST(ClosedLoopRendered, TheFollowedWallGoingTexturelessIsNotMistakenForTheFarWalls) {
  // `gaps` from its start: 1 m from the south wall, whose textureless stretch
  // (x in [5, 10]) begins 4 m ahead, across from the north wall's (x in [5.8, 12]).
  // With the one-sided antipode sum and the free mu (the loop before
  // docs/closed-loop.md's "gaps" analysis) the textureless rays' pairs carry only
  // the far walls' flow: mu drops to ~0.1 (true 0.5-1), the distance regulation
  // turns in and the vehicle touches the south wall at t = 10.05 s. With the
  // believed-wall antipode policy and the kinematic bound on mu it flies past.
  // The reference is the scene's clearance (ground truth), not the program's
  // output; kMargin_m is far below the 0.6-0.7 m the fixed loop keeps here.
  constexpr double kMargin_m = 0.35;
  const SimConfig fixed = RenderedConfig("gaps", 14.0);
  SimConfig before = WithoutFix5(fixed);
  before.antipode = "one-sided";
  before.limit_mu_drop = false;
  before.lambda_on_regulated_mu = false;
  before.far_fit_ratio = 0.0;
  before.side_hold_coverage = 0.0;
  ExpectFixPassesWhereBeforeTouched(fixed, before, kMargin_m);
}

TEST(ClosedLoopRendered, TheAwayLawPassesTheWestSectionAfterTheNorthWestCorner) {
  // docs/closed-loop.md, "Fix 4": seed 5 flying west along the north wall turns left at
  // the north-west corner 2 m before the west wall's textureless section (y in [6, 8])
  // with its heading still 10-15 deg into the west wall; then nothing is usable and,
  // flying straight on (the defaults, fixes 1-3), it touches the west wall at
  // y = 6.3 m, t = 10.3 s. Blind, the away law (opt-in: over 10 h it halves the
  // contacts but doubles the RMS distance error) turns it off the believed wall.
  // Reference: the scene's clearance; kMargin_m is below the 0.53 m it keeps.
  constexpr double kMargin_m = 0.35;
  SimConfig fixed = RenderedConfig("gaps", 35.0);
  fixed.seed = 5;
  fixed.start = Eigen::Vector3d(3.56, 8.93, -3.121);
  fixed.image_noise_grey_levels = 2.0;
  fixed.gyro_noise_rad_per_s = 0.005;
  fixed = WithoutFix5(fixed);
  SimConfig before = fixed;  // Fixes 1-3: straight on when nothing is usable.
  fixed.no_data = control::NoDataAction::kAwayFromBelief;
  fixed.belief_min_coverage = 0.3;
  ExpectFixPassesWhereBeforeTouched(fixed, before, kMargin_m);
}

TEST(ClosedLoopRendered, TheFilteredBeliefHoldsTheNorthSectionWhereTheLastFitDriftsIntoIt) {
  // docs/closed-loop.md, "Fix 5": seed 1 following the north wall east enters its
  // textureless section (x in [5.8, 12]) at t = 47-50 s; nothing is usable there, and
  // steering on the believed wall (--no-data belief) with the belief the last fit of
  // coverage >= 0.3 (that fit 8-10 deg off) flies it into the wall: contact at
  // t = 55.4 s. The same law on the filtered belief (2 deg off at the entry) keeps
  // 0.7 m. Reference: the scene's clearance; kMargin_m is below what it keeps.
  constexpr double kMargin_m = 0.4;
  SimConfig fixed = RenderedConfig("gaps", 60.0);
  fixed.image_noise_grey_levels = 2.0;
  fixed.gyro_noise_rad_per_s = 0.005;
  fixed.no_data = control::NoDataAction::kBelievedWall;  // The defaults of fix 5 ...
  fixed.belief_min_coverage = 0.1;
  fixed.belief_filter = true;
  SimConfig before = fixed;  // ... with the last fit of coverage >= 0.3 as the belief.
  before.belief_filter = false;
  before.belief_min_coverage = 0.3;
  ExpectFixPassesWhereBeforeTouched(fixed, before, kMargin_m);
}

TEST(ClosedLoopRendered, AntipodePolicyNamesResolveAndBadOnesAreRejected) {
  SimConfig c;
  c.sensor = "rendered";
  EXPECT_EQ(ResolveAntipodePolicy(c), kRenderedLoopAntipodePolicy);
  c.sensor = "ideal";
  EXPECT_EQ(ResolveAntipodePolicy(c), control::AntipodePolicy::kRequireBoth);
  c.antipode = "one-sided";
  EXPECT_EQ(ResolveAntipodePolicy(c), control::AntipodePolicy::kOneSided);
  c.antipode = "believed";
  EXPECT_EQ(ResolveAntipodePolicy(c), control::AntipodePolicy::kBelievedWall);
  c.antipode = "sideways";
  EXPECT_THROW(ValidateSimConfig(c), std::invalid_argument);
  c.antipode = "auto";
  c.hold_coverage = 1.5;
  EXPECT_THROW(ValidateSimConfig(c), std::invalid_argument);
}

}  // namespace

TEST(ClosedLoopRendered, TheWestSectionBeforeTheNorthWestCornerIsPassed) {
  // docs/closed-loop.md, "Mechanism 3": seed 9 with image and gyro noise follows the
  // west wall north into its textureless section (y in [6, 8]) 2-4 m before the north
  // wall. With the bounded mu in the regulation only (the loop before), fits of the far
  // walls (mu ~0.1 where the floor says >= 0.4) flip the side switch, the vehicle turns
  // left into the unseen wall and touches it at t = 38.45 s. With lambda on the bounded
  // mu, the far-wall test and the side hold it turns right at the corner. Reference:
  // the scene's clearance (ground truth); kMargin_m is far below the 0.8 m it keeps.
  constexpr double kMargin_m = 0.35;
  SimConfig fixed = RenderedConfig("gaps", 40.0);
  fixed.seed = 9;
  fixed.image_noise_grey_levels = 2.0;
  fixed.gyro_noise_rad_per_s = 0.005;
  SimConfig before = WithoutFix5(fixed);
  before.lambda_on_regulated_mu = false;
  before.far_fit_ratio = 0.0;
  before.side_hold_coverage = 0.0;
  ExpectFixPassesWhereBeforeTouched(fixed, before, kMargin_m);
}

}  // namespace wallflow::loop
