// The unicycle's exact-arc step against the closed-form circle and straight line.
#include "control/unicycle.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>

namespace wallflow::control {
namespace {

constexpr double kPi = std::numbers::pi;
// Positions of order 10 m computed through a handful of trig calls: rounding ~1e-15
// relative; 1e-12 m leaves room for the sinc series and the yaw wrap.
constexpr double kTol_m = 1e-12;

// Closed form: centre c = p + (v/w)(-sin yaw, cos yaw), position at time t is
// c + (v/w)(sin(yaw + w t), -cos(yaw + w t)).
Eigen::Vector2d ArcPosition(const Eigen::Vector2d& p0, double yaw0, double v, double w,
                            double t) {
  const double r = v / w;
  const Eigen::Vector2d c = p0 + r * Eigen::Vector2d(-std::sin(yaw0), std::cos(yaw0));
  return c + r * Eigen::Vector2d(std::sin(yaw0 + w * t), -std::cos(yaw0 + w * t));
}

TEST(Unicycle, StepFollowsTheClosedFormArc) {
  for (double v : {0.5, 2.0}) {
    const Unicycle u(v);
    for (double w : {-3.0, -0.7, 0.01, 1.3, 5.0}) {
      for (double dt : {0.05, 0.5, 2.0}) {
        UnicycleState s;
        s.p_W = {1.5, -2.0};
        s.yaw_rad = 0.8;
        const UnicycleState out = u.Step(s, w, dt);
        const Eigen::Vector2d ref = ArcPosition(s.p_W, s.yaw_rad, v, w, dt);
        EXPECT_NEAR(out.p_W.x(), ref.x(), kTol_m) << "v=" << v << " w=" << w << " dt=" << dt;
        EXPECT_NEAR(out.p_W.y(), ref.y(), kTol_m) << "v=" << v << " w=" << w << " dt=" << dt;
        EXPECT_NEAR(std::remainder(out.yaw_rad - (0.8 + w * dt), 2 * kPi), 0.0, 1e-14);
      }
    }
  }
}

TEST(Unicycle, ZeroYawRateIsAStraightLine) {
  const Unicycle u(1.25);
  UnicycleState s;
  s.p_W = {3.0, 4.0};
  s.yaw_rad = -2.1;
  const UnicycleState out = u.Step(s, 0.0, 0.8);
  EXPECT_NEAR(out.p_W.x(), 3.0 + 1.25 * 0.8 * std::cos(-2.1), kTol_m);
  EXPECT_NEAR(out.p_W.y(), 4.0 + 1.25 * 0.8 * std::sin(-2.1), kTol_m);
  EXPECT_DOUBLE_EQ(out.yaw_rad, -2.1);
}

TEST(Unicycle, TinyYawRateIsContinuousWithTheStraightLine) {
  // For w dt = 1e-9 the arc departs from the line by (v dt)(w dt)/2 = 5e-10 m
  // sideways; the naive (v/w)(sin - sin) form would lose ~1e-7 m to cancellation.
  const Unicycle u(1.0);
  UnicycleState s;
  s.yaw_rad = 0.3;
  const double w = 1e-9, dt = 1.0;
  const UnicycleState out = u.Step(s, w, dt);
  const Eigen::Vector2d ref(std::cos(0.3 + 0.5e-9), std::sin(0.3 + 0.5e-9));
  EXPECT_NEAR(out.p_W.x(), ref.x(), 1e-15);
  EXPECT_NEAR(out.p_W.y(), ref.y(), 1e-15);
}

TEST(Unicycle, StepsCompose) {
  // Exact for constant inputs, so two steps equal one of the summed duration.
  const Unicycle u(1.7);
  UnicycleState s;
  s.p_W = {-1.0, 0.5};
  s.yaw_rad = 3.0;  // the yaw wraps through pi during the steps
  for (double w : {0.0, 0.9, -2.2}) {
    const UnicycleState two = u.Step(u.Step(s, w, 0.3), w, 0.45);
    const UnicycleState one = u.Step(s, w, 0.75);
    EXPECT_NEAR(two.p_W.x(), one.p_W.x(), kTol_m) << "w=" << w;
    EXPECT_NEAR(two.p_W.y(), one.p_W.y(), kTol_m) << "w=" << w;
    EXPECT_NEAR(std::remainder(two.yaw_rad - one.yaw_rad, 2 * kPi), 0.0, 1e-14);
  }
}

TEST(Unicycle, ManySmallStepsStayOnTheCircle) {
  // 20 Hz for 100 s at constant w: every point lies on the circle of radius v / w.
  const double v = 1.0, w = 0.5, dt = 0.05;
  const Unicycle u(v);
  UnicycleState s;
  const Eigen::Vector2d centre(0.0, v / w);
  for (int k = 0; k < 2000; ++k) {
    s = u.Step(s, w, dt);
    ASSERT_NEAR((s.p_W - centre).norm(), v / w, 1e-11) << "step " << k;
    ASSERT_GE(s.yaw_rad, -kPi);
    ASSERT_LT(s.yaw_rad, kPi);
  }
  const Eigen::Vector2d ref = ArcPosition({0, 0}, 0.0, v, w, 2000 * dt);
  EXPECT_NEAR((s.p_W - ref).norm(), 0.0, 1e-10);
}

TEST(Unicycle, BadInputsThrow) {
  EXPECT_THROW(Unicycle(-1.0), std::invalid_argument);
  EXPECT_THROW(Unicycle(std::nan("")), std::invalid_argument);
  const Unicycle u(1.0);
  EXPECT_THROW(u.Step({}, 0.0, -0.1), std::invalid_argument);
  EXPECT_THROW(u.Step({}, std::nan(""), 0.1), std::invalid_argument);
  EXPECT_THROW(u.Step({}, 0.0, std::numeric_limits<double>::infinity()), std::invalid_argument);
  try {
    Unicycle bad(-2.0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("speed_m_per_s"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace wallflow::control
