// `wallflow sense`: one measurement of the circle flow at a pose in a world.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "apps/cli/commands.h"
#include "apps/sim/closed_loop.h"
#include "apps/io/outputs.h"
#include "apps/io/parse.h"
#include "apps/run/sense_run.h"
#include "vision/flow_estimator.h"

namespace wallflow::apps {
namespace {

struct SenseArgs {
  std::string config, world = "corner_room", pose, velocity, angular_velocity, sensor = "ideal",
                      bearings = "80", flow_noise, flow_noise_rel, seed = "1", side = "auto",
                      preset = "auto",
                      distance, out, camera, flow, dt = "0.05", gyro;
  std::vector<std::string> frames;
  bool world_given = false;
};

void Run(const SenseArgs& a) {
  loop::SenseConfig c;
  if (!a.camera.empty()) c.rendered.camera = a.camera;
  if (!a.flow.empty()) c.rendered.flow_method = a.flow;
  c.dt_s = loop::ParseFinite(a.dt, "--dt");
  if (!a.frames.empty()) {
    // Two image files instead of a world: no pose, no rendering.
    if (a.world_given) throw std::invalid_argument("--frames: takes no --world (the images are the input)");
    if (!a.pose.empty()) throw std::invalid_argument("--frames: takes no --pose (the images are the input)");
    if (a.camera.empty()) throw std::invalid_argument("--frames: needs --camera SPEC (the images' camera)");
    if (a.gyro.empty()) throw std::invalid_argument("--frames: needs --gyro WX,WY,WZ (rad/s, body frame)");
    if (a.sensor != "ideal" && a.sensor != "rendered") {
      throw std::invalid_argument("--sensor: expected ideal or rendered, got '" + a.sensor + "'");
    }
    if (!a.flow_noise.empty() || !a.flow_noise_rel.empty()) {
      throw std::invalid_argument("--flow-noise/--flow-noise-rel: only for --sensor ideal");
    }
    c.frames = a.frames;
    const auto g = loop::ParseList(a.gyro, "--gyro", 3, 3);
    c.gyro_w_WB_B = Eigen::Vector3d(g[0], g[1], g[2]);
    c.sensor = "rendered";
    if (!a.velocity.empty()) c.speed_m_per_s = loop::ParseFinite(a.velocity, "--velocity");
  } else {
    if (a.pose.empty()) throw std::invalid_argument("--pose: required (X,Y,Z,YAW[,PITCH,ROLL])");
    if (a.velocity.empty()) throw std::invalid_argument("--velocity: required (m/s)");
    if (!a.gyro.empty()) throw std::invalid_argument("--gyro: only with --frames (use --angular-velocity)");
  }
  c.world = a.world;
  const auto p = a.frames.empty() ? loop::ParseList(a.pose, "--pose", 4, 6, 3)
                                  : std::vector<double>{0, 0, 0, 0};
  c.p_WB = Eigen::Vector3d(p[0], p[1], p[2]);
  c.yaw_rad = p[3];
  if (p.size() > 4) c.pitch_rad = p[4];
  if (p.size() > 5) c.roll_rad = p[5];
  if (a.frames.empty()) c.speed_m_per_s = loop::ParseFinite(a.velocity, "--velocity");
  if (!a.angular_velocity.empty()) {
    if (!a.frames.empty()) throw std::invalid_argument("--angular-velocity: not with --frames (use --gyro)");
    const auto w = loop::ParseList(a.angular_velocity, "--angular-velocity", 3, 3);
    c.w_WB_B = Eigen::Vector3d(w[0], w[1], w[2]);
  }
  if (a.frames.empty()) c.sensor = a.sensor;
  if (c.sensor == "ideal" && (!a.camera.empty() || !a.flow.empty())) {
    throw std::invalid_argument(std::string(a.camera.empty() ? "--flow" : "--camera") +
                                ": only for --sensor rendered or --frames");
  }
  const double n = loop::ParseFinite(a.bearings, "--bearings");
  if (n < 4 || n != static_cast<double>(static_cast<long long>(n)) ||
      static_cast<long long>(n) % 4 != 0 || n > 1e6) {
    throw std::invalid_argument("--bearings: must be a positive multiple of 4 (got '" + a.bearings + "')");
  }
  c.sensor_params.bearings = static_cast<std::size_t>(n);
  if (!a.flow_noise.empty()) {
    c.sensor_params.noise_sigma_rad_per_s = loop::ParseFinite(a.flow_noise, "--flow-noise");
  }
  if (!a.flow_noise_rel.empty()) {
    c.sensor_params.noise_rel = loop::ParseFinite(a.flow_noise_rel, "--flow-noise-rel");
  }
  const double seed = loop::ParseFinite(a.seed, "--seed");
  if (seed < 0 || seed != static_cast<double>(static_cast<std::uint64_t>(seed))) {
    throw std::invalid_argument("--seed: expected a non-negative integer (got '" + a.seed + "')");
  }
  c.seed = static_cast<std::uint64_t>(seed);
  c.law.side = loop::ParseWallSide(a.side, "--side");
  c.preset = a.preset;
  if (a.distance.empty()) {
    c.law.distance_control = false;
  } else {
    const double d = loop::ParseFinite(a.distance, "--distance");
    if (!(d > 0)) throw std::invalid_argument("--distance: must be > 0 (got '" + a.distance + "')");
    c.law.distance_control = true;
    c.law.mu_ref_per_s = std::abs(c.speed_m_per_s) / d;
    if (!(c.law.mu_ref_per_s > 0)) {
      throw std::invalid_argument("--distance needs a non-zero --velocity");
    }
  }
  const loop::SenseResult r = loop::Sense(c);
  const std::filesystem::path out_dir =
      a.out.empty() ? loop::DefaultOutDir("sense") : std::filesystem::path(a.out);
  loop::OutputDir out(out_dir);
  loop::WriteSenseOutputs(c, r, out);
  out.Commit();
  const auto& f = r.rendered ? r.rendered->measured : r.measurement.flow;
  std::printf("%s: mu = %.6g 1/s, q = %.6g rad/s, E = %.6g, theta_r = %.6g rad, valid %.3f",
              out_dir.string().c_str(), r.command.mu_per_s, r.command.q, r.command.cost,
              r.command.theta_ref_rad, f.valid_fraction());
  if (r.rendered && c.frames.empty()) {
    std::printf(", RMS vs ideal %.1f %% of mean |ideal|", 100 * r.rendered->rms_fraction_vs_ideal);
  }
  std::printf("\n");
}

}  // namespace

void AddSenseCommand(CLI::App& app) {
  auto a = std::make_shared<SenseArgs>();
  CLI::App* sub = AddCommand(app, "sense", R"(
Make one measurement of the translational optic flow on the horizontal circle of
bearings at a pose in a world (ideal sensor: ray-cast ranges, exact flow; rotation
removed exactly), and run the 2D wall follower on it.
Writes circle.csv (alpha_rad,flow,valid; rad/s, anticlockwise positive) and
summary.json (mu, q, E, theta_r, valid fraction) into --out.
--sensor rendered renders two frames --dt apart with --camera, estimates --flow,
derotates with a gyro reading of --angular-velocity, and also writes frame0.png,
frame1.png, flow.png and circle.png (measured over ideal; RMS difference in summary).
--frames A B --camera SPEC --gyro WX,WY,WZ --dt DT: the same from two image files.
Example: wallflow sense --world long_wall --pose 0,0,1,0 --velocity 1 --out runs/s1
         wallflow sense --sensor rendered --world corridor --pose 5,0.25,1,0 --velocity 1
)", &a->config);
  auto* world = sub->add_option("--world", a->world, "Built-in world name or a mesh/YAML scene file")
                    ->capture_default_str();
  sub->add_option("--pose", a->pose,
                  "X,Y,Z,YAW[,PITCH,ROLL] (m, rad or deg suffix); R_WB = Rz(yaw) Ry(-pitch) Rx(roll);\n"
                  "required unless --frames");
  sub->add_option("--velocity", a->velocity, "Body speed V along body x (m/s); required unless --frames");
  sub->add_option("--angular-velocity", a->angular_velocity,
                  "WX,WY,WZ body rates (rad/s); the ideal sensor derotates exactly");
  sub->add_option("--sensor", a->sensor, "ideal or rendered")->capture_default_str();
  const loop::RenderedSensorParams defaults;
  sub->add_option("--camera", a->camera,
                  "Camera spec of the rendered sensor or of --frames (default " + defaults.camera + ")");
  std::string methods;
  for (const auto& m : vision::FlowMethodNames()) methods += (methods.empty() ? "" : ", ") + m;
  sub->add_option("--flow", a->flow, "Flow method: " + methods + " (default " + defaults.flow_method + ")");
  sub->add_option("--dt", a->dt, "Time between the two frames (s)")->capture_default_str();
  sub->add_option("--frames", a->frames, "Two image files A B instead of a world")
      ->expected(2)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  sub->add_option("--gyro", a->gyro, "WX,WY,WZ gyro reading for --frames (rad/s, body frame)");
  sub->add_option("--bearings", a->bearings, "Number of bearings N (multiple of 4)")
      ->capture_default_str();
  sub->add_option("--flow-noise", a->flow_noise, "Gaussian flow noise sigma (rad/s)");
  sub->add_option("--flow-noise-rel", a->flow_noise_rel, "Noise sigma as a fraction of mean |flow|");
  sub->add_option("--seed", a->seed, "Seed of the noise")->capture_default_str();
  sub->add_option("--side", a->side, "left, right or auto")->capture_default_str();
  sub->add_option("--preset", a->preset,
                  "The controller (as in wallflow sim): paper, robust, or auto (robust for "
                  "--sensor rendered and --frames, paper for ideal); one step, no believed wall yet")
      ->capture_default_str();
  sub->add_option("--distance", a->distance,
                  "Desired wall distance (m): enables distance regulation in theta_r");
  sub->add_option("--out", a->out, "Output folder (default: a fresh folder under runs/)");
  sub->callback([a, world] {
    a->world_given = world->count() > 0;
    Run(*a);
  });
}

}  // namespace wallflow::apps
