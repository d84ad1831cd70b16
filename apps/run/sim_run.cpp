#include "apps/run/sim_run.h"

#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <fstream>
#include <limits>
#include <optional>
#include <random>
#include <stdexcept>

#include "apps/io/outputs.h"
#include "apps/io/plots.h"
#include "apps/io/progress.h"
#include "apps/io/sim_video.h"
#include "render/mesh.h"
#include "vision/flow_colour.h"

namespace wallflow::loop {
namespace fs = std::filesystem;

nlohmann::ordered_json SimConfigJson(const SimConfig& c) {
  nlohmann::ordered_json j;
  j["world"] = c.world;
  if (c.start) {
    j["start"] = {(*c.start)[0], (*c.start)[1], (*c.start)[2]};
  } else {
    j["start"] = nullptr;
  }
  j["height_m"] = c.height_m;
  j["duration_s"] = c.duration_s;
  j["seed"] = c.seed;
  j["speed_m_per_s"] = c.speed_m_per_s;
  j["rate_hz"] = c.rate_hz;
  j["distance_m"] = c.distance_m;
  j["mu_ref_per_s"] = c.speed_m_per_s / c.distance_m;
  j["gain_k_s"] = c.gain_k_s;
  j["distance_control"] = c.distance_control;
  j["side"] = WallSideName(c.side);
  j["bearings"] = c.bearings;
  j["flow_noise_rad_per_s"] = c.flow_noise_rad_per_s;
  j["flow_noise_rel"] = c.flow_noise_rel;
  j["radius_m"] = c.radius_m;
  j["steering_gain"] = c.steering_gain;
  j["max_yaw_rate_rad_per_s"] = c.max_yaw_rate_rad_per_s;
  j["sensor"] = c.sensor;
  j["missing_flow"] = c.missing_flow;
  AddControllerJson(c, j);  // The controller as resolved (preset, overrides).
  if (c.sensor == "rendered") AddRenderedSensorJson(c, j);
  return j;
}

std::string TrajectoryHeader() {
  return "t,x,y,z,yaw,q,yaw_rate,mu,theta_r,cost,clearance,collision,valid_fraction,side,"
         "usable_fraction,flow_available,theta_fit,fit_coverage,mu_true,theta_true,mu_regulation,held,"
         "theta_belief,mu_belief\n";
}

std::string TrajectoryRow(const StepRecord& r, const WallGeometry& wall, double speed_m_per_s) {
  const auto& c = r.command;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const double mu_true = wall.valid && speed_m_per_s > 0 ? speed_m_per_s / r.clearance_m : kNaN;
  return fmt::format(
      "{:.4f},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{},{:.6g},{},"
      "{:.6g},{},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{},{:.6g},{:.6g}\n",
      r.t_s, r.p_WB.x(), r.p_WB.y(), r.p_WB.z(), r.yaw_rad, c.q, c.yaw_rate_rad_per_s,
      c.mu_per_s, c.theta_ref_rad, c.cost, r.clearance_m, r.collision ? 1 : 0,
      r.valid_fraction, c.side == control::WallSide::kRight ? "right" : "left",
      c.usable_fraction, c.flow_available ? 1 : 0, c.fit.ok ? c.fit.theta_rad : kNaN,
      c.fit.coverage, mu_true, wall.valid ? wall.theta_rad : kNaN, c.mu_regulation_per_s,
      c.held ? 1 : 0, r.belief.valid ? r.belief.theta_rad : kNaN,
      r.belief.valid ? r.belief.mu_per_s : kNaN);
}

WallGeometry NearestWall(const render::Scene& scene, const Eigen::Vector2d& p_W, double height_m,
                         double yaw_rad, double clearance_m) {
  WallGeometry g;
  // Central differences of the distance field at 1 mm; the bounded queries
  // (clearance + 2 h) return the same distances as unbounded ones.
  constexpr double kH_m = 1e-3;
  const double bound = clearance_m + 2 * kH_m + 1e-6;
  auto c = [&](const Eigen::Vector2d& p) {
    return scene.Clearance(Eigen::Vector3d(p.x(), p.y(), height_m), bound);
  };
  const Eigen::Vector2d ex(kH_m, 0), ey(0, kH_m);
  const Eigen::Vector2d grad((c(p_W + ex) - c(p_W - ex)) / (2 * kH_m),
                             (c(p_W + ey) - c(p_W - ey)) / (2 * kH_m));
  if (!std::isfinite(clearance_m) || !grad.allFinite() || !(grad.norm() > 0.5)) return g;
  g.valid = true;
  g.away_W = grad.normalized();
  const Eigen::Vector2d heading(std::cos(yaw_rad), std::sin(yaw_rad));
  g.heading_error_rad = std::asin(std::clamp(heading.dot(g.away_W), -1.0, 1.0));
  // The wall lies along -away_W; its bearing in the body is that direction's
  // angle minus the yaw, and theta = pi/2 - bearing (EQUATIONS.md (4)).
  const double bearing = std::atan2(-g.away_W.y(), -g.away_W.x()) - yaw_rad;
  g.theta_rad = WrapTwoPi(kPi / 2 - bearing);
  return g;
}

nlohmann::ordered_json RunSim(const SimConfig& config, const SimRunOptions& options) {
  ValidateSimConfig(config);  // Cheap checks before the world loads.
  const worlds::World world = worlds::LoadWorld(config.world);
  return RunSim(world, config, options);
}

nlohmann::ordered_json RunSim(const worlds::World& world, const SimConfig& config,
                              const SimRunOptions& options) {
  if (options.log_every < 1) {
    throw std::invalid_argument(
        fmt::format("--log-every: must be >= 1, got {}", options.log_every));
  }
  const auto wall_start = std::chrono::steady_clock::now();
  ClosedLoop2D loop(world, config);  // Validates config and start pose.
  if (world.is_3d) {
    // Not an error: the 2D loop flies level through any world; say it once.
    std::fprintf(stderr, "wallflow: note: world '%s' is meant for the 3D controller\n",
                 world.name.c_str());
  }

  OutputDir out(options.out_dir);  // Inputs are valid: now the folder may appear.
  const fs::path traj_tmp = out.Path(".trajectory.csv.partial");
  std::ofstream traj(traj_tmp, std::ios::binary | std::ios::trunc);
  if (!traj) throw std::runtime_error(fmt::format("{}: cannot open", traj_tmp.string()));
  traj << TrajectoryHeader();

  const std::int64_t total = loop.steps_total();
  const std::int64_t map_stride = std::max<std::int64_t>(1, total / 40000);
  MapPath path;
  const Eigen::Vector3d s = loop.start_pose();
  path.start_W = s.head<2>();
  path.start_yaw_rad = s.z();
  path.p_W.push_back(path.start_W);
  path.t_s.push_back(0.0);
  path.clearance_m.push_back(loop.start_clearance_m());
  nlohmann::ordered_json events = nlohmann::ordered_json::array();
  constexpr std::size_t kMaxEvents = 1000;

  double min_clear = loop.start_clearance_m();
  double sum_clear = 0.0, sum_valid = 0.0, sum_usable = 0.0;
  std::int64_t no_flow_steps = 0;
  double sum_dist_err2 = 0.0, sum_heading_err2 = 0.0, sum_abs_heading_err = 0.0;
  std::int64_t heading_samples = 0;
  std::optional<SimVideo> video;
  std::int64_t video_stride = 1;
  std::unique_ptr<render::IdealSensor2D> video_ideal;
  std::vector<Eigen::Vector2d> video_path;
  std::vector<render::Segment2> walls;
  std::vector<bool> textureless;
  if (options.write_map || options.write_video) {
    walls = render::SliceAtHeight(loop.scene().meshes(), config.height_m);
    textureless.assign(walls.size(), false);
    for (std::size_t i = 0; i < walls.size(); ++i) {
      if (walls[i].mesh >= 0) {
        textureless[i] = loop.scene().material_of(static_cast<unsigned>(walls[i].mesh)).textureless;
      }
    }
  }
  if (options.write_video) {
    video_stride = std::max<std::int64_t>(
        1, (total + options.max_video_frames - 1) / std::max<std::int64_t>(1, options.max_video_frames));
    video.emplace(out.Path("video.mp4"), walls, textureless,
                  config.rate_hz / static_cast<double>(video_stride));
    video_ideal = std::make_unique<render::IdealSensor2D>(loop.scene(), render::IdealSensorParams{config.bearings, 0.0, 0.0});
    video_path.push_back(s.head<2>());
  }
  double logging_ms = 0.0;
  bool interrupted = false;
  ProgressBar bar("sim", options.progress);
  StepRecord last;
  last.p_WB = Eigen::Vector3d(s.x(), s.y(), config.height_m);
  last.yaw_rad = s.z();
  std::string buffer;
  buffer.reserve(1 << 16);
  std::int64_t prev_collisions = 0;
  // Wall ticks on the map: every 2 s, at most ~200 in all.
  const double tick_every_s = std::max(2.0, config.duration_s / 200.0);
  double next_tick_s = tick_every_s;

  for (std::int64_t k = 0; k < total; ++k) {
    if (options.should_stop && options.should_stop()) {
      interrupted = true;
      break;
    }
    const Eigen::Vector3d p_before = last.p_WB;
    const double yaw_before = last.yaw_rad;
    last = loop.Step();
    min_clear = std::min(min_clear, last.clearance_m);
    const auto t_log = std::chrono::steady_clock::now();
    const double dist_err = last.clearance_m - config.distance_m;
    sum_dist_err2 += dist_err * dist_err;
    const WallGeometry wall =
        NearestWall(loop.scene(), last.p_WB.head<2>(), config.height_m, last.yaw_rad, last.clearance_m);
    if (wall.valid) {
      sum_heading_err2 += wall.heading_error_rad * wall.heading_error_rad;
      sum_abs_heading_err += std::abs(wall.heading_error_rad);
      ++heading_samples;
    }
    if (video && last.step % video_stride == 0) {
      video_path.push_back(last.p_WB.head<2>());
      std::mt19937_64 no_noise(0);
      // The rendered measurement is of the motion into the pose before the
      // step; the ideal sensor is evaluated there, with the same velocity.
      const Eigen::Vector3d p_meas = loop.last_rendered() ? p_before : last.p_WB;
      const double yaw_meas = loop.last_rendered() ? yaw_before : last.yaw_rad;
      const Eigen::Matrix3d R_WB = render::BodyPose(p_meas, yaw_meas).linear();
      const render::IdealMeasurement truth = video_ideal->Measure(
          R_WB, p_meas, Eigen::Vector3d(config.speed_m_per_s, 0, 0), no_noise);
      cv::Mat pano, colour;
      if (const RenderedMeasurement* r = loop.last_rendered()) {
        pano = r->frame1.bgr;
        colour = vision::FlowToColour(r->pixel_flow.flow_px_per_frame, r->pixel_flow.valid);
      }
      video->Add(pano, colour, loop.last_flow(), truth.flow, last.p_WB.head<2>(), last.yaw_rad,
                 video_path,
                 fmt::format("{} {} sensor  t = {:.1f} s  clearance {:.2f} m  q {:+.3f}  "
                             "collisions {}",
                             world.name, config.sensor, last.t_s, last.clearance_m,
                             last.command.q, loop.collisions()));
    }
    sum_clear += last.clearance_m;
    sum_valid += last.valid_fraction;
    sum_usable += last.command.usable_fraction;
    if (!last.command.flow_available) ++no_flow_steps;
    if (last.step % options.log_every == 0) {
      buffer += TrajectoryRow(last, wall, config.speed_m_per_s);
      if (buffer.size() > (1 << 16) - 512) {
        traj << buffer;
        buffer.clear();
      }
    }
    if (loop.collisions() != prev_collisions) {
      prev_collisions = loop.collisions();
      path.collisions_W.push_back(last.p_WB.head<2>());
      if (events.size() < kMaxEvents) {
        events.push_back({{"t_s", last.t_s}, {"x", last.p_WB.x()}, {"y", last.p_WB.y()},
                          {"clearance_m", last.clearance_m}});
      }
    }
    if (options.write_map && last.t_s + 1e-9 >= next_tick_s) {
      next_tick_s += tick_every_s;
      WallTick t;
      t.p_W = last.p_WB.head<2>();
      if (wall.valid) {
        t.has_true = true;
        t.true_rad = std::atan2(wall.away_W.y(), wall.away_W.x()) + kPi / 2;
      }
      // The believed wall lies at body bearing pi/2 - theta (EQUATIONS.md (4)); its
      // direction is a quarter turn from there. Held: the belief it steered on.
      const auto& cmd = last.command;
      const bool held = cmd.held && last.belief.valid;
      if (held || cmd.fit.ok) {
        const double theta = held ? last.belief.theta_rad : cmd.fit.theta_rad;
        t.has_estimate = true;
        t.held = held;
        t.estimate_rad = last.yaw_rad + kPi - theta;
      }
      path.ticks.push_back(t);
    }
    if (last.step % map_stride == 0) {
      path.p_W.push_back(last.p_WB.head<2>());
      path.t_s.push_back(last.t_s);
      path.clearance_m.push_back(last.clearance_m);
    }
    logging_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_log).count();
    if (options.progress && (k & 255) == 0) {
      bar.Update(static_cast<double>(k + 1) / static_cast<double>(total),
                 fmt::format("{:.0f} of {:.0f} s simulated, {} collisions", last.t_s,
                             config.duration_s, loop.collisions()));
    }
  }
  bar.Finish();
  if (video) video->Close();
  traj << buffer;
  traj.flush();
  if (!traj) throw std::runtime_error(fmt::format("{}: write failed", traj_tmp.string()));
  traj.close();
  std::error_code ec;
  fs::rename(traj_tmp, out.Path("trajectory.csv"), ec);
  if (ec) throw std::runtime_error(fmt::format("{}: cannot rename", traj_tmp.string()));

