#include "apps/run/video_run.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>
#include <cstdlib>
#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/io/telemetry.h"
#include "apps/sim/closed_loop.h"
#include "apps/io/plots.h"
#include "apps/io/progress.h"
#include "apps/sim/rendered_sensor.h"
#include "apps/io/video_overlay.h"
#include "apps/io/video_reader.h"
#include "vision/calibration_file.h"
#include "vision/flow_estimator.h"

namespace wallflow::loop {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string Num(double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : std::string("nan"); }

nlohmann::json NumberOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

/// Flow stored for the second pass: at the resampler's taps and at the arrow grid.
struct PairRecord {
  double t0_s = 0, t1_s = 0;
  std::int64_t frame = 0;  ///< Index of the pair's second frame.
  std::vector<cv::Vec2f> tap_flow;
  std::vector<std::uint8_t> tap_valid;
  std::vector<cv::Vec2f> arrow_flow;
  std::vector<std::uint8_t> arrow_valid;
};

/// Sets OpenCV's thread count for the run and restores it after.
class CvThreadsGuard {
 public:
  explicit CvThreadsGuard(int n) : previous_(cv::getNumThreads()) { cv::setNumThreads(n); }
  ~CvThreadsGuard() { cv::setNumThreads(previous_); }
  CvThreadsGuard(const CvThreadsGuard&) = delete;
  CvThreadsGuard& operator=(const CvThreadsGuard&) = delete;

