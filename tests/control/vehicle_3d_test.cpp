// The 3D vehicle's exact step against independent references: a fine RK4 integration
// of the ODE, the geometry of the circle and the helix, and the semigroup property.
#include "control/vehicle_3d.h"

#include <gtest/gtest.h>

#include <Eigen/LU>

#include <cmath>

#include "control/frames.h"

namespace wallflow::control {
namespace {

Eigen::Vector3d VelocityOf(double v, double yaw, double pitch) {
  return v * Eigen::Vector3d(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                             std::sin(pitch));
}

// Classical RK4 of p_dot = v(yaw(t), pitch(t)) with the angles exact linear functions.
Eigen::Vector3d Rk4Position(const Vehicle3DState& s, const Vehicle3DInput& u, double v, double T, int n) {
  Eigen::Vector3d p = s.p_W;
  const double h = T / n;
  auto f = [&](double t) {
    return VelocityOf(v, s.yaw_rad + u.yaw_rate_rad_per_s * t, s.pitch_rad + u.pitch_rate_rad_per_s * t);
  };
  for (int k = 0; k < n; ++k) {
    const double t = k * h;
    p += h / 6 * (f(t) + 4 * f(t + h / 2) + f(t + h));
  }
  return p;
}

TEST(Vehicle3D, ExactStepMatchesFineRk4ForConstantRates) {
  // RK4 with 20000 steps of a smooth integrand over a few seconds: error ~ (h w)^4 ~ 1e-14.
  constexpr double kTol_m = 1e-10;
  const Vehicle3D vehicle(2.3);
  const Vehicle3DState s{Eigen::Vector3d(1, -2, 0.5), 0.4, -0.2};
  for (const Vehicle3DInput u : {Vehicle3DInput{0.0, 0.0}, Vehicle3DInput{0.7, 0.0}, Vehicle3DInput{0.0, -0.3},
                                 Vehicle3DInput{-1.1, 0.25}, Vehicle3DInput{0.5, 0.5}, Vehicle3DInput{1e-7, -3e-8}}) {
    for (double T : {0.01, 0.5, 3.0}) {
      const Vehicle3DState e = vehicle.Step(s, u, T);
      EXPECT_LT((e.p_W - Rk4Position(s, u, 2.3, T, 20000)).norm(), kTol_m)
          << "yaw rate " << u.yaw_rate_rad_per_s << " pitch rate " << u.pitch_rate_rad_per_s << " T " << T;
      EXPECT_NEAR(WrapPi(e.yaw_rad - (0.4 + u.yaw_rate_rad_per_s * T)), 0.0, 1e-14);
      EXPECT_NEAR(e.pitch_rad, -0.2 + u.pitch_rate_rad_per_s * T, 1e-15);
    }
  }
}

TEST(Vehicle3D, ConstantYawRateAtFixedPitchFliesAHelix) {
  // Radius v cos(pitch) / w about a vertical axis, climb v sin(pitch) per second.
  constexpr double kTol_m = 1e-12;
  const double v = 1.5, w = 0.8, pitch = 0.3;
  const Vehicle3D vehicle(v);
  const Vehicle3DState s{Eigen::Vector3d::Zero(), 0.0, pitch};
  const double radius = v * std::cos(pitch) / w;
  const Eigen::Vector3d centre(0, radius, 0);  // turning left from +x
  for (double t = 0.3; t < 12; t += 1.1) {
    const Vehicle3DState e = vehicle.Step(s, {w, 0.0}, t);
    EXPECT_NEAR(std::hypot(e.p_W.x() - centre.x(), e.p_W.y() - centre.y()), radius, kTol_m) << t;
    EXPECT_NEAR(e.p_W.z(), v * std::sin(pitch) * t, kTol_m) << t;
  }
}

TEST(Vehicle3D, ConstantPitchRateFliesAVerticalCircle) {
  // Loop in the vertical plane of the heading: radius v / b, centre above the start.
  constexpr double kTol_m = 1e-12;
  const double v = 2.0, b = 0.5, yaw = 1.0;
  const Vehicle3D vehicle(v);
  const Vehicle3DState s{Eigen::Vector3d(3, 4, 5), yaw, 0.0};
  const Eigen::Vector3d centre = s.p_W + Eigen::Vector3d(0, 0, v / b);
  for (double t = 0.2; t < 10; t += 0.9) {
    const Vehicle3DState e = vehicle.Step(s, {0.0, b}, t);
    EXPECT_NEAR((e.p_W - centre).norm(), v / b, kTol_m) << t;
    const Eigen::Vector3d d = e.p_W - s.p_W;
    EXPECT_NEAR(-std::sin(yaw) * d.x() + std::cos(yaw) * d.y(), 0.0, kTol_m);  // stays in the plane
  }
}

TEST(Vehicle3D, TwoHalfStepsEqualOneStep) {
  // Exactness implies the semigroup property; only rounding differs.
  const Vehicle3D vehicle(1.0);
  const Vehicle3DState s{Eigen::Vector3d(0.1, 0.2, 0.3), -2.0, 0.4};
  const Vehicle3DInput u{0.9, -0.35};
  const Vehicle3DState one = vehicle.Step(s, u, 2.0);
  const Vehicle3DState two = vehicle.Step(vehicle.Step(s, u, 1.0), u, 1.0);
  EXPECT_LT((one.p_W - two.p_W).norm(), 1e-14);
  EXPECT_NEAR(WrapPi(one.yaw_rad - two.yaw_rad), 0.0, 1e-14);
}

TEST(Vehicle3D, OrientationHasTheVelocityOnBodyXAndNoRoll) {
  const Vehicle3D vehicle(1.7);
  for (double yaw : {-2.5, 0.0, 1.2}) {
    for (double pitch : {-0.8, 0.0, 0.5}) {
      const Vehicle3DState s{Eigen::Vector3d::Zero(), yaw, pitch};
      const Eigen::Matrix3d R_WB = Vehicle3D::Orientation_WB(s);
      EXPECT_LT((R_WB.transpose() * R_WB - Eigen::Matrix3d::Identity()).norm(), 1e-15);
      EXPECT_NEAR(R_WB.determinant(), 1.0, 1e-15);
      EXPECT_LT((R_WB.col(0) * 1.7 - vehicle.Velocity_W(s)).norm(), 1e-15);
      EXPECT_NEAR(R_WB.col(1).z(), 0.0, 1e-15);  // body y stays horizontal: no roll
      EXPECT_GT(R_WB.col(2).z(), 0.0);           // body z up
    }
  }
}

TEST(Vehicle3D, RejectsBadInput) {
  EXPECT_THROW(Vehicle3D(-1.0), std::invalid_argument);
  const Vehicle3D vehicle(1.0);
  EXPECT_THROW(vehicle.Step({}, {}, -0.1), std::invalid_argument);
  EXPECT_THROW(vehicle.Step({}, {std::nan(""), 0.0}, 0.1), std::invalid_argument);
}

}  // namespace
}  // namespace wallflow::control
