#include "vision/flow_estimator.h"

#include <cmath>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <utility>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/optflow.hpp>
#include <opencv2/optflow/pcaflow.hpp>
#include <opencv2/optflow/rlofflow.hpp>
#include <opencv2/video/tracking.hpp>

namespace wallflow::vision {
namespace {

using Factory = std::function<cv::Ptr<cv::DenseOpticalFlow>()>;

struct MethodSpec {
  const char* name;
  Factory make;
  int dis_preset;     ///< cv::DISOpticalFlow preset, or -1 for a method that is not DIS.
  bool colour_input;  ///< The OpenCV method wants CV_8UC3 (RLOF's cross support, SimpleFlow).
  int min_side_px;
};

// Minimum sides: DIS builds a pyramid down to patches of 8 px and crashed on
// images only a few patches wide; 16 px keeps at least two patches at the
// finest scale it uses. The other methods get the same floor; SimpleFlow and
// DeepFlow build deeper pyramids and need more. OpenCV 4.6's PCAFlow corrupts
// the heap on images 48 rows high (measured: 300x48, 450x48 and 584x48 abort
// in malloc; 56 and 64 rows work), so it gets 64.
const std::vector<MethodSpec>& Methods() {
  static const std::vector<MethodSpec> methods = {
      {"dis-ultrafast", nullptr, cv::DISOpticalFlow::PRESET_ULTRAFAST, false, 16},
      {"dis-fast", nullptr, cv::DISOpticalFlow::PRESET_FAST, false, 16},
      {"dis-medium", nullptr, cv::DISOpticalFlow::PRESET_MEDIUM, false, 16},
      {"farneback", [] { return cv::FarnebackOpticalFlow::create(); }, -1, false, 16},
      {"tvl1", [] { return cv::optflow::createOptFlow_DualTVL1(); }, -1, false, 16},
      {"deepflow", [] { return cv::optflow::createOptFlow_DeepFlow(); }, -1, false, 32},
      {"pcaflow", [] { return cv::optflow::createOptFlow_PCAFlow(); }, -1, false, 64},
      {"rlof", [] { return cv::optflow::DenseRLOFOpticalFlow::create(); }, -1, true, 16},
      {"simpleflow", [] { return cv::optflow::createOptFlow_SimpleFlow(); }, -1, true, 32},
      {"sparsetodense", [] { return cv::optflow::createOptFlow_SparseToDense(); }, -1, false, 16},
  };
  return methods;
}

/// Sets OpenCV's thread count for one scope and restores it after.
class ScopedCvThreads {
 public:
  explicit ScopedCvThreads(int n) : previous_(cv::getNumThreads()) {
    if (previous_ != n) cv::setNumThreads(n);
  }
  ~ScopedCvThreads() {
    if (cv::getNumThreads() != previous_) cv::setNumThreads(previous_);
  }
  ScopedCvThreads(const ScopedCvThreads&) = delete;
  ScopedCvThreads& operator=(const ScopedCvThreads&) = delete;

 private:
  int previous_;
};

/// A DIS preset with the overrides applied.
cv::Ptr<cv::DISOpticalFlow> MakeDis(int preset, const DisOverrides& o) {
  cv::Ptr<cv::DISOpticalFlow> d = cv::DISOpticalFlow::create(preset);
  if (o.finest_scale >= 0) d->setFinestScale(o.finest_scale);
  if (o.patch_size > 0) d->setPatchSize(o.patch_size);
  if (o.patch_stride > 0) d->setPatchStride(o.patch_stride);
  if (o.variational_refinement_iter >= 0) d->setVariationalRefinementIterations(o.variational_refinement_iter);
  if (o.mean_normalization >= 0) d->setUseMeanNormalization(o.mean_normalization != 0);
  return d;
}

class OpenCvFlowEstimator final : public FlowEstimator {
 public:
  OpenCvFlowEstimator(const MethodSpec& spec, const FlowEstimatorOptions& options,
                      const DisOverrides& dis)
      : spec_(spec), options_(options), dis_(dis) {
    if (spec_.dis_preset >= 0) {
      const cv::Ptr<cv::DISOpticalFlow> d = MakeDis(spec_.dis_preset, dis_);
      texture_scale_ = {d->getFinestScale(), d->getPatchSize(), d->getUseMeanNormalization()};
    }
  }

  std::string_view name() const override { return spec_.name; }
  int min_side_px() const override { return spec_.min_side_px; }
  TextureScale texture_scale() const override { return texture_scale_; }

