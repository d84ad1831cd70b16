#include "apps/run/video_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "apps/sim/closed_loop.h"
#include "apps/io/plots.h"
#include "apps/io/progress.h"
#include "apps/sim/rendered_sensor.h"
#include "apps/io/video_overlay.h"
#include "apps/io/video_reader.h"
#include "vision/flow_estimator.h"

namespace wallflow::loop {
namespace {

constexpr std::size_t kMinFitSamples = 50;
constexpr double kCoarseStep_s = 0.005;
constexpr double kFineStep_s = 0.0002;
constexpr int kAlternations = 6;

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Normal equations of J(w) = sum_i (y_i - a_i . w)^2 over the kept samples.
RotationFit Accumulate(const std::vector<Eigen::Vector3d>& a, const std::vector<double>& y,
                       const std::vector<std::uint8_t>& keep) {
  RotationFit f;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!keep[i]) continue;
    f.H += a[i] * a[i].transpose();
    f.b += y[i] * a[i];
    f.c += y[i] * y[i];
    ++f.samples;
  }
  if (f.samples >= kMinFitSamples) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(f.H);
    if (eig.eigenvalues()(0) > 1e-6 * std::max(eig.eigenvalues()(2), 1e-300)) {
      f.w_fit_C = f.H.ldlt().solve(f.b);
      f.ok = f.w_fit_C.allFinite();
    }
  }
  if (!f.ok) f.w_fit_C.setZero();
  return f;
}

/// Rows of the epipolar residual for translation direction v: n_i = unit
/// (r_i x v), y_i = n_i . d_i, a_i = dt (n_i x r_i) (n . (r x w) = w . (n x r)).
/// Samples within ~3 degrees of the focus of expansion (|r x v| < 0.05) carry no
/// direction and are left out.
void EpipolarRows(const std::vector<Eigen::Vector3d>& r0, const std::vector<Eigen::Vector3d>& d,
                  const Eigen::Vector3d& v, double dt_s, std::vector<Eigen::Vector3d>* a,
                  std::vector<double>* y, std::vector<std::uint8_t>* usable) {
  a->assign(r0.size(), Eigen::Vector3d::Zero());
  y->assign(r0.size(), 0.0);
  usable->assign(r0.size(), 0);
  for (std::size_t i = 0; i < r0.size(); ++i) {
    const Eigen::Vector3d n = r0[i].cross(v);
    const double len = n.norm();
    if (len < 0.05) continue;
    const Eigen::Vector3d nu = n / len;
    (*a)[i] = dt_s * nu.cross(r0[i]);
    (*y)[i] = nu.dot(d[i]);
    (*usable)[i] = 1;
  }
}

/// The translation direction that best explains the derotated flow u_i:
/// u_i lies in the plane of r_i and v, so v minimises sum ((u_i x r_i) . v)^2.
Eigen::Vector3d TranslationDirection(const std::vector<Eigen::Vector3d>& r0,
                                     const std::vector<Eigen::Vector3d>& d, const Eigen::Vector3d& w,
                                     double dt_s, const std::vector<std::uint8_t>& keep) {
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < r0.size(); ++i) {
    if (!keep[i]) continue;
    const Eigen::Vector3d m = (d[i] - dt_s * r0[i].cross(w)).cross(r0[i]);
    M += m * m.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(M);
  return eig.eigenvectors().col(0);
}

/// The log covers every pair at offset d.
bool CoversAll(const OffsetProblem& p, const vision::GyroLog& g, double d) {
  return g.Covers(p.t0_s.front() + d, p.t1_s.back() + d);
}

/// sum_k J_k(gyro mean rate at offset d) over pairs with a fit.
double Unexplained(const OffsetProblem& p, const vision::GyroLog& g, double d) {
  double sum = 0.0;
  for (std::size_t k = 0; k < p.fits.size(); ++k) {
    if (!p.fits[k].ok) continue;
    sum += p.fits[k].J(g.MeanRate(p.t0_s[k] + d, p.t1_s[k] + d));
  }
  return sum;
}

double TotalEnergy(const OffsetProblem& p) {
  double sum = 0.0;
  for (const auto& f : p.fits) sum += f.ok ? f.c : 0.0;
  return sum;
}