 private:
  int previous_;
};

/// What the options resolve to before any flow is computed.
struct VideoInputs {
  std::optional<io::Telemetry> telemetry;
  std::optional<vision::GyroLog> raw_gyro;  ///< Stored axes.
  std::string gyro_source;
  vision::GyroAxisMap axes;
  bool auto_axes = false;
  std::string axes_source;
  std::string camera, camera_source;
  double offset_center_s = 0.0;
  /// The image's orientation from the telemetry (CORI, IORI), when read and present.
  std::optional<vision::OrientationLog> image_orientation;
  double orientation_offset_s = 0.0;  ///< Its time minus video time.
  /// Video time window whose pairs are processed.
  double window_lo_s = -std::numeric_limits<double>::infinity();
  double window_hi_s = std::numeric_limits<double>::infinity();
};

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string DataDir() {
  if (const char* d = std::getenv("WALLFLOW_DATA_DIR"); d && *d) return d;
  return WALLFLOW_DATA_DIR;
}

void CheckOptions(const VideoConfig& config) {
  if (config.video.empty()) throw std::invalid_argument("--video: required (a video file)");
  if (config.camera.empty()) throw std::invalid_argument("--camera: required (a camera spec or auto)");
  if (config.gyro.empty()) throw std::invalid_argument("--gyro: required (a CSV t_s,c0,c1,c2, or auto)");
  if (config.time_offset_s && !std::isfinite(*config.time_offset_s)) {
    throw std::invalid_argument("--time-offset: must be finite");
  }
  if (config.rolling_shutter_s && !(*config.rolling_shutter_s >= 0 && *config.rolling_shutter_s < 1)) {
    throw std::invalid_argument(fmt::format("--rolling-shutter: the readout must be in [0, 1) s, got {:.6g}",
                                            *config.rolling_shutter_s));
  }
  if (!std::isfinite(config.offset_center_s) || !std::isfinite(config.offset_search_s) ||
      !(config.offset_search_s >= 0)) {
    throw std::invalid_argument("--offset-search: must be finite and >= 0");
  }
}

/// The gyro log, its axis map and the telemetry, from the options.
VideoInputs ResolveGyro(const VideoConfig& config) {
  VideoInputs in;
  if (config.gyro == "auto" || config.camera == "auto" || config.derotation == Derotation::kStabilised) {
    try {
      in.telemetry = io::ReadTelemetry(config.video);
    } catch (const io::NoTelemetryError&) {
      if (config.gyro == "auto") throw;
      if (config.camera == "auto") {
        throw std::invalid_argument("--camera auto: '" + config.video +
                                    "' has no GoPro telemetry to pick a camera by; pass --camera SPEC");
      }
      throw std::invalid_argument("--derotation stabilised: '" + config.video +
                                  "' has no GoPro telemetry (CORI, IORI); use --derotation gyro or vision");
    }
  }
  if (in.telemetry && (config.derotation == Derotation::kStabilised || config.derotation == Derotation::kAuto)) {
    in.image_orientation = io::ImageOrientationOf(*in.telemetry);
    in.orientation_offset_s = 0.0 - in.telemetry->presentation_start_s;
    if (!in.image_orientation && config.derotation == Derotation::kStabilised) {
      throw std::invalid_argument("--derotation stabilised: the telemetry of '" + config.video +
                                  "' has no CORI and IORI orientation streams; use --derotation gyro or vision");
    }
  }
  const io::TelemetryStream* g = nullptr;
  if (config.gyro == "auto") {
    in.raw_gyro = io::GyroLogOf(*in.telemetry);
    in.gyro_source = config.video + " (embedded GPMF GYRO)";
    g = in.telemetry->Find("GYRO");
    // Telemetry time is movie time minus the track's presentation start.
    in.offset_center_s = config.offset_center_s - in.telemetry->presentation_start_s;
  } else {
    in.raw_gyro = vision::GyroLog::ReadCsv(config.gyro);
    in.gyro_source = config.gyro;
    in.offset_center_s = config.offset_center_s;
  }
  in.auto_axes = config.gyro_axes == "auto";
  if (in.auto_axes) {
    in.axes_source = "auto (best of the 24 proper maps)";
  } else if (!config.gyro_axes.empty()) {
    in.axes = vision::GyroAxisMap::Parse(config.gyro_axes);
    in.axes_source = "--gyro-axes";
  } else if (g && io::CameraAxesOf(*g)) {
    in.axes = vision::GyroAxisMap::Parse(*io::CameraAxesOf(*g));
    in.axes_source = g->orin.empty() ? "telemetry STNM '" + g->name + "'" : "telemetry ORIN '" + g->orin + "'";
  } else {
    in.axes = vision::GyroAxisMap::Parse(kGoProHero5GyroAxes);
    in.axes_source = "default (GoPro HERO5)";
  }
  return in;
}

/// The camera: the given spec, or the shipped one PickCamera chooses.
void ResolveCamera(const VideoConfig& config, const VideoReader& reader, VideoInputs* in) {
  if (config.camera != "auto") {
    in->camera = config.camera;
    in->camera_source = "--camera";
    return;
  }
  const io::Telemetry& t = *in->telemetry;
  std::string why;
  in->camera = PickCamera(t.camera_model.empty() ? t.device : t.camera_model, t.firmware,
                          t.stabilised.value_or(false), reader.width(), reader.height(), &why);
  in->camera_source = "auto: " + why;
}

/// Checks the log against the video before any flow: a given offset at which
/// the log covers none of the clip, or a search range at which it covers no
/// part of it at every offset, fails; partial cover narrows the window of
/// processed pairs and warns.
void CheckCoverage(const VideoConfig& config, const VideoReader& reader, const vision::GyroLog& g,
                   VideoInputs* in, std::vector<std::string>* warnings) {
  if (!(reader.duration_s() > 0) || !(reader.fps() > 0)) return;
  const double last_s = reader.duration_s() - 1.0 / reader.fps();  // Last frame's time, about.
  // Video times covered at every offset in [c - h, c + h] (h = 0 for a given offset).
  const double c = config.time_offset_s ? *config.time_offset_s : in->offset_center_s;
  const double h = config.time_offset_s ? 0.0 : config.offset_search_s;
  // Some offset in the range covers every frame: the search keeps to those offsets.
  if (std::max(g.t_begin_s(), c - h) <= std::min(g.t_end_s() - last_s, c + h)) return;
  const double lo = g.t_begin_s() - c + h, hi = g.t_end_s() - c - h;
  const std::string at = config.time_offset_s ? fmt::format("at --time-offset {:.6g} s", c)
                                              : fmt::format("at every time offset in {:.6g} .. {:.6g} s", c - h, c + h);
  if (!(std::min(hi, last_s) - std::max(lo, 0.0) > 2.0 / reader.fps())) {
    throw std::runtime_error(fmt::format("{}: the gyro log ({:.6g} .. {:.6g} s) does not cover any of the video '{}' "
                                         "({:.6g} s long) {}",
                                         in->gyro_source, g.t_begin_s(), g.t_end_s(), config.video,
                                         reader.duration_s(), at));
  }
  in->window_lo_s = std::max(lo, 0.0);
  in->window_hi_s = std::min(hi, last_s + 1.0 / reader.fps());
  warnings->push_back(fmt::format("the gyro log ({:.6g} .. {:.6g} s) covers only video {:.3f} .. {:.3f} s {}; "
                                  "processing that span",
                                  g.t_begin_s(), g.t_end_s(), in->window_lo_s, in->window_hi_s, at));
}

/// The resampler's pixels: the flow the second pass needs of each pair.
std::vector<int> TapPixels(const vision::CircleResampler& resampler, std::size_t bearings) {
  std::vector<int> taps;
  for (std::size_t i = 0; i < bearings; ++i) {
    for (std::size_t k = 0; k < resampler.samples_per_bearing(); ++k) {
      const vision::BilinearTaps& t = resampler.taps(i, k);
      if (!t.in_view) continue;
      for (std::size_t j = 0; j < 4; ++j) {
        if (t.weight[j] > 0) taps.push_back(t.index[j]);
      }
    }
  }
  std::sort(taps.begin(), taps.end());
  taps.erase(std::unique(taps.begin(), taps.end()), taps.end());
  return taps;
}

PairRecord Record(const vision::PixelFlow& flow, const std::vector<int>& taps, const std::vector<cv::Point>& arrows) {
  PairRecord rec;
  const auto* fl = flow.flow_px_per_frame.ptr<cv::Vec2f>();
  const auto* va = flow.valid.ptr<std::uint8_t>();
  rec.tap_flow.reserve(taps.size());
  for (int idx : taps) {
    rec.tap_flow.push_back(fl[idx]);
    rec.tap_valid.push_back(va[idx]);
  }
  for (const cv::Point& a : arrows) {
    rec.arrow_flow.push_back(flow.flow_px_per_frame.at<cv::Vec2f>(a));
    rec.arrow_valid.push_back(flow.valid.at<std::uint8_t>(a));
  }
  return rec;
}

/// Pass 1: the flow of every pair in the window, its rotation fit, and what pass 2 needs of it.
struct FlowPass {
  vision::OffsetProblem problem;
  std::vector<PairRecord> records;
};

/// Pass 1 in parallel: this thread decodes (and checks the frame times), `flows.size()`
/// workers each estimate whole pairs with their own CameraFlow. Each pair's result
/// depends only on its two frames, and the results are kept in pair order, so the
/// output is the same for any number of workers.
FlowPass ComputeFlow(const VideoConfig& config, const VideoInputs& in, const vision::CameraModel& model,
                     std::vector<vision::CameraFlow>& flows, VideoReader& reader, const std::vector<int>& taps,
                     const std::vector<cv::Point>& arrows, VideoResult* result) {
  struct Done {
    vision::RotationFit fit;
    PairRecord rec;
  };
  struct Job {
    std::shared_ptr<const VideoFrame> a, b;
    Done* out = nullptr;
  };
  std::mutex mu;
  std::condition_variable job_ready, slot_free;
  std::deque<Job> jobs;
  std::deque<Done> done;  // push_back keeps references to earlier elements valid.
  bool closed = false;
  std::exception_ptr failure;
  std::vector<double> flow_seconds(flows.size(), 0.0);
  const std::size_t capacity = 2 * flows.size();

  auto work = [&](std::size_t w) {
    for (;;) {
      Job job;
      {
        std::unique_lock<std::mutex> lock(mu);
        job_ready.wait(lock, [&] { return !jobs.empty() || closed; });
        if (jobs.empty()) return;
        job = std::move(jobs.front());
        jobs.pop_front();
      }
      slot_free.notify_one();
      try {
        const auto tf = std::chrono::steady_clock::now();
        const vision::PixelFlow flow = flows[w].Estimate(job.a->grey, job.b->grey);
        flow_seconds[w] += SecondsSince(tf);
        const double dt = job.b->t_s - job.a->t_s;
        job.out->fit = vision::FitRotation(model, flow, dt, config.rotation_grid_px);
        job.out->rec = Record(flow, taps, arrows);
        job.out->rec.t0_s = job.a->t_s;
        job.out->rec.t1_s = job.b->t_s;
        job.out->rec.frame = job.b->index;
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!failure) failure = std::current_exception();
        closed = true;
        jobs.clear();
        job_ready.notify_all();
        slot_free.notify_all();
        return;
      }
    }
  };
  std::vector<std::thread> workers;
  for (std::size_t w = 0; w < flows.size(); ++w) workers.emplace_back(work, w);
  auto finish = [&] {
    {
      std::lock_guard<std::mutex> lock(mu);
      closed = true;
    }
    job_ready.notify_all();
    for (std::thread& t : workers) t.join();
  };