  PixelFlow Estimate(const cv::Mat& grey0, const cv::Mat& grey1) override {
    const std::string who = std::string("flow method ") + spec_.name + ": ";
    if (grey0.empty() || grey1.empty()) throw std::invalid_argument(who + "empty image");
    if (grey0.type() != CV_8UC1 || grey1.type() != CV_8UC1) {
      throw std::invalid_argument(who + "images must be 8-bit grey (CV_8UC1), got types " +
                                  std::to_string(grey0.type()) + " and " +
                                  std::to_string(grey1.type()));
    }
    if (grey0.size() != grey1.size()) {
      throw std::invalid_argument(who + "image sizes differ: " + std::to_string(grey0.cols) +
                                  "x" + std::to_string(grey0.rows) + " vs " +
                                  std::to_string(grey1.cols) + "x" +
                                  std::to_string(grey1.rows));
    }
    if (grey0.cols < spec_.min_side_px || grey0.rows < spec_.min_side_px) {
      throw std::invalid_argument(who + "image " + std::to_string(grey0.cols) + "x" +
                                  std::to_string(grey0.rows) + " is too small, each side must be >= " +
                                  std::to_string(spec_.min_side_px) + " px");
    }
    // A fresh OpenCV instance per image size: DIS keeps per-size buffers and has
    // crashed when one instance was reused across sizes.
    if (!algorithm_ || size_ != grey0.size()) {
      if (spec_.dis_preset >= 0) {
        algorithm_ = MakeDis(spec_.dis_preset, dis_);
      } else {
        algorithm_ = spec_.make();
      }
      size_ = grey0.size();
    }
    ScopedCvThreads threads(options_.num_threads);
    cv::Mat in0 = grey0, in1 = grey1;
    if (spec_.colour_input) {
      cv::cvtColor(grey0, in0, cv::COLOR_GRAY2BGR);
      cv::cvtColor(grey1, in1, cv::COLOR_GRAY2BGR);
    }
    PixelFlow out;
    out.flow_px_per_frame = cv::Mat(grey0.size(), CV_32FC2, cv::Scalar(0, 0));
    algorithm_->calc(in0, in1, out.flow_px_per_frame);
    if (out.flow_px_per_frame.type() != CV_32FC2 || out.flow_px_per_frame.size() != grey0.size()) {
      throw std::runtime_error(who + "OpenCV returned a flow of unexpected type or size");
    }
    out.valid = cv::Mat(grey0.size(), CV_8UC1);
    for (int r = 0; r < out.flow_px_per_frame.rows; ++r) {
      const auto* f = out.flow_px_per_frame.ptr<cv::Vec2f>(r);
      auto* v = out.valid.ptr<std::uint8_t>(r);
      for (int c = 0; c < out.flow_px_per_frame.cols; ++c) {
        v[c] = (std::isfinite(f[c][0]) && std::isfinite(f[c][1])) ? 255 : 0;
      }
    }
    return out;
  }

 private:
  const MethodSpec& spec_;
  FlowEstimatorOptions options_;
  DisOverrides dis_;
  cv::Ptr<cv::DenseOpticalFlow> algorithm_;
  cv::Size size_;
  TextureScale texture_scale_;
};

}  // namespace

std::vector<std::string> FlowMethodNames() {
  std::vector<std::string> names;
  for (const auto& m : Methods()) names.emplace_back(m.name);
  return names;
}

std::unique_ptr<FlowEstimator> MakeFlowEstimator(const std::string& name,
                                                 const FlowEstimatorOptions& options) {
  return MakeFlowEstimator(name, options, DisOverrides{});
}

std::unique_ptr<FlowEstimator> MakeFlowEstimator(const std::string& name,
                                                 const FlowEstimatorOptions& options,
                                                 const DisOverrides& d) {
  if (d.finest_scale > 8 || d.patch_size == 0 || d.patch_size == 1 || d.patch_stride == 0 ||
      (d.patch_size > 0 && d.patch_stride > d.patch_size) || d.mean_normalization > 1) {
    throw std::invalid_argument("DIS overrides: finest scale must be <= 8, patch size >= 2, patch "
                                "stride in [1, patch size] and mean normalisation 0, 1 or negative");
  }
  if (options.num_threads < 1) {
    throw std::invalid_argument("flow estimator threads must be >= 1, got " +
                                std::to_string(options.num_threads));
  }
  for (const auto& m : Methods()) {
    if (name == m.name) return std::make_unique<OpenCvFlowEstimator>(m, options, d);
  }
  std::string known;
  for (const auto& m : Methods()) known += (known.empty() ? "" : ", ") + std::string(m.name);
  throw std::invalid_argument("unknown flow method '" + name + "' (known: " + known + ")");
}

}  // namespace wallflow::vision
