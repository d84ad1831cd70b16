// The closed loop as a library: bounded clearance in the corridor, exact
// determinism (seed, thread count), collision counting and start validation.
#include "apps/sim/closed_loop.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/parallel_for.h>
#include <sstream>
#include <string>
#include <vector>

#include "apps/io/plots.h"
#include "apps/run/sim_run.h"
#include "worlds/world.h"

namespace wallflow::loop {
namespace {

using ::testing::HasSubstr;

std::vector<std::string> Rows(const worlds::World& world, const SimConfig& c, int steps) {
  ClosedLoop2D loop(world, c);
  std::vector<std::string> rows;
  for (int k = 0; k < steps; ++k) rows.push_back(TrajectoryRow(loop.Step()));
  return rows;
}

TEST(ClosedLoop, CorridorSettlesAtTheTwoWallEquilibrium) {
  // Corridor of width W = 2.5 m (walls y = +-1.25), start 1 m from the left
  // wall heading along it. For two parallel walls the extended flow is
  // kappa = v sin^2(a) (1/d1 - 1/d2) (the antipodal samples subtract), so the
  // regulated distance d1 from the followed wall solves
  //   1/d1 - 1/(W - d1) = 1/D,  D = the desired distance (1 m):
  //   d1 = ((W + 2D) - sqrt((W + 2D)^2 - 4 W D)) / 2 = 0.6492 m.
  // After 30 s the vehicle must sit there; over the whole run the clearance
  // stays within [d1 - 0.01, 1.0 + 0.01] (it moves monotonically from the
  // start to the equilibrium) and nothing collides. 60 s = 30 m of a 60 m corridor.
  constexpr double kW = 2.5, kD = 1.0;
  const double d_eq = ((kW + 2 * kD) - std::sqrt((kW + 2 * kD) * (kW + 2 * kD) - 4 * kW * kD)) / 2;
  // The end walls (>= 25 m ahead) add a little flow at shallow bearings; 5 mm
  // covers it, and the heading's residual wobble.
  constexpr double kTol_m = 5e-3;
  const worlds::World world = worlds::MakeBuiltinWorld("corridor");
  SimConfig c;
  c.world = "corridor";
  c.distance_m = kD;
  c.duration_s = 60.0;
  ClosedLoop2D loop(world, c);
  double min_c = 1e9, max_c = 0;
  for (std::int64_t k = 0; k < loop.steps_total(); ++k) {
    const StepRecord r = loop.Step();
    min_c = std::min(min_c, r.clearance_m);
    max_c = std::max(max_c, r.clearance_m);
    ASSERT_TRUE(std::isfinite(r.p_WB.x()));
    // Analytic clearance: the nearer long wall (end walls are > 20 m away).
    EXPECT_NEAR(r.clearance_m, kW / 2 - std::abs(r.p_WB.y()), 1e-4) << "t=" << r.t_s;
    if (r.t_s > 30.0) {
      EXPECT_NEAR(kW / 2 - r.p_WB.y(), d_eq, kTol_m) << "t=" << r.t_s;
    }
  }
  EXPECT_EQ(loop.collisions(), 0);
  EXPECT_GE(min_c, d_eq - 0.01);
  EXPECT_LE(max_c, 1.0 + 0.01);
  EXPECT_EQ(loop.steps_done(), 1200);
}

TEST(ClosedLoop, SameSeedSameBytesDifferentSeedDiffers) {
  const worlds::World world = worlds::MakeBuiltinWorld("corner_room");
  SimConfig c;
  c.flow_noise_rel = 0.116;
  c.seed = 7;
  const auto a = Rows(world, c, 2000);
  const auto b = Rows(world, c, 2000);
  EXPECT_EQ(a, b);
  c.seed = 8;
  const auto d = Rows(world, c, 2000);
  EXPECT_NE(a.back(), d.back());
}

TEST(ClosedLoop, OneAndTwoThreadsGiveIdenticalTrajectories) {
  const worlds::World world = worlds::MakeBuiltinWorld("gaps");
  SimConfig c;
  c.world = "gaps";
  c.flow_noise_rel = 0.116;
  std::vector<std::string> one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = Rows(world, c, 1500);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    // Keep the second thread busy elsewhere meanwhile, as another stage would.
    std::vector<std::string> rows;
    tbb::parallel_for(0, 2, [&](int i) {
      if (i == 0) rows = Rows(world, c, 1500);
    });
    two = rows;
  }
  EXPECT_EQ(one, two);
}

TEST(ClosedLoop, StartInsideOrTooCloseToAWallIsRejected) {
  const worlds::World world = worlds::MakeBuiltinWorld("corner_room");
  SimConfig c;
  c.start = Eigen::Vector3d(6.0, 0.1, 0.0);  // 0.1 m from the south wall y = 0 < radius 0.2
  try {
    ClosedLoop2D loop(world, c);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("--start"));
    EXPECT_THAT(e.what(), HasSubstr("overlaps a wall"));
  }
}