  try {
    const std::int64_t hint = config.max_frames > 0 ? config.max_frames : reader.frame_count_hint();
    ProgressBar bar("video: flow", config.progress && ProgressBar::StderrIsTerminal());
    std::optional<VideoFrame> first = reader.Next();
    if (!first) throw std::runtime_error(config.video + ": the video has no frames");
    std::shared_ptr<const VideoFrame> prev = std::make_shared<const VideoFrame>(std::move(*first));
    result->frames = 1;
    while (config.max_frames <= 0 || result->frames < config.max_frames) {
      std::optional<VideoFrame> next = reader.Next();
      if (!next) break;
      auto cur = std::make_shared<const VideoFrame>(std::move(*next));
      ++result->frames;
      if (!(cur->t_s > prev->t_s)) {
        throw std::runtime_error(fmt::format("{}: frame {} at {:.6g} s is not after frame {} at {:.6g} s",
                                             config.video, cur->index, cur->t_s, prev->index, prev->t_s));
      }
      if (prev->t_s >= in.window_lo_s && cur->t_s <= in.window_hi_s) {
        std::unique_lock<std::mutex> lock(mu);
        slot_free.wait(lock, [&] { return jobs.size() < capacity || closed; });
        if (closed) break;  // A worker failed.
        done.emplace_back();
        jobs.push_back(Job{prev, cur, &done.back()});
        lock.unlock();
        job_ready.notify_one();
      }
      prev = std::move(cur);
      if (hint > 1) {
        bar.Update(std::min(1.0, static_cast<double>(result->frames) / static_cast<double>(hint)),
                   fmt::format("frame {} of {}", result->frames, hint));
      }
    }
    bar.Finish();
  } catch (...) {
    finish();
    throw;
  }
  finish();
  if (failure) std::rethrow_exception(failure);
  for (double f : flow_seconds) result->flow_time_s += f;

  FlowPass pass;
  for (Done& d : done) {
    pass.problem.t0_s.push_back(d.rec.t0_s);
    pass.problem.t1_s.push_back(d.rec.t1_s);
    pass.problem.fits.push_back(d.fit);
    pass.records.push_back(std::move(d.rec));
  }
  if (pass.records.empty()) {
    throw std::runtime_error(config.video + ": no frame pair to process (fewer than two frames in the span)");
  }
  return pass;
}

/// The axis map (searched when auto) and the time offset.
void SolveAxesAndOffset(const VideoConfig& config, const VideoInputs& in, const vision::OffsetProblem& problem,
                        vision::GyroAxisMap* axes, VideoResult* result,
                        std::vector<std::pair<std::string, double>>* candidates) {
  auto solve = [&](const vision::GyroLog& g) {
    return config.time_offset_s
               ? vision::GivenOffset(problem, g, *config.time_offset_s)
               : vision::EstimateTimeOffset(problem, g, in.offset_center_s, config.offset_search_s);
  };
  if (in.auto_axes) {
    double best = -std::numeric_limits<double>::infinity();
    for (const vision::GyroAxisMap& m : vision::GyroAxisMap::AllProper()) {
      const double e = solve(in.raw_gyro->Mapped(m)).explained_fraction;
      candidates->emplace_back(m.spec, e);
      if (e > best) {
        best = e;
        *axes = m;
      }
    }
  }
  result->offset = solve(in.raw_gyro->Mapped(*axes));
  result->offset.estimated = !config.time_offset_s;
}

/// Stabilisation: the file says so, or the gyro explains little while the
/// flow shows much less rotation than the gyro (the stabiliser removed it).
std::string DetectStabilisation(const VideoInputs& in, const VideoResult& r) {
  if (in.telemetry && in.telemetry->stabilised.value_or(false)) {
    return "telemetry EISE Y" + (in.telemetry->stabiliser.empty() ? "" : " (" + in.telemetry->stabiliser + ")");
  }
  if (r.offset.explained_fraction < 0.3 && r.flow_to_gyro_scale < 0.6 &&
      r.gyro_rotation_rms_rad_per_s >= kMinStabilisedGyroRotation_rad_per_s) {
    return fmt::format("flow (the gyro explains {:.0f} %, the flow shows x{:.2f} of its rotation)",
                       100 * r.offset.explained_fraction, r.flow_to_gyro_scale);
  }
  return "";
}

/// The rolling shutter to derotate with (VideoConfig::rolling_shutter_s).
VideoResult::RollingShutter ResolveRollingShutter(const VideoConfig& config, const VideoInputs& in,
                                                  Derotation derotation) {
  VideoResult::RollingShutter rs;
  if (config.rolling_shutter_s) {
    rs.readout_s = *config.rolling_shutter_s;
    rs.source = rs.readout_s > 0 ? "--rolling-shutter" : "off (--rolling-shutter off)";
    return rs;
  }
  if (derotation != Derotation::kGyro) {
    rs.source = derotation == Derotation::kVision ? "none: derotated with the flow's own rotation"
                                                  : "none: the stabiliser re-timed the rows it warped";
    return rs;
  }
  if (in.telemetry && in.telemetry->readout_s) {
    rs.readout_s = *in.telemetry->readout_s;
    rs.source = "telemetry SROT";
    return rs;
  }
  if (in.camera.rfind("kb:", 0) == 0) {
    if (const auto readout = vision::ReadKbCalibration(in.camera.substr(3)).readout_s; readout && *readout > 0) {
      rs.readout_s = *readout;
      rs.source = "camera file frame_readout_s";
      return rs;
    }
  }
  rs.source = "none: readout unknown (no SROT in the telemetry, no frame_readout_s for the camera)";
  return rs;
}

/// Accumulated over pass 2: the rotation before and after derotation.
struct RotationStats {
  double before = 0, after = 0, turn_before = 0, turn_after = 0;
  std::size_t fitted = 0;
};

/// RMS of the gyro's mean rate over the pairs with a fit (rad/s).
double GyroRotationRms(const vision::OffsetProblem& p, const vision::GyroLog& gyro, double offset) {
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < p.fits.size(); ++k) {
    if (!p.fits[k].ok) continue;
    sum += gyro.MeanRate(p.t0_s[k] + offset, p.t1_s[k] + offset).squaredNorm();
    ++n;
  }
  return n > 0 ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
}

