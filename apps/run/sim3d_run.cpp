#include "apps/run/sim3d_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <memory>
#include <limits>
#include <stdexcept>

#include "apps/io/outputs.h"
#include "apps/io/parse.h"
#include "apps/io/plots.h"
#include "apps/io/plots_3d.h"
#include "apps/io/progress.h"
#include "apps/io/run_writer.h"
#include "apps/sim/rendered_sphere_sensor.h"
#include "vision/flow_estimator.h"
#include "control/frames.h"
#include "render/mesh.h"

namespace wallflow::loop {
namespace fs = std::filesystem;
namespace {

void RequirePositive(double v, const char* option) {
  if (!(v > 0) || !std::isfinite(v)) {
    throw std::invalid_argument(fmt::format("{}: must be a finite value > 0, got {}", option, v));
  }
}

/// Throws "OPTION: must be >= 0 UNIT, got V" for a negative or non-finite v.
void RequireNonNegative(double v, const char* option, const char* unit) {
  if (!(v >= 0) || !std::isfinite(v)) {
    throw std::invalid_argument(fmt::format("{}: must be >= 0{}, got {}", option, unit, v));
  }
}

const char* SideName(control::PlaneSide s) {
  switch (s) {
    case control::PlaneSide::kLeft: return "left";
    case control::PlaneSide::kRight: return "right";
    case control::PlaneSide::kAuto: break;
  }
  return "auto";
}

}  // namespace

Laws3D ParseLaws3D(const std::string& text, const std::string& option) {
  if (text == "auto") return Laws3D::kAuto;
  if (text == "wall") return Laws3D::kWall;
  if (text == "terrain") return Laws3D::kTerrain;
  if (text == "both") return Laws3D::kBoth;
  throw std::invalid_argument(
      fmt::format("{}: expected auto, wall, terrain or both, got '{}'", option, text));
}

const char* Laws3DName(Laws3D laws) {
  switch (laws) {
    case Laws3D::kWall: return "wall";
    case Laws3D::kTerrain: return "terrain";
    case Laws3D::kBoth: return "both";
    case Laws3D::kAuto: break;
  }
  return "auto";
}

Laws3D ResolveLaws3D(Laws3D laws, const worlds::World& world) {
  if (laws != Laws3D::kAuto) return laws;
  if (world.name == "canyon") return Laws3D::kBoth;
  return world.is_3d ? Laws3D::kTerrain : Laws3D::kWall;
}

void ValidateSim3DConfig(const Sim3DConfig& c) {
  if (c.sensor != "ideal" && c.sensor != "rendered") {
    throw std::invalid_argument(
        fmt::format("--sensor: expected ideal or rendered with --controller 3d, got '{}'", c.sensor));
  }
  if (c.sensor == "rendered") {
    const vision::CameraModel cam = vision::CameraModel::Parse(c.camera);  // throws on a bad spec
    const auto names = vision::FlowMethodNames();
    if (std::find(names.begin(), names.end(), c.flow_method) == names.end()) {
      throw std::invalid_argument(fmt::format("--flow: unknown method '{}' (expected one of {})",
                                              c.flow_method, fmt::join(names, ", ")));
    }
    if (c.flow_threads < 1) {
      throw std::invalid_argument(fmt::format("--flow-threads: must be >= 1, got {}", c.flow_threads));
    }
    RequireNonNegative(c.image_noise_grey_levels, "--image-noise", " grey levels");
    RequireNonNegative(c.gyro_noise_rad_per_s, "--gyro-noise", " rad/s");
    if (!c.gyro_bias_rad_per_s.allFinite()) {
      throw std::invalid_argument("--gyro-bias: must be finite");
    }
    (void)cam;
  }
  RequirePositive(c.duration_s, "--duration");
  RequirePositive(c.speed_m_per_s, "--speed");
  RequirePositive(c.rate_hz, "--rate");
  RequirePositive(c.distance_m, "--distance");
  RequirePositive(c.altitude_m, "--altitude");
  RequirePositive(c.gain_k_s, "--gain");
  RequirePositive(c.steering_gain_per_s, "--steering-gain");
  RequirePositive(c.radius_m, "--radius");
  if (!(c.max_pitch_rad > 0 && c.max_pitch_rad <= kPi / 2)) {
    throw std::invalid_argument(
        fmt::format("--max-pitch: must be in (0, pi/2] rad, got {}", c.max_pitch_rad));
  }
  RequireNonNegative(c.flow_noise_rad_per_s, "--flow-noise", " rad/s");
  RequireNonNegative(c.flow_noise_rel, "--flow-noise-rel", "");
  if (c.flow_noise_rad_per_s > 0 && c.flow_noise_rel > 0) {
    throw std::invalid_argument("--flow-noise and --flow-noise-rel: give at most one");
  }
  CheckSphereGrid(c.n_azimuth, c.n_elevation);
  for (const auto& [band, option] : {std::pair{c.wall_band_rad, "--wall-band"},
                                     std::pair{c.ground_band_rad, "--ground-band"}}) {
    try {
      control::BandEdgeRad(control::SphereGrid(c.n_azimuth, c.n_elevation), band);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("{}: {}", option, e.what()));
    }
  }
  if (!(std::abs(c.start_pitch_rad) < kPi / 2) || !std::isfinite(c.start_yaw_rad)) {
    throw std::invalid_argument(
        fmt::format("--start: pitch must be in (-pi/2, pi/2), got {}", c.start_pitch_rad));
  }
  if (c.duration_s * c.rate_hz > 1e9) {
    throw std::invalid_argument(fmt::format(
        "--duration: {} s at {} Hz is more than 1e9 steps", c.duration_s, c.rate_hz));
  }
}