std::string Num(double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : std::string("nan"); }

nlohmann::json NumberOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

/// Flow stored for the second pass: at the resampler's taps and at the arrow grid.
struct PairRecord {
  double t0_s = 0, t1_s = 0;
  std::vector<cv::Vec2f> tap_flow;
  std::vector<std::uint8_t> tap_valid;
  std::vector<cv::Vec2f> arrow_flow;
  std::vector<std::uint8_t> arrow_valid;
};

}  // namespace

RotationFit FitRotation(const vision::CameraModel& camera, const vision::PixelFlow& flow, double dt_s,
                        int step_px) {
  if (step_px < 1) throw std::invalid_argument("rotation fit: grid step must be >= 1 px");
  std::vector<Eigen::Vector3d> r0, d;
  for (int row = step_px / 2; row < flow.height(); row += step_px) {
    for (int col = step_px / 2; col < flow.width(); col += step_px) {
      if (!flow.valid.at<std::uint8_t>(row, col)) continue;
      const cv::Vec2f f = flow.flow_px_per_frame.at<cv::Vec2f>(row, col);
      if (!std::isfinite(f[0]) || !std::isfinite(f[1])) continue;
      const Eigen::Vector2d p(col + 0.5, row + 0.5);
      const auto a = camera.PixelToRay(p);
      const auto b = camera.PixelToRay(p + Eigen::Vector2d(f[0], f[1]));
      if (!a || !b) continue;
      r0.push_back(a->normalized());
      d.push_back(b->normalized() - r0.back());
    }
  }
  RotationFit fit;
  if (r0.size() < kMinFitSamples) return fit;
  // Alternate: the rotation given the translation direction (linear), the
  // direction given the rotation (an eigenvector); start from no rotation.
  // Then trim samples more than 3 median residuals off (moving things,
  // flow errors) and alternate again.
  std::vector<std::uint8_t> keep(r0.size(), 1), usable;
  std::vector<Eigen::Vector3d> a;
  std::vector<double> y;
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  for (int round = 0; round < 2; ++round) {
    for (int it = 0; it < kAlternations; ++it) {
      fit.v_dir_C = TranslationDirection(r0, d, w, dt_s, keep);
      EpipolarRows(r0, d, fit.v_dir_C, dt_s, &a, &y, &usable);
      for (std::size_t i = 0; i < keep.size(); ++i) usable[i] = usable[i] && keep[i];
      const RotationFit next = Accumulate(a, y, usable);
      if (!next.ok) return fit;
      const Eigen::Vector3d v = fit.v_dir_C;
      fit = next;
      fit.v_dir_C = v;
      w = fit.w_fit_C;
    }
    if (round == 1) break;
    std::vector<double> res;
    for (std::size_t i = 0; i < r0.size(); ++i) {
      if (usable[i]) res.push_back(std::abs(y[i] - a[i].dot(w)));
    }
    std::nth_element(res.begin(), res.begin() + static_cast<std::ptrdiff_t>(res.size() / 2), res.end());
    const double limit = 3.0 * res[res.size() / 2];
    for (std::size_t i = 0; i < r0.size(); ++i) keep[i] = usable[i] && std::abs(y[i] - a[i].dot(w)) <= limit;
  }
  return fit;
}

