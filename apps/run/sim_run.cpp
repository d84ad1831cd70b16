#include "apps/run/sim_run.h"

#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <optional>
#include <random>
#include <stdexcept>

#include "apps/io/outputs.h"
#include "apps/io/plots.h"
#include "apps/io/progress.h"
#include "apps/io/run_writer.h"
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

nlohmann::ordered_json RunSim(const SimConfig& config, const SimRunOptions& options) {
  ValidateSimConfig(config);  // Cheap checks before the world loads.
  // Ctrl-C while a large scene loads stops the loading.
  const worlds::World world = worlds::LoadWorld(
      config.world, {.interrupted = options.should_stop, .max_triangles = config.max_triangles});
  return RunSim(world, config, options);
}

namespace {

/// What a 2D flight leaves for the summary and the maps: the clearance, distance
/// and heading metrics, the decimated path with its wall ticks and collisions.
struct Flight2D {
  static constexpr std::size_t kMaxEvents = 1000;
  MapPath path;
  nlohmann::ordered_json events = nlohmann::ordered_json::array();
  double min_clear = 0.0, sum_clear = 0.0, sum_valid = 0.0, sum_usable = 0.0;
  std::int64_t no_flow_steps = 0;
  double sum_dist_err2 = 0.0, sum_heading_err2 = 0.0, sum_abs_heading_err = 0.0;
  std::int64_t heading_samples = 0;
  std::int64_t prev_collisions = 0;
  double tick_every_s = 0.0, next_tick_s = 0.0;
  double logging_ms = 0.0;
  bool interrupted = false;
  StepRecord last;

  Flight2D(const ClosedLoop2D& loop, const SimConfig& config) {
    const Eigen::Vector3d s = loop.start_pose();
    path.start_W = s.head<2>();
    path.start_yaw_rad = s.z();
    path.p_W.push_back(path.start_W);
    path.t_s.push_back(0.0);
    path.clearance_m.push_back(loop.start_clearance_m());
    min_clear = loop.start_clearance_m();
    last.p_WB = Eigen::Vector3d(s.x(), s.y(), config.height_m);
    last.yaw_rad = s.z();
    // Wall ticks on the map: every 2 s, at most ~200 in all.
    tick_every_s = std::max(2.0, config.duration_s / 200.0);
    next_tick_s = tick_every_s;
  }

  /// The metrics of step `last` (the nearest wall `wall` at its pose).
  void AddMetrics(const WallGeometry& wall, double distance_m) {
    min_clear = std::min(min_clear, last.clearance_m);
    const double dist_err = last.clearance_m - distance_m;
    sum_dist_err2 += dist_err * dist_err;
    if (wall.valid) {
      sum_heading_err2 += wall.heading_error_rad * wall.heading_error_rad;
      sum_abs_heading_err += std::abs(wall.heading_error_rad);
      ++heading_samples;
    }
    sum_clear += last.clearance_m;
    sum_valid += last.valid_fraction;
    sum_usable += last.command.usable_fraction;
    if (!last.command.flow_available) ++no_flow_steps;
  }

  /// A new contact event at step `last`: a cross on the map, an event in the summary.
  void AddCollisionIfNew(std::int64_t collisions) {
    if (collisions == prev_collisions) return;
    prev_collisions = collisions;
    path.collisions_W.push_back(last.p_WB.head<2>());
    if (events.size() < kMaxEvents) {
      events.push_back({{"t_s", last.t_s}, {"x", last.p_WB.x()}, {"y", last.p_WB.y()},
                        {"clearance_m", last.clearance_m}});
    }
  }

  /// A wall tick every tick_every_s: the true wall direction and the believed one
  /// (held: the belief it steered on).
  void AddTickIfDue(const WallGeometry& wall) {
    if (last.t_s + 1e-9 < next_tick_s) return;
    next_tick_s += tick_every_s;
    WallTick t;
    t.p_W = last.p_WB.head<2>();
    if (wall.valid) {
      t.has_true = true;
      t.true_rad = std::atan2(wall.away_W.y(), wall.away_W.x()) + kPi / 2;
    }
    // The believed wall lies at body bearing pi/2 - theta (EQUATIONS.md (4)); its
    // direction is a quarter turn from there.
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

  void AddPathPoint() {
    path.p_W.push_back(last.p_WB.head<2>());
    path.t_s.push_back(last.t_s);
    path.clearance_m.push_back(last.clearance_m);
  }
};

/// video.mp4: at most max_video_frames frames of the camera, its flow and the
/// measured against the ideal circle flow, beside the map.
class VideoRecorder {
 public:
  VideoRecorder(const OutputDir& out, const ClosedLoop2D& loop, const TopView& top_view,
                const SimRunOptions& options)
      : stride_(std::max<std::int64_t>(1, (loop.steps_total() + options.max_video_frames - 1) /
                                              std::max<std::int64_t>(1, options.max_video_frames))),
        video_(out.Path("video.mp4"), top_view.walls, top_view.textureless,
               loop.config().rate_hz / static_cast<double>(stride_)),
        ideal_(loop.scene(), render::IdealSensorParams{loop.config().bearings, 0.0, 0.0}) {
    path_.push_back(loop.start_pose().head<2>());
  }

