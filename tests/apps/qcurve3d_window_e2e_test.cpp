// `wallflow qcurve --controller 3d --wall-band B` end to end: the windowed law's
// equilibria for wall following against docs/paper-3d.md Section 5b's closed form
// (slopes pi (1 - m + m^2) at 0 with a minus, pi (1 + 3m + m^2) at pi; m of the window's
// edge, computed here from the 64 x 32 grid's geometry), the CSV against the closed-form
// q, summary.json's window keys; bad windows are one-line errors with no folder; the
// option is rejected with --controller 2d.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/apps/cli_harness.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>

namespace {
using wallflow::testing::Slurp;
constexpr double kPi = std::numbers::pi;

class QCurve3DWindowCli : public wallflow::testing::CliTest {};

TEST_F(QCurve3DWindowCli, WallFollowingEquilibriaMatchTheWindowedClosedForm) {
  const Result r = Run("qcurve --controller 3d --theta-r 0 --wall-band 45deg --points 90 --out " +
                       Out("q45"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // 45 deg on 64 x 32 (elevation step 5.625 deg): the outermost elevation inside is
  // 42.1875 deg, the window's edge its cell edge, 45 deg exactly; X = sin 45 deg.
  const double X2 = 0.5, m = 2.0 / (1.0 - X2 / 3.0) - 1.0;  // 1.4
  const auto s = nlohmann::json::parse(Slurp(dir_ / "q45" / "summary.json"));
  EXPECT_NEAR(s["band_edge_rad"].get<double>(), kPi / 4, 1e-14);
  EXPECT_NEAR(s["band_m"].get<double>(), m, 1e-14);
  // summary's slope is a central difference (h = 1e-5) of an exact trigonometric
  // polynomial on the grid: 1e-8 truncation; 1e-6 leaves room.
  EXPECT_NEAR(s["slope_at_theta_r"].get<double>(), -kPi * (1 - m + m * m), 1e-6);
  EXPECT_THAT(r.out, ::testing::HasSubstr("-4.900885"));   // -1.56 pi
  EXPECT_THAT(r.out, ::testing::HasSubstr("+22.493803"));  // 7.16 pi at theta = pi
  // Every CSV row: q = pi sin theta (2m cos theta - (1 + m + m^2)) (psi = psi_r = 0),
  // to 1e-9 (rounding of an exact quadrature; the CSV has 17 digits).
  std::istringstream csv(Slurp(dir_ / "q45" / "qcurve.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "theta_rad,q");
  int rows = 0;
  while (std::getline(csv, line)) {
    const double th = std::stod(line.substr(0, line.find(',')));
    const double q = std::stod(line.substr(line.find(',') + 1));
    EXPECT_NEAR(q, kPi * std::sin(th) * (2 * m * std::cos(th) - (1 + m + m * m)), 1e-9) << th;
    ++rows;
  }
  EXPECT_EQ(rows, 90);
}

TEST_F(QCurve3DWindowCli, BadWindowIsOneLineNamingTheOption) {
  ExpectFailure("qcurve --controller 3d --theta-r 0 --wall-band 2deg", {"--wall-band"});
  ExpectFailure("qcurve --controller 3d --theta-r 0 --wall-band 100deg", {"--wall-band"});
  ExpectFailure("qcurve --controller 3d --theta-r 0 --wall-band wide", {"--wall-band"});
  ExpectFailure("qcurve --theta-r 0 --wall-band 45deg", {"--wall-band", "--controller 2d"});
}

}  // namespace
