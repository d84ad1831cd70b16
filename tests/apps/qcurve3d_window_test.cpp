// `wallflow qcurve --controller 3d --wall-band B`: the windowed law's q(theta) for the
// single plane (docs/paper-3d.md Section 7b) against its closed form, derived here from
// lambda_xy = cos psi sin(a + theta) u_m(a), u_m = (cos 2a - m, sin 2a),
// |u_m|^2 = 1 + m^2 - 2 m cos 2a, integrated over a in [0, 2 pi):
//
//   E(theta) = (pi/2) [c^2 (1 + m^2 + m cos 2theta)
//                      - 2 c c_r ((1 + m^2) cos(theta - theta_r) + m cos(theta + theta_r))
//                      + c_r^2 (1 + m^2 + m cos 2theta_r)]
//   q(theta) = pi m c^2 sin 2theta + pi c c_r ((1 + m^2) sin(theta_r - theta) - m sin(theta + theta_r))
//
// (c = cos psi, c_r = cos psi_r, m = 2 I1/I3 - 1 of the window's edge X = sin(edge):
// m = 2 / (1 - X^2/3) - 1; m = 2 gives Section 5's eq. Q). The window's edge is computed
// here from the grid's geometry, not by the library.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "apps/run/qcurve3d_run.h"
#include "control/frames.h"