/// flow_to_gyro_scale: s minimising sum_k J_k(s w_gyro,k).
double FlowToGyroScale(const vision::OffsetProblem& p, const vision::GyroLog& gyro, double offset) {
  double num = 0, den = 0;
  for (std::size_t k = 0; k < p.fits.size(); ++k) {
    if (!p.fits[k].ok) continue;
    const Eigen::Vector3d w = gyro.MeanRate(p.t0_s[k] + offset, p.t1_s[k] + offset);
    num += p.fits[k].b.dot(w);
    den += w.dot(p.fits[k].H * w);
  }
  return den > 0 ? num / den : std::numeric_limits<double>::quiet_NaN();
}

/// flow_to_gyro_scale_C: s minimising sum_k J_k(diag(s) w_gyro,k), i.e.
/// (sum_k D_k H_k D_k) s = sum_k D_k b_k with D_k = diag(w_gyro,k), solved on the
/// axes the clip turns about (NaN on the others).
Eigen::Vector3d FlowToGyroScalePerAxis(const vision::OffsetProblem& p, const vision::GyroLog& gyro, double offset) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d y = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < p.fits.size(); ++k) {
    if (!p.fits[k].ok) continue;
    const Eigen::Vector3d w = gyro.MeanRate(p.t0_s[k] + offset, p.t1_s[k] + offset);
    const Eigen::Matrix3d D = w.asDiagonal();
    A += D * p.fits[k].H * D;
    y += D * p.fits[k].b;
  }
  Eigen::Vector3d s = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  const double largest = A.diagonal().maxCoeff();
  std::vector<int> axes;
  for (int i = 0; i < 3; ++i) {
    if (largest > 0 && A(i, i) >= 1e-6 * largest) axes.push_back(i);
  }
  const int n = static_cast<int>(axes.size());
  if (n == 0) return s;
  Eigen::MatrixXd a(n, n);
  Eigen::VectorXd r(n);
  for (int i = 0; i < n; ++i) {
    r(i) = y(axes[i]);
    for (int j = 0; j < n; ++j) a(i, j) = A(axes[i], axes[j]);
  }
  const Eigen::VectorXd x = a.ldlt().solve(r);
  for (int i = 0; i < n; ++i) s(axes[i]) = x(i);
  return s;
}

/// 1 - sum_k J_k(w_k) / sum_k J_k(0) over the pairs with a fit that rate(k, &w) gives a rate for.
template <typename RateOf>
double Explained(const vision::OffsetProblem& p, RateOf rate) {
  double unexplained = 0, total = 0;
  for (std::size_t k = 0; k < p.fits.size(); ++k) {
    Eigen::Vector3d w;
    if (!p.fits[k].ok || !rate(k, &w)) continue;
    unexplained += p.fits[k].J(w);
    total += p.fits[k].c;
  }
  return total > 0 ? 1.0 - unexplained / total : std::numeric_limits<double>::quiet_NaN();
}

/// What the image orientation track explains of the flow, at its offset and around it.
VideoResult::ImageOrientation DescribeOrientation(const vision::OrientationLog& o, double offset_s,
                                                  const vision::OffsetProblem& p, double frame_interval_s) {
  VideoResult::ImageOrientation d;
  d.source = o.source();
  d.samples = o.size();
  d.offset_s = offset_s;
  auto at = [&](double off) {
    return Explained(p, [&](std::size_t k, Eigen::Vector3d* w) {
      if (!o.Covers(p.t0_s[k] + off, p.t1_s[k] + off)) return false;
      *w = o.MeanRate(p.t0_s[k] + off, p.t1_s[k] + off);
      return true;
    });
  };
  d.explained_fraction = at(offset_s);
  d.best_offset_s = offset_s;
  d.best_explained_fraction = d.explained_fraction;
  const int steps = static_cast<int>(std::ceil(frame_interval_s / 1e-3));
  for (int i = -steps; i <= steps; ++i) {
    const double off = offset_s + 1e-3 * i;
    const double e = at(off);
    if (e > d.best_explained_fraction) {
      d.best_explained_fraction = e;
      d.best_offset_s = off;
    }
  }
  double num = 0, den = 0;
  for (std::size_t k = 0; k < p.fits.size(); ++k) {
    const double a = p.t0_s[k] + offset_s, b = p.t1_s[k] + offset_s;
    if (!o.Covers(a, b)) {
      ++d.pairs_not_covered;
      continue;
    }
    if (!p.fits[k].ok) continue;
    const Eigen::Vector3d w = o.MeanRate(a, b);
    num += p.fits[k].b.dot(w);
    den += w.dot(p.fits[k].H * w);
  }
  d.flow_to_orientation_scale = den > 0 ? num / den : std::numeric_limits<double>::quiet_NaN();
  return d;
}

