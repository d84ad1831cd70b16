// Closed-loop flights of docs/paper-3d.md in the built-in "canyon" and "terrain"
// worlds on the ideal sphere sensor (apps/sim/closed_loop_3d.h), with and without
// flow noise: clearances over time (PNG) and summary numbers (stdout).
// Built and run by docs/scripts/paper3d.sh.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "apps/sim/closed_loop_3d.h"
#include "worlds/world.h"

using namespace wallflow;

namespace {

struct Series {
  std::vector<double> t, y;
  cv::Scalar colour;
  std::string label;
};

void PlotSeries(const std::string& path, const std::string& title, const std::string& ylabel, double tmax,
                double ymin, double ymax, const std::vector<Series>& series) {
  const int w = 760, h = 420;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Rect a(70, 40, w - 100, h - 95);
  auto px = [&](double t) { return a.x + static_cast<int>(std::lround(t / tmax * a.width)); };
  auto py = [&](double y) { return a.y + a.height - static_cast<int>(std::lround((y - ymin) / (ymax - ymin) * a.height)); };
  cv::rectangle(img, a, {0, 0, 0}, 1);
  cv::putText(img, title, {a.x, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, "t (s)", {a.x + a.width / 2, h - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, ylabel, {5, a.y - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  for (int k = 0; k <= 4; ++k) {
    char b[32];
    std::snprintf(b, sizeof b, "%.3g", tmax * k / 4);
    cv::putText(img, b, {px(tmax * k / 4) - 10, a.y + a.height + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
    std::snprintf(b, sizeof b, "%.3g", ymin + (ymax - ymin) * k / 4);
    cv::putText(img, b, {5, py(ymin + (ymax - ymin) * k / 4) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
  }
  for (std::size_t s = 0; s < series.size(); ++s) {
    std::vector<cv::Point> pts;
    for (std::size_t i = 0; i < series[s].t.size(); ++i) {
      pts.emplace_back(px(series[s].t[i]), py(std::clamp(series[s].y[i], ymin, ymax)));
    }
    cv::polylines(img, pts, false, series[s].colour, 1, cv::LINE_AA);
    const int y = a.y + 15 + 18 * static_cast<int>(s);
    cv::rectangle(img, cv::Point(a.x + a.width - 265, y - 14), cv::Point(a.x + a.width - 2, y + 5), {255, 255, 255}, cv::FILLED);
    cv::line(img, {a.x + a.width - 260, y - 4}, {a.x + a.width - 235, y - 4}, series[s].colour, 2);
    cv::putText(img, series[s].label, {a.x + a.width - 230, y}, cv::FONT_HERSHEY_SIMPLEX, 0.42, {0, 0, 0}, 1, cv::LINE_AA);
  }
  cv::imwrite(path, img);
}

loop::ClosedLoop3DOptions Options(double duration_s, double noise_rel) {
  loop::ClosedLoop3DOptions o;
  o.duration_s = duration_s;
  o.wall.mu_ref_per_s = 1.0;
  o.wall.steering_gain_per_s = 0.5;
  o.terrain.plane.mu_ref_per_s = 1.0;
  o.terrain.plane.steering_gain_per_s = 0.5;
  o.noise_rel = noise_rel;
  o.seed = 11;
  o.stop_on_collision = false;
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "docs/img";
  const double noises[3] = {0.0, 0.116, 0.5};
  const cv::Scalar cs[3] = {{200, 80, 30}, {30, 30, 200}, {30, 160, 30}};
  {
    worlds::World w = worlds::MakeBuiltinWorld("canyon");
    const control::Vehicle3DState start{w.start.p_WB, w.start.yaw_rad, 0.0};
    const render::Scene scene(std::move(w.meshes), std::move(w.materials));
    std::vector<Series> walls, alts;
    for (int k = 0; k < 3; ++k) {
      const loop::ClosedLoop3DResult r = loop::RunClosedLoop3D(scene, start, Options(150.0, noises[k]));
      Series sw{{}, {}, cs[k], ""}, sa{{}, {}, cs[k], ""};
      double wlo = 1e9, whi = -1e9, alo = 1e9, ahi = -1e9;
      for (const auto& f : r.samples) {
        const double wall = 3.0 - std::abs(f.state.p_W.y());
        sw.t.push_back(f.t_s), sw.y.push_back(wall), sa.t.push_back(f.t_s), sa.y.push_back(f.altitude_m);
        if (f.t_s > 30) wlo = std::min(wlo, wall), whi = std::max(whi, wall), alo = std::min(alo, f.altitude_m), ahi = std::max(ahi, f.altitude_m);
      }
      char b[96];
      std::snprintf(b, sizeof b, "noise %.0f %% of mean |flow|", 100 * noises[k]);
      sw.label = sa.label = b;
      walls.push_back(sw), alts.push_back(sa);
      std::printf("canyon, noise_rel %.3f: collisions %zu, min clearance %.3f m, after 30 s nearest wall [%.3f, %.3f] m, altitude [%.3f, %.3f] m, x travelled %.1f m\n",
                  noises[k], r.collisions, r.min_clearance_m, wlo, whi, alo, ahi, r.samples.back().state.p_W.x() - start.p_W.x());
    }
    PlotSeries(out + "/3d-canyon-wall.png", "canyon (6 m wide, floor, open top): distance to the nearer wall, desired 1 m",
               "m", 150, 0, 3, walls);
    PlotSeries(out + "/3d-canyon-altitude.png", "canyon: altitude above the floor, desired 1 m", "m", 150, 0, 3, alts);
  }
  {
    worlds::World w = worlds::MakeBuiltinWorld("terrain");
    const control::Vehicle3DState start{w.start.p_WB, w.start.yaw_rad, 0.0};
    const render::Scene scene(std::move(w.meshes), std::move(w.materials));
    std::vector<Series> alts;
    for (int k = 0; k < 3; ++k) {
      loop::ClosedLoop3DOptions o = Options(150.0, noises[k]);
      o.steer_yaw = false;  // no wall to follow: heading held, pitch steered
      const loop::ClosedLoop3DResult r = loop::RunClosedLoop3D(scene, start, o);
      Series sa{{}, {}, cs[k], ""};
      double alo = 1e9, ahi = -1e9, sum = 0;
      int n = 0;
      for (const auto& f : r.samples) {
        sa.t.push_back(f.t_s), sa.y.push_back(f.altitude_m);
        if (f.t_s > 10) alo = std::min(alo, f.altitude_m), ahi = std::max(ahi, f.altitude_m), sum += f.altitude_m, ++n;
      }
      char b[96];
      std::snprintf(b, sizeof b, "noise %.0f %% of mean |flow|", 100 * noises[k]);
      sa.label = b;
      alts.push_back(sa);
      std::printf("terrain, noise_rel %.3f: collisions %zu, min clearance %.3f m, after 10 s altitude [%.3f, %.3f] mean %.3f m\n",
                  noises[k], r.collisions, r.min_clearance_m, alo, ahi, sum / n);
    }
    PlotSeries(out + "/3d-terrain-world.png", "built-in terrain (slopes to ~0.75): altitude above ground, desired 1 m",
               "m", 150, 0, 3, alts);
  }
  return 0;
}
