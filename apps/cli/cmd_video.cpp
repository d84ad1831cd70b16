// `wallflow video`: recorded video + camera model + gyro CSV -> commands.csv,
// overlay.mp4, summary.json (apps/run/video_run.h does the work).
#include <cmath>
#include <cstdio>
#include <malloc.h>
#include <memory>
#include <string>

#include "apps/cli/commands.h"
#include "apps/sim/closed_loop.h"
#include "apps/io/outputs.h"
#include "apps/io/parse.h"
#include "apps/run/video_run.h"
#include "vision/flow_estimator.h"

namespace wallflow::apps {
namespace {

struct VideoArgs {
  std::string config, video, camera = "auto", gyro = "auto", gyro_axes, derotation = "auto", level = "auto",
                          time_offset = "auto", rolling_shutter = "auto", offset_search = "1", flow = "dis-fast",
                          bearings = "80", side = "auto", mu_ref, max_frames = "0", out;
  bool no_overlay = false, no_progress = false, strict = false;
};

void Run(const VideoArgs& a) {
  // Every frame allocates image-sized buffers on the decoding and flow threads; glibc
  // would return them to the kernel and fault them in again each time (a third of
  // the run in system time, docs/video.md "Speed"). Keep them in the process.
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  loop::VideoConfig c;
  c.video = a.video;
  c.camera = a.camera;
  c.gyro = a.gyro;
  c.gyro_axes = a.gyro_axes;
  if (a.derotation == "gyro") {
    c.derotation = loop::Derotation::kGyro;
  } else if (a.derotation == "stabilised") {
    c.derotation = loop::Derotation::kStabilised;
  } else if (a.derotation == "vision") {
    c.derotation = loop::Derotation::kVision;
  } else if (a.derotation == "auto") {
    c.derotation = loop::Derotation::kAuto;
  } else {
    throw std::invalid_argument("--derotation: expected gyro, stabilised, vision or auto (got '" + a.derotation + "')");
  }
  if (a.level == "auto") {
    c.level_from_gravity = true;
  } else if (a.level == "camera") {
    c.level_from_gravity = false;
  } else {
    throw std::invalid_argument("--level: expected auto or camera (got '" + a.level + "')");
  }
  if (a.time_offset != "auto") {
    c.time_offset_s = loop::ParseFinite(a.time_offset, "--time-offset");
  }
  if (a.rolling_shutter == "off") {
    c.rolling_shutter_s = 0.0;
  } else if (a.rolling_shutter != "auto") {
    c.rolling_shutter_s = loop::ParseFinite(a.rolling_shutter, "--rolling-shutter");
  }
  c.offset_search_s = loop::ParseFinite(a.offset_search, "--offset-search");
  if (!(c.offset_search_s >= 0)) {
    throw std::invalid_argument("--offset-search: must be >= 0 s (got '" + a.offset_search + "')");
  }
  c.flow_method = a.flow;
  const double n = loop::ParseFinite(a.bearings, "--bearings");
  if (n < 4 || n != static_cast<double>(static_cast<long long>(n)) ||
      static_cast<long long>(n) % 4 != 0 || n > 1e6) {
    throw std::invalid_argument("--bearings: must be a positive multiple of 4 (got '" + a.bearings + "')");
  }
  c.circle.bearings = static_cast<std::size_t>(n);
  c.follower.side = loop::ParseWallSide(a.side, "--side");
  if (a.mu_ref.empty()) {
    c.follower.distance_control = false;
  } else {
    c.follower.distance_control = true;
    c.follower.mu_ref_per_s = loop::ParseFinite(a.mu_ref, "--mu-ref");
    if (!(c.follower.mu_ref_per_s > 0)) {
      throw std::invalid_argument("--mu-ref: must be > 0 1/s (got '" + a.mu_ref + "')");
    }
  }
  const double mf = loop::ParseFinite(a.max_frames, "--max-frames");
  if (mf < 0 || mf != static_cast<double>(static_cast<long long>(mf))) {
    throw std::invalid_argument("--max-frames: expected a non-negative integer (got '" + a.max_frames + "')");
  }
  c.max_frames = static_cast<std::int64_t>(mf);
  c.overlay = !a.no_overlay;
  c.progress = !a.no_progress;
  const std::filesystem::path out_dir =
      a.out.empty() ? loop::DefaultOutDir("video") : std::filesystem::path(a.out);
  loop::OutputDir out(out_dir);
  const loop::VideoResult r = loop::RunVideo(c, out);
  out.Commit();
  for (const std::string& w : r.warnings) std::fprintf(stderr, "wallflow: warning: %s\n", w.c_str());
  const std::string used =
      r.image_orientation ? " (" + r.image_orientation->source + ": explains " +
                                std::to_string(static_cast<int>(std::lround(100 * r.image_orientation->explained_fraction))) +
                                " % of the flow)"
                          : "";
  std::printf(
      "%s: %zu frame pairs, time offset %.4f s (%s, gyro explains %.1f %% of the flow), derotation %s%s, "
      "rotation %.3f -> %.3f rad/s RMS after derotation (x%.2f), %.1f pairs/s\n",
      out_dir.string().c_str(), r.steps.size(), r.offset.offset_s, r.offset.estimated ? "estimated" : "given",
      100 * r.offset.explained_fraction, r.derotation.c_str(), used.c_str(), r.rms_rotation_before_rad_per_s,
      r.rms_rotation_after_rad_per_s, r.rotation_reduction_factor, r.frames_per_s);
  if (a.strict && !r.warnings.empty()) {
    throw std::runtime_error(out_dir.string() + ": " + std::to_string(r.warnings.size()) +
                             " warning(s) and --strict (the first: " + r.warnings.front() + ")");
  }
}

}  // namespace

void AddVideoCommand(CLI::App& app) {
  auto a = std::make_shared<VideoArgs>();
  CLI::App* sub = AddCommand(app, "video", R"(
Process a recorded video with its gyro log: dense flow of every frame pair, derotation
with the gyro integrated over the frame interval, the circle of bearings in the body's
horizontal plane (bearings out of view are missing flow), and the 2D wall follower.
Writes commands.csv, summary.json and overlay.mp4 into --out (docs/video.md).
Example: wallflow video --video data/gopro/karma.mp4 --out runs/karma
)", &a->config);
  sub->add_option("--video", a->video, "Video file (MP4, MKV, ...; decoded with FFmpeg)")->required();
  sub->add_option("--camera", a->camera,
                  "Camera spec of the video (its size must be the video's), or auto: a shipped\n"
                  "GoPro calibration picked by the telemetry's camera, the size and stabilisation")
      ->capture_default_str();
  sub->add_option("--gyro", a->gyro,
                  "Gyro CSV t_s,c0,c1,c2 (s, rad/s, optional header), or auto: the video's own\n"
                  "GoPro telemetry (GPMF GYRO)")
      ->capture_default_str();
  sub->add_option("--gyro-axes", a->gyro_axes,
                  "Camera axis (FLU: x forward, y left, z up) of each gyro column, signed, or auto\n"
                  "(search); default: from the telemetry's ORIN/STNM, GoPro HERO5 for a CSV");
  sub->add_option("--derotation", a->derotation,
                  "gyro; stabilised (the rotation the image underwent, from the stabiliser's\n"
                  "per-frame orientations CORI, IORI in the telemetry); vision (the rotation fitted\n"
                  "to each pair's flow); auto (stabilised when the telemetry has CORI and IORI,\n"
                  "else vision when the footage is stabilised, else gyro)")
      ->capture_default_str();
  sub->add_option("--rolling-shutter", a->rolling_shutter,
                  "Sensor readout time of a frame, top row to bottom (s): each bearing is derotated\n"
                  "with the rotation over its own rows' exposure times; off; or auto: with gyro\n"
                  "derotation the telemetry's SROT, else the camera file's frame_readout_s")
      ->capture_default_str();
  sub->add_option("--level", a->level,
                  "auto: the circle of bearings in the world's horizontal plane, the body levelled by\n"
                  "the telemetry's gravity in the image (GRAV, IORI) where it records one; camera:\n"
                  "in the camera's (the body is the camera)")
      ->capture_default_str();
  sub->add_option("--time-offset", a->time_offset,
                  "Gyro log time minus video time (s), or auto (estimated from the clip)")
      ->capture_default_str();
  sub->add_option("--offset-search", a->offset_search, "auto: search offsets within +-S seconds of 0")
      ->capture_default_str();
  std::string methods;
  for (const auto& m : vision::FlowMethodNames()) methods += (methods.empty() ? "" : ", ") + m;
  sub->add_option("--flow", a->flow, "Flow method: " + methods)->capture_default_str();
  sub->add_option("--bearings", a->bearings, "Number of bearings N (multiple of 4)")->capture_default_str();
  sub->add_option("--side", a->side, "left, right or auto")->capture_default_str();
  sub->add_option("--mu-ref", a->mu_ref, "Desired v/d (1/s): enables distance regulation in theta_r");
  sub->add_option("--max-frames", a->max_frames, "Process at most N frames (0: all)")->capture_default_str();
  sub->add_flag("--no-overlay", a->no_overlay, "Do not write overlay.mp4");
  sub->add_flag("--no-progress", a->no_progress, "No progress bar");
  sub->add_flag("--strict", a->strict, "Exit non-zero when the run has a trust warning (outputs are kept)");
  sub->add_option("--out", a->out, "Output folder (default: a fresh folder under runs/)");
  sub->callback([a] { Run(*a); });
}

}  // namespace wallflow::apps