/// Pass 2: derotate, resample, control; the overlay.
void ControlPass(const VideoConfig& config, const vision::CameraRig& rig, const vision::CircleResampler& resampler,
                 const vision::GyroLog& gyro, const FlowPass& pass, const std::vector<int>& taps,
                 const std::vector<cv::Point>& arrows, Derotation derotation,
                 const vision::OrientationLog* orientation, double orientation_offset_s, const OutputDir& out,
                 VideoResult* result, RotationStats* stats) {
  const bool vision_derotation = derotation == Derotation::kVision;
  control::WallController2D controller(control::PresetParams(config.preset, config.follower));
  const int W = rig.model.width(), H = rig.model.height();
  vision::PixelFlow sparse;
  sparse.flow_px_per_frame = cv::Mat(H, W, CV_32FC2, cv::Scalar(0, 0));
  sparse.valid = cv::Mat(H, W, CV_8UC1, cv::Scalar(0));
  std::optional<PrefetchedVideoReader> again;  // Decodes ahead while this thread draws and encodes.
  std::unique_ptr<VideoOverlay> overlay;
  const std::filesystem::path overlay_tmp = out.Path("overlay.mp4.partial.mp4");
  if (config.overlay) {
    again.emplace(config.video, /*with_bgr=*/true, 8);
    overlay = std::make_unique<VideoOverlay>(overlay_tmp.string(), rig, result->fps > 0 ? result->fps : 30.0, W, H);
  }
  const double offset = result->offset.offset_s;
  ProgressBar bar("video: control", config.progress && ProgressBar::StderrIsTerminal() && config.overlay);
  for (std::size_t k = 0; k < pass.records.size(); ++k) {
    const PairRecord& rec = pass.records[k];
    auto* fl = sparse.flow_px_per_frame.ptr<cv::Vec2f>();
    auto* va = sparse.valid.ptr<std::uint8_t>();
    for (std::size_t j = 0; j < taps.size(); ++j) {
      fl[taps[j]] = rec.tap_flow[j];
      va[taps[j]] = rec.tap_valid[j];
    }
    const vision::RotationFit& fit = pass.problem.fits[k];
    VideoStep s;
    s.t_s = rec.t1_s;
    s.dt_s = rec.t1_s - rec.t0_s;
    const Eigen::Vector3d gyro_C = gyro.MeanRate(rec.t0_s + offset, rec.t1_s + offset);
    // The pair's rotation: the image's orientation where it covers the pair, else
    // the pair's own fit with vision derotation, else the gyro.
    const double o_off = orientation_offset_s;
    const vision::OrientationLog* image =
        orientation && orientation->Covers(rec.t0_s + o_off, rec.t1_s + o_off) ? orientation : nullptr;
    const bool fitted = !image && vision_derotation && fit.ok;
    const Eigen::Vector3d w_C = image ? image->MeanRate(rec.t0_s + o_off, rec.t1_s + o_off)
                                : fitted ? fit.w_fit_C
                                         : gyro_C;
    s.gyro_w_WB_B = rig.R_BC * gyro_C;
    const control::CircleFlow circle = [&] {
      const double readout = result->rolling_shutter.readout_s;
      const Eigen::Vector3d w_B = rig.R_BC * w_C;
      if (!(readout > 0)) return resampler.Resample(sparse, s.dt_s, w_B);
      if (fitted) {
        return resampler.Resample(sparse, s.dt_s, vision::RollingShutter{readout, [&](double, double) { return w_B; }});
      }
      // Every tap's span lies within half a readout of the pair's.
      const double from = rec.t0_s - 0.5 * readout, to = rec.t1_s + 0.5 * readout;
      const auto rows_timed = [&](const auto& log, double log_offset) {
        const auto rate_B = [&](double a, double b) -> Eigen::Vector3d {
          return rig.R_BC * log.MeanRate(rec.t0_s + log_offset + a, rec.t0_s + log_offset + b);
        };
        return resampler.Resample(sparse, s.dt_s, vision::RollingShutter{readout, rate_B});
      };
      if (image && image->Covers(from + o_off, to + o_off)) return rows_timed(*image, o_off);
      if (!image && gyro.Covers(from + offset, to + offset)) return rows_timed(gyro, offset);
      ++result->rolling_shutter.pairs_not_covered;
      return resampler.Resample(sparse, s.dt_s, w_B);
    }();
    // The speed is not known from a clip; the estimator's dead reckoning of mu = v / d is
    // the same for any v (d and the arc scale together), so a nominal 1 m/s stands in.
    constexpr double kNominalSpeed_m_per_s = 1.0;
    s.command = controller.Step(circle, (rig.R_BC * w_C).z(), kNominalSpeed_m_per_s, s.dt_s).command;
    s.valid_fraction = circle.valid_fraction();
    s.circle_rad_per_s.resize(circle.size());
    for (std::size_t i = 0; i < circle.size(); ++i) {
      s.circle_rad_per_s[i] = circle.valid[i] ? static_cast<float>(circle.flow_rad_per_s[i])
                                              : std::numeric_limits<float>::quiet_NaN();
    }
    s.fit_ok = fit.ok;
    s.flow_w_C = fit.w_fit_C;
    s.residual_w_C = fit.ok ? Eigen::Vector3d(fit.w_fit_C - w_C) : Eigen::Vector3d::Zero();
    result->pairs_with_flow += s.command.flow_available ? 1 : 0;
    if (fit.ok) {
      stats->before += fit.w_fit_C.squaredNorm();
      stats->after += s.residual_w_C.squaredNorm();
      ++stats->fitted;
      if (gyro_C.norm() > kTurnRate_rad_per_s) {
        stats->turn_before += fit.w_fit_C.squaredNorm();
        stats->turn_after += s.residual_w_C.squaredNorm();
        ++result->turning_pairs;
      }
    }
    if (overlay) {
      std::optional<VideoFrame> frame;
      do {
        frame = again->Next();
      } while (frame && frame->index < rec.frame);
      if (!frame) throw std::runtime_error(config.video + ": fewer frames on the second reading");
      overlay->Add(frame->bgr, arrows, rec.arrow_flow, rec.arrow_valid, w_C, s.dt_s, circle, s.command, s.t_s,
                   s.residual_w_C.norm());
      bar.Update(static_cast<double>(k + 1) / static_cast<double>(pass.records.size()), "overlay");
    }
    result->steps.push_back(s);
  }
  bar.Finish();
  if (overlay) {
    overlay->Close();
    std::filesystem::rename(overlay_tmp, out.Path("overlay.mp4"));
  }
}

void Summarise(const RotationStats& st, bool vision_derotation, VideoResult* r) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (st.fitted > 0) {
    r->rms_rotation_before_rad_per_s = std::sqrt(st.before / static_cast<double>(st.fitted));
    r->rms_rotation_after_rad_per_s = std::sqrt(st.after / static_cast<double>(st.fitted));
    r->rotation_reduction_factor = vision_derotation ? nan
                                   : r->rms_rotation_after_rad_per_s > 0
                                       ? r->rms_rotation_before_rad_per_s / r->rms_rotation_after_rad_per_s
                                       : std::numeric_limits<double>::infinity();
  }
  if (r->turning_pairs > 0) {
    const double n = static_cast<double>(r->turning_pairs);
    r->turning_rms_before_rad_per_s = std::sqrt(st.turn_before / n);
    r->turning_rms_after_rad_per_s = std::sqrt(st.turn_after / n);
    r->turning_reduction_factor =
        vision_derotation ? nan : r->turning_rms_before_rad_per_s / r->turning_rms_after_rad_per_s;
  }
}