namespace wallflow::loop {
namespace {

constexpr double kDeg = kPi / 180;

// The edge of |b| < half on an n_elevation grid: elevations b_j = -pi/2 + (j + 1/2) step;
// the outermost one inside is (k - 1/2) step, its cell edge k step.
double EdgeOf(std::size_t n_elevation, double half_rad) {
  const double step = kPi / static_cast<double>(n_elevation);
  const double k = std::ceil(half_rad / step - 0.5);  // count of (k' - 1/2) step < half
  return k * step;
}
double MOf(double edge_rad) {
  const double X = std::sin(edge_rad);
  return 2.0 / (1.0 - X * X / 3.0) - 1.0;
}
double ClosedQ(double th, double c, double tr, double cr, double m) {
  return kPi * m * c * c * std::sin(2 * th) +
         kPi * c * cr * ((1 + m * m) * std::sin(tr - th) - m * std::sin(th + tr));
}
double ClosedE(double th, double c, double tr, double cr, double m) {
  return kPi / 2 *
         (c * c * (1 + m * m + m * std::cos(2 * th)) -
          2 * c * cr * ((1 + m * m) * std::cos(th - tr) + m * std::cos(th + tr)) +
          cr * cr * (1 + m * m + m * std::cos(2 * tr)));
}

TEST(QCurve3DWindow, EdgeAndShapeMatchTheGridGeometry) {
  // Edges 45 deg (8 cells of 5.625 deg) and 28.125 deg (30 deg keeps 5 per side) on 64x32.
  EXPECT_NEAR(EdgeOf(32, 45 * kDeg), 45 * kDeg, 1e-15);
  EXPECT_NEAR(EdgeOf(32, 30 * kDeg), 28.125 * kDeg, 1e-15);
  for (double half : {30.0, 45.0, 60.0, 90.0}) {
    QCurve3DConfig c;
    c.wall_band_rad = half * kDeg;
    c.points = 8;
    const QCurve3DResult r = ComputeQCurve3D(c);
    EXPECT_NEAR(r.band_edge_rad, EdgeOf(32, half * kDeg), 1e-14) << half;
    EXPECT_NEAR(r.band_m, MOf(EdgeOf(32, half * kDeg)), 1e-14) << half;
  }
}

// The sampled q equals the closed form, which equals -dE/dtheta of the closed-form E by
// central differences. Tolerances: the windowed quadrature is exact for a plane's band
// integrand and the 64-azimuth sum is exact for these low-degree trigonometric
// polynomials, so only rounding remains (|q| <= ~25 summed over 64 azimuths: ~1e-12;
// 1e-9 leaves room). The central difference with h = 1e-4 rad has truncation error
// h^2 |E'''| / 6 <= 1e-8 * 40 / 6 < 1e-7 (|E'''| <= pi (4m + (1 + m + m^2)) < 40 for m <= 2).
TEST(QCurve3DWindow, WindowedQIsTheClosedFormAndMinusTheCostGradient) {
  for (double half : {30.0, 45.0, 60.0}) {
    const double m = MOf(EdgeOf(32, half * kDeg));
    for (double psi : {30.0, -55.0}) {  // psi = 0: the next test
      for (double tr : {0.0, 60.0, 180.0, 270.0}) {
        for (double psr : {psi, 0.0}) {
          QCurve3DConfig c;
          c.wall_band_rad = half * kDeg;
          c.psi_rad = psi * kDeg;
          c.psi_ref_rad = psr * kDeg;
          c.theta_ref_rad = tr * kDeg;
          c.points = 48;
          const QCurve3DResult r = ComputeQCurve3D(c);
          const double cp = std::cos(psi * kDeg), cr = std::cos(psr * kDeg);
          for (std::size_t j = 0; j < r.theta_rad.size(); ++j) {
            const double th = r.theta_rad[j];
            const double qc = ClosedQ(th, cp, c.theta_ref_rad, cr, m);
            ASSERT_NEAR(r.q[j], qc, 1e-9) << half << " " << psi << " " << tr << " " << th;
            constexpr double kH = 1e-4;
            const double fd = -(ClosedE(th + kH, cp, c.theta_ref_rad, cr, m) -
                                ClosedE(th - kH, cp, c.theta_ref_rad, cr, m)) / (2 * kH);
            ASSERT_NEAR(r.q[j], fd, 1e-7) << half << " " << psi << " " << tr << " " << th;
          }
        }
      }
    }
  }
}

// psi_r = psi: theta_r is a zero with slope pi c^2 (m cos 2theta_r - (1 + m^2)) < 0
// (strictly: 1 - m + m^2 > 0 for every m). Wall following keeps exactly two zeros, 0
// (stable) and pi (unstable, slope pi c^2 (1 + 3m + m^2)), because the third factor's
// root cos theta = (1 + m + m^2) / (2m) exceeds 1; retreat (3pi/2) has its unstable zeros
// at asin((1 - m + m^2) / (2m)) and pi minus it, so the window narrows its basin.
TEST(QCurve3DWindow, ThetaRIsAStableZeroAndTheBasinsFollowTheClosedForm) {
  for (double half : {30.0, 45.0, 60.0, 90.0}) {
    const double m = MOf(EdgeOf(32, half * kDeg));
    for (double psi : {0.0, 40.0}) {
      const double c2 = std::pow(std::cos(psi * kDeg), 2);
      for (double tr : {0.0, 45.0, 200.0, 270.0}) {
        QCurve3DConfig c;
        c.wall_band_rad = half * kDeg;
        c.psi_rad = psi * kDeg;
        c.theta_ref_rad = tr * kDeg;
        c.points = 16;
        const QCurve3DResult r = ComputeQCurve3D(c);
        // Central difference (h = 1e-5) on an exact trigonometric polynomial: 1e-8.
        EXPECT_NEAR(r.slope_at_theta_r, kPi * c2 * (m * std::cos(2 * tr * kDeg) - (1 + m * m)), 1e-6)
            << half << " " << psi << " " << tr;
        EXPECT_LT(r.slope_at_theta_r, 0.0);
        bool found = false;
        for (const auto& e : r.equilibria) {
          if (std::abs(WrapPi(e.theta_rad - tr * kDeg)) < 1e-9) found = e.stable;
        }
        EXPECT_TRUE(found) << half << " " << psi << " " << tr;
        if (tr == 0.0) {
          ASSERT_EQ(r.equilibria.size(), 2u) << half;
          EXPECT_NEAR(r.equilibria[1].theta_rad, kPi, 1e-9);
          EXPECT_NEAR(r.equilibria[1].slope, kPi * c2 * (1 + 3 * m + m * m), 1e-5);
          ASSERT_TRUE(r.basin.has_value());
        }
        if (tr == 270.0) {
          const double s = std::asin((1 - m + m * m) / (2 * m));
          ASSERT_TRUE(r.basin.has_value()) << r.basin_note;
          EXPECT_NEAR(r.basin->lower_rad, kPi - s, 1e-9) << half;
          EXPECT_NEAR(WrapTwoPi(r.basin->upper_rad), s, 1e-9) << half;
        }
      }
    }
  }
}

TEST(QCurve3DWindow, BadWindowNamesTheOption) {
  for (double half : {0.0, -10.0, 91.0, 2.0}) {  // 2 deg keeps no elevation of 64x32
    QCurve3DConfig c;
    c.wall_band_rad = half * kDeg;
    try {
      ComputeQCurve3D(c);
      ADD_FAILURE() << "no error for " << half;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("--wall-band"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace wallflow::loop
