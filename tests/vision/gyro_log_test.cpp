// Gyro logs: CSV parsing and its errors, the axis map, linear interpolation and
// the rotation integrated over an interval, against closed forms and an
// independent ODE integration.
#include "vision/gyro_log.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <fstream>
#include <set>
#include <string>
#include <unistd.h>

#include <Eigen/Geometry>

namespace wallflow::vision {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

class GyroCsv : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("wallflow_gyro_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& text) const {
    const fs::path p = dir_ / "gyro.csv";
    std::ofstream(p) << text;
    return p.string();
  }
  /// The message of the runtime_error that reading `text` throws ("" if none).
  std::string ErrorOf(const std::string& text) const {
    try {
      GyroLog::ReadCsv(Write(text));
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

TEST_F(GyroCsv, ReadsHeaderCommentsAndValuesExactly) {
  const GyroLog log = GyroLog::ReadCsv(Write("t_s,c0,c1,c2\n# a comment\n0.0,1,2,3\n\n0.5,-1.5,+2.25,1e-3\n"));
  ASSERT_EQ(log.size(), 2u);
  EXPECT_EQ(log.t_s()[1], 0.5);
  EXPECT_EQ(log.rates()[0], Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(log.rates()[1], Eigen::Vector3d(-1.5, 2.25, 1e-3));
  EXPECT_EQ(log.median_interval_s(), 0.5);
}

TEST_F(GyroCsv, ReadsTheShippedGoProLog) {
  const GyroLog log = GyroLog::ReadCsv(std::string(WALLFLOW_SOURCE_DIR) + "/data/gopro/karma-gyro.csv");
  EXPECT_EQ(log.size(), 4795u);  // data/gopro README: 4795 gyro samples.
  // ~369 Hz on average over the log (README), ~400 Hz within a GPMF payload.
  EXPECT_NEAR((log.size() - 1) / (log.t_end_s() - log.t_begin_s()), 369.0, 1.0);
  EXPECT_NEAR(1.0 / log.median_interval_s(), 400.0, 5.0);
}

TEST_F(GyroCsv, BadRowsNameFileAndLine) {
  EXPECT_THAT(ErrorOf("t_s,c0,c1,c2\n0,1,2,3\n0.1,1,2\n"), HasSubstr("gyro.csv:3: expected 4 columns"));
  EXPECT_THAT(ErrorOf("t_s,c0,c1,c2\n0,1,2,3\n0.1,1,x,3\n"), HasSubstr("gyro.csv:3: column 3"));
  EXPECT_THAT(ErrorOf("0,1,2,3\n0.1,1,nan,3\n"), HasSubstr("gyro.csv:2: column 3"));
  EXPECT_THAT(ErrorOf("0,1,2,3\n0.1,1,2,3\n0.1,1,2,3\n"), HasSubstr("gyro.csv:3: time 0.1 s is not after"));
  EXPECT_THAT(ErrorOf("0,1,2,3\n0.2,1,2,3\n0.1,1,2,3\n"), HasSubstr("gyro.csv:3"));
  EXPECT_THAT(ErrorOf("t_s,c0,c1,c2\n0,1,2,3\n"), HasSubstr("at least two"));
  EXPECT_THAT(ErrorOf(""), HasSubstr("at least two"));
  EXPECT_THROW(GyroLog::ReadCsv((dir_ / "missing.csv").string()), std::runtime_error);
}

// A rate linear in time is reproduced exactly by linear interpolation, and its
// integral over any interval is a(t1 - t0) + b (t1^2 - t0^2) / 2: the midpoint
// of each linear piece is its exact mean. Only rounding remains.
constexpr double kRoundingTol = 1e-12;

GyroLog SampledLog(const std::function<Eigen::Vector3d(double)>& w, double t0, double t1, double rate_hz) {
  std::vector<double> t;
  std::vector<Eigen::Vector3d> r;
  const int n = static_cast<int>(std::lround((t1 - t0) * rate_hz));
  for (int i = 0; i <= n; ++i) {
    const double ti = t0 + (t1 - t0) * i / n;
    t.push_back(ti);
    r.push_back(w(ti));
  }
  return GyroLog(t, r, "test");
}

TEST(GyroLog, LinearRateInterpolatesAndIntegratesExactly) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, -2, 0.5).normalized();
  const double a = 0.3, b = -0.8;
  const GyroLog log = SampledLog([&](double t) { return Eigen::Vector3d(axis * (a + b * t)); }, 0.0, 2.0, 397);
  for (double t : {0.0, 0.0123, 0.5, 1.37777, 2.0}) {
    EXPECT_NEAR((log.RateAt(t) - axis * (a + b * t)).norm(), 0.0, kRoundingTol) << t;
  }
  for (auto [t0, t1] : {std::pair{0.011, 0.0443}, std::pair{0.5, 0.5 + 1.0 / 29.97}, std::pair{0.0, 2.0}}) {
    const double angle = a * (t1 - t0) + 0.5 * b * (t1 * t1 - t0 * t0);
    EXPECT_NEAR((log.IntegratedRotation(t0, t1) - angle * axis).norm(), 0.0, kRoundingTol) << t0;
    EXPECT_NEAR((log.MeanRate(t0, t1) - angle / (t1 - t0) * axis).norm(), 0.0, kRoundingTol / (t1 - t0));
  }
  EXPECT_EQ(log.IntegratedRotation(0.7, 0.7), Eigen::Vector3d::Zero());
}

// A sinusoidal yaw rate A sin(2 pi f t) sampled at 400 Hz: the mean over a frame
// interval is A (cos(2 pi f t0) - cos(2 pi f t1)) / (2 pi f (t1 - t0)). Linear
// interpolation integrates it with the trapezoid error, at most
// (t1 - t0) h^2 max|w''| / 12 with h the sample step.
TEST(GyroLog, SinusoidalMeanRateWithinTheTrapezoidBound) {
  const double A = 0.8, f = 1.7, w0 = 2 * M_PI * f, h = 1.0 / 400;
  const GyroLog log = SampledLog([&](double t) { return Eigen::Vector3d(0, 0, A * std::sin(w0 * t)); }, 0, 3, 400);
  for (double t0 = 0.01; t0 < 2.9; t0 += 0.0731) {
    const double t1 = t0 + 1.0 / 29.97;
    const double exact = A * (std::cos(w0 * t0) - std::cos(w0 * t1)) / (w0 * (t1 - t0));
    const double bound = h * h * A * w0 * w0 / 12 + kRoundingTol;
    EXPECT_NEAR(log.MeanRate(t0, t1).z(), exact, bound) << t0;
    EXPECT_NEAR(log.MeanRate(t0, t1).head<2>().norm(), 0.0, kRoundingTol);
  }
}

// A turning axis: the product of exponentials against an RK4 integration of
// dR/dt = R [w(t)]x with 200 steps per sample of the same piecewise-linear rate
// (an independent method). The product's error per piece is O(|w|^2 |dw/dt| h^3);
// at 1-3 rad/s, |dw/dt| ~ 6 rad/s^2 and h = 1/200 s that is ~1e-6 rad per piece.
TEST(GyroLog, TurningAxisMatchesAnOdeIntegration) {
  const auto w = [](double t) { return Eigen::Vector3d(1.5 * std::cos(3 * t), 1.5 * std::sin(3 * t), 0.7); };
  const GyroLog log = SampledLog(w, 0.0, 1.0, 200);
  const double t0 = 0.1234, t1 = 0.4567;
  auto skew = [](const Eigen::Vector3d& v) {
    Eigen::Matrix3d s;
    s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return s;
  };
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  const int steps = static_cast<int>((t1 - t0) * 200 * 200);
  const double dt = (t1 - t0) / steps;
  for (int i = 0; i < steps; ++i) {
    const double t = t0 + i * dt;
    auto f = [&](const Eigen::Matrix3d& X, double s) -> Eigen::Matrix3d { return X * skew(log.RateAt(s)); };
    const Eigen::Matrix3d k1 = f(R, t), k2 = f(R + 0.5 * dt * k1, t + 0.5 * dt),
                          k3 = f(R + 0.5 * dt * k2, t + 0.5 * dt), k4 = f(R + dt * k3, t + dt);
    R += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  const Eigen::AngleAxisd ref(R);
  constexpr double kTol_rad = 2e-5;  // ~67 pieces x ~1e-6 rad, plus margin.
  EXPECT_NEAR((log.IntegratedRotation(t0, t1) - ref.angle() * ref.axis()).norm(), 0.0, kTol_rad);
}

TEST(GyroLog, OutsideTheLogThrowsNamingTheSpan) {
  const GyroLog log = SampledLog([](double) { return Eigen::Vector3d(0, 0, 1); }, 1.0, 2.0, 100);
  EXPECT_TRUE(log.Covers(1.0, 2.0));
  EXPECT_FALSE(log.Covers(0.99, 1.5));
  try {
    log.MeanRate(1.9, 2.1);
    FAIL() << "no throw";
  } catch (const std::out_of_range& e) {
    EXPECT_THAT(e.what(), HasSubstr("test covers 1 .. 2 s"));
  }
  EXPECT_THROW(log.RateAt(0.5), std::out_of_range);
  EXPECT_THROW(log.MeanRate(1.5, 1.5), std::invalid_argument);
  EXPECT_THROW(GyroLog({0.0, 0.0}, {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()}, "x"),
               std::invalid_argument);
}

TEST(GyroAxisMap, ParsesSignedAxesPerColumn) {
  const GyroAxisMap m = GyroAxisMap::Parse("y,-z,-x");
  // Column 0 measures +y_C, column 1 -z_C, column 2 -x_C.
  EXPECT_EQ(m.M_C_raw * Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(m.M_C_raw * Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 0, -1));
  EXPECT_EQ(m.M_C_raw * Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(-1, 0, 0));
  EXPECT_EQ(GyroAxisMap::Parse("+x, Y ,z").M_C_raw, Eigen::Matrix3d::Identity());
  EXPECT_THROW(GyroAxisMap::Parse("x,x,z"), std::invalid_argument);
  EXPECT_THROW(GyroAxisMap::Parse("x,y"), std::invalid_argument);
  EXPECT_THROW(GyroAxisMap::Parse("x,y,w"), std::invalid_argument);
  EXPECT_THROW(GyroAxisMap::Parse("x,--y,z"), std::invalid_argument);
}

TEST(GyroAxisMap, TwentyFourDistinctProperRotations) {
  const auto all = GyroAxisMap::AllProper();
  ASSERT_EQ(all.size(), 24u);
  std::set<std::string> specs;
  for (const auto& m : all) {
    EXPECT_NEAR(m.M_C_raw.determinant(), 1.0, 0.0) << m.spec;
    EXPECT_TRUE((m.M_C_raw.transpose() * m.M_C_raw).isIdentity(0.0)) << m.spec;
    specs.insert(m.spec);
  }
  EXPECT_EQ(specs.size(), 24u);
}

// Mapping the rates by a fixed rotation M maps the integrated rotation by M
// (log(M R M') = M log(R)), even for a turning axis.
TEST(GyroAxisMap, MappedLogIntegratesToTheMappedRotation) {
  const auto w = [](double t) { return Eigen::Vector3d(0.3 + t, -0.4 * std::sin(5 * t), 0.9 * t * t); };
  const GyroLog raw = SampledLog(w, 0.0, 1.0, 300);
  for (const auto& m : GyroAxisMap::AllProper()) {
    const GyroLog mapped = raw.Mapped(m);
    EXPECT_NEAR((mapped.IntegratedRotation(0.2, 0.61) - m.M_C_raw * raw.IntegratedRotation(0.2, 0.61)).norm(),
                0.0, 1e-12)
        << m.spec;
  }
}

}  // namespace
}  // namespace wallflow::vision