/// The trust warnings of a finished run.
void Warn(const VideoResult& r, std::vector<std::string>* w) {
  const vision::SyncConfidence& c = r.offset.confidence;
  // With the stabiliser's orientations the gyro neither derotates nor feeds the
  // controller, except on pairs the orientations do not cover: only then are its
  // sync and explained fraction warned about.
  const bool gyro_used = r.derotation != "stabilised" ||
                         (r.image_orientation && r.image_orientation->pairs_not_covered > 0);
  if (const auto& o = r.image_orientation) {
    if (!(o->explained_fraction >= kMinExplainedFraction)) {
      w->push_back(fmt::format("the image orientation ({}) explains {:.1f} % of the flow's rotation (< {:.0f} %)",
                               o->source, 100 * o->explained_fraction, 100 * kMinExplainedFraction));
    }
    if (o->pairs_not_covered > 0) {
      w->push_back(fmt::format("the image orientation ({}) does not cover {} pair(s); those were derotated with "
                               "the gyro",
                               o->source, o->pairs_not_covered));
    }
  }
  if (gyro_used && r.offset.estimated && !c.synchronisable) {
    w->push_back(fmt::format(
        "time offset not synchronisable (needs minimum depth >= {}, explained >= {}, flow rotation >= {} rad/s "
        "RMS; has {:.3f}, {:.3f}, {:.3f}, width {:.3f} s): the offset {:.4f} s is not to be trusted",
        vision::kMinSyncDepth, vision::kMinSyncExplained, vision::kMinSyncRotation_rad_per_s, c.depth,
        r.offset.explained_fraction, c.rotation_rms_rad_per_s, c.width_s, r.offset.offset_s));
  }
  if (gyro_used && !(r.offset.explained_fraction >= kMinExplainedFraction)) {
    w->push_back(fmt::format("the gyro explains {:.1f} % of the flow's rotation (< {:.0f} %)",
                             100 * r.offset.explained_fraction, 100 * kMinExplainedFraction));
  }
  if (r.rotation_reduction_factor < 1.0) {
    w->push_back(fmt::format("derotation increased the rotation ({:.3f} -> {:.3f} rad/s RMS, x{:.2f})",
                             r.rms_rotation_before_rad_per_s, r.rms_rotation_after_rad_per_s,
                             r.rotation_reduction_factor));
  }
  if (gyro_used && !r.stabilisation.empty()) {
    w->push_back("stabilised footage detected (" + r.stabilisation + "); derotation: " + r.derotation);
  }
  const double with_flow = static_cast<double>(r.pairs_with_flow) / static_cast<double>(r.steps.size());
  if (with_flow < kMinFlowPairFraction) {
    w->push_back(fmt::format("only {:.0f} % of the pairs have flow (< {:.0f} %)", 100 * with_flow,
                             100 * kMinFlowPairFraction));
  }
}

void WriteCommandsCsv(const VideoResult& result, const OutputDir& out) {
  std::string csv =
      "t,dt,q,yaw_rate,mu,theta_r,cost,side,flow_available,valid_fraction,usable_fraction,"
      "gyro_x,gyro_y,gyro_z,flow_rot_x,flow_rot_y,flow_rot_z,residual_rot_x,residual_rot_y,"
      "residual_rot_z,residual_rot,rotation_fit\n";
  for (const VideoStep& s : result.steps) {
    const auto& c = s.command;
    csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", Num(s.t_s),
                       Num(s.dt_s), Num(c.q), Num(c.yaw_rate_rad_per_s), Num(c.mu_per_s), Num(c.theta_ref_rad),
                       Num(c.cost), WallSideName(c.side), c.flow_available ? 1 : 0, Num(s.valid_fraction),
                       Num(c.usable_fraction), Num(s.gyro_w_WB_B.x()), Num(s.gyro_w_WB_B.y()),
                       Num(s.gyro_w_WB_B.z()), Num(s.flow_w_C.x()), Num(s.flow_w_C.y()), Num(s.flow_w_C.z()),
                       Num(s.residual_w_C.x()), Num(s.residual_w_C.y()), Num(s.residual_w_C.z()),
                       Num(s.residual_w_C.norm()), s.fit_ok ? 1 : 0);
  }
  WriteFileAtomic(out.Path("commands.csv"), csv);
}

/// circle.csv: per pair its time and the circle flow at each bearing (degrees in the header).
void WriteCircleCsv(const VideoResult& result, std::size_t bearings, const OutputDir& out) {
  const control::BearingGrid grid(bearings);
  std::string csv = "t";
  for (std::size_t i = 0; i < bearings; ++i) csv += fmt::format(",b{:.2f}", grid.alpha_rad(i) * 180 / M_PI);
  csv += "\n";
  for (const VideoStep& s : result.steps) {
    csv += Num(s.t_s);
    for (float f : s.circle_rad_per_s) csv += std::isfinite(f) ? fmt::format(",{:.6g}", f) : std::string(",");
    csv += "\n";
  }
  WriteFileAtomic(out.Path("circle.csv"), csv);
}

void WriteTimeSeries(const VideoConfig& config, const vision::CameraRig& rig, const VideoResult& result,
                     const OutputDir& out) {
  std::vector<double> t, q, gz, fz, res;
  for (const VideoStep& st : result.steps) {
    t.push_back(st.t_s);
    q.push_back(st.command.q);
    gz.push_back((rig.R_BC.transpose() * st.gyro_w_WB_B).z());
    fz.push_back(st.flow_w_C.z());
    res.push_back(st.residual_w_C.norm());
  }
  WriteFileAtomic(out.Path("timeseries.png"),
                  EncodePng(DrawTimeSeries(
                      t, {q, gz, fz, res},
                      {"q (rad/s)", "gyro z_C (rad/s)", "flow rotation z_C (rad/s)", "|residual rotation| (rad/s)"},
                      {}, "rad/s",
                      fmt::format("{}: q, gyro and the flow's rotation, offset {:.3f} s",
                                  std::filesystem::path(config.video).filename().string(), result.offset.offset_s))));
}

nlohmann::ordered_json OffsetJson(const vision::OffsetFit& f) {
  nlohmann::ordered_json o;
  o["offset_s"] = f.offset_s;
  o["mode"] = f.estimated ? "auto" : "given";
  o["explained_fraction"] = NumberOrNull(f.explained_fraction);
  o["explained_fraction_at_zero_offset"] = NumberOrNull(f.explained_fraction_zero_offset);
  if (f.estimated) {
    o["search_s"] = {f.search_lo_s, f.search_hi_s};
    o["synchronisable"] = f.confidence.synchronisable;
    o["minimum_depth"] = NumberOrNull(f.confidence.depth);
    o["minimum_width_s"] = NumberOrNull(f.confidence.width_s);
    o["flow_rotation_rms_rad_per_s"] = f.confidence.rotation_rms_rad_per_s;
    nlohmann::json curve = nlohmann::json::array();
    for (const auto& [d, e] : f.curve) curve.push_back({d, e});
    o["curve_offset_s_explained"] = curve;
  }
  return o;
}