OffsetFit EstimateTimeOffset(const OffsetProblem& p, const vision::GyroLog& g, double center_s,
                             double half_range_s) {
  if (p.fits.empty() || p.t0_s.size() != p.fits.size() || p.t1_s.size() != p.fits.size()) {
    throw std::invalid_argument("time offset: no frame pairs");
  }
  const double total = TotalEnergy(p);
  if (!(total > 0)) {
    throw std::invalid_argument("time offset: no frame pair has a rotation fit (too little texture?)");
  }
  // Offsets at which the log covers every pair.
  const double lo = std::max(center_s - half_range_s, g.t_begin_s() - p.t0_s.front());
  const double hi = std::min(center_s + half_range_s, g.t_end_s() - p.t1_s.back());
  if (!(lo <= hi)) {
    throw std::runtime_error(fmt::format(
        "{}: the gyro log ({:.6g} .. {:.6g} s) does not cover the video ({:.6g} .. {:.6g} s) at any "
        "time offset in {:.6g} .. {:.6g} s",
        g.source(), g.t_begin_s(), g.t_end_s(), p.t0_s.front(), p.t1_s.back(), center_s - half_range_s,
        center_s + half_range_s));
  }
  OffsetFit fit;
  fit.estimated = true;
  fit.search_lo_s = lo;
  fit.search_hi_s = hi;
  double best = lo, best_cost = std::numeric_limits<double>::infinity();
  const int n = static_cast<int>(std::floor((hi - lo) / kCoarseStep_s)) + 1;
  for (int i = 0; i <= n; ++i) {
    const double d = std::min(hi, lo + i * kCoarseStep_s);
    const double cost = Unexplained(p, g, d);
    fit.curve.emplace_back(d, 1.0 - cost / total);
    if (cost < best_cost) {
      best_cost = cost;
      best = d;
    }
  }
  const double a = std::max(lo, best - kCoarseStep_s), b = std::min(hi, best + kCoarseStep_s);
  for (double d = a; d <= b + 1e-12; d += kFineStep_s) {
    const double dd = std::min(d, hi);
    const double cost = Unexplained(p, g, dd);
    if (cost < best_cost) {
      best_cost = cost;
      best = dd;
    }
  }
  fit.offset_s = best;
  fit.explained_fraction = 1.0 - best_cost / total;
  fit.explained_fraction_zero_offset = CoversAll(p, g, 0.0)
                                           ? 1.0 - Unexplained(p, g, 0.0) / total
                                           : std::numeric_limits<double>::quiet_NaN();
  return fit;
}

