#include "apps/run/sense_run.h"

#include "render/image_io.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/sim/closed_loop.h"
#include "apps/io/plots.h"
#include "control/frames.h"
#include "render/scene.h"
#include "vision/camera_model.h"
#include "vision/flow_colour.h"
#include "vision/flow_estimator.h"
#include "vision/panorama.h"
#include "vision/resampling.h"

namespace wallflow::loop {
namespace {

/// Closest a sensed pose may be to a surface (m).
constexpr double kMinSenseClearance_m = 1e-3;

void CheckDt(double dt_s) {
  if (!std::isfinite(dt_s) || !(dt_s > 0)) {
    throw std::invalid_argument(fmt::format("--dt: must be a finite time > 0 s, got {}", dt_s));
  }
}

/// The rendered sensor's params with the sense command's bearing count.
RenderedSensorParams RenderedParams(const SenseConfig& c) {
  RenderedSensorParams p = c.rendered;
  p.circle.bearings = c.sensor_params.bearings;
  return p;
}

/// The --frames path: flow between two image files, no world.
SenseResult SenseFrames(const SenseConfig& c) {
  if (c.frames.size() != 2) {
    throw std::invalid_argument(
        fmt::format("--frames: needs exactly two image files, got {}", c.frames.size()));
  }
  CheckDt(c.dt_s);
  if (!c.gyro_w_WB_B.allFinite()) throw std::invalid_argument("--gyro: values must be finite");
  const RenderedSensorParams p = RenderedParams(c);
  const vision::CameraRig rig{vision::CameraModel::Parse(p.camera), p.R_BC};
  auto estimator = vision::MakeFlowEstimator(p.flow_method, {p.flow_threads});
  const cv::Mat g0 = render::ReadGreyImage(c.frames[0], "--frames");
  const cv::Mat g1 = render::ReadGreyImage(c.frames[1], "--frames");
  for (std::size_t k = 0; k < 2; ++k) {
    const cv::Mat& g = k == 0 ? g0 : g1;
    if (g.cols != rig.model.width() || g.rows != rig.model.height()) {
      throw std::invalid_argument(fmt::format("--frames: '{}' is {}x{} but --camera '{}' is {}x{}",
                                              c.frames[k], g.cols, g.rows, p.camera,
                                              rig.model.width(), rig.model.height()));
    }
  }
  control::WallController2D controller(control::PresetParams(ResolvePreset(c), c.law));
  const vision::CircleResampler resampler(rig, p.circle);
  vision::CameraFlowParams flow_params = p.camera_flow;
  // Image files come from a camera whose noise is unknown: the validity default's.
  flow_params.validity.noise_grey_levels = vision::ValidityParams{}.noise_grey_levels;
  vision::CameraFlow camera_flow(rig.model, std::move(estimator), flow_params);
  SenseResult r;
  r.world_name = "";
  RenderedSense& s = r.rendered.emplace();
  s.pixel_flow = camera_flow.Estimate(g0, g1);
  s.gyro_w_WB_B = c.gyro_w_WB_B;
  s.measured = resampler.Resample(s.pixel_flow, c.dt_s, c.gyro_w_WB_B);
  s.frame0 = g0;
  s.frame1 = g1;
  s.rms_fraction_vs_ideal = std::numeric_limits<double>::quiet_NaN();
  r.measurement.flow = control::CircleFlow(s.measured.size());
  std::fill(r.measurement.flow.valid.begin(), r.measurement.flow.valid.end(), 0);
  r.command =
      controller.Step(s.measured, c.gyro_w_WB_B.z(), std::abs(c.speed_m_per_s), c.dt_s).command;
  r.clearance_m = std::numeric_limits<double>::quiet_NaN();
  return r;
}

/// circle.png: the measured circle flow (red dots, valid bearings; grey crosses
/// on the zero line where invalid) over the ideal sensor's (blue line) if given.
cv::Mat DrawCircle(const control::CircleFlow& measured, const control::CircleFlow* ideal,
                   const std::string& title) {
  const int W = 900, H = 420, left = 70, right = 20, top = 40, bottom = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double lo = 0, hi = 0;
  auto extend = [&](const control::CircleFlow& f) {
    for (std::size_t i = 0; i < f.size(); ++i) {
      if (!f.valid[i] || !std::isfinite(f.flow_rad_per_s[i])) continue;
      lo = std::min(lo, f.flow_rad_per_s[i]);
      hi = std::max(hi, f.flow_rad_per_s[i]);
    }
  };
  extend(measured);
  if (ideal) extend(*ideal);
  if (hi - lo < 1e-9) { lo -= 1; hi += 1; }
  const double pad = 0.08 * (hi - lo);
  lo -= pad;
  hi += pad;
  const double two_pi = 2 * M_PI;
  auto X = [&](double a) { return left + static_cast<int>(std::lround(a / two_pi * (W - left - right))); };
  auto Y = [&](double v) {
    return top + static_cast<int>(std::lround((hi - v) / (hi - lo) * (H - top - bottom)));
  };
  const cv::Scalar black(0, 0, 0), grey(160, 160, 160), blue(200, 80, 0), red(0, 0, 220);
  cv::rectangle(img, {left, top}, {W - right, H - bottom}, black, 1);
  cv::line(img, {left, Y(0)}, {W - right, Y(0)}, grey, 1);
  const char* xt[] = {"0", "pi/2", "pi", "3pi/2", "2pi"};
  for (int k = 0; k <= 4; ++k) {
    const int x = X(k * M_PI / 2);
    cv::line(img, {x, H - bottom}, {x, H - bottom + 5}, black, 1);
    cv::putText(img, xt[k], {x - 12, H - bottom + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  }
  for (int k = 0; k <= 4; ++k) {
    const double v = lo + (hi - lo) * k / 4.0;
    cv::putText(img, fmt::format("{:.3g}", v), {4, Y(v) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1,
                cv::LINE_AA);
  }
  cv::putText(img, "bearing alpha (rad)", {W / 2 - 70, H - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
              cv::LINE_AA);
  cv::putText(img, title, {left, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1, cv::LINE_AA);
  if (ideal) {
    for (std::size_t i = 0; i + 1 < ideal->size(); ++i) {
      if (!ideal->valid[i] || !ideal->valid[i + 1]) continue;
      cv::line(img, {X(ideal->grid.alpha_rad(i)), Y(ideal->flow_rad_per_s[i])},
               {X(ideal->grid.alpha_rad(i + 1)), Y(ideal->flow_rad_per_s[i + 1])}, blue, 2, cv::LINE_AA);
    }
  }
  for (std::size_t i = 0; i < measured.size(); ++i) {
    const int x = X(measured.grid.alpha_rad(i));
    if (measured.valid[i] && std::isfinite(measured.flow_rad_per_s[i])) {
      cv::circle(img, {x, Y(measured.flow_rad_per_s[i])}, 3, red, cv::FILLED, cv::LINE_AA);
    } else {
      const int y = Y(0);
      cv::line(img, {x - 3, y - 3}, {x + 3, y + 3}, grey, 1);
      cv::line(img, {x - 3, y + 3}, {x + 3, y - 3}, grey, 1);
    }
  }
  int ly = top + 18;
  cv::circle(img, {W - right - 190, ly - 4}, 3, red, cv::FILLED, cv::LINE_AA);
  cv::putText(img, "measured (rad/s)", {W - right - 180, ly}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
              cv::LINE_AA);
  ly += 18;
  cv::putText(img, "x  invalid", {W - right - 194, ly}, cv::FONT_HERSHEY_SIMPLEX, 0.45, grey, 1, cv::LINE_AA);
  if (ideal) {
    ly += 18;
    cv::line(img, {W - right - 196, ly - 4}, {W - right - 184, ly - 4}, blue, 2);
    cv::putText(img, "ideal (true)", {W - right - 180, ly}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1,
                cv::LINE_AA);
  }
  return img;
}

}  // namespace

double RmsFractionVsIdeal(const control::CircleFlow& measured, const control::CircleFlow& ideal,
                          std::size_t* compared) {
  if (measured.size() != ideal.size()) {
    throw std::invalid_argument(fmt::format("RmsFractionVsIdeal: {} measured bearings vs {} ideal",
                                            measured.size(), ideal.size()));
  }
  double sq = 0, abs_sum = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < ideal.size(); ++i) {
    if (!measured.valid[i] || !ideal.valid[i]) continue;
    const double d = measured.flow_rad_per_s[i] - ideal.flow_rad_per_s[i];
    sq += d * d;
    abs_sum += std::abs(ideal.flow_rad_per_s[i]);
    ++n;
  }
  if (compared) *compared = n;
  if (n == 0 || !(abs_sum > 0)) return std::numeric_limits<double>::quiet_NaN();
  return std::sqrt(sq / n) / (abs_sum / n);
}

control::ControllerPreset ResolvePreset(const SenseConfig& c) {
  if (c.preset != "auto") return control::ParseControllerPreset(c.preset, "--preset");
  return c.sensor == "rendered" || !c.frames.empty() ? control::ControllerPreset::kRobust
                                                     : control::ControllerPreset::kPaper;
}

SenseResult Sense(const SenseConfig& c) {
  if (!c.frames.empty()) return SenseFrames(c);
  if (c.sensor != "ideal" && c.sensor != "rendered") {
    throw std::invalid_argument(fmt::format("--sensor: expected ideal or rendered, got '{}'", c.sensor));
  }
  const bool rendered = c.sensor == "rendered";
  if (rendered) {
    CheckDt(c.dt_s);
    if (c.sensor_params.noise_sigma_rad_per_s != 0 || c.sensor_params.noise_rel != 0) {
      throw std::invalid_argument("--flow-noise/--flow-noise-rel: only for --sensor ideal");
    }
  }
  if (!c.p_WB.allFinite() || !std::isfinite(c.yaw_rad) || !std::isfinite(c.pitch_rad) ||
      !std::isfinite(c.roll_rad)) {
    throw std::invalid_argument("--pose: values must be finite");
  }
  if (!std::isfinite(c.speed_m_per_s)) {
    throw std::invalid_argument(fmt::format("--velocity: must be finite, got {}", c.speed_m_per_s));
  }
  if (!c.w_WB_B.allFinite()) throw std::invalid_argument("--angular-velocity: values must be finite");
  // Validates its parameters and the preset.
  control::WallController2D controller(control::PresetParams(ResolvePreset(c), c.law));
  const worlds::World world = worlds::LoadWorld(c.world);
  const render::Scene scene(world.meshes, world.materials);
  // On a surface a bearing sees range 0 and its flow v/d is not defined.
  if (const double clearance = scene.Clearance(c.p_WB); !(clearance >= kMinSenseClearance_m)) {
    throw std::invalid_argument(fmt::format(
        "--pose: ({:g}, {:g}, {:g}) is {:g} m from a surface of {}, closer than "
        "kMinSenseClearance_m = {:g} m: optic flow is not defined there",
        c.p_WB.x(), c.p_WB.y(), c.p_WB.z(), clearance, world.name, kMinSenseClearance_m));
  }
  const render::IdealSensor2D sensor(scene, c.sensor_params);
  std::mt19937_64 rng(c.seed);
  SenseResult r;
  r.world_name = world.name;
  const Eigen::Matrix3d R_WB = RotationFromYawPitchRoll(c.yaw_rad, c.pitch_rad, c.roll_rad);
  const Eigen::Vector3d v_WB_B(c.speed_m_per_s, 0, 0);
  r.measurement = sensor.Measure(R_WB, c.p_WB, v_WB_B, rng);
  if (rendered) {
    RenderedSensorParams p = RenderedParams(c);
    p.seed = c.seed;
    RenderedSensor2D rs(scene, p);
    Eigen::Isometry3d X_WB0 = Eigen::Isometry3d::Identity();
    X_WB0.linear() = R_WB;
    X_WB0.translation() = c.p_WB;
    const Eigen::Isometry3d X_WB1 = RenderedSensor2D::MovedPose(X_WB0, v_WB_B, c.w_WB_B, c.dt_s);
    RenderedMeasurement m = rs.Measure(X_WB0, X_WB1, c.w_WB_B, c.dt_s);
    RenderedSense& s = r.rendered.emplace();
    s.measured = m.flow;
    s.pixel_flow = std::move(m.pixel_flow);
    s.frame0 = m.frame0.bgr;
    s.frame1 = m.frame1.bgr;
    s.gyro_w_WB_B = m.gyro_w_WB_B;
    s.rms_fraction_vs_ideal = RmsFractionVsIdeal(s.measured, r.measurement.flow, &s.compared_bearings);
    r.command = controller.Step(s.measured, s.gyro_w_WB_B.z(), std::abs(c.speed_m_per_s), c.dt_s)
                    .command;
  } else {
    r.command =
        controller.Step(r.measurement.flow, c.w_WB_B.z(), std::abs(c.speed_m_per_s), c.dt_s)
            .command;
  }
  r.clearance_m = scene.Clearance(c.p_WB);
  return r;
}

void WriteSenseOutputs(const SenseConfig& c, const SenseResult& r, const OutputDir& out) {
  const bool frames = !c.frames.empty();
  const auto& f = r.rendered ? r.rendered->measured : r.measurement.flow;
  std::string csv = "alpha_rad,flow,valid\n";
  for (std::size_t i = 0; i < f.size(); ++i) {
    csv += fmt::format("{:.17g},{:.17g},{}\n", f.grid.alpha_rad(i), f.flow_rad_per_s[i],
                       f.valid[i] ? 1 : 0);
  }
  WriteFileAtomic(out.Path("circle.csv"), csv);
  const auto& k = r.command;
  nlohmann::ordered_json j;
  auto number_or_null = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  if (frames) {
    j["frames"] = c.frames;
    j["sensor"] = "frames";
  } else {
    j["world"] = r.world_name;
    j["sensor"] = c.sensor;
    j["pose"] = {c.p_WB.x(), c.p_WB.y(), c.p_WB.z(), c.yaw_rad, c.pitch_rad, c.roll_rad};
    j["velocity_m_per_s"] = c.speed_m_per_s;
    j["angular_velocity_rad_per_s"] = {c.w_WB_B.x(), c.w_WB_B.y(), c.w_WB_B.z()};
  }
  if (r.rendered) {
    const RenderedSense& s = *r.rendered;
    j["camera"] = c.rendered.camera;
    j["flow_method"] = c.rendered.flow_method;
    j["dt_s"] = c.dt_s;
    j["gyro_rad_per_s"] = {s.gyro_w_WB_B.x(), s.gyro_w_WB_B.y(), s.gyro_w_WB_B.z()};
    j["derotation"] = "gyro reading, through the camera model";
    if (!frames) {
      j["rms_fraction_vs_ideal"] = number_or_null(s.rms_fraction_vs_ideal);
      j["compared_bearings"] = s.compared_bearings;
      j["ideal_valid_fraction"] = r.measurement.flow.valid_fraction();
    }
  } else {
    j["derotation"] = "exact (ideal sensor: rotational flow removed)";
  }
  j["preset"] = control::ControllerPresetName(ResolvePreset(c));
  j["bearings"] = f.size();
  j["mu"] = k.mu_per_s;
  j["q"] = k.q;
  j["yaw_rate_rad_per_s"] = k.yaw_rate_rad_per_s;
  j["E"] = k.cost;
  j["theta_r"] = k.theta_ref_rad;
  j["side"] = WallSideName(k.side);
  j["flow_available"] = k.flow_available;
  j["valid_fraction"] = f.valid_fraction();
  j["usable_fraction"] = k.usable_fraction;
  if (!frames) {
    if (!r.rendered) j["noise_sigma_rad_per_s"] = r.measurement.noise_sigma_rad_per_s;
    j["clearance_m"] = r.clearance_m;
    j["seed"] = c.seed;
  }
  WriteFileAtomic(out.Path("summary.json"), j.dump(2) + "\n");
  if (!r.rendered) return;
  const RenderedSense& s = *r.rendered;
  if (!frames) {
    WriteFileAtomic(out.Path("frame0.png"), EncodePng(s.frame0));
    WriteFileAtomic(out.Path("frame1.png"), EncodePng(s.frame1));
  }
  WriteFileAtomic(out.Path("flow.png"),
                  EncodePng(vision::FlowToColour(s.pixel_flow.flow_px_per_frame, s.pixel_flow.valid)));
  const std::string title =
      frames ? fmt::format("circle flow from {} ({}), derotated, valid {:.0f} %", c.rendered.flow_method,
                           c.rendered.camera, 100 * f.valid_fraction())
             : fmt::format("{} at ({:.2f}, {:.2f}): {} ({}) vs ideal, RMS {:.1f} % of mean |ideal|",
                           r.world_name, c.p_WB.x(), c.p_WB.y(), c.rendered.flow_method,
                           c.rendered.camera, 100 * s.rms_fraction_vs_ideal);
  WriteFileAtomic(out.Path("circle.png"),
                  EncodePng(DrawCircle(f, frames ? nullptr : &r.measurement.flow, title)));
}

}  // namespace wallflow::loop