void WriteSummary(const VideoConfig& config, const VideoInputs& in, const vision::GyroLog& gyro,
                  const VideoResult& r, const std::vector<std::pair<std::string, double>>& candidates,
                  const OutputDir& out) {
  double mean_q = 0, mean_valid = 0;
  for (const auto& s : r.steps) {
    mean_q += s.command.q;
    mean_valid += s.valid_fraction;
  }
  const double n = static_cast<double>(r.steps.size());
  nlohmann::ordered_json j;
  j["video"] = config.video;
  j["camera"] = r.camera;
  j["camera_source"] = in.camera_source;
  j["gyro"] = in.gyro_source;
  j["gyro_axes"] = r.gyro_axes;
  j["gyro_axes_source"] = in.axes_source;
  j["body_frame"] = r.body_frame;
  {
    // The optical axis's angle below the horizontal, and the image's left edge's above it.
    const Eigen::Vector3d x_B = r.R_BC * Eigen::Vector3d::UnitX(), y_B = r.R_BC * Eigen::Vector3d::UnitY();
    j["camera_pitch_down_deg"] = -std::asin(std::clamp(x_B.z(), -1.0, 1.0)) * 180 / M_PI;
    j["camera_roll_deg"] = std::asin(std::clamp(y_B.z(), -1.0, 1.0)) * 180 / M_PI;
    j["gravity_spread_deg"] = r.gravity_spread_rad * 180 / M_PI;
  }
  if (!candidates.empty()) {
    nlohmann::ordered_json cand;
    for (const auto& [spec, e] : candidates) cand[spec] = e;
    j["gyro_axes_candidates_explained"] = cand;
  }
  j["gyro_samples"] = gyro.size();
  j["gyro_span_s"] = {gyro.t_begin_s(), gyro.t_end_s()};
  j["gyro_median_interval_s"] = gyro.median_interval_s();
  j["width"] = r.width;
  j["height"] = r.height;
  j["fps"] = r.fps;
  j["frames"] = r.frames;
  j["pairs"] = r.steps.size();
  j["span_s"] = {r.span_begin_s, r.span_end_s};
  j["flow_method"] = config.flow_method;
  j["bearings"] = config.circle.bearings;
  j["controller_preset"] = control::ControllerPresetName(config.preset);
  j["time_offset"] = OffsetJson(r.offset);
  j["stabilisation"] = r.stabilisation.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(r.stabilisation);
  j["derotation"] = r.derotation;
  j["rolling_shutter"] = {{"readout_s", r.rolling_shutter.readout_s},
                          {"source", r.rolling_shutter.source},
                          {"pairs_not_covered", r.rolling_shutter.pairs_not_covered}};
  if (const auto& o = r.image_orientation) {
    nlohmann::ordered_json oj;
    oj["source"] = o->source;
    oj["samples"] = o->samples;
    oj["offset_s"] = o->offset_s;
    oj["explained_fraction"] = NumberOrNull(o->explained_fraction);
    oj["best_offset_within_one_frame_s"] = o->best_offset_s;
    oj["best_explained_fraction"] = NumberOrNull(o->best_explained_fraction);
    oj["flow_to_orientation_scale"] = NumberOrNull(o->flow_to_orientation_scale);
    oj["pairs_not_covered"] = o->pairs_not_covered;
    j["image_orientation"] = oj;
  }
  j["rotation_fit_pairs"] = std::count_if(r.steps.begin(), r.steps.end(), [](const VideoStep& s) { return s.fit_ok; });
  j["rms_rotation_before_rad_per_s"] = r.rms_rotation_before_rad_per_s;
  j["rms_rotation_after_rad_per_s"] = r.rms_rotation_after_rad_per_s;
  j["rotation_reduction_factor"] = NumberOrNull(r.rotation_reduction_factor);
  j["turning_pairs"] = r.turning_pairs;
  j["turning_threshold_rad_per_s"] = kTurnRate_rad_per_s;
  j["turning_rms_rotation_before_rad_per_s"] = r.turning_rms_before_rad_per_s;
  j["turning_rms_rotation_after_rad_per_s"] = r.turning_rms_after_rad_per_s;
  j["turning_reduction_factor"] = NumberOrNull(r.turning_reduction_factor);
  j["flow_to_gyro_scale"] = NumberOrNull(r.flow_to_gyro_scale);
  j["flow_to_gyro_scale_C"] = {NumberOrNull(r.flow_to_gyro_scale_C.x()), NumberOrNull(r.flow_to_gyro_scale_C.y()),
                               NumberOrNull(r.flow_to_gyro_scale_C.z())};
  j["gyro_rotation_rms_rad_per_s"] = r.gyro_rotation_rms_rad_per_s;
  j["pairs_with_flow_fraction"] = static_cast<double>(r.pairs_with_flow) / n;
  j["mean_q"] = mean_q / n;
  j["mean_valid_fraction"] = mean_valid / n;
  j["warnings"] = r.warnings;
  j["wall_time_s"] = r.wall_time_s;
  j["flow_time_s"] = r.flow_time_s;
  j["flow_workers"] = config.flow_threads > 1 ? 1 : std::max(1, config.flow_workers);
  j["flow_pass_wall_s"] = r.flow_pass_wall_s;
  j["offset_search_wall_s"] = r.offset_search_wall_s;
  j["control_pass_wall_s"] = r.control_pass_wall_s;
  j["pairs_per_s"] = r.frames_per_s;
  j["overlay"] = config.overlay;
  WriteFileAtomic(out.Path("summary.json"), j.dump(2) + "\n");
}

}  // namespace

std::string PickCamera(const std::string& model, const std::string& firmware, bool stabilised, int width,
                       int height, std::string* why) {
  const std::string m = Lower(model);
  std::string file;
  if (m.find("max") != std::string::npos && width == 848 && height == 480) {
    file = stabilised ? "gopro_max_wide_hs_848x480.yaml" : "gopro_max_wide_noeis_848x480.yaml";
    *why = fmt::format("{} at 848x480, {}", model, stabilised ? "stabilised (HyperSmooth)" : "not stabilised");
  } else if ((firmware.rfind("HD5", 0) == 0 || m.find("hero5") != std::string::npos ||
              (m == "camera" && firmware.empty())) &&
             width == 854 && height == 480) {
    // A remuxed HERO5 clip loses its FIRM box; its device is then only "Camera".
    file = "gopro_hero5_black_wide_854x480.yaml";
    *why = fmt::format("GoPro HERO5 Black ({}) at 854x480",
                       firmware.empty() ? "device '" + model + "', no firmware box" : "firmware " + firmware);
  } else {
    throw std::invalid_argument(fmt::format(
        "--camera auto: no shipped camera for '{}' (firmware '{}') at {}x{}; pass --camera SPEC", model,
        firmware, width, height));
  }
  return "kb:" + DataDir() + "/cameras/" + file;
}