  /// A frame of step `last` if it is due; p_before, yaw_before: the pose before it.
  void AddIfDue(const ClosedLoop2D& loop, const StepRecord& last, const Eigen::Vector3d& p_before,
                double yaw_before, const std::string& world_name) {
    if (last.step % stride_ != 0) return;
    const SimConfig& config = loop.config();
    path_.push_back(last.p_WB.head<2>());
    std::mt19937_64 no_noise(0);
    // The rendered measurement is of the motion into the pose before the
    // step; the ideal sensor is evaluated there, with the same velocity.
    const Eigen::Vector3d p_meas = loop.last_rendered() ? p_before : last.p_WB;
    const double yaw_meas = loop.last_rendered() ? yaw_before : last.yaw_rad;
    const Eigen::Matrix3d R_WB = render::BodyPose(p_meas, yaw_meas).linear();
    const render::IdealMeasurement truth =
        ideal_.Measure(R_WB, p_meas, Eigen::Vector3d(config.speed_m_per_s, 0, 0), no_noise);
    cv::Mat pano, colour;
    if (const RenderedMeasurement* r = loop.last_rendered()) {
      pano = r->frame1.bgr;
      colour = vision::FlowToColour(r->pixel_flow.flow_px_per_frame, r->pixel_flow.valid);
    }
    video_.Add(pano, colour, loop.last_flow(), truth.flow, last.p_WB.head<2>(), last.yaw_rad, path_,
               fmt::format("{} {} sensor  t = {:.1f} s  clearance {:.2f} m  q {:+.3f}  "
                           "collisions {}",
                           world_name, config.sensor, last.t_s, last.clearance_m, last.command.q,
                           loop.collisions()));
  }

  void Close() { video_.Close(); }
  std::int64_t frames() const { return video_.frames(); }

