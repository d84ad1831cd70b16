// Generates the figures and numbers of docs/paper-3d.md: the closed-form slope of q at
// theta_r, the equilibrium shift when psi_r ignores the tilt, q(theta) curves (closed
// form against the sampled controller), the region of attraction over (theta0, psi)
// in closed loop on the ideal single-plane flow, and terrain / wall+terrain flights on
// analytic scenes. Build and run with docs/scripts/paper3d.sh.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <fmt/format.h>
#include <functional>
#include <string>
#include <vector>

#include "control/single_plane.h"
#include "control/terrain_follower.h"
#include "control/wall_follower_3d.h"

using namespace wallflow;
using namespace wallflow::control;

namespace {

constexpr double kDeg = kPi / 180;

// A minimal 2D plot on an OpenCV canvas.
struct Plot {
  cv::Mat img;
  cv::Rect area;
  double x0, x1, y0, y1;
  Plot(int w, int h, double xa, double xb, double ya, double yb, const std::string& title,
       const std::string& xl, const std::string& yl, int right_margin = 30)
      : img(h, w, CV_8UC3, cv::Scalar(255, 255, 255)), area(70, 40, w - 70 - right_margin, h - 95),
        x0(xa), x1(xb), y0(ya), y1(yb) {
    cv::rectangle(img, area, cv::Scalar(0, 0, 0), 1);
    cv::putText(img, title, {area.x, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0}, 1, cv::LINE_AA);
    cv::putText(img, xl, {area.x + area.width / 2 - 120, h - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    cv::putText(img, yl, {5, area.y - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
    for (int k = 0; k <= 4; ++k) {
      const double xv = x0 + (x1 - x0) * k / 4, yv = y0 + (y1 - y0) * k / 4;
      char b[32];
      std::snprintf(b, sizeof b, "%.3g", xv);
      cv::putText(img, b, {Px(xv) - 15, area.y + area.height + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
      std::snprintf(b, sizeof b, "%.3g", yv);
      cv::putText(img, b, {5, Py(yv) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
      cv::line(img, {Px(xv), area.y + area.height}, {Px(xv), area.y + area.height + 4}, {0, 0, 0});
      cv::line(img, {area.x - 4, Py(yv)}, {area.x, Py(yv)}, {0, 0, 0});
    }
  }
  int Px(double x) const { return area.x + static_cast<int>(std::lround((x - x0) / (x1 - x0) * area.width)); }
  int Py(double y) const { return area.y + area.height - static_cast<int>(std::lround((y - y0) / (y1 - y0) * area.height)); }
  void Line(const std::vector<double>& xs, const std::vector<double>& ys, cv::Scalar c, int thick = 2) {
    std::vector<cv::Point> pts;
    for (std::size_t i = 0; i < xs.size(); ++i) pts.emplace_back(Px(xs[i]), Py(ys[i]));
    cv::polylines(img, pts, false, c, thick, cv::LINE_AA);
  }
  void Dots(const std::vector<double>& xs, const std::vector<double>& ys, cv::Scalar c) {
    for (std::size_t i = 0; i < xs.size(); ++i) cv::circle(img, {Px(xs[i]), Py(ys[i])}, 3, c, 1, cv::LINE_AA);
  }
  void HLine(double y, cv::Scalar c) { cv::line(img, {area.x, Py(y)}, {area.x + area.width, Py(y)}, c, 1); }
  void Legend(int row, const std::string& text, cv::Scalar c) {
    const int y = area.y + 15 + 18 * row;
    cv::rectangle(img, cv::Point(area.x + area.width - 215, y - 14), cv::Point(area.x + area.width - 2, y + 5),
                  cv::Scalar(255, 255, 255), cv::FILLED);
    cv::line(img, {area.x + area.width - 210, y - 4}, {area.x + area.width - 185, y - 4}, c, 2);
    cv::putText(img, text, {area.x + area.width - 180, y}, cv::FONT_HERSHEY_SIMPLEX, 0.42, {0, 0, 0}, 1, cv::LINE_AA);
  }
  void Save(const std::string& path) const { cv::imwrite(path, img); }
};

// Heat map of f over [x0,x1] x [y0,y1] with a colour bar; cells of nx x ny.
void HeatMap(const std::string& path, const std::string& title, const std::string& xl, const std::string& yl,
             double x0, double x1, double y0, double y1, int nx, int ny, double vmin, double vmax,
             const std::function<double(double, double)>& f) {
  Plot p(760, 480, x0, x1, y0, y1, title, xl, yl, 90);
  cv::Mat v(ny, nx, CV_8UC1);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const double x = x0 + (x1 - x0) * (i + 0.5) / nx, y = y1 - (y1 - y0) * (j + 0.5) / ny;
      const double t = std::clamp((f(x, y) - vmin) / (vmax - vmin), 0.0, 1.0);
      v.at<std::uint8_t>(j, i) = static_cast<std::uint8_t>(std::lround(255 * t));
    }
  }
  cv::Mat c, big;
  cv::applyColorMap(v, c, cv::COLORMAP_VIRIDIS);
  cv::resize(c, big, p.area.size(), 0, 0, cv::INTER_NEAREST);
  big.copyTo(p.img(p.area));
  cv::rectangle(p.img, p.area, {0, 0, 0}, 1);
  // colour bar
  const cv::Rect bar(p.area.x + p.area.width + 15, p.area.y, 18, p.area.height);
  cv::Mat ramp(bar.height, 1, CV_8UC1);
  for (int r = 0; r < bar.height; ++r) ramp.at<std::uint8_t>(r, 0) = static_cast<std::uint8_t>(255 - 255 * r / (bar.height - 1));
  cv::Mat rc, rb;
  cv::applyColorMap(ramp, rc, cv::COLORMAP_VIRIDIS);
  cv::resize(rc, rb, bar.size(), 0, 0, cv::INTER_NEAREST);
  rb.copyTo(p.img(bar));
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", vmax);
  cv::putText(p.img, b, {bar.x - 5, bar.y - 5}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
  std::snprintf(b, sizeof b, "%.3g", vmin);
  cv::putText(p.img, b, {bar.x - 5, bar.y + bar.height + 15}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
  p.Save(path);
}

// Equilibrium of the closed-form q nearest theta_r (Newton from theta_r, then checked).
double EquilibriumNear(double theta_r, double psi, double psi_r) {
  double t = theta_r;
  for (int k = 0; k < 60; ++k) {
    const double s = SinglePlaneQSlope(t, psi, theta_r, psi_r);
    const double step = SinglePlaneQ(t, psi, theta_r, psi_r) / s;
    t -= std::clamp(step, -0.2, 0.2);
    if (std::abs(step) < 1e-14) break;
  }
  return t;
}

enum Outcome { kLeftFollow, kRightFollow, kCollision, kOther };

Outcome Fly(double theta0, double psi, double gain, bool distance_control, double d0, FlightLog3D* keep = nullptr,
            double band_half_width_rad = kPi / 2) {
  AnalyticScene3D scene;
  scene.planes.push_back({Eigen::Vector3d(0, std::cos(psi), std::sin(psi)), d0});
  FlightOptions3D o;
  o.n_azimuth = 32;
  o.n_elevation = 16;
  o.duration_s = 25.0;
  o.wall.mu_ref_per_s = 1.0;
  o.wall.steering_gain_per_s = gain;
  o.wall.distance_control = distance_control;
  // The paper's mu (distance along the normal), so that "converged" means d = 1 m for
  // every tilt; kInPlane would hold 1 m in the yaw plane instead (cos psi m along it).
  o.wall.distance_measure = DistanceMeasure::kTotal;
  o.wall.band_half_width_rad = band_half_width_rad;
  const FlightLog3D log = FlyAnalytic(scene, Vehicle3DState{Eigen::Vector3d::Zero(), theta0, 0.0}, o);
  if (keep) *keep = log;
  if (log.collided) return kCollision;
  const auto& e = log.samples.back();
  const bool parallel = std::abs(std::sin(e.state.yaw_rad)) < 0.02;
  const bool at_distance = !distance_control || std::abs(e.clearance_m - 1.0) < 0.05;
  if (parallel && at_distance) return std::cos(e.state.yaw_rad) > 0 ? kLeftFollow : kRightFollow;
  return kOther;
}

void RegionOfAttraction(const std::string& path, double gain, bool distance_control, double d0,
                        double band_half_width_rad = kPi / 2) {
  const int nt = 36, np = 17;
  const std::string band =
      band_half_width_rad < kPi / 2
          ? fmt::format(", band {:.1f} deg", BandEdgeRad(SphereGrid(32, 16), band_half_width_rad) / kDeg)
          : "";
  Plot p(760, 480, -180, 180, -85, 85,
         "closed loop, ideal flow: gain " + std::to_string(gain).substr(0, 4) + " /s, d0 " +
             std::to_string(d0).substr(0, 3) + " m" + (distance_control ? ", dist. control" : ", theta_r = 0/pi") + band,
         "initial heading theta0 (deg), 90 = at the plane", "tilt psi (deg)");
  int counts[4] = {0, 0, 0, 0};
  const cv::Scalar colours[4] = {{80, 170, 60}, {200, 120, 40}, {40, 40, 220}, {160, 160, 160}};
  for (int j = 0; j < np; ++j) {
    for (int i = 0; i < nt; ++i) {
      const double th = -180 + 360.0 * (i + 0.5) / nt, ps = -85 + 170.0 * (j + 0.5) / np;
      const Outcome o = Fly(th * kDeg, ps * kDeg, gain, distance_control, d0, nullptr, band_half_width_rad);
      ++counts[o];
      const cv::Point a(p.Px(-180 + 360.0 * i / nt), p.Py(-85 + 170.0 * (j + 1) / np));
      const cv::Point b(p.Px(-180 + 360.0 * (i + 1) / nt), p.Py(-85 + 170.0 * j / np));
      cv::rectangle(p.img, a, b, colours[o], cv::FILLED);
    }
  }
  cv::rectangle(p.img, p.area, {0, 0, 0}, 1);
  const char* names[4] = {"follows, plane left", "follows, plane right", "collision", "not converged"};
  for (int k = 0; k < 4; ++k) p.Legend(k, names[k], colours[k]);
  p.Save(path);
  std::printf("ROA %s: left %d right %d collision %d other %d of %d\n", path.c_str(), counts[0], counts[1],
              counts[2], counts[3], nt * np);
}

// Section 7b's windowed law for the single plane (m = 2 I1/I3 - 1 of the window's edge):
// dq/dtheta at theta_r (psi_r = psi) = pi cos^2 psi (m cos 2theta_r - (1 + m^2)), in
// [-pi c^2 (1 + m + m^2), -pi c^2 (1 - m + m^2)]; the slope map, the wall-following and
// retreat zeros, and the closed-loop region of attraction on the 32 x 16 grid.
void WindowedAnalysis(const std::string& out) {
  const SphereGrid g64(64, 32), g32(32, 16);
  for (double half : {30.0, 45.0, 60.0, 90.0}) {
    const double e64 = BandEdgeRad(g64, half * kDeg), e32 = BandEdgeRad(g32, half * kDeg);
    const double m = BandShapeForEdge(e64).m, m32 = BandShapeForEdge(e32).m;
    const double r = (1 - m + m * m) / (2 * m);
    std::printf("band %2.0f deg: 64x32 edge %.3f deg m %.4f; slope at theta_r in [%.3f, %.3f] pi cos^2 psi "
                "(wall following %.3f pi, full band 3 pi); shift diagonal max %.2f; retreat unstable zeros %.1f, %.1f deg "
                "(basin of 3pi/2 %.1f deg wide); 32x16 edge %.3f deg m %.4f\n",
                half, e64 / kDeg, m, -(1 + m + m * m), -(1 - m + m * m), -(1 - m + m * m), (m + 1) / (m - 1),
                std::asin(r) / kDeg, 180 - std::asin(r) / kDeg, 180 + 2 * std::asin(r) / kDeg, e32 / kDeg, m32);
  }
  const double m45 = BandShapeForEdge(BandEdgeRad(g64, 45 * kDeg)).m;
  HeatMap(out + "/paper3d-slope-band45.png",
          "dq/dtheta at theta_r (psi_r = psi), 45 deg band, closed form: always < 0", "theta_r (deg)", "psi (deg)",
          0, 360, -89, 89, 360, 178, -7 * kPi, 0, [m45](double tr, double ps) {
            return kPi * std::pow(std::cos(ps * kDeg), 2) * (m45 * std::cos(2 * tr * kDeg) - (1 + m45 * m45));
          });
  // q(theta) for wall following and retreat: full band against the 45 deg window, the
  // closed form (lines) and the sampled controller on 64 x 32 (circles).
  {
    Plot p(760, 480, 0, 360, -36, 36, "q(theta), psi = psi_r = 0, band 90 vs 45 deg: lines closed form, circles 64x32",
           "theta (deg)", "q");
    p.HLine(0, {120, 120, 120});
    const cv::Scalar cs[4] = {{200, 80, 30}, {240, 170, 120}, {30, 30, 200}, {130, 130, 240}};
    int k = 0;
    for (double tr : {0.0, 270.0}) {
      for (double half : {90.0, 45.0}) {
        const double edge = BandEdgeRad(g64, half * kDeg), m = BandShapeForEdge(edge).m;
        const std::vector<double> w = BandQuadratureWeights(g64, half * kDeg);
        std::vector<double> xs, ys, xd, yd;
        for (double t = 0; t <= 360; t += 1) {
          const double th = t * kDeg, r = tr * kDeg;
          xs.push_back(t);
          ys.push_back(kPi * m * std::sin(2 * th) + kPi * ((1 + m * m) * std::sin(r - th) - m * std::sin(th + r)));
        }
        for (double t = 5; t < 360; t += 15) {
          const SphereFlow f = PlaneSphereFlow(g64, PlaneNormal_S(t * kDeg, 0.0), 1.0, Eigen::Vector3d::UnitX());
          xd.push_back(t);
          yd.push_back(EvaluateReference3D(g64, ComputeKappa(f, w, edge), tr * kDeg, 0.0).q);
        }
        p.Line(xs, ys, cs[k]);
        p.Dots(xd, yd, cs[k]);
        char b[64];
        std::snprintf(b, sizeof b, "theta_r %3.0f, band %2.0f deg", tr, half);
        p.Legend(k, b, cs[k]);
        ++k;
      }
    }
    p.Save(out + "/paper3d-qcurves-band45.png");
  }
  RegionOfAttraction(out + "/paper3d-roa-band45-gain0.5.png", 0.5, true, 2.0, 45 * kDeg);
  RegionOfAttraction(out + "/paper3d-roa-band30-gain0.5.png", 0.5, true, 2.0, 30 * kDeg);
  RegionOfAttraction(out + "/paper3d-roa-band60-gain0.5.png", 0.5, true, 2.0, 60 * kDeg);
  RegionOfAttraction(out + "/paper3d-roa-band45-gain0.05.png", 0.05, true, 2.0, 45 * kDeg);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "docs/img";
  if (argc > 2 && std::string(argv[2]) == "windows") {  // Section 7b's windowed analysis only
    WindowedAnalysis(out);
    return 0;
  }
  // (1) Slope of q at theta_r, psi_r = psi: pi cos^2 psi (2 cos 2theta_r - 5).
  HeatMap(out + "/3d-slope.png", "dq/dtheta at theta = theta_r (psi_r = psi), closed form: always < 0",
          "theta_r (deg)", "psi (deg)", 0, 360, -89, 89, 360, 178, -7 * kPi, 0,
          [](double tr, double ps) { return SinglePlaneQSlope(tr * kDeg, ps * kDeg, tr * kDeg, ps * kDeg); });
  double worst = -1e9;
  for (double tr = 0; tr < 360; tr += 1)
    for (double ps = -89; ps <= 89; ps += 1) worst = std::max(worst, SinglePlaneQSlope(tr * kDeg, ps * kDeg, tr * kDeg, ps * kDeg));
  std::printf("slope at theta_r (psi_r = psi): max over grid %.4f (closed form max -3 pi cos^2(89 deg) = %.4f)\n", worst,
              -3 * kPi * std::pow(std::cos(89 * kDeg), 2));
  // (2) psi_r = 0 while the plane is tilted: the equilibrium moves off theta_r.
  HeatMap(out + "/3d-psiref-shift.png", "|theta* - theta_r| (deg) when psi_r = 0 but the plane is tilted by psi",
          "theta_r (deg)", "psi (deg)", 0, 360, -80, 80, 180, 80, 0, 30, [](double tr, double ps) {
            return std::abs(WrapPi(EquilibriumNear(tr * kDeg, ps * kDeg, 0.0) - tr * kDeg)) / kDeg;
          });
  for (double ps : {30.0, 60.0}) {
    double mx = 0;
    for (double tr = 0; tr < 360; tr += 1) mx = std::max(mx, std::abs(WrapPi(EquilibriumNear(tr * kDeg, ps * kDeg, 0) - tr * kDeg)) / kDeg);
    std::printf("psi_r = 0, psi = %.0f deg: max equilibrium shift %.2f deg; at theta_r = 0: slope %.4f (pi cos psi (4 cos psi - 7) = %.4f)\n",
                ps, mx, SinglePlaneQSlope(0, ps * kDeg, 0, 0), kPi * std::cos(ps * kDeg) * (4 * std::cos(ps * kDeg) - 7));
  }
  // (3) q(theta) curves: closed form and the sampled controller on 64 x 32.
  {
    const SphereGrid grid(64, 32);
    Plot p(760, 480, 0, 360, -30, 30, "q(theta), single plane: closed form (lines), 64x32 sampled controller (circles)",
           "theta (deg)", "q");
    p.HLine(0, {120, 120, 120});
    const cv::Scalar cs[4] = {{200, 80, 30}, {30, 150, 30}, {30, 30, 200}, {150, 50, 150}};
    const double psis[3] = {0, 40, 70};
    for (int k = 0; k < 4; ++k) {
      const double ps = k < 3 ? psis[k] * kDeg : 0.0, tr = k < 3 ? 0.0 : 270 * kDeg;
      std::vector<double> xs, ys, xd, yd;
      for (double t = 0; t <= 360; t += 1) xs.push_back(t), ys.push_back(SinglePlaneQ(t * kDeg, ps, tr, ps));
      for (double t = 5; t < 360; t += 15) xd.push_back(t), yd.push_back(QForSinglePlane(grid, t * kDeg, ps, tr, ps));
      p.Line(xs, ys, cs[k]);
      p.Dots(xd, yd, cs[k]);
      char b[64];
      std::snprintf(b, sizeof b, "theta_r %3.0f, psi = psi_r = %2.0f", tr / kDeg, ps / kDeg);
      p.Legend(k, b, cs[k]);
    }
    p.Save(out + "/3d-qcurves.png");
  }
  // (4) Region of attraction in closed loop.
  RegionOfAttraction(out + "/3d-roa-gain0.5.png", 0.5, true, 2.0);
  RegionOfAttraction(out + "/3d-roa-gain0.05.png", 0.05, true, 2.0);
  RegionOfAttraction(out + "/3d-roa-nodistance.png", 0.5, false, 2.0);
  // (5) Terrain: sinusoid, side view, exact and noisy flow.
  {
    AnalyticScene3D scene;
    scene.sinusoid = true;
    scene.sinusoid_amplitude_m = 0.5;
    scene.sinusoid_wavelength_m = 10.0;
    Plot p(760, 420, 0, 60, -0.8, 2.4, "terrain following over z = 0.5 sin(2 pi x / 10), desired 1 m, side view",
           "x (m)", "z (m)");
    std::vector<double> gx, gz;
    for (double x = 0; x <= 60; x += 0.1) gx.push_back(x), gz.push_back(scene.GroundHeight(x));
    p.Line(gx, gz, {60, 60, 60});
    p.Legend(0, "ground", {60, 60, 60});
    const cv::Scalar cs[3] = {{200, 80, 30}, {30, 30, 200}, {30, 160, 30}};
    for (int k = 0; k < 3; ++k) {
      FlightOptions3D o;
      o.n_azimuth = 32;
      o.n_elevation = 16;
      o.duration_s = 60;
      o.steer_yaw = false;
      o.steer_pitch = true;
      o.terrain.plane.mu_ref_per_s = 1.0;
      o.terrain.plane.steering_gain_per_s = 0.5;
      // Mean |flow| over the visible hemisphere at 1 m/s, 1 m is 0.43 rad/s: sigma
      // 0.06 rad/s per component is 14 % of it (the paper's noisy 2D run: 11.6 %),
      // 0.2 rad/s is 47 %.
      o.flow_noise_rad_per_s = k == 0 ? 0.0 : k == 1 ? 0.06 : 0.2;
      o.seed = 3;
      const FlightLog3D log = FlyAnalytic(scene, Vehicle3DState{Eigen::Vector3d(0, 0, 2.0), 0.0, 0.0}, o);
      std::vector<double> xs, zs;
      double lo = 1e9, hi = -1e9, sum = 0;
      int n = 0;
      for (const auto& f : log.samples) {
        xs.push_back(f.state.p_W.x()), zs.push_back(f.state.p_W.z());
        if (f.t_s > 20) lo = std::min(lo, f.clearance_m), hi = std::max(hi, f.clearance_m), sum += f.clearance_m, ++n;
      }
      p.Line(xs, zs, cs[k]);
      const char* names[3] = {"path, exact flow", "path, noise 0.06 rad/s", "path, noise 0.2 rad/s"};
      p.Legend(k + 1, names[k], cs[k]);
      std::printf("terrain sinusoid, noise %.2f rad/s: collided %d, clearance after 20 s [%.3f, %.3f] mean %.3f m\n",
                  o.flow_noise_rad_per_s, log.collided, lo, hi, sum / n);
    }
    p.Save(out + "/3d-terrain.png");
  }
  // (6) Wall and ground at once.
  {
    Plot p(760, 420, 0, 60, 0, 2.5, "wall (y = 2 m) and ground (z = 0) at once: clearances over time", "t (s)", "m");
    const cv::Scalar cs[4] = {{200, 80, 30}, {240, 170, 120}, {30, 30, 200}, {130, 130, 240}};
    int row = 0;
    for (int k = 0; k < 2; ++k) {
      AnalyticScene3D scene;
      scene.planes.push_back({Eigen::Vector3d(0, 0, -1), 0.0});
      scene.planes.push_back({Eigen::Vector3d(0, 1, 0), 2.0});
      FlightOptions3D o;
      o.n_azimuth = 32;
      o.n_elevation = 16;
      o.duration_s = 60;
      o.steer_pitch = true;
      o.wall.mu_ref_per_s = k == 0 ? 0.5 : 1.0;
      o.wall.steering_gain_per_s = 0.5;
      o.terrain.plane.mu_ref_per_s = 1.0;
      o.terrain.plane.steering_gain_per_s = 0.5;
      const FlightLog3D log = FlyAnalytic(scene, Vehicle3DState{Eigen::Vector3d(0, 0, 1.0), k == 0 ? 0.0 : 0.5, 0.0}, o);
      std::vector<double> t, w, g;
      double wlo = 1e9, whi = -1e9, glo = 1e9, ghi = -1e9;
      for (const auto& f : log.samples) {
        t.push_back(f.t_s), w.push_back(2.0 - f.state.p_W.y()), g.push_back(f.state.p_W.z());
        if (f.t_s > 30) wlo = std::min(wlo, w.back()), whi = std::max(whi, w.back()), glo = std::min(glo, g.back()), ghi = std::max(ghi, g.back());
      }
      p.Line(t, w, cs[2 * k]);
      p.Line(t, g, cs[2 * k + 1]);
      p.Legend(row++, k == 0 ? "wall, desired 2 m" : "wall, desired 1 m", cs[2 * k]);
      p.Legend(row++, k == 0 ? "ground, desired 1 m" : "ground, desired 1 m (2nd run)", cs[2 * k + 1]);
      std::printf("wall+ground desired (%.0f, 1) m: collided %d, after 30 s wall [%.3f, %.3f] ground [%.3f, %.3f]\n",
                  1.0 / o.wall.mu_ref_per_s, log.collided, wlo, whi, glo, ghi);
    }
    p.Save(out + "/3d-wall-terrain.png");
  }
  WindowedAnalysis(out);
  return 0;
}
