// The angle conventions of control/frames.h against their stated meaning.

#include "control/frames.h"

#include <gtest/gtest.h>

namespace wallflow {
namespace {

TEST(Frames, YawPitchRollMeanWhatTheirNamesSay) {
  const Eigen::Vector3d forward = Eigen::Vector3d::UnitX(), left = Eigen::Vector3d::UnitY();
  // Yaw turns the nose anticlockwise seen from above: +x_B towards +y_W.
  EXPECT_TRUE((RotationFromYawPitchRoll(kPi / 2, 0, 0) * forward).isApprox(Eigen::Vector3d::UnitY()));
  // Positive pitch lifts the nose.
  const Eigen::Vector3d nose = RotationFromYawPitchRoll(0, 0.3, 0) * forward;
  EXPECT_NEAR(nose.z(), std::sin(0.3), 1e-12);
  EXPECT_NEAR(nose.x(), std::cos(0.3), 1e-12);
  // Positive roll lowers the right side (-y_B), i.e. lifts the left one.
  EXPECT_NEAR((RotationFromYawPitchRoll(0, 0, 0.2) * left).z(), std::sin(0.2), 1e-12);
  // Order: roll about the body's own x after pitch, pitch before yaw.
  const double yaw = 0.7, pitch = -0.4, roll = 1.1;
  const Eigen::Matrix3d R = RotationFromYawPitchRoll(yaw, pitch, roll);
  const Eigen::Vector3d nose_W = R * forward;
  EXPECT_NEAR(std::atan2(nose_W.y(), nose_W.x()), yaw, 1e-12);
  EXPECT_NEAR(std::asin(nose_W.z()), pitch, 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_TRUE((R.transpose() * R).isIdentity(1e-12));
}

}  // namespace
}  // namespace wallflow
