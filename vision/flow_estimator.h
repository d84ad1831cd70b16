#pragma once
/// \file
/// Dense optic-flow estimators over OpenCV 4.6 (video + contrib optflow),
/// selected by name: one interface, many methods.

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "vision/flow_field.h"
#include "vision/validity.h"

namespace wallflow::vision {

/// Changes to a DIS preset (dis-ultrafast, dis-fast, dis-medium); ignored by the other
/// methods. A negative value keeps the preset's. OpenCV's presets assume video-sized
/// frames: PRESET_FAST matches 8 px patches at a quarter of the resolution, which on
/// the 48-row cylinder leaves a single pyramid level of 12 rows (docs/vision-accuracy.md,
/// "The rendered 2D sensor's DIS").
struct DisOverrides {
  int finest_scale = -1;                 ///< Pyramid level of the finest estimate (0: full resolution).
  int patch_size = -1;                   ///< Side of the matched patches, pixels of each level.
  int patch_stride = -1;                 ///< Pixels between patch centres at each level.
  int variational_refinement_iter = -1;  ///< Refinement iterations per level (0: none).
  int mean_normalization = -1;           ///< 0: match raw intensities; 1: subtract each patch's mean.
};

/// Options shared by every estimator.
struct FlowEstimatorOptions {
  /// OpenCV worker threads used while estimating (cv::setNumThreads is set to
  /// this before each call and restored after). DIS splits its patch search
  /// into one stripe per thread, so its output depends on this number; every
  /// method is deterministic for a fixed value. OpenCV's thread count is
  /// process-global: do not run estimators with different values concurrently.
  /// Default 1 (docs/performance.md, "Vision").
  int num_threads = 1;
};

/// A dense optic-flow method. Not thread-safe: one instance per thread.
/// Not copyable (it owns an OpenCV algorithm object whose buffers depend on the
/// image size; the instance is recreated when the size changes, a guard
/// against OpenCV's DIS misbehaving when reused across sizes).
class FlowEstimator {
 public:
  virtual ~FlowEstimator() = default;
  FlowEstimator(const FlowEstimator&) = delete;
  FlowEstimator& operator=(const FlowEstimator&) = delete;

  /// The name it was made with, e.g. "dis-fast".
  virtual std::string_view name() const = 0;
  /// Smallest width and height (pixels) the method accepts.
  virtual int min_side_px() const = 0;
  /// The scale at which it matches the image, for the texture test (vision/validity.h):
  /// DIS's finest level, patch and mean normalisation; full resolution and a 5 px
  /// window for the other methods.
  virtual TextureScale texture_scale() const = 0;

  /// Forward flow from grey0 to grey1 (both CV_8UC1, same size, each side at
  /// least min_side_px()). The result's valid mask is set where the flow is
  /// finite (it says nothing about texture: see vision/validity.h).
  /// Throws std::invalid_argument naming the method and the offending size or type.
  virtual PixelFlow Estimate(const cv::Mat& grey0, const cv::Mat& grey1) = 0;

 protected:
  FlowEstimator() = default;
};

/// Names MakeFlowEstimator accepts, in a stable order.
std::vector<std::string> FlowMethodNames();

/// Makes the estimator called name: dis-ultrafast, dis-fast, dis-medium,
/// farneback, tvl1, deepflow, pcaflow, rlof, simpleflow, sparsetodense.
/// Throws std::invalid_argument naming the unknown method and listing the known ones.
std::unique_ptr<FlowEstimator> MakeFlowEstimator(const std::string& name,
                                                 const FlowEstimatorOptions& options = {});

/// The same with changes to the DIS presets (ignored by the other methods).
/// Throws std::invalid_argument also on an override out of range.
std::unique_ptr<FlowEstimator> MakeFlowEstimator(const std::string& name,
                                                 const FlowEstimatorOptions& options,
                                                 const DisOverrides& dis);

}  // namespace wallflow::vision
