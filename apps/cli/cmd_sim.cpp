// `wallflow sim`: the 2D closed loop on the rendered or the ideal sensor.
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "apps/cli/cmd_sim3d.h"
#include "apps/cli/commands.h"
#include "apps/io/outputs.h"
#include "apps/io/parse.h"
#include "apps/io/progress.h"
#include "apps/run/sim_run.h"
#include "worlds/world.h"

namespace wallflow::apps {
namespace {

struct SimArgs {
  std::string config, world = "corner_room", start, height = "1", duration = "60s", seed = "1",
                      speed = "0.5", rate = "20", distance = "1", gain = "1", side = "auto",
                      bearings = "80", flow_noise, flow_noise_rel, radius = "0.2",
                      sensor = "rendered", out, log_every = "1", steering_gain = "2",
                      max_yaw_rate = "0", camera = "cylinder:360x48:60",
                      flow = "dis-fast", flow_threads = "1", image_noise = "0",
                      gyro_noise = "0", gyro_bias = "0,0,0", missing_flow = "on",
                      preset = "auto", max_triangles;
  // Expert overrides of the preset; empty: the preset's value.
  std::string antipode_policy, limit_mu_drop, lambda_on_regulated_mu, far_fit_ratio,
      side_hold_coverage, side_switch_ratio, gap_fill, gap_fill_edge, gap_fill_skip, gap_fill_gain,
      no_data, belief_filter, belief_min_coverage, looming_reflex;
  bool no_distance_control = false, no_progress = false, no_map = false, video = false;
};

std::string WorldList() {
  std::string s;
  for (const auto& n : worlds::BuiltinWorldNames()) s += (s.empty() ? "" : ", ") + n;
  return s;
}

using loop::ParseCount;

std::optional<bool> ParseOnOff(const std::string& text, const char* option) {
  if (text.empty()) return std::nullopt;
  if (text == "on") return true;
  if (text == "off") return false;
  throw std::invalid_argument(std::string(option) + ": expected on or off, got '" + text + "'");
}

std::optional<double> ParseOptional(const std::string& text, const char* option) {
  if (text.empty()) return std::nullopt;
  return loop::ParseFinite(text, option);
}

/// The expert overrides of the controller's preset (loop::SimConfig), each option
/// named as its field.
void SetControllerOverrides(const SimArgs& a, loop::SimConfig* c) {
  if (!a.antipode_policy.empty()) {
    c->antipode_policy = loop::ParseAntipodePolicy(a.antipode_policy, "--antipode-policy");
  }
  c->limit_mu_drop = ParseOnOff(a.limit_mu_drop, "--limit-mu-drop");
  c->lambda_on_regulated_mu = ParseOnOff(a.lambda_on_regulated_mu, "--lambda-on-regulated-mu");
  c->far_fit_ratio = ParseOptional(a.far_fit_ratio, "--far-fit-ratio");
  c->side_hold_coverage = ParseOptional(a.side_hold_coverage, "--side-hold-coverage");
  c->side_switch_ratio = ParseOptional(a.side_switch_ratio, "--side-switch-ratio");
  c->gap_fill_max_deg = ParseOptional(a.gap_fill, "--gap-fill");
  c->gap_fill_edge_deg = ParseOptional(a.gap_fill_edge, "--gap-fill-edge");
  c->gap_fill_skip_deg = ParseOptional(a.gap_fill_skip, "--gap-fill-skip");
  c->gap_fill_max_gain = ParseOptional(a.gap_fill_gain, "--gap-fill-gain");
  if (!a.no_data.empty()) c->no_data = loop::ParseNoDataAction(a.no_data, "--no-data");
  c->belief_filter = ParseOnOff(a.belief_filter, "--belief-filter");
  c->belief_min_coverage = ParseOptional(a.belief_min_coverage, "--belief-min-coverage");
  c->looming_reflex = ParseOnOff(a.looming_reflex, "--looming-reflex");
}

void Run(const SimArgs& a) {
  loop::SimConfig c;
  c.world = a.world;
  if (!a.max_triangles.empty()) c.max_triangles = ParseCount(a.max_triangles, "--max-triangles", false);
  if (!a.start.empty()) {
    const auto v = loop::ParseList(a.start, "--start", 3, 3, 2);
    c.start = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  c.height_m = loop::ParseFinite(a.height, "--height");
  c.duration_s = loop::ParseDurationS(a.duration, "--duration");
  c.seed = ParseCount(a.seed, "--seed", true);
  c.speed_m_per_s = loop::ParseFinite(a.speed, "--speed");
  c.rate_hz = loop::ParseFinite(a.rate, "--rate");
  c.distance_m = loop::ParseFinite(a.distance, "--distance");
  c.gain_k_s = loop::ParseFinite(a.gain, "--gain");
  c.distance_control = !a.no_distance_control;
  c.side = loop::ParseWallSide(a.side, "--side");
  c.bearings = ParseCount(a.bearings, "--bearings", false);
  if (!a.flow_noise.empty()) c.flow_noise_rad_per_s = loop::ParseFinite(a.flow_noise, "--flow-noise");
  if (!a.flow_noise_rel.empty()) {
    c.flow_noise_rel = loop::ParseFinite(a.flow_noise_rel, "--flow-noise-rel");
  }
  c.radius_m = loop::ParseFinite(a.radius, "--radius");
  c.steering_gain = loop::ParseFinite(a.steering_gain, "--steering-gain");
  c.max_yaw_rate_rad_per_s = loop::ParseFinite(a.max_yaw_rate, "--max-yaw-rate");
  c.sensor = a.sensor;
  c.camera = a.camera;
  c.flow_method = a.flow;
  c.flow_threads = static_cast<int>(ParseCount(a.flow_threads, "--flow-threads", false));
  c.image_noise_grey_levels = loop::ParseFinite(a.image_noise, "--image-noise");
  c.gyro_noise_rad_per_s = loop::ParseFinite(a.gyro_noise, "--gyro-noise");
  {
    const auto b = loop::ParseList(a.gyro_bias, "--gyro-bias", 1, 3);
    c.gyro_bias_rad_per_s = b.size() == 1 ? Eigen::Vector3d(0, 0, b[0])
                                          : Eigen::Vector3d(b[0], b[1], b[2]);
    if (b.size() == 2) throw std::invalid_argument("--gyro-bias: expected Z or X,Y,Z (rad/s), got '" + a.gyro_bias + "'");
  }
  if (a.missing_flow == "on") {
    c.missing_flow = true;
  } else if (a.missing_flow == "off") {
    c.missing_flow = false;
  } else {
    throw std::invalid_argument("--missing-flow: expected on or off, got '" + a.missing_flow + "'");
  }

  c.preset = a.preset;
  SetControllerOverrides(a, &c);

  loop::SimRunOptions o;
  o.log_every = static_cast<std::int64_t>(ParseCount(a.log_every, "--log-every", false));
  o.out_dir = a.out.empty() ? loop::DefaultOutDir("sim") : std::filesystem::path(a.out);
  o.progress = !a.no_progress && loop::ProgressBar::StderrIsTerminal();
  o.write_map = !a.no_map;
  o.write_video = a.video;
  loop::InstallSigintHandler();
  o.should_stop = [] { return loop::SigintRequested(); };

  loop::CheckAtLeastOneStep(c.duration_s, c.rate_hz);
  loop::ValidateSimConfig(c);
  const auto summary = loop::RunSim(c, o);
  std::printf("%s sensor in %s: %lld steps, %.1f s simulated in %.2f s wall (%.0f steps/s), "
              "%lld collisions, min clearance %.3f m, rms distance error %.3f m%s\n",
              c.sensor.c_str(), summary["world"].get<std::string>().c_str(),
              static_cast<long long>(summary["steps"].get<std::int64_t>()),
              summary["sim_time_s"].get<double>(), summary["wall_time_s"].get<double>(),
              summary["steps_per_s"].get<double>(),
              static_cast<long long>(summary["collisions"].get<std::int64_t>()),
              summary["min_clearance_m"].get<double>(),
              summary["rms_distance_error_m"].get<double>(),
              summary["interrupted"].get<bool>() ? " (interrupted)" : "");
  std::printf("outputs in %s: trajectory.csv, summary.json%s%s\n", o.out_dir.string().c_str(),
              o.write_map ? ", map.png, clearance.png" : "", o.write_video ? ", video.mp4" : "");
}

/// The rendered sensor's options (camera, flow, image and gyro noise).
void AddRenderedSensorOptions(CLI::App* sub, SimArgs* a) {
  sub->add_option("--camera", a->camera, "Rendered sensor: camera spec (see `wallflow render`)")
      ->capture_default_str();
  sub->add_option("--flow", a->flow, "Rendered sensor: optic-flow method")->capture_default_str();
  sub->add_option("--flow-threads", a->flow_threads, "Rendered sensor: OpenCV threads of the flow")
      ->capture_default_str();
  sub->add_option("--image-noise", a->image_noise,
                  "Rendered sensor: Gaussian noise on each frame (8-bit grey levels)")
      ->capture_default_str();
  sub->add_option("--gyro-noise", a->gyro_noise,
                  "Rendered sensor: gyro white noise per axis and reading (rad/s)")
      ->capture_default_str();
  sub->add_option("--gyro-bias", a->gyro_bias,
                  "Rendered sensor: constant gyro bias, Z or X,Y,Z (rad/s, body frame)")
      ->capture_default_str();
}

/// The expert overrides of the controller preset.
void AddControllerOverrides(CLI::App* sub, SimArgs* a) {
  // Expert overrides, named as the fields of control::MissingFlowPolicy2DParams and
  // control::WallEstimator2DParams; each kept because a preset uses it.
  const char* expert = "Expert override of the preset (docs/closed-loop.md): ";
  sub->add_option("--antipode-policy", a->antipode_policy,
                  std::string(expert) + "kappa with one ray of a pair unmeasured: both (drop the "
                  "pair; paper) or believed (keep the measured half unless the missing ray lies on "
                  "the believed wall; robust)");
  sub->add_option("--limit-mu-drop", a->limit_mu_drop,
                  std::string(expert) + "on: distance regulation on max(mu, the kinematic floor "
                  "mu / (1 + mu dt)) (both presets), off: on the measured mu");
  sub->add_option("--lambda-on-regulated-mu", a->lambda_on_regulated_mu,
                  std::string(expert) + "on: eq (3) normalised by that bounded mu too (robust), "
                  "off (paper)");
  sub->add_option("--far-fit-ratio", a->far_fit_ratio,
                  std::string(expert) + "a fit whose mu is below this times the kinematic floor is "
                  "of a farther wall: keep the believed side and belief (robust 0.7, paper 0 = off)");
  sub->add_option("--side-hold-coverage", a->side_hold_coverage,
                  std::string(expert) + "below this fit coverage the left/right switch keeps the "
                  "believed side (robust 0.3, paper 0 = off)");
  sub->add_option("--side-switch-ratio", a->side_switch_ratio,
                  std::string(expert) + "hysteresis of the left/right switch: move to the other "
                  "side only where its cost E is below this fraction of the believed side's "
                  "(paper 1 = the smaller E)");
  sub->add_option("--gap-fill", a->gap_fill,
                  std::string(expert) + "fill each run of unmeasured bearings up to this wide "
                  "(degrees) with the flow of the plane through its measured edges (robust 170, "
                  "paper 0 = off)");
  sub->add_option("--gap-fill-edge", a->gap_fill_edge,
                  std::string(expert) + "the measured bearings either side of a gap the plane is "
                  "fitted to (degrees, both presets 9)");
  sub->add_option("--gap-fill-skip", a->gap_fill_skip,
                  std::string(expert) + "pass over the measured bearings this near a gap when "
                  "fitting its plane, where a side has enough beyond them (degrees, both "
                  "presets 0)");
  sub->add_option("--gap-fill-gain", a->gap_fill_gain,
                  std::string(expert) + "fill a gap's bearing only where the plane's flow is known "
                  "to within this many times one edge sample's noise (0 = no bound)");
  sub->add_option("--no-data", a->no_data,
                  std::string(expert) + "with no usable sample: straight (q = 0; paper) or belief "
                  "(the law on the believed wall; robust)");
  sub->add_option("--belief-filter", a->belief_filter,
                  std::string(expert) + "on: the believed wall is a Kalman filter of the fits "
                  "(robust), off: the last fit (paper)");
  sub->add_option("--belief-min-coverage", a->belief_min_coverage,
                  std::string(expert) + "fits below this coverage do not enter the believed wall "
                  "(robust 0.1, paper 0)");
  sub->add_option("--looming-reflex", a->looming_reflex,
                  "on: turn away when the flow around the heading looms (a surface ahead nearer "
                  "than --distance; docs/generalization.md); off (both presets)");
}

}  // namespace

void AddSimCommand(CLI::App& app) {
  auto a = std::make_shared<SimArgs>();
  CLI::App* sub = AddCommand(app, "sim", R"(
Fly the paper's 2D closed loop: a unicycle at constant speed, level at --height, steered
by the wide-field wall follower. --sensor rendered (the default): each step renders the
--camera image, estimates optic flow (--flow) against the previous frame, derotates it
with a simulated gyro and resamples it onto --bearings directions; --sensor ideal: exact
translational flow at the bearings (the paper's simulator), optionally with noise.
With no arguments: 60 s with the rendered sensor in the built-in corner_room.
Writes trajectory.csv, summary.json, map.png (and video.mp4 with --video) into --out.
A collision is counted when the vehicle's disc (--radius) touches a wall; the vehicle then
bounces (heading mirrored about the wall normal, pushed out) and flies on.
Ctrl-C stops cleanly: the outputs hold every completed step and "interrupted": true.
Example: wallflow sim --world corridor --duration 20min --distance 1.2 --out runs/c1
)", &a->config);
  sub->add_option("--world", a->world,
                  "Built-in world (" + WorldList() + ") or a mesh/YAML scene file")
      ->capture_default_str();
  sub->add_option("--max-triangles", a->max_triangles,
                  "Most triangles the world may have (default 4,000,000, kMaxWorldTriangles; up to 1e9 "
                  "where the memory allows: about 150 bytes a triangle)");
  sub->add_option("--start", a->start,
                  "Start pose X,Y,YAW (m, m, rad or deg suffix); default: the world's start");
  sub->add_option("--height", a->height, "Flight height z (m)")->capture_default_str();
  sub->add_option("--duration", a->duration, "Simulated time: 90s, 20min, 1.5h, 12h or seconds")
      ->capture_default_str();
  sub->add_option("--seed", a->seed, "Seed of the flow noise (integer)")->capture_default_str();
  sub->add_option("--speed", a->speed, "Forward speed v (m/s), > 0")->capture_default_str();
  sub->add_option("--rate", a->rate, "Control rate (Hz)")->capture_default_str();
  sub->add_option("--distance", a->distance,
                  "Desired wall distance d (m); sets mu_r = speed / distance")
      ->capture_default_str();
  sub->add_option("--gain", a->gain, "k (s) of the distance regulation theta_r = atan(k (mu_r - mu))")
      ->capture_default_str();
  sub->add_flag("--no-distance-control", a->no_distance_control,
                "Pure wall tracking: theta_r = 0 (left) or pi (right), no distance regulation");
  sub->add_option("--side", a->side,
                  "Wall to follow: left (theta_r = 0), right (pi), auto (the smaller E)")
      ->capture_default_str();
  sub->add_option("--bearings", a->bearings, "Number of bearings N (multiple of 4)")
      ->capture_default_str();
  sub->add_option("--flow-noise", a->flow_noise, "Gaussian flow noise sigma (rad/s)");
  sub->add_option("--flow-noise-rel", a->flow_noise_rel,
                  "Gaussian flow noise sigma as a fraction of the mean |flow| of each measurement "
                  "(the paper's 0.003/0.0258 = 0.116)");
  sub->add_option("--radius", a->radius, "Vehicle radius for collisions (m)")->capture_default_str();
  sub->add_option("--steering-gain", a->steering_gain, "yaw rate = gain * q")->capture_default_str();
  sub->add_option("--max-yaw-rate", a->max_yaw_rate, "Yaw-rate limit (rad/s), 0 = none")
      ->capture_default_str();
  sub->add_option("--sensor", a->sensor,
                  "Flow sensor: rendered (camera + optic flow) or ideal (exact flow)")
      ->capture_default_str();
  AddRenderedSensorOptions(sub, a.get());
  sub->add_option("--missing-flow", a->missing_flow,
                  "on: mask samples without flow (the Section 3 form and the preset's missing-flow "
                  "policy); off: feed them as zero flow, the policy off (kept to show what the mask "
                  "is worth: docs/closed-loop.md)")
      ->capture_default_str();
  sub->add_option("--preset", a->preset,
                  "The controller: paper (the paper's law, straight on without data, the last fit "
                  "as the believed wall, the kinematic mu floor), robust (the missing-flow policy "
                  "and the filtered belief for camera flow), auto (paper for --sensor ideal, robust "
                  "for rendered). docs/closed-loop.md")
      ->capture_default_str();
  AddControllerOverrides(sub, a.get());
  sub->add_flag("--video", a->video,
                "Also write video.mp4 (panorama, colour flow, circle flow vs. ideal, top view)");
  sub->add_option("--out", a->out, "Output folder (default: a fresh folder under runs/)");
  sub->add_option("--log-every", a->log_every, "Write every n-th step to trajectory.csv")
      ->capture_default_str();
  sub->add_flag("--no-progress", a->no_progress, "No progress bar even on a terminal");
  sub->add_flag("--no-map", a->no_map, "Skip map.png");
  const auto run_3d = AddSim3DOptions(sub);  // --controller 3d (apps/cli/cmd_sim3d.h)
  sub->callback([a, run_3d] {
    if (!run_3d()) Run(*a);
  });
}

}  // namespace wallflow::apps
