// `wallflow flow`: one dense optic-flow estimator on two image files, the
// vision stage on its own: flow.flo (Middlebury), flow.png (colour wheel),
// summary.json (and the endpoint error when --truth is given).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "apps/cli/commands.h"
#include "apps/io/outputs.h"
#include "apps/io/parse.h"
#include "render/image_io.h"
#include "vision/camera_model.h"
#include "vision/flow_colour.h"
#include "vision/flow_estimator.h"
#include "vision/flow_metrics.h"
#include "vision/panorama.h"

namespace wallflow::apps {
namespace {

struct FlowArgs {
  std::string config;
  std::vector<std::string> frames;
  std::string method = "dis-fast", camera, truth, threads = "1", out;
};

void Run(const FlowArgs& a) {
  if (a.frames.size() != 2) {
    throw std::invalid_argument(
        fmt::format("--frames: needs exactly two image files, got {}", a.frames.size()));
  }
  const double threads = loop::ParseFinite(a.threads, "--threads");
  if (threads < 1 || threads > 256 || threads != std::floor(threads)) {
    throw std::invalid_argument(fmt::format("--threads: must be an integer in 1..256 (got '{}')", a.threads));
  }
  // Validate everything before anything is computed or written.
  auto estimator = vision::MakeFlowEstimator(a.method, {static_cast<int>(threads)});
  const cv::Mat g0 = render::ReadGreyImage(a.frames[0], "--frames");
  const cv::Mat g1 = render::ReadGreyImage(a.frames[1], "--frames");
  if (g0.size() != g1.size()) {
    throw std::invalid_argument(fmt::format("--frames: '{}' is {}x{} but '{}' is {}x{}", a.frames[0],
                                            g0.cols, g0.rows, a.frames[1], g1.cols, g1.rows));
  }
  cv::Mat truth;
  if (!a.truth.empty()) {
    truth = render::ReadFlo(a.truth);
    if (truth.size() != g0.size()) {
      throw std::invalid_argument(fmt::format("--truth: '{}' is {}x{} but the frames are {}x{}",
                                              a.truth, truth.cols, truth.rows, g0.cols, g0.rows));
    }
  }
  std::unique_ptr<vision::CameraFlow> camera_flow;
  if (!a.camera.empty()) {
    const auto cam = vision::CameraModel::Parse(a.camera);
    if (cam.width() != g0.cols || cam.height() != g0.rows) {
      throw std::invalid_argument(fmt::format("--camera: '{}' is {}x{} but '{}' is {}x{}", a.camera,
                                              cam.width(), cam.height(), a.frames[0], g0.cols, g0.rows));
    }
    camera_flow = std::make_unique<vision::CameraFlow>(cam, std::move(estimator));
  } else if (g0.cols < estimator->min_side_px() || g0.rows < estimator->min_side_px()) {
    throw std::invalid_argument(fmt::format("--frames: '{}' is {}x{}, too small for {} (each side >= {} px)",
                                            a.frames[0], g0.cols, g0.rows, a.method,
                                            estimator->min_side_px()));
  }
  const std::filesystem::path out_dir =
      a.out.empty() ? loop::DefaultOutDir("flow") : std::filesystem::path(a.out);

  const auto t0 = std::chrono::steady_clock::now();
  const vision::PixelFlow flow = camera_flow ? camera_flow->Estimate(g0, g1) : estimator->Estimate(g0, g1);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

  nlohmann::json summary = {{"method", a.method},          {"frames", a.frames},
                            {"width", g0.cols},            {"height", g0.rows},
                            {"camera", a.camera},          {"threads", static_cast<int>(threads)},
                            {"time_ms", ms},
                            {"valid_fraction", cv::countNonZero(flow.valid) / double(flow.valid.total())}};
  if (!truth.empty()) {
    const vision::EndpointError all = vision::ComputeEndpointError(flow.flow_px_per_frame, truth);
    const vision::EndpointError valid =
        vision::ComputeEndpointError(flow.flow_px_per_frame, truth, flow.valid);
    summary["truth"] = a.truth;
    summary["epe_mean_px"] = all.mean_px;
    summary["epe_rms_px"] = all.rms_px;
    summary["epe_pixels"] = all.count;
    summary["epe_valid_mean_px"] = valid.mean_px;
    summary["epe_valid_rms_px"] = valid.rms_px;
    summary["epe_valid_pixels"] = valid.count;
  }
  loop::OutputDir out(out_dir);
  // Without --camera every pixel has a flow value (validity is texture only
  // with a camera); .flo marks the rest unknown.
  render::WriteFlo(out.Path("flow.flo").string(), flow.flow_px_per_frame,
                   camera_flow ? flow.valid : cv::Mat());
  render::WritePng(out.Path("flow.png").string(),
                   vision::FlowToColour(flow.flow_px_per_frame, camera_flow ? flow.valid : cv::Mat()));
  loop::WriteFileAtomic(out.Path("summary.json"), summary.dump(2) + "\n");
  out.Commit();

  std::printf("%s: %dx%d flow in %.1f ms", a.method.c_str(), g0.cols, g0.rows, ms);
  if (!truth.empty()) {
    std::printf(", endpoint error mean %.3f px, rms %.3f px over %zu known pixels",
                summary["epe_mean_px"].get<double>(), summary["epe_rms_px"].get<double>(),
                summary["epe_pixels"].get<std::size_t>());
  }
  std::printf("\nwrote %s (flow.flo, flow.png, summary.json)\n", out_dir.string().c_str());
}

}  // namespace

void AddFlowCommand(CLI::App& app) {
  auto a = std::make_shared<FlowArgs>();
  std::string methods;
  for (const auto& m : vision::FlowMethodNames()) methods += (methods.empty() ? "" : ", ") + m;
  CLI::App* sub = AddCommand(app, "flow", R"(
Run one dense optic-flow estimator on two image files (the vision stage on its own).
Writes flow.flo (Middlebury format, pixels from frame A to frame B), flow.png (Middlebury
colour wheel) and summary.json into --out. With --camera SPEC the images are treated as
that camera's (panoramas padded across the seam, fisheyes masked, textureless pixels
marked unknown in flow.flo); with --truth FILE.flo the endpoint error is reported.
Example: wallflow flow --frames data/middlebury/RubberWhale/frame10.png \
           data/middlebury/RubberWhale/frame11.png --method dis-medium \
           --truth data/middlebury/RubberWhale/flow10.flo --out runs/rubberwhale
)", &a->config);
  sub->add_option("--frames", a->frames, "The two image files A B (flow from A to B)")
      ->expected(2)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->required();
  sub->add_option("--method", a->method, "Flow method: " + methods)->capture_default_str();
  sub->add_option("--camera", a->camera,
                  "Camera spec of the images (equirect:WxH, cylinder:WxH:VFOV, fisheye:..., kb:FILE)");
  sub->add_option("--truth", a->truth, "Ground-truth .flo to compute the endpoint error against");
  sub->add_option("--threads", a->threads, "OpenCV threads for the estimator")->capture_default_str();
  sub->add_option("--out", a->out, "Output folder (default: a fresh folder under runs/)");
  sub->callback([a] { Run(*a); });
}

}  // namespace wallflow::apps