nlohmann::ordered_json Sim3DConfigJson(const Sim3DConfig& c) {
  nlohmann::ordered_json j;
  j["controller"] = "3d";
  j["world"] = c.world;
  if (c.start_p_W) {
    j["start"] = {c.start_p_W->x(), c.start_p_W->y(), c.start_p_W->z(), c.start_yaw_rad,
                  c.start_pitch_rad};
  } else {
    j["start"] = nullptr;
  }
  j["duration_s"] = c.duration_s;
  j["seed"] = c.seed;
  j["speed_m_per_s"] = c.speed_m_per_s;
  j["rate_hz"] = c.rate_hz;
  j["distance_m"] = c.distance_m;
  j["altitude_m"] = c.altitude_m;
  j["gain_k_s"] = c.gain_k_s;
  j["steering_gain_per_s"] = c.steering_gain_per_s;
  j["distance_control"] = c.distance_control;
  j["side"] = SideName(c.side);
  j["laws"] = Laws3DName(c.laws);
  j["sphere_grid"] = {c.n_azimuth, c.n_elevation};
  j["flow_noise_rad_per_s"] = c.flow_noise_rad_per_s;
  j["flow_noise_rel"] = c.flow_noise_rel;
  j["radius_m"] = c.radius_m;
  j["max_pitch_rad"] = c.max_pitch_rad;
  j["wall_band_rad"] = c.wall_band_rad;
  j["ground_band_rad"] = c.ground_band_rad;
  j["sensor"] = c.sensor;
  if (c.sensor == "rendered") AddRenderedSensorJson(c, j);
  return j;
}

std::string Trajectory3DHeader() {
  return "t,x,y,z,yaw,q,yaw_rate,mu,theta_r,cost,clearance,collision,valid_fraction,side,"
         "pitch,pitch_rate,q_pitch,mu_ground,theta_r_pitch,altitude\n";
}

std::string Trajectory3DRow(const ClosedLoop3DSample& f, bool collision, Laws3D laws) {
  const auto& w = f.wall;
  const auto& g = f.terrain;
  const bool wall_steers = laws == Laws3D::kWall || laws == Laws3D::kBoth;
  const double valid = wall_steers ? w.usable_fraction : g.usable_fraction;
  return fmt::format(
      "{:.4f},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{},{:.6g},{},"
      "{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}\n",
      f.t_s, f.state.p_W.x(), f.state.p_W.y(), f.state.p_W.z(), f.state.yaw_rad, w.q,
      f.input.yaw_rate_rad_per_s, w.mu_in_plane_per_s, w.theta_ref_rad, w.cost, f.clearance_m,
      collision ? 1 : 0, valid, w.side == control::PlaneSide::kRight ? "right" : "left",
      f.state.pitch_rad, f.input.pitch_rate_rad_per_s, g.q, g.mu_in_plane_per_s, g.theta_ref_rad,
      f.altitude_m);
}