TEST(ClosedLoop, BadConfigValuesNameTheOption) {
  const worlds::World world = worlds::MakeBuiltinWorld("corridor");
  auto message = [&](auto mutate) {
    SimConfig c;
    mutate(c);
    try {
      ClosedLoop2D loop(world, c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_THAT(message([](SimConfig& c) { c.speed_m_per_s = 0; }), HasSubstr("--speed"));
  EXPECT_THAT(message([](SimConfig& c) { c.speed_m_per_s = -1; }), HasSubstr("--speed"));
  EXPECT_THAT(message([](SimConfig& c) { c.speed_m_per_s = NAN; }), HasSubstr("--speed"));
  EXPECT_THAT(message([](SimConfig& c) { c.rate_hz = INFINITY; }), HasSubstr("--rate"));
  EXPECT_THAT(message([](SimConfig& c) { c.duration_s = -5; }), HasSubstr("--duration"));
  EXPECT_THAT(message([](SimConfig& c) { c.bearings = 42; }), HasSubstr("--bearings"));
  EXPECT_THAT(message([](SimConfig& c) { c.sensor = "sonar"; }), HasSubstr("--sensor"));
  EXPECT_THAT(message([](SimConfig& c) { c.radius_m = 0; }), HasSubstr("--radius"));
}

TEST(ClosedLoop, PresetsResolveByTheSensorAndOverridesApplyInOnePlace) {
  SimConfig c;  // "auto"
  c.sensor = "ideal";
  EXPECT_EQ(ResolvePreset(c), control::ControllerPreset::kPaper);
  c.sensor = "rendered";
  EXPECT_EQ(ResolvePreset(c), control::ControllerPreset::kRobust);
  c.preset = "paper";
  EXPECT_EQ(ResolvePreset(c), control::ControllerPreset::kPaper);
  // The resolved parameters are the preset's with the law's from the config ...
  c.speed_m_per_s = 0.6;
  c.distance_m = 1.5;
  control::WallController2DParams p = ControllerParams(c);
  EXPECT_DOUBLE_EQ(p.law.mu_ref_per_s, 0.6 / 1.5);
  EXPECT_FALSE(p.estimator.belief_filter);
  // ... and each override, named as its field, replaces the preset's value alone.
  c.far_fit_ratio = 0.25;
  c.belief_filter = true;
  p = ControllerParams(c);
  EXPECT_EQ(p.policy.far_fit_ratio, 0.25);
  EXPECT_TRUE(p.estimator.belief_filter);
  EXPECT_EQ(p.policy.side_hold_coverage,
            control::PresetParams(control::ControllerPreset::kPaper).policy.side_hold_coverage);
  // With the mask off every sample is fed as measured: the policy and estimator are off.
  c.missing_flow = false;
  p = ControllerParams(c);
  EXPECT_EQ(p.policy.far_fit_ratio, 0.0);
  EXPECT_FALSE(p.policy.limit_mu_drop);
  EXPECT_FALSE(p.estimator.belief_filter);
}

TEST(ClosedLoop, BadControllerOptionsNameTheOption) {
  const worlds::World world = worlds::MakeBuiltinWorld("corridor");
  auto message = [&](auto mutate) {
    SimConfig c;
    mutate(c);
    try {
      ClosedLoop2D loop(world, c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_THAT(message([](SimConfig& c) { c.preset = "fast"; }), HasSubstr("--preset"));
  EXPECT_THAT(message([](SimConfig& c) { c.far_fit_ratio = 1.5; }), HasSubstr("--far-fit-ratio"));
  EXPECT_THAT(message([](SimConfig& c) { c.side_hold_coverage = -0.1; }),
              HasSubstr("--side-hold-coverage"));
  EXPECT_THAT(message([](SimConfig& c) { c.side_switch_ratio = 0.0; }),
              HasSubstr("--side-switch-ratio"));
  EXPECT_THAT(message([](SimConfig& c) { c.belief_min_coverage = NAN; }),
              HasSubstr("--belief-min-coverage"));
  EXPECT_THAT(message([](SimConfig& c) { c.gap_fill_max_deg = 180.0; }), HasSubstr("--gap-fill"));
  EXPECT_THAT(message([](SimConfig& c) { c.gap_fill_edge_deg = 0.0; }),
              HasSubstr("--gap-fill-edge"));
  EXPECT_THAT(message([](SimConfig& c) { c.gap_fill_skip_deg = -4.5; }),
              HasSubstr("--gap-fill-skip"));
  EXPECT_THAT(message([](SimConfig& c) { c.gap_fill_skip_deg = NAN; }),
              HasSubstr("--gap-fill-skip"));
  EXPECT_THAT(message([](SimConfig& c) { c.gap_fill_max_gain = -1.0; }),
              HasSubstr("--gap-fill-gain"));
  EXPECT_THROW(ParseAntipodePolicy("one-sided", "--antipode-policy"), std::invalid_argument);
  EXPECT_THROW(ParseNoDataAction("away", "--no-data"), std::invalid_argument);
}

TEST(ClosedLoop, TheEstimatorTurnsWithTheBounceAsTheGyroSeesIt) {
  // Heading straight at the corridor's left wall with almost no steering: the disc
  // touches and bounces (its heading mirrored). The paper's preset takes every fit
  // as its belief and dead-reckons it by the yaw rate the simulated gyro reports
  // over the step, so the belief the next step uses must have turned from the
  // step's fit by exactly the vehicle's true change of heading over the step, the
  // bounce's rotation included (theta_dot = yaw rate; the scene moves the vehicle,
  // the estimator only sees the gyro). Reference: the simulator's yaw (ground truth).
  constexpr double kTol_rad = 1e-9;
  const worlds::World world = worlds::MakeBuiltinWorld("corridor");
  SimConfig c;
  c.start = Eigen::Vector3d(10.0, 0.75, kPi / 2);
  c.steering_gain = 1e-6;
  c.duration_s = 1.0;
  ClosedLoop2D loop(world, c);
  // Step k measures at the pose step k-1 ended in; its belief is step k-1's fit turned by
  // the gyro's reading over step k-1, which ran from yaw_{k-2} to yaw_{k-1}.
  StepRecord older = loop.Step(), before = loop.Step();
  int checked = 0;
  bool bounced = false;
  for (std::int64_t k = 2; k < loop.steps_total(); ++k) {
    const StepRecord r = loop.Step();
    if (before.command.flow_available && before.command.fit.ok) {
      const double turned =
          std::remainder(r.belief.theta_rad - before.command.fit.theta_rad, 2 * kPi);
      const double truth = std::remainder(before.yaw_rad - older.yaw_rad, 2 * kPi);
      EXPECT_NEAR(turned, truth, kTol_rad) << "step " << k << (before.collision ? " (bounce)" : "");
      bounced = bounced || (before.collision && std::abs(truth) > 1.0);
      ++checked;
    }
    older = before;
    before = r;
  }
  EXPECT_TRUE(bounced);
  EXPECT_GT(checked, 5);
}

TEST(ClosedLoop, CollisionsAreCountedAndTheRunGoesOn) {
  // Heading straight at the corridor's left wall (yaw = +90 deg) from 0.5 m,
  // with a steering gain so small that it cannot turn in time: the disc must
  // touch, be counted once, and be pushed back out to the radius.
  const worlds::World world = worlds::MakeBuiltinWorld("corridor");
  SimConfig c;
  c.start = Eigen::Vector3d(10.0, 0.75, kPi / 2);
  c.steering_gain = 1e-6;
  c.duration_s = 1.0;
  ClosedLoop2D loop(world, c);
  bool touched = false;
  for (std::int64_t k = 0; k < loop.steps_total(); ++k) {
    const StepRecord r = loop.Step();
    if (r.collision) {
      touched = true;
      // After the bounce the heading points away from the wall (-y) and the
      // centre is back at >= radius from it.
      EXPECT_LT(std::sin(r.yaw_rad), 0.0);
      EXPECT_LE(r.p_WB.y(), 1.25 - c.radius_m + 1e-4);
      break;
    }
  }
  EXPECT_TRUE(touched);
  EXPECT_EQ(loop.collisions(), 1);
}


TEST(ClosedLoop, TrueWallColumnsMatchTheLongWallsGeometry) {
  // long_wall is the line y = 0. From (x, -d) with yaw psi the wall lies at body
  // bearing pi/2 - psi, so the paper's theta (EQUATIONS.md (4)) is psi, and the true
  // mu is v / d. NearestWall differentiates the scene's distance field at 1 mm:
  // exact for a plane up to rounding of the point queries (kTol).
  constexpr double kTol = 1e-6;
  const worlds::World world = worlds::MakeBuiltinWorld("long_wall");
  SimConfig c;
  c.world = "long_wall";
  c.sensor = "ideal";
  const ClosedLoop2D loop(world, c);
  for (double yaw : {0.0, 0.3, -0.4, 2.9}) {
    for (double d : {0.5, 1.7}) {
      const WallGeometry g = NearestWall(loop.scene(), {-40.0, -d}, 1.0, yaw, d);
      ASSERT_TRUE(g.valid);
      EXPECT_NEAR(std::remainder(g.theta_rad - yaw, 2 * M_PI), 0.0, kTol) << yaw << " " << d;
      EXPECT_NEAR(g.away_W.y(), -1.0, kTol);
      StepRecord r;
      r.clearance_m = d;
      const std::string row = TrajectoryRow(r, g, 0.5);
      // mu_true and theta_true are the 19th and 20th columns.
      std::vector<std::string> cols;
      std::stringstream ss(row);
      for (std::string x; std::getline(ss, x, ',');) cols.push_back(x);
      ASSERT_GE(cols.size(), 20u);
      EXPECT_NEAR(std::stod(cols[18]), 0.5 / d, 1e-5);
      EXPECT_NEAR(std::stod(cols[19]), g.theta_rad, 1e-5);
    }
  }
  // The header names the columns in the same order.
  EXPECT_THAT(TrajectoryHeader(), HasSubstr(",mu_true,theta_true,"));
}


TEST(ClosedLoop, MapTicksAreDrawnAlongTheGivenWallDirections) {
  // DrawMap with one tick against the same map without it: the changed pixels above
  // the legend strip form a short line whose principal axis must be the tick's
  // direction (image y points down, so the angle flips sign). kTolDeg: a 3-px-wide
  // anti-aliased line of ~20 px length has its axis to within ~2 deg.
  constexpr double kTolDeg = 3.0;
  const std::vector<render::Segment2> walls = {
      {{0, 0}, {10, 0}, 0}, {{10, 0}, {10, 10}, 0}, {{10, 10}, {0, 10}, 0}, {{0, 10}, {0, 0}, 0}};
  MapPath path;
  path.p_W = {{2, 2}, {8, 8}};
  path.t_s = {0, 1};
  path.start_W = {2, 2};
  path.end_W = {8, 8};
  const cv::Mat plain = DrawMap(walls, {}, path, "t");
  for (bool estimate : {false, true}) {
    for (double dir : {0.3, 1.2, -0.7}) {
      MapPath with = path;
      WallTick t;
      t.p_W = {5, 3};
      (estimate ? t.has_estimate : t.has_true) = true;
      (estimate ? t.estimate_rad : t.true_rad) = dir;
      with.ticks = {t};
      const cv::Mat img = DrawMap(walls, {}, with, "t");
      double n = 0, mx = 0, my = 0, sxx = 0, syy = 0, sxy = 0;
      for (int y = 0; y < img.rows - 70; ++y) {
        for (int x = 0; x < img.cols; ++x) {
          if (img.at<cv::Vec3b>(y, x) == plain.at<cv::Vec3b>(y, x)) continue;
          n += 1, mx += x, my += y, sxx += double(x) * x, syy += double(y) * y, sxy += double(x) * y;
        }
      }
      ASSERT_GT(n, 10) << "no tick drawn";
      mx /= n, my /= n;
      const double cxx = sxx / n - mx * mx, cyy = syy / n - my * my, cxy = sxy / n - mx * my;
      const double axis = 0.5 * std::atan2(2 * cxy, cxx - cyy);  // image frame
      const double err = std::remainder(-axis - dir, M_PI) * 180 / M_PI;
      EXPECT_LT(std::abs(err), kTolDeg) << "estimate=" << estimate << " dir=" << dir;
    }
  }
}

}  // namespace
}  // namespace wallflow::loop