Eigen::Matrix3d LevelFrame(const Eigen::Vector3d& down_C) {
  if (!down_C.allFinite() || !(down_C.norm() > 0)) {
    throw std::invalid_argument("LevelFrame: the gravity direction is not a direction");
  }
  const Eigen::Vector3d z = -down_C.normalized();
  const Eigen::Vector3d x_h = Eigen::Vector3d::UnitX() - z.x() * z;
  if (!(x_h.norm() > std::sin(M_PI / 180))) {
    throw std::invalid_argument("LevelFrame: the optical axis is within 1 degree of the vertical");
  }
  const Eigen::Vector3d x = x_h.normalized();
  Eigen::Matrix3d R_BC;
  R_BC.row(0) = x.transpose();
  R_BC.row(1) = z.cross(x).transpose();
  R_BC.row(2) = z.transpose();
  return R_BC;
}

VideoResult RunVideo(const VideoConfig& config, const OutputDir& out) {
  const auto t_start = std::chrono::steady_clock::now();
  CheckOptions(config);
  VideoInputs in = ResolveGyro(config);
  VideoReader reader(config.video, /*with_bgr=*/false);  // Pass 1 needs the grey images only.
  ResolveCamera(config, reader, &in);
  Eigen::Matrix3d R_BC = config.R_BC;
  std::string body_frame = "R_BC given";
  double gravity_spread = 0.0;
  if (config.level_from_gravity && in.telemetry) {
    if (const auto g = io::ImageGravityOf(*in.telemetry)) {
      R_BC = LevelFrame(g->down_C);
      body_frame = "level by " + g->source;
      gravity_spread = g->spread_rad;
    }
  }
  const vision::CameraRig rig{vision::CameraModel::Parse(in.camera), R_BC};
  if (reader.width() != rig.model.width() || reader.height() != rig.model.height()) {
    throw std::invalid_argument(fmt::format("--camera '{}' is {}x{} but the video '{}' is {}x{}", in.camera,
                                            rig.model.width(), rig.model.height(), config.video, reader.width(),
                                            reader.height()));
  }
  VideoResult result;
  result.camera = in.camera;
  result.R_BC = R_BC;
  result.body_frame = body_frame;
  result.gravity_spread_rad = gravity_spread;
  result.width = rig.model.width();
  result.height = rig.model.height();
  result.fps = reader.fps();
  CheckCoverage(config, reader, in.raw_gyro->Mapped(in.axes), &in, &result.warnings);
  const vision::CircleResampler resampler(rig, config.circle);
  const std::vector<int> taps = TapPixels(resampler, config.circle.bearings);
  // OpenCV's thread count is process-global and DIS's output depends on it: fixed for
  // the whole run, so that concurrent estimators neither change it nor see it change.
  const CvThreadsGuard cv_threads(config.flow_threads);
  const std::size_t workers =
      config.flow_threads > 1 ? 1 : static_cast<std::size_t>(std::max(1, config.flow_workers));
  std::vector<vision::CameraFlow> flows;
  for (std::size_t w = 0; w < workers; ++w) {
    flows.emplace_back(rig.model, vision::MakeFlowEstimator(config.flow_method, {config.flow_threads}),
                       config.camera_flow);
  }
  const std::vector<cv::Point> arrows = OverlayArrowGrid(rig.model, flows.front().camera_mask());
  auto t_stage = std::chrono::steady_clock::now();
  const FlowPass pass = ComputeFlow(config, in, rig.model, flows, reader, taps, arrows, &result);
  result.flow_pass_wall_s = SecondsSince(t_stage);
  t_stage = std::chrono::steady_clock::now();
  result.span_begin_s = pass.records.front().t0_s;
  result.span_end_s = pass.records.back().t1_s;

  vision::GyroAxisMap axes = in.axes;
  std::vector<std::pair<std::string, double>> candidates;
  SolveAxesAndOffset(config, in, pass.problem, &axes, &result, &candidates);
  result.gyro_axes = axes.spec;
  const vision::GyroLog gyro = in.raw_gyro->Mapped(axes);
  result.flow_to_gyro_scale = FlowToGyroScale(pass.problem, gyro, result.offset.offset_s);
  result.flow_to_gyro_scale_C = FlowToGyroScalePerAxis(pass.problem, gyro, result.offset.offset_s);
  result.gyro_rotation_rms_rad_per_s = GyroRotationRms(pass.problem, gyro, result.offset.offset_s);
  result.stabilisation = DetectStabilisation(in, result);
  Derotation derotation = config.derotation;
  if (derotation == Derotation::kAuto) {
    derotation = in.image_orientation ? Derotation::kStabilised
                 : !result.stabilisation.empty() ? Derotation::kVision
                                                 : Derotation::kGyro;
  }
  const bool vision_derotation = derotation == Derotation::kVision;
  result.derotation = derotation == Derotation::kVision       ? "vision"
                      : derotation == Derotation::kStabilised ? "stabilised"
                                                              : "gyro";
  result.rolling_shutter = ResolveRollingShutter(config, in, derotation);
  if (result.fps > 0 && !(result.rolling_shutter.readout_s < 1.0 / result.fps)) {
    throw std::invalid_argument(fmt::format("--rolling-shutter: a readout of {:.6g} s is not shorter than the "
                                            "frame interval of '{}' ({:.6g} s)",
                                            result.rolling_shutter.readout_s, config.video, 1.0 / result.fps));
  }
  const vision::OrientationLog* orientation = nullptr;
  if (derotation == Derotation::kStabilised) {
    orientation = &*in.image_orientation;
    result.image_orientation = DescribeOrientation(*orientation, in.orientation_offset_s, pass.problem,
                                                   result.fps > 0 ? 1.0 / result.fps : 1.0 / 30);
  }

  result.offset_search_wall_s = SecondsSince(t_stage);
  t_stage = std::chrono::steady_clock::now();
  RotationStats stats;
  ControlPass(config, rig, resampler, gyro, pass, taps, arrows, derotation, orientation, in.orientation_offset_s,
              out, &result, &stats);
  result.control_pass_wall_s = SecondsSince(t_stage);
  Summarise(stats, vision_derotation, &result);
  Warn(result, &result.warnings);
  WriteCommandsCsv(result, out);
  WriteCircleCsv(result, config.circle.bearings, out);
  WriteTimeSeries(config, rig, result, out);
  result.wall_time_s = SecondsSince(t_start);
  result.frames_per_s = static_cast<double>(pass.records.size()) / result.wall_time_s;
  WriteSummary(config, in, gyro, result, candidates, out);
  return result;
}

}  // namespace wallflow::loop
