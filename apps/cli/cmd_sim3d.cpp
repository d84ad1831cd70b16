// `wallflow sim --controller 3d` and `wallflow qcurve --controller 3d`.
#include "apps/cli/cmd_sim3d.h"

#include <cmath>
#include <cstdio>
#include <fmt/format.h>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/io/outputs.h"
#include "apps/io/parse.h"
#include "apps/io/progress.h"
#include "apps/run/qcurve3d_run.h"
#include "apps/run/qcurve_run.h"
#include "apps/run/sim3d_run.h"
#include "control/frames.h"

namespace wallflow::apps {
namespace {

struct Controller3DArgs {
  std::string controller = "2d", laws = "auto", altitude = "1", sphere_grid = "64x32",
              max_pitch = "45deg", psi = "0", psi_r, wall_band = "45deg", ground_band = "30deg";
};

/// --controller: "2d" or "3d".
bool Is3D(const std::string& controller) {
  if (controller == "3d") return true;
  if (controller == "2d") return false;
  throw std::invalid_argument("--controller: expected 2d or 3d, got '" + controller + "'");
}

/// The option's last value if it was given (command line, key=value or --config).
bool Given(const CLI::App* sub, const std::string& name, std::string* value = nullptr) {
  const CLI::Option* opt = sub->get_option(name);
  if (opt->count() == 0) return false;
  if (value != nullptr) *value = opt->results().back();
  return true;
}

/// Options of the other controller are an error rather than silently ignored.
void RejectGiven(const CLI::App* sub, const std::vector<std::string>& names,
                 const char* controller, const char* why) {
  for (const auto& n : names) {
    if (sub->get_option_no_throw(n) != nullptr && Given(sub, n)) {
      throw std::invalid_argument(
          fmt::format("{}: not used by --controller {} ({})", n, controller, why));
    }
  }
}

using loop::ParseCount;

/// "AxE", e.g. 64x32.
std::pair<std::size_t, std::size_t> ParseSphereGrid(const std::string& text) {
  const auto x = text.find('x');
  if (x == std::string::npos) {
    throw std::invalid_argument("--sphere-grid: expected AZIMUTHSxELEVATIONS, e.g. 64x32, got '" +
                                text + "'");
  }
  const auto a = ParseCount(text.substr(0, x), "--sphere-grid", false);
  const auto e = ParseCount(text.substr(x + 1), "--sphere-grid", false);
  return {static_cast<std::size_t>(a), static_cast<std::size_t>(e)};
}

control::PlaneSide ParseSide(const std::string& text) {
  if (text == "left") return control::PlaneSide::kLeft;
  if (text == "right") return control::PlaneSide::kRight;
  if (text == "auto") return control::PlaneSide::kAuto;
  throw std::invalid_argument("--side: expected left, right or auto, got '" + text + "'");
}

void RunSim3DCommand(const CLI::App* sub, const Controller3DArgs& a) {
  RejectGiven(sub, {"--height", "--bearings", "--max-yaw-rate", "--missing-flow", "--video"}, "3d",
              "2D option; see --altitude, --sphere-grid, --max-pitch");
  loop::Sim3DConfig c;
  std::string v;
  c.sensor = Given(sub, "--sensor", &v) ? v : "ideal";
  const std::vector<std::string> rendered_only = {"--camera",      "--flow",       "--flow-threads",
                                                  "--image-noise", "--gyro-noise", "--gyro-bias"};
  if (c.sensor == "rendered") {
    if (Given(sub, "--camera", &v)) c.camera = v;
    if (Given(sub, "--flow", &v)) c.flow_method = v;
    if (Given(sub, "--flow-threads", &v)) {
      c.flow_threads = static_cast<int>(ParseCount(v, "--flow-threads", false));
    }
    if (Given(sub, "--image-noise", &v)) c.image_noise_grey_levels = loop::ParseFinite(v, "--image-noise");
    if (Given(sub, "--gyro-noise", &v)) c.gyro_noise_rad_per_s = loop::ParseFinite(v, "--gyro-noise");
    if (Given(sub, "--gyro-bias", &v)) {
      const auto b = loop::ParseList(v, "--gyro-bias", 1, 3);
      if (b.size() == 2) {
        throw std::invalid_argument("--gyro-bias: expected Z or X,Y,Z (rad/s), got '" + v + "'");
      }
      c.gyro_bias_rad_per_s =
          b.size() == 1 ? Eigen::Vector3d(0, 0, b[0]) : Eigen::Vector3d(b[0], b[1], b[2]);
    }
  } else {
    RejectGiven(sub, rendered_only, "3d --sensor ideal", "a rendered-sensor option");
  }
  if (Given(sub, "--world", &v)) c.world = v;
  if (Given(sub, "--max-triangles", &v)) c.max_triangles = ParseCount(v, "--max-triangles", false);
  if (Given(sub, "--start", &v)) {
    const auto s = loop::ParseList(v, "--start", 4, 5, 3);
    c.start_p_W = Eigen::Vector3d(s[0], s[1], s[2]);
    c.start_yaw_rad = s[3];
    c.start_pitch_rad = s.size() == 5 ? s[4] : 0.0;
  }
  if (Given(sub, "--duration", &v)) c.duration_s = loop::ParseDurationS(v, "--duration");
  if (Given(sub, "--seed", &v)) c.seed = ParseCount(v, "--seed", true);
  if (Given(sub, "--speed", &v)) c.speed_m_per_s = loop::ParseFinite(v, "--speed");
  if (Given(sub, "--rate", &v)) c.rate_hz = loop::ParseFinite(v, "--rate");
  if (Given(sub, "--distance", &v)) c.distance_m = loop::ParseFinite(v, "--distance");
  c.altitude_m = loop::ParseFinite(a.altitude, "--altitude");
  if (Given(sub, "--gain", &v)) c.gain_k_s = loop::ParseFinite(v, "--gain");
  if (Given(sub, "--steering-gain", &v)) {
    c.steering_gain_per_s = loop::ParseFinite(v, "--steering-gain");
  }
  c.distance_control = !Given(sub, "--no-distance-control") ||
                       sub->get_option("--no-distance-control")->as<bool>() == false;
  if (Given(sub, "--side", &v)) c.side = ParseSide(v);
  c.laws = loop::ParseLaws3D(a.laws, "--laws");
  const auto [na, ne] = ParseSphereGrid(a.sphere_grid);
  c.n_azimuth = na;
  c.n_elevation = ne;
  if (Given(sub, "--flow-noise", &v)) c.flow_noise_rad_per_s = loop::ParseFinite(v, "--flow-noise");
  if (Given(sub, "--flow-noise-rel", &v)) {
    c.flow_noise_rel = loop::ParseFinite(v, "--flow-noise-rel");
  }
  if (Given(sub, "--radius", &v)) c.radius_m = loop::ParseFinite(v, "--radius");
  c.max_pitch_rad = loop::ParseAngleRad(a.max_pitch, "--max-pitch");
  c.wall_band_rad = loop::ParseAngleRad(a.wall_band, "--wall-band");
  c.ground_band_rad = loop::ParseAngleRad(a.ground_band, "--ground-band");

  loop::SimRunOptions o;
  if (Given(sub, "--log-every", &v)) {
    o.log_every = static_cast<std::int64_t>(ParseCount(v, "--log-every", false));
  }
  o.out_dir = Given(sub, "--out", &v) && !v.empty() ? std::filesystem::path(v)
                                                    : loop::DefaultOutDir("sim");
  const bool no_progress = Given(sub, "--no-progress") && sub->get_option("--no-progress")->as<bool>();
  o.progress = !no_progress && loop::ProgressBar::StderrIsTerminal();
  o.write_map = !(Given(sub, "--no-map") && sub->get_option("--no-map")->as<bool>());
  loop::InstallSigintHandler();
  o.should_stop = [] { return loop::SigintRequested(); };

  loop::CheckAtLeastOneStep(c.duration_s, c.rate_hz);
  loop::ValidateSim3DConfig(c);
  const auto j = loop::RunSim3D(c, o);
  std::printf(
      "3d controller (%s), %s sensor in %s: %lld steps, %.1f s simulated in %.2f s wall "
      "(%.0f steps/s), %lld collisions, min clearance %.3f m, altitude min %s m mean %.3f m%s\n",
      j["laws"].get<std::string>().c_str(), c.sensor.c_str(), j["world"].get<std::string>().c_str(),
      static_cast<long long>(j["steps"].get<std::int64_t>()), j["sim_time_s"].get<double>(),
      j["wall_time_s"].get<double>(), j["steps_per_s"].get<double>(),
      static_cast<long long>(j["collisions"].get<std::int64_t>()), j["min_clearance_m"].get<double>(),
      j["min_altitude_m"].is_null() ? "-" : fmt::format("{:.3f}", j["min_altitude_m"].get<double>()).c_str(),
      j["mean_altitude_m"].get<double>(), j["interrupted"].get<bool>() ? " (interrupted)" : "");
  std::printf("outputs in %s: trajectory.csv, summary.json%s\n", o.out_dir.string().c_str(),
              o.write_map ? ", map.png" : "");
}

void RunQCurve3DCommand(const CLI::App* sub, const Controller3DArgs& a) {
  RejectGiven(sub, {"--mask", "--bearings", "--form", "--overlay-mask"}, "3d",
              "single-wall 2D option; see --psi, --psi-r, --sphere-grid");
  loop::QCurve3DConfig c;
  std::string v;
  Given(sub, "--theta-r", &v);
  c.theta_ref_rad = loop::ParseAngleRad(v, "--theta-r");
  c.psi_rad = loop::ParseAngleRad(a.psi, "--psi");
  if (!a.psi_r.empty()) c.psi_ref_rad = loop::ParseAngleRad(a.psi_r, "--psi-r");
  const auto [na, ne] = ParseSphereGrid(a.sphere_grid);
  c.n_azimuth = na;
  c.n_elevation = ne;
  if (Given(sub, "--points", &v)) {
    c.points = static_cast<std::size_t>(ParseCount(v, "--points", false));
  }
  c.wall_band_rad = loop::ParseAngleRad(a.wall_band, "--wall-band");
  const std::filesystem::path out_dir = Given(sub, "--out", &v) && !v.empty()
                                            ? std::filesystem::path(v)
                                            : loop::DefaultOutDir("qcurve");
  const loop::QCurve3DResult r = loop::ComputeQCurve3D(c);
  loop::OutputDir out(out_dir);
  loop::WriteQCurve3DOutputs(c, r, out);
  out.Commit();
  std::printf("q(theta), single plane, 3d controller: theta_r = %.6f rad (%.2f deg), psi = %.2f "
              "deg, psi_r = %.2f deg, %zux%zu sphere grid, band |b| < %.2f deg (m = %.4f)\n",
              c.theta_ref_rad, c.theta_ref_rad * 180 / kPi, c.psi_rad * 180 / kPi,
              r.psi_ref_rad * 180 / kPi, c.n_azimuth, c.n_elevation, r.band_edge_rad * 180 / kPi,
              r.band_m);
  std::fputs(loop::EquilibriaText(r.equilibria, r.basin, r.basin_note).c_str(), stdout);
  std::printf("wrote %s (qcurve.csv, qcurve.png, summary.json)\n", out_dir.string().c_str());
}

}  // namespace

std::function<bool()> AddSim3DOptions(CLI::App* sub) {
  auto a = std::make_shared<Controller3DArgs>();
  sub->add_option("--controller", a->controller,
                  "2d: the paper's planar loop (default); 3d: the Section 5 sphere controller on "
                  "a 3D vehicle (yaw and pitch) with the ideal sphere sensor (default with 3d) or "
                  "--sensor rendered (--camera, default equirect:256x128), in canyon, terrain, "
                  "plane or a 3D scene file. 3D defaults: world canyon, speed 1 m/s, rate 50 Hz, "
                  "steering gain 0.5/s; outputs gain pitch, pitch_rate, altitude columns and a "
                  "side view in map.png")
      ->capture_default_str();
  sub->add_option("--laws", a->laws,
                  "3d: wall (yaw law), terrain (pitch law), both, or auto (canyon: both; other 3D "
                  "worlds: terrain; 2D worlds: wall)")
      ->capture_default_str();
  sub->add_option("--altitude", a->altitude, "3d: desired ground clearance h (m); mu_r = speed / h")
      ->capture_default_str();
  sub->add_option("--sphere-grid", a->sphere_grid,
                  "3d: azimuths x elevations of the sphere grid (azimuths a multiple of 4)")
      ->capture_default_str();
  sub->add_option("--max-pitch", a->max_pitch, "3d: pitch envelope |pitch| <= this, in (0, pi/2]")
      ->capture_default_str();
  sub->add_option("--wall-band", a->wall_band,
                  "3d: the yaw law integrates each band over |elevation| < this (B: keeps the "
                  "floor at B's poles out), in (0, 90deg]; 90deg is the paper's full band")
      ->capture_default_str();
  sub->add_option("--ground-band", a->ground_band,
                  "3d: the pitch law integrates each band over |elevation| < this (P: keeps the "
                  "walls at P's poles out), in (0, 90deg]")
      ->capture_default_str();
  return [sub, a] {
    if (!Is3D(a->controller)) {
      RejectGiven(sub, {"--laws", "--altitude", "--sphere-grid", "--max-pitch", "--wall-band",
                        "--ground-band"}, "2d",
                  "a 3d option; the 2D loop flies level at --height");
      return false;
    }
    RunSim3DCommand(sub, *a);
    return true;
  };
}

std::function<bool()> AddQCurve3DOptions(CLI::App* sub) {
  auto a = std::make_shared<Controller3DArgs>();
  sub->add_option("--controller", a->controller,
                  "2d: the single wall (default); 3d: the Section 5 controller for a single "
                  "infinite plane tilted by --psi, on --sphere-grid (QForSinglePlane)")
      ->capture_default_str();
  sub->add_option("--psi", a->psi, "3d: tilt of the plane's normal out of the yaw plane, |psi| < pi/2")
      ->capture_default_str();
  sub->add_option("--psi-r", a->psi_r, "3d: tilt of the reference pattern (default: --psi)");
  sub->add_option("--sphere-grid", a->sphere_grid, "3d: azimuths x elevations (azimuths a multiple of 4)")
      ->capture_default_str();
  a->wall_band = "90deg";  // qcurve: the paper's full band unless asked (sim: 45deg)
  sub->add_option("--wall-band", a->wall_band,
                  "3d: integrate each band over |elevation| < this, in (0, 90deg] (the sim's "
                  "yaw-law window, docs/paper-3d.md 7b); 90deg is the paper's full band")
      ->capture_default_str();
  return [sub, a] {
    if (!Is3D(a->controller)) {
      RejectGiven(sub, {"--psi", "--psi-r", "--sphere-grid", "--wall-band"}, "2d", "a 3d option");
      return false;
    }
    RunQCurve3DCommand(sub, *a);
    return true;
  };
}

}  // namespace wallflow::apps