  path.end_W = last.p_WB.head<2>();
  path.end_yaw_rad = last.yaw_rad;
  if (path.t_s.back() != last.t_s) {
    path.p_W.push_back(path.end_W);
    path.t_s.push_back(last.t_s);
    path.clearance_m.push_back(last.clearance_m);
  }

  const std::int64_t steps = loop.steps_done();
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  nlohmann::ordered_json j;
  j["collisions"] = loop.collisions();
  j["contact_steps"] = loop.contact_steps();
  j["steps"] = steps;
  j["sim_time_s"] = static_cast<double>(steps) * loop.dt_s();
  j["min_clearance_m"] = min_clear;
  j["mean_clearance_m"] = steps > 0 ? sum_clear / static_cast<double>(steps) : min_clear;
  j["rms_distance_error_m"] = steps > 0 ? std::sqrt(sum_dist_err2 / static_cast<double>(steps)) : 0.0;
  j["rms_heading_error_rad"] =
      heading_samples > 0 ? std::sqrt(sum_heading_err2 / static_cast<double>(heading_samples)) : 0.0;
  j["mean_abs_heading_error_rad"] =
      heading_samples > 0 ? sum_abs_heading_err / static_cast<double>(heading_samples) : 0.0;
  j["heading_error_definition"] =
      "asin(heading . n), n the unit gradient of the clearance field (away from the nearest "
      "surface): the heading's angle to the nearest wall's direction, positive away from it";
  j["world"] = world.name;
  j["sensor"] = config.sensor;
  j["seed"] = config.seed;
  j["wall_time_s"] = wall_s;
  j["interrupted"] = interrupted;
  j["steps_per_s"] = wall_s > 0 ? static_cast<double>(steps) / wall_s : 0.0;
  j["rays_per_s"] = wall_s > 0 ? static_cast<double>(steps * static_cast<std::int64_t>(config.bearings)) / wall_s : 0.0;
  j["mean_valid_fraction"] = steps > 0 ? sum_valid / static_cast<double>(steps) : 1.0;
  j["mean_usable_fraction"] = steps > 0 ? sum_usable / static_cast<double>(steps) : 1.0;
  j["no_flow_steps"] = no_flow_steps;
  j["start"] = {s.x(), s.y(), s.z()};
  j["end"] = {last.p_WB.x(), last.p_WB.y(), last.yaw_rad};
  j["collision_policy"] =
      "bounce: heading mirrored about the wall normal, pushed out to the radius, run continues";
  j["collision_events"] = events;
  j["log_every"] = options.log_every;
  {
    const StageTimes& st = loop.stage_times();
    nlohmann::ordered_json t;
    t["render_ms"] = st.render_ms;
    t["flow_ms"] = st.flow_ms;
    t["derotate_resample_ms"] = st.resample_ms;
    t["ideal_sensor_ms"] = st.ideal_ms;
    t["control_ms"] = st.control_ms;
    t["metrics_logging_video_ms"] = logging_ms;
    j["stage_times"] = t;
  }
  if (video) j["video_frames"] = video->frames();
  j["config"] = SimConfigJson(config);

  if (options.write_map) {
    const std::string title = fmt::format(
        "{}: {:.0f} s, {} collisions, min clearance {:.2f} m{}", world.name,
        static_cast<double>(steps) * loop.dt_s(), loop.collisions(), min_clear,
        interrupted ? " (interrupted)" : "");
    WriteFileAtomic(out.Path("map.png"), EncodePng(DrawMap(walls, textureless, path, title)));
    WriteFileAtomic(
        out.Path("clearance.png"),
        EncodePng(DrawTimeSeries(path.t_s, {path.clearance_m}, {"clearance"},
                                 {{config.radius_m, "radius"}, {config.distance_m, "desired distance"}},
                                 "clearance (m)", title)));
  }
  WriteFileAtomic(out.Path("summary.json"), j.dump(2) + "\n");
  out.Commit();
  return j;
}

}  // namespace wallflow::loop