nlohmann::ordered_json RunSim3D(const Sim3DConfig& config, const SimRunOptions& options) {
  ValidateSim3DConfig(config);  // Cheap checks before the world loads.
  // Ctrl-C while a large scene loads stops the loading.
  const worlds::World world = worlds::LoadWorld(
      config.world, {.interrupted = options.should_stop, .max_triangles = config.max_triangles});
  return RunSim3D(world, config, options);
}

namespace {

/// The start pose: --start, or the world's at pitch 0. Throws if its clearance is
/// not more than the radius.
control::Vehicle3DState Start3D(const worlds::World& world, const render::Scene& scene,
                                const Sim3DConfig& c) {
  control::Vehicle3DState start;
  start.p_W = c.start_p_W ? *c.start_p_W : world.start.p_WB;
  start.yaw_rad = WrapPi(c.start_p_W ? c.start_yaw_rad : world.start.yaw_rad);
  start.pitch_rad = c.start_p_W ? c.start_pitch_rad : 0.0;
  const double start_clearance = scene.Clearance(start.p_W);
  if (!(start_clearance > c.radius_m)) {
    throw std::invalid_argument(fmt::format(
        "--start: ({:g}, {:g}, {:g}) is {:.3g} m from the nearest surface of '{}', not more than "
        "--radius {:g} m",
        start.p_W.x(), start.p_W.y(), start.p_W.z(), start_clearance, world.name, c.radius_m));
  }
  return start;
}

/// The loop's options for a config and the laws that steer.
ClosedLoop3DOptions LoopOptions3D(const Sim3DConfig& c, Laws3D laws) {
  ClosedLoop3DOptions o;
  o.speed_m_per_s = c.speed_m_per_s;
  o.dt_s = 1.0 / c.rate_hz;
  o.duration_s = c.duration_s;
  o.n_azimuth = c.n_azimuth;
  o.n_elevation = c.n_elevation;
  o.steer_yaw = laws == Laws3D::kWall || laws == Laws3D::kBoth;
  o.steer_pitch = laws == Laws3D::kTerrain || laws == Laws3D::kBoth;
  o.wall.side = c.side;
  o.wall.distance_control = c.distance_control;
  o.wall.mu_ref_per_s = c.speed_m_per_s / c.distance_m;
  o.wall.gain_k_s = c.gain_k_s;
  o.wall.steering_gain_per_s = c.steering_gain_per_s;
  o.terrain.plane.distance_control = c.distance_control;
  o.terrain.plane.mu_ref_per_s = c.speed_m_per_s / c.altitude_m;
  o.terrain.plane.gain_k_s = c.gain_k_s;
  o.terrain.plane.steering_gain_per_s = c.steering_gain_per_s;
  o.wall.band_half_width_rad = c.wall_band_rad;
  o.terrain.plane.band_half_width_rad = c.ground_band_rad;
  o.max_abs_pitch_rad = c.max_pitch_rad;
  o.noise_sigma_rad_per_s = c.flow_noise_rad_per_s;
  o.noise_rel = c.flow_noise_rel;
  o.seed = c.seed;
  o.collision_radius_m = c.radius_m;
  o.stop_on_collision = true;
  return o;
}

/// The sphere sensor of --sensor: rendered (apps/sim/rendered_sphere_sensor.h) or ideal.
std::unique_ptr<SphereFlowSensor3D> MakeSphereSensor(const render::Scene& scene, const Sim3DConfig& c,
                                                     const ClosedLoop3DOptions& o) {
  if (c.sensor != "rendered") return MakeIdealSphereFlowSensor3D(scene, o);
  RenderedSphereSensorParams rp;
  rp.camera = c.camera;
  rp.flow_method = c.flow_method;
  rp.flow_threads = c.flow_threads;
  rp.n_azimuth = c.n_azimuth;
  rp.n_elevation = c.n_elevation;
  rp.image_noise_grey_levels = c.image_noise_grey_levels;
  rp.gyro_noise_rad_per_s = c.gyro_noise_rad_per_s;
  rp.gyro_bias_rad_per_s = c.gyro_bias_rad_per_s;
  rp.seed = c.seed;
  rp.flow_noise_rad_per_s = c.flow_noise_rad_per_s;
  rp.flow_noise_rel = c.flow_noise_rel;
  return std::make_unique<RenderedSphereSensor>(scene, rp);
}

/// What a 3D flight leaves for the summary and the map: the decimated path (top
/// view and, against the distance travelled, side view), collisions, altitudes.
struct Flight3D {
  MapPath path;
  std::vector<double> s_m, z_m, g_m, col_s, col_z;
  double min_alt = std::numeric_limits<double>::infinity(), sum_alt = 0, distance = 0;
  std::size_t n_alt = 0;
  ClosedLoop3DSample last;
  std::int64_t n_samples = 0;
  bool interrupted = false;

