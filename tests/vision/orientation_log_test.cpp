// vision::OrientationLog against closed forms: a constant body rate (which
// spherical interpolation reproduces exactly between and across samples), a
// non-commuting motion at the sample times, the double cover of quaternions,
// and the errors.
#include "vision/gyro_log.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>

namespace wallflow::vision {
namespace {

using ::testing::HasSubstr;

Eigen::Quaterniond Exp(const Eigen::Vector3d& v) {
  const double a = v.norm();
  return a == 0 ? Eigen::Quaterniond::Identity() : Eigen::Quaterniond(Eigen::AngleAxisd(a, v / a));
}

Eigen::Vector3d Log(const Eigen::Quaterniond& q) {
  const Eigen::AngleAxisd aa(q.w() < 0 ? Eigen::Quaterniond(-q.coeffs()) : q);
  return aa.angle() * aa.axis();
}

/// Uneven sample times near 30 Hz over [0, 2] s.
std::vector<double> Times() {
  std::vector<double> t;
  for (int k = 0; k <= 60; ++k) t.push_back(k / 30.0 + 0.004 * std::sin(1.7 * k));
  return t;
}

TEST(OrientationLog, ConstantBodyRateIsExactBetweenAndAcrossSamples) {
  const Eigen::Quaterniond R0 = Exp(Eigen::Vector3d(0.3, -1.1, 0.7));
  const Eigen::Vector3d w(0.4, -0.25, 0.9);  // rad/s, body frame.
  std::vector<Eigen::Quaterniond> q;
  for (double t : Times()) q.push_back(R0 * Exp(w * t));
  const OrientationLog log(Times(), q, "synthetic");
  // Any interval, aligned with the samples or not: R_V0V1 = exp(w (t1 - t0)).
  for (const auto& [a, b] : std::vector<std::pair<double, double>>{
           {0.0, 2.0}, {0.013, 0.047}, {0.5, 0.5 + 1.0 / 30}, {1.21, 1.9}, {Times()[7], Times()[8]}}) {
    EXPECT_LT((log.MeanRate(a, b) - w).norm(), 1e-12) << a << " .. " << b;
    EXPECT_LT((log.RelativeRotation(a, b) - w * (b - a)).norm(), 1e-12);
    EXPECT_LT(log.At(a).angularDistance(R0 * Exp(w * a)), 1e-12);
  }
}

TEST(OrientationLog, NonCommutingMotionAtTheSampleTimes) {
  // Yaw then pitch, both varying: the body rate turns, so only the samples are exact.
  auto R = [](double t) {
    return Exp(Eigen::Vector3d(0, 0, 0.8 * std::sin(2.1 * t))) * Exp(Eigen::Vector3d(0.5 * t * t, 0, 0)) *
           Exp(Eigen::Vector3d(0, 0.3 * std::cos(3 * t), 0));
  };
  std::vector<Eigen::Quaterniond> q;
  for (double t : Times()) q.push_back(R(t));
  const OrientationLog log(Times(), q, "synthetic");
  const std::vector<double> t = Times();
  for (std::size_t i : {0u, 5u, 17u, 42u}) {
    for (std::size_t j : {i + 1, i + 3, std::size_t{60}}) {
      const Eigen::Vector3d expected = Log(R(t[i]).conjugate() * R(t[j])) / (t[j] - t[i]);
      EXPECT_LT((log.MeanRate(t[i], t[j]) - expected).norm(), 1e-12) << i << " " << j;
    }
  }
  // Between samples the track turns at the constant rate from one sample to the next.
  const double mid = 0.5 * (t[9] + t[10]);
  const Eigen::Vector3d step = Log(R(t[9]).conjugate() * R(t[10]));
  EXPECT_LT(log.At(mid).angularDistance(R(t[9]) * Exp(0.5 * step)), 1e-12);
}

TEST(OrientationLog, EitherSignOfAQuaternionIsTheSameOrientation) {
  const Eigen::Vector3d w(0.1, 0.2, -0.6);
  std::vector<Eigen::Quaterniond> q, flipped;
  for (std::size_t k = 0; k < Times().size(); ++k) {
    q.push_back(Exp(w * Times()[k]));
    flipped.push_back(k % 2 ? Eigen::Quaterniond(-q.back().coeffs()) : q.back());
    flipped.back().coeffs() *= 3.0;  // Not unit: normalised on construction.
  }
  const OrientationLog a(Times(), q, "a"), b(Times(), flipped, "b");
  for (double t0 : {0.0, 0.31, 1.5}) {
    EXPECT_LT((a.MeanRate(t0, t0 + 0.07) - b.MeanRate(t0, t0 + 0.07)).norm(), 1e-12);
    EXPECT_LT((b.MeanRate(t0, t0 + 0.07) - w).norm(), 1e-12);
  }
}

TEST(OrientationLog, BadSamplesAndTimesOutsideThrowNamingTheSource) {
  const Eigen::Quaterniond I = Eigen::Quaterniond::Identity();
  EXPECT_THROW(OrientationLog({0.0, 1.0}, {I}, "x"), std::invalid_argument);
  EXPECT_THROW(OrientationLog({0.0}, {I}, "x"), std::invalid_argument);
  EXPECT_THROW(OrientationLog({0.0, 0.0}, {I, I}, "x"), std::invalid_argument);
  EXPECT_THROW(OrientationLog({0.0, 1.0}, {I, Eigen::Quaterniond(0, 0, 0, 0)}, "x"), std::invalid_argument);
  EXPECT_THROW(OrientationLog({0.0, NAN}, {I, I}, "x"), std::invalid_argument);
  const OrientationLog log({0.0, 1.0}, {I, I}, "clip (CORI, IORI)");
  EXPECT_TRUE(log.Covers(0.0, 1.0));
  EXPECT_FALSE(log.Covers(-0.1, 0.5));
  try {
    log.MeanRate(0.5, 1.5);
    FAIL() << "no throw";
  } catch (const std::out_of_range& e) {
    EXPECT_THAT(e.what(), HasSubstr("clip (CORI, IORI)"));
    EXPECT_THAT(e.what(), HasSubstr("1.5"));
  }
  EXPECT_THROW(log.MeanRate(0.5, 0.5), std::invalid_argument);
}

}  // namespace
}  // namespace wallflow::vision