 private:
  std::int64_t stride_;
  SimVideo video_;
  render::IdealSensor2D ideal_;
  std::vector<Eigen::Vector2d> path_;
};

/// Steps the loop to its end (or should_stop), logging every log_every-th step.
Flight2D Fly2D(ClosedLoop2D& loop, const worlds::World& world, const SimRunOptions& options,
               RunWriter& writer, VideoRecorder* video) {
  const SimConfig& config = loop.config();
  Flight2D fl(loop, config);
  const std::int64_t total = loop.steps_total();
  const std::int64_t map_stride = std::max<std::int64_t>(1, total / 40000);
  ProgressBar bar("sim", options.progress);
  for (std::int64_t k = 0; k < total; ++k) {
    if (options.should_stop && options.should_stop()) {
      fl.interrupted = true;
      break;
    }
    const Eigen::Vector3d p_before = fl.last.p_WB;
    const double yaw_before = fl.last.yaw_rad;
    fl.last = loop.Step();
    const StepRecord& last = fl.last;
    const auto t_log = std::chrono::steady_clock::now();
    const WallGeometry wall =
        NearestWall(loop.scene(), last.p_WB.head<2>(), config.height_m, last.yaw_rad, last.clearance_m);
    fl.AddMetrics(wall, config.distance_m);
    if (video) video->AddIfDue(loop, last, p_before, yaw_before, world.name);
    if (last.step % options.log_every == 0) writer.AddRow(TrajectoryRow(last, wall, config.speed_m_per_s));
    fl.AddCollisionIfNew(loop.collisions());
    if (options.write_map) fl.AddTickIfDue(wall);
    if (last.step % map_stride == 0) fl.AddPathPoint();
    fl.logging_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_log).count();
    if (options.progress && (k & 255) == 0) {
      bar.Update(static_cast<double>(k + 1) / static_cast<double>(total),
                 fmt::format("{:.0f} of {:.0f} s simulated, {} collisions", last.t_s,
                             config.duration_s, loop.collisions()));
    }
  }
  bar.Finish();
  fl.path.end_W = fl.last.p_WB.head<2>();
  fl.path.end_yaw_rad = fl.last.yaw_rad;
  if (fl.path.t_s.back() != fl.last.t_s) fl.AddPathPoint();
  return fl;
}

/// summary.json's content.
nlohmann::ordered_json Summary2D(const worlds::World& world, const ClosedLoop2D& loop,
                                 const Flight2D& fl, double wall_s, const SimRunOptions& options) {
  const SimConfig& config = loop.config();
  const std::int64_t steps = loop.steps_done();
  const auto per_step = [&](double sum, double none) {
    return steps > 0 ? sum / static_cast<double>(steps) : none;
  };
  const auto per_heading = [&](double sum) {
    return fl.heading_samples > 0 ? sum / static_cast<double>(fl.heading_samples) : 0.0;
  };
  nlohmann::ordered_json j;
  j["collisions"] = loop.collisions();
  j["contact_steps"] = loop.contact_steps();
  j["steps"] = steps;
  j["sim_time_s"] = static_cast<double>(steps) * loop.dt_s();
  j["min_clearance_m"] = fl.min_clear;
  j["mean_clearance_m"] = per_step(fl.sum_clear, fl.min_clear);
  j["rms_distance_error_m"] = steps > 0 ? std::sqrt(fl.sum_dist_err2 / static_cast<double>(steps)) : 0.0;
  j["rms_heading_error_rad"] = std::sqrt(per_heading(fl.sum_heading_err2));
  j["mean_abs_heading_error_rad"] = per_heading(fl.sum_abs_heading_err);
  j["heading_error_definition"] =
      "asin(heading . n), n the unit gradient of the clearance field (away from the nearest "
      "surface): the heading's angle to the nearest wall's direction, positive away from it";
  AddRunKeys(j, world.name, config.sensor, config.seed, wall_s, fl.interrupted);
  j["steps_per_s"] = wall_s > 0 ? static_cast<double>(steps) / wall_s : 0.0;
  j["rays_per_s"] = wall_s > 0 ? static_cast<double>(steps * static_cast<std::int64_t>(config.bearings)) / wall_s : 0.0;
  j["mean_valid_fraction"] = per_step(fl.sum_valid, 1.0);
  j["mean_usable_fraction"] = per_step(fl.sum_usable, 1.0);
  j["no_flow_steps"] = fl.no_flow_steps;
  const Eigen::Vector3d s = loop.start_pose();
  j["start"] = {s.x(), s.y(), s.z()};
  j["end"] = {fl.last.p_WB.x(), fl.last.p_WB.y(), fl.last.yaw_rad};
  j["collision_policy"] =
      "bounce: heading mirrored about the wall normal, pushed out to the radius, run continues";
  j["collision_events"] = fl.events;
  j["log_every"] = options.log_every;
  const StageTimes& st = loop.stage_times();
  j["stage_times"] = nlohmann::ordered_json{{"render_ms", st.render_ms},
                                            {"flow_ms", st.flow_ms},
                                            {"derotate_resample_ms", st.resample_ms},
                                            {"ideal_sensor_ms", st.ideal_ms},
                                            {"control_ms", st.control_ms},
                                            {"metrics_logging_video_ms", fl.logging_ms}};
  return j;
}

/// map.png (top view) and clearance.png (clearance against time).
void WriteMaps2D(const OutputDir& out, const worlds::World& world, const ClosedLoop2D& loop,
                 const TopView& top_view, const Flight2D& fl) {
  const SimConfig& config = loop.config();
  const std::string title = fmt::format(
      "{}: {:.0f} s, {} collisions, min clearance {:.2f} m{}", world.name,
      static_cast<double>(loop.steps_done()) * loop.dt_s(), loop.collisions(), fl.min_clear,
      fl.interrupted ? " (interrupted)" : "");
  WriteFileAtomic(out.Path("map.png"),
                  EncodePng(DrawMap(top_view.walls, top_view.textureless, fl.path, title)));
  WriteFileAtomic(
      out.Path("clearance.png"),
      EncodePng(DrawTimeSeries(fl.path.t_s, {fl.path.clearance_m}, {"clearance"},
                               {{config.radius_m, "radius"}, {config.distance_m, "desired distance"}},
                               "clearance (m)", title)));
}

}  // namespace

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
  RunWriter writer(out, TrajectoryHeader());
  TopView top_view;
  if (options.write_map || options.write_video) top_view = SliceTopView(loop.scene(), config.height_m);
  std::optional<VideoRecorder> video;
  if (options.write_video) video.emplace(out, loop, top_view, options);
  const Flight2D fl = Fly2D(loop, world, options, writer, video ? &*video : nullptr);
  if (video) video->Close();
  writer.CloseTrajectory();

  nlohmann::ordered_json j = Summary2D(world, loop, fl, SecondsSince(wall_start), options);
  if (video) j["video_frames"] = video->frames();
  j["config"] = SimConfigJson(config);
  if (options.write_map) WriteMaps2D(out, world, loop, top_view, fl);
  writer.WriteSummary(j);
  out.Commit();
  return j;
}

}  // namespace wallflow::loop