  void AddPathPoint(const ClosedLoop3DSample& f) {
    path.p_W.push_back(f.state.p_W.head<2>());
    path.t_s.push_back(f.t_s);
    path.clearance_m.push_back(f.clearance_m);
    s_m.push_back(distance);
    z_m.push_back(f.state.p_W.z());
    g_m.push_back(f.state.p_W.z() - f.altitude_m);  // -inf over nothing: skipped
  }
};

/// Steps the loop to its end (or should_stop), logging every log_every-th sample
/// and every collision to trajectory.csv.
Flight3D Fly3D(ClosedLoop3D& loop, const control::Vehicle3DState& start, const Sim3DConfig& c,
               Laws3D laws, const SimRunOptions& options, RunWriter& writer) {
  Flight3D fl;
  const long total = loop.steps_total();
  const long map_stride = std::max(1L, total / 20000);
  ProgressBar bar("sim 3d", options.progress);
  Eigen::Vector3d prev_p = start.p_W;
  while (!loop.done()) {
    const long k = loop.samples_done();
    const ClosedLoop3DSample f = loop.Step();
    fl.last = f;
    ++fl.n_samples;
    fl.distance += (f.state.p_W - prev_p).norm();
    prev_p = f.state.p_W;
    if (std::isfinite(f.altitude_m)) {
      fl.min_alt = std::min(fl.min_alt, f.altitude_m);
      fl.sum_alt += f.altitude_m;
      ++fl.n_alt;
    }
    const bool collision = f.clearance_m <= c.radius_m;
    if (k % options.log_every == 0 || collision) writer.AddRow(Trajectory3DRow(f, collision, laws));
    if (k % map_stride == 0 || collision) fl.AddPathPoint(f);
    if (collision) {
      fl.path.collisions_W.push_back(f.state.p_W.head<2>());
      fl.col_s.push_back(fl.distance);
      fl.col_z.push_back(f.state.p_W.z());
    }
    if (options.progress && (k & 255) == 0) {
      bar.Update(static_cast<double>(k) / static_cast<double>(std::max(1L, total)),
                 fmt::format("{:.0f} of {:.0f} s simulated", f.t_s, c.duration_s));
    }
    if (options.should_stop && options.should_stop()) {
      fl.interrupted = true;
      break;
    }
  }
  bar.Finish();
  if (fl.path.t_s.back() != fl.last.t_s) fl.AddPathPoint(fl.last);
  return fl;
}

/// summary.json: the 2D keys, then the 3D ones. steps = control steps taken (the
/// samples after the one at t = 0; trajectory.csv holds t = 0 as well).
nlohmann::ordered_json Summary3D(const worlds::World& world, const Sim3DConfig& c, Laws3D laws,
                                 const control::Vehicle3DState& start, const ClosedLoop3D& loop,
                                 const Flight3D& fl, double wall_s, const SimRunOptions& options) {
  const std::int64_t steps = std::max<std::int64_t>(0, fl.n_samples - 1);
  nlohmann::ordered_json j;
  j["collisions"] = loop.collisions();
  j["steps"] = steps;
  j["sim_time_s"] = fl.last.t_s;
  j["min_clearance_m"] = loop.min_clearance_m();
  j["mean_clearance_m"] = loop.mean_clearance_m();
  AddRunKeys(j, world.name, c.sensor, c.seed, wall_s, fl.interrupted);
  j["controller"] = "3d";
  j["laws"] = Laws3DName(laws);
  j["steps_per_s"] = wall_s > 0 ? static_cast<double>(steps) / wall_s : 0.0;
  j["min_altitude_m"] = fl.n_alt > 0 ? fl.min_alt : std::numeric_limits<double>::quiet_NaN();
  j["mean_altitude_m"] = fl.n_alt > 0 ? fl.sum_alt / static_cast<double>(fl.n_alt) : 0.0;
  j["distance_travelled_m"] = fl.distance;
  j["start"] = {start.p_W.x(), start.p_W.y(), start.p_W.z(), start.yaw_rad, start.pitch_rad};
  const control::Vehicle3DState& e = fl.last.state;
  j["end"] = {e.p_W.x(), e.p_W.y(), e.p_W.z(), e.yaw_rad, e.pitch_rad};
  j["collision_policy"] = "stop: the run ends at the first step whose clearance is <= radius";
  j["log_every"] = options.log_every;
  const StageTimes st = loop.stage_times();
  j["stage_times"] = nlohmann::ordered_json{
      {"render_ms", st.render_ms},
      {"flow_ms", st.flow_ms},
      {"resample_ms", st.resample_ms},
      {"control_ms", st.control_ms},
      {"ideal_sensor_ms", st.ideal_ms},
      {"note", "wall-clock ms summed over the run; the rest is clearance, altitude and logging"}};
  j["config"] = Sim3DConfigJson(c);
  if (fl.n_alt == 0) j["min_altitude_m"] = nullptr;
  return j;
}

/// map.png: the top view (the scene cut at the start height: walls, contours of a
/// terrain) beside the side view.
void WriteMap3D(const OutputDir& out, const worlds::World& world, const render::Scene& scene,
                const control::Vehicle3DState& start, Laws3D laws, const ClosedLoop3D& loop,
                Flight3D& fl) {
  fl.path.start_W = start.p_W.head<2>();
  fl.path.start_yaw_rad = start.yaw_rad;
  fl.path.end_W = fl.last.state.p_W.head<2>();
  fl.path.end_yaw_rad = fl.last.state.yaw_rad;
  const TopView top_view = SliceTopView(scene, start.p_W.z());
  const std::string title =
      fmt::format("{} (3d, {}): {:.0f} s, {} collisions, min clearance {:.2f} m{}", world.name,
                  Laws3DName(laws), fl.last.t_s, loop.collisions(), loop.min_clearance_m(),
                  fl.interrupted ? " (interrupted)" : "");
  const cv::Mat top = DrawMap(top_view.walls, top_view.textureless, fl.path,
                              fmt::format("top view, cut at z = {:.2f} m", start.p_W.z()));
  const cv::Mat side = DrawSideView(fl.s_m, fl.z_m, fl.g_m, fl.col_s, fl.col_z, title);
  WriteFileAtomic(out.Path("map.png"), EncodePng(SideBySide(top, side)));
}

}  // namespace