VideoResult RunVideo(const VideoConfig& config, const OutputDir& out) {
  const auto t_start = std::chrono::steady_clock::now();
  if (config.video.empty()) throw std::invalid_argument("--video: required (a video file)");
  if (config.camera.empty()) throw std::invalid_argument("--camera: required (the video's camera spec)");
  if (config.gyro.empty()) throw std::invalid_argument("--gyro: required (a CSV t_s,c0,c1,c2)");
  const bool auto_axes = config.gyro_axes == "auto";
  vision::GyroAxisMap axes = auto_axes ? vision::GyroAxisMap() : vision::GyroAxisMap::Parse(config.gyro_axes);
  if (config.time_offset_s && !std::isfinite(*config.time_offset_s)) {
    throw std::invalid_argument("--time-offset: must be finite");
  }
  if (!std::isfinite(config.offset_center_s) || !std::isfinite(config.offset_search_s) ||
      !(config.offset_search_s >= 0)) {
    throw std::invalid_argument("--offset-search: must be finite and >= 0");
  }
  const vision::CameraRig rig{vision::CameraModel::Parse(config.camera), config.R_BC};
  control::WallController2D controller(control::PresetParams(config.preset, config.follower));
  const vision::CircleResampler resampler(rig, config.circle);
  const vision::GyroLog raw_gyro = vision::GyroLog::ReadCsv(config.gyro);
  vision::GyroLog gyro = raw_gyro.Mapped(axes);

  VideoReader reader(config.video);
  if (reader.width() != rig.model.width() || reader.height() != rig.model.height()) {
    throw std::invalid_argument(fmt::format("--camera '{}' is {}x{} but the video '{}' is {}x{}",
                                            config.camera, rig.model.width(), rig.model.height(),
                                            config.video, reader.width(), reader.height()));
  }
  // A log that cannot cover the clip at any searched offset fails now, not after the flow.
  if (!config.time_offset_s && reader.duration_s() > 0 && reader.fps() > 0) {
    const double last_s = reader.duration_s() - 2.0 / reader.fps();  // Conservative last frame time.
    const double lo = std::max(config.offset_center_s - config.offset_search_s, gyro.t_begin_s());
    const double hi = std::min(config.offset_center_s + config.offset_search_s, gyro.t_end_s() - last_s);
    if (last_s > 0 && !(lo <= hi)) {
      throw std::runtime_error(fmt::format(
          "{}: the gyro log ({:.6g} .. {:.6g} s) does not cover the video '{}' ({:.6g} s long) at any time "
          "offset in {:.6g} .. {:.6g} s",
          gyro.source(), gyro.t_begin_s(), gyro.t_end_s(), config.video, reader.duration_s(),
          config.offset_center_s - config.offset_search_s, config.offset_center_s + config.offset_search_s));
    }
  }
  vision::CameraFlow camera_flow(rig.model,
                                 vision::MakeFlowEstimator(config.flow_method, {config.flow_threads}),
                                 config.camera_flow);
  const int W = rig.model.width(), H = rig.model.height();

  // Pixels the resampler reads, and the overlay's arrow grid.
  std::vector<int> taps;
  for (std::size_t i = 0; i < config.circle.bearings; ++i) {
    for (std::size_t k = 0; k < resampler.samples_per_bearing(); ++k) {
      const vision::BilinearTaps& t = resampler.taps(i, k);
      if (!t.in_view) continue;
      for (int j = 0; j < 4; ++j) {
        if (t.weight[static_cast<std::size_t>(j)] > 0) taps.push_back(t.index[static_cast<std::size_t>(j)]);
      }
    }
  }
  std::sort(taps.begin(), taps.end());
  taps.erase(std::unique(taps.begin(), taps.end()), taps.end());
  const std::vector<cv::Point> arrows = OverlayArrowGrid(rig.model, camera_flow.camera_mask());

  // Pass 1: flow of every pair, its rotation fit, and what pass 2 needs of it.
  VideoResult result;
  result.width = W;
  result.height = H;
  result.fps = reader.fps();
  OffsetProblem problem;
  std::vector<PairRecord> records;
  const std::int64_t hint = config.max_frames > 0 ? config.max_frames : reader.frame_count_hint();
  {
    ProgressBar bar("video: flow", config.progress && ProgressBar::StderrIsTerminal());
    std::optional<VideoFrame> prev = reader.Next();
    if (!prev) throw std::runtime_error(config.video + ": the video has no frames");
    result.frames = 1;
    while (config.max_frames <= 0 || result.frames < config.max_frames) {
      std::optional<VideoFrame> cur = reader.Next();
      if (!cur) break;
      ++result.frames;
      const double dt = cur->t_s - prev->t_s;
      if (!(dt > 0)) {
        throw std::runtime_error(fmt::format("{}: frame {} at {:.6g} s is not after frame {} at {:.6g} s",
                                             config.video, cur->index, cur->t_s, prev->index, prev->t_s));
      }
      if (config.time_offset_s && !gyro.Covers(prev->t_s + *config.time_offset_s,
                                               cur->t_s + *config.time_offset_s)) {
        throw std::runtime_error(fmt::format(
            "{}: the gyro log ({:.6g} .. {:.6g} s) does not cover frames {}-{} of '{}' ({:.6g} .. {:.6g} s "
            "video time, {:.6g} .. {:.6g} s log time at --time-offset {:.6g})",
            gyro.source(), gyro.t_begin_s(), gyro.t_end_s(), prev->index, cur->index, config.video,
            prev->t_s, cur->t_s, prev->t_s + *config.time_offset_s, cur->t_s + *config.time_offset_s,
            *config.time_offset_s));
      }
      const auto tf = std::chrono::steady_clock::now();
      const vision::PixelFlow flow = camera_flow.Estimate(prev->grey, cur->grey);
      result.flow_time_s += SecondsSince(tf);
      problem.t0_s.push_back(prev->t_s);
      problem.t1_s.push_back(cur->t_s);
      problem.fits.push_back(FitRotation(rig.model, flow, dt, config.rotation_grid_px));
      PairRecord rec;
      rec.t0_s = prev->t_s;
      rec.t1_s = cur->t_s;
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
      records.push_back(std::move(rec));
      prev = std::move(cur);
      if (hint > 1) {
        bar.Update(std::min(1.0, static_cast<double>(result.frames) / static_cast<double>(hint)),
                   fmt::format("frame {} of {}", result.frames, hint));
      }
    }
    bar.Finish();
  }
  if (records.empty()) throw std::runtime_error(config.video + ": needs at least two frames, has one");

  // The axis map: each of the 24 proper signed permutations, the best agreement wins.
  std::vector<std::pair<std::string, double>> axis_candidates;
  if (auto_axes) {
    double best = -std::numeric_limits<double>::infinity();
    for (const vision::GyroAxisMap& m : vision::GyroAxisMap::AllProper()) {
      const vision::GyroLog g = raw_gyro.Mapped(m);
      const double e = config.time_offset_s
                           ? 1.0 - Unexplained(problem, g, *config.time_offset_s) / TotalEnergy(problem)
                           : EstimateTimeOffset(problem, g, config.offset_center_s, config.offset_search_s)
                                 .explained_fraction;
      axis_candidates.emplace_back(m.spec, e);
      if (e > best) {
        best = e;
        axes = m;
      }
    }
    gyro = raw_gyro.Mapped(axes);
  }

  // The time offset.
  if (config.time_offset_s) {
    result.offset.offset_s = *config.time_offset_s;
    const double total = TotalEnergy(problem);
    result.offset.explained_fraction =
        total > 0 ? 1.0 - Unexplained(problem, gyro, *config.time_offset_s) / total
                  : std::numeric_limits<double>::quiet_NaN();
    result.offset.explained_fraction_zero_offset =
        total > 0 && CoversAll(problem, gyro, 0.0) ? 1.0 - Unexplained(problem, gyro, 0.0) / total
                                                   : std::numeric_limits<double>::quiet_NaN();
  } else {
    result.offset = EstimateTimeOffset(problem, gyro, config.offset_center_s, config.offset_search_s);
  }
  const double offset = result.offset.offset_s;

  // Pass 2: derotate, resample, control; the overlay.
  vision::PixelFlow sparse;
  sparse.flow_px_per_frame = cv::Mat(H, W, CV_32FC2, cv::Scalar(0, 0));
  sparse.valid = cv::Mat(H, W, CV_8UC1, cv::Scalar(0));
  std::optional<VideoReader> again;
  std::unique_ptr<VideoOverlay> overlay;
  const std::filesystem::path overlay_tmp = out.Path("overlay.mp4.partial.mp4");
  if (config.overlay) {
    again.emplace(config.video);
    again->Next();  // Pair k is drawn on its second frame.
    overlay = std::make_unique<VideoOverlay>(overlay_tmp.string(), rig,
                                             result.fps > 0 ? result.fps : 30.0, W, H);
  }
  double sum_before = 0, sum_after = 0, turn_before = 0, turn_after = 0, scale_num = 0, scale_den = 0;
  std::size_t fitted = 0;
  {
    ProgressBar bar("video: control", config.progress && ProgressBar::StderrIsTerminal() && config.overlay);
    for (std::size_t k = 0; k < records.size(); ++k) {
      const PairRecord& rec = records[k];
      auto* fl = sparse.flow_px_per_frame.ptr<cv::Vec2f>();
      auto* va = sparse.valid.ptr<std::uint8_t>();
      for (std::size_t j = 0; j < taps.size(); ++j) {
        fl[taps[j]] = rec.tap_flow[j];
        va[taps[j]] = rec.tap_valid[j];
      }
      VideoStep s;
      s.t_s = rec.t1_s;
      s.dt_s = rec.t1_s - rec.t0_s;
      const Eigen::Vector3d w_C = gyro.MeanRate(rec.t0_s + offset, rec.t1_s + offset);
      s.gyro_w_WB_B = rig.R_BC * w_C;
      const control::CircleFlow circle = resampler.Resample(sparse, s.dt_s, s.gyro_w_WB_B);
      // The speed is not known from a clip; the estimator's dead reckoning of mu = v / d is
      // the same for any v (d and the arc scale together), so a nominal 1 m/s stands in.
      constexpr double kNominalSpeed_m_per_s = 1.0;
      s.command =
          controller.Step(circle, s.gyro_w_WB_B.z(), kNominalSpeed_m_per_s, s.dt_s).command;
      s.valid_fraction = circle.valid_fraction();
      const RotationFit& fit = problem.fits[k];
      s.fit_ok = fit.ok;
      s.flow_w_C = fit.w_fit_C;
      s.residual_w_C = fit.ok ? Eigen::Vector3d(fit.w_fit_C - w_C) : Eigen::Vector3d::Zero();
      if (fit.ok) {
        sum_before += fit.w_fit_C.squaredNorm();
        sum_after += s.residual_w_C.squaredNorm();
        ++fitted;
        scale_num += fit.b.dot(w_C);
        scale_den += w_C.dot(fit.H * w_C);
        if (w_C.norm() > kTurnRate_rad_per_s) {
          turn_before += fit.w_fit_C.squaredNorm();
          turn_after += s.residual_w_C.squaredNorm();
          ++result.turning_pairs;
        }
      }
      if (overlay) {
        std::optional<VideoFrame> frame = again->Next();
        if (!frame) throw std::runtime_error(config.video + ": fewer frames on the second reading");
        overlay->Add(frame->bgr, arrows, rec.arrow_flow, rec.arrow_valid, w_C, s.dt_s, circle, s.command,
                     s.t_s, s.residual_w_C.norm());
        bar.Update(static_cast<double>(k + 1) / static_cast<double>(records.size()), "overlay");
      }
      result.steps.push_back(s);
    }
    bar.Finish();
  }
  if (overlay) {
    overlay->Close();
    std::filesystem::rename(overlay_tmp, out.Path("overlay.mp4"));
  }
  if (fitted > 0) {
    result.rms_rotation_before_rad_per_s = std::sqrt(sum_before / static_cast<double>(fitted));
    result.rms_rotation_after_rad_per_s = std::sqrt(sum_after / static_cast<double>(fitted));
    result.rotation_reduction_factor =
        result.rms_rotation_after_rad_per_s > 0
            ? result.rms_rotation_before_rad_per_s / result.rms_rotation_after_rad_per_s
            : std::numeric_limits<double>::infinity();
    result.flow_to_gyro_scale = scale_den > 0 ? scale_num / scale_den : std::numeric_limits<double>::quiet_NaN();
  }
  if (result.turning_pairs > 0) {
    const double n = static_cast<double>(result.turning_pairs);
    result.turning_rms_before_rad_per_s = std::sqrt(turn_before / n);
    result.turning_rms_after_rad_per_s = std::sqrt(turn_after / n);
    result.turning_reduction_factor = result.turning_rms_before_rad_per_s / result.turning_rms_after_rad_per_s;
  }

  // commands.csv
  std::string csv =
      "t,dt,q,yaw_rate,mu,theta_r,cost,side,flow_available,valid_fraction,usable_fraction,"
      "gyro_x,gyro_y,gyro_z,flow_rot_x,flow_rot_y,flow_rot_z,residual_rot_x,residual_rot_y,"
      "residual_rot_z,residual_rot,rotation_fit\n";
  for (const VideoStep& s : result.steps) {
    const auto& c = s.command;
    csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", Num(s.t_s),
                       Num(s.dt_s), Num(c.q), Num(c.yaw_rate_rad_per_s), Num(c.mu_per_s),
                       Num(c.theta_ref_rad), Num(c.cost), WallSideName(c.side), c.flow_available ? 1 : 0,
                       Num(s.valid_fraction), Num(c.usable_fraction), Num(s.gyro_w_WB_B.x()),
                       Num(s.gyro_w_WB_B.y()), Num(s.gyro_w_WB_B.z()), Num(s.flow_w_C.x()),
                       Num(s.flow_w_C.y()), Num(s.flow_w_C.z()), Num(s.residual_w_C.x()),
                       Num(s.residual_w_C.y()), Num(s.residual_w_C.z()), Num(s.residual_w_C.norm()),
                       s.fit_ok ? 1 : 0);
  }
  WriteFileAtomic(out.Path("commands.csv"), csv);
  {
    std::vector<double> t, q, gz, fz, res;
    for (const VideoStep& st : result.steps) {
      t.push_back(st.t_s);
      q.push_back(st.command.q);
      const Eigen::Vector3d g_C = rig.R_BC.transpose() * st.gyro_w_WB_B;
      gz.push_back(g_C.z());
      fz.push_back(st.flow_w_C.z());
      res.push_back(st.residual_w_C.norm());
    }
    WriteFileAtomic(out.Path("timeseries.png"),
                    EncodePng(DrawTimeSeries(t, {q, gz, fz, res},
                                             {"q (rad/s)", "gyro z_C (rad/s)", "flow rotation z_C (rad/s)",
                                              "|residual rotation| (rad/s)"},
                                             {}, "rad/s",
                                             fmt::format("{}: q, gyro and the flow's rotation, offset {:.3f} s",
                                                         std::filesystem::path(config.video).filename().string(),
                                                         offset))));
  }

  result.wall_time_s = SecondsSince(t_start);
  result.frames_per_s = static_cast<double>(records.size()) / result.wall_time_s;
  double mean_q = 0, mean_valid = 0;
  for (const auto& s : result.steps) {
    mean_q += s.command.q;
    mean_valid += s.valid_fraction;
  }
  mean_q /= static_cast<double>(result.steps.size());
  mean_valid /= static_cast<double>(result.steps.size());
  nlohmann::ordered_json j;
  j["video"] = config.video;
  j["camera"] = config.camera;
  j["gyro"] = config.gyro;
  j["gyro_axes"] = axes.spec;
  if (auto_axes) {
    nlohmann::ordered_json cand;
    for (const auto& [spec, e] : axis_candidates) cand[spec] = e;
    j["gyro_axes_candidates_explained"] = cand;
  }
  j["gyro_samples"] = gyro.size();
  j["gyro_span_s"] = {gyro.t_begin_s(), gyro.t_end_s()};
  j["gyro_median_interval_s"] = gyro.median_interval_s();
  j["width"] = W;
  j["height"] = H;
  j["fps"] = result.fps;
  j["frames"] = result.frames;
  j["pairs"] = records.size();
  j["flow_method"] = config.flow_method;
  j["bearings"] = config.circle.bearings;
  j["antipode_policy"] = "one-sided (kRenderedSensorAntipodePolicy)";
  nlohmann::ordered_json o;
  o["offset_s"] = offset;
  o["mode"] = result.offset.estimated ? "auto" : "given";
  o["explained_fraction"] = NumberOrNull(result.offset.explained_fraction);
  o["explained_fraction_at_zero_offset"] = NumberOrNull(result.offset.explained_fraction_zero_offset);
  if (result.offset.estimated) {
    o["search_s"] = {result.offset.search_lo_s, result.offset.search_hi_s};
    nlohmann::json curve = nlohmann::json::array();
    for (const auto& [d, e] : result.offset.curve) curve.push_back({d, e});
    o["curve_offset_s_explained"] = curve;
  }
  j["time_offset"] = o;
  j["rotation_fit_pairs"] = fitted;
  j["rms_rotation_before_rad_per_s"] = result.rms_rotation_before_rad_per_s;
  j["rms_rotation_after_rad_per_s"] = result.rms_rotation_after_rad_per_s;
  j["rotation_reduction_factor"] = NumberOrNull(result.rotation_reduction_factor);
  j["turning_pairs"] = result.turning_pairs;
  j["turning_threshold_rad_per_s"] = kTurnRate_rad_per_s;
  j["turning_rms_rotation_before_rad_per_s"] = result.turning_rms_before_rad_per_s;
  j["turning_rms_rotation_after_rad_per_s"] = result.turning_rms_after_rad_per_s;
  j["turning_reduction_factor"] = NumberOrNull(result.turning_reduction_factor);
  j["flow_to_gyro_scale"] = NumberOrNull(result.flow_to_gyro_scale);
  j["mean_q"] = mean_q;
  j["mean_valid_fraction"] = mean_valid;
  j["wall_time_s"] = result.wall_time_s;
  j["flow_time_s"] = result.flow_time_s;
  j["pairs_per_s"] = result.frames_per_s;
  j["overlay"] = config.overlay;
  WriteFileAtomic(out.Path("summary.json"), j.dump(2) + "\n");
  return result;
}

}  // namespace wallflow::loop