nlohmann::ordered_json RunSim3D(const worlds::World& world, const Sim3DConfig& c,
                                const SimRunOptions& options) {
  ValidateSim3DConfig(c);
  if (options.log_every < 1) {
    throw std::invalid_argument(fmt::format("--log-every: must be >= 1, got {}", options.log_every));
  }
  if (options.write_video) {
    throw std::invalid_argument("--video: not available with --controller 3d");
  }
  const auto wall_start = std::chrono::steady_clock::now();
  const Laws3D laws = ResolveLaws3D(c.laws, world);
  const render::Scene scene(world.meshes, world.materials);
  const control::Vehicle3DState start = Start3D(world, scene, c);
  const ClosedLoop3DOptions o = LoopOptions3D(c, laws);
  const std::unique_ptr<SphereFlowSensor3D> sensor = MakeSphereSensor(scene, c, o);
  ClosedLoop3D loop(scene, *sensor, start, o);  // validates o

  OutputDir out(options.out_dir);  // Inputs are valid: now the (staging) folder may appear.
  RunWriter writer(out, Trajectory3DHeader());
  Flight3D fl = Fly3D(loop, start, c, laws, options, writer);
  writer.CloseTrajectory();
  const nlohmann::ordered_json j =
      Summary3D(world, c, laws, start, loop, fl, SecondsSince(wall_start), options);
  if (options.write_map) WriteMap3D(out, world, scene, start, laws, loop, fl);
  writer.WriteSummary(j);
  out.Commit();
  return j;
}

}  // namespace wallflow::loop
