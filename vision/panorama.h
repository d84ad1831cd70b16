#pragma once
/// \file
/// Flow on a camera's image: panoramas wrap across their seam, fisheyes are
/// masked outside their image circle, textureless and inconsistent pixels are
/// marked invalid.

#include <memory>
#include <optional>
#include <utility>

#include <opencv2/core.hpp>

#include "vision/camera_model.h"
#include "vision/flow_estimator.h"
#include "vision/flow_field.h"
#include "vision/validity.h"

namespace wallflow::vision {

/// Columns copied across the seam on each side of a wrapping panorama of
/// width_px by default: an eighth of the width, at least 16 (two DIS patches),
/// at most half the width.
int DefaultSeamPad(int width_px);

/// The image with pad_px columns copied from the other side onto each side:
/// [last pad_px columns | image | first pad_px columns]. Any type.
/// Throws std::invalid_argument if pad_px is negative or more than the width.
cv::Mat PadSeam(const cv::Mat& image, int pad_px);

/// The inverse of PadSeam: drops pad_px columns on each side (a view, no copy).
cv::Mat CropSeam(const cv::Mat& padded, int pad_px);

/// CV_8UC1 of the camera's size: 255 where the pixel centre maps to a ray
/// (everything for panoramas and pinholes; the image circle of a fisheye),
/// eroded by margin_px so that the static rim of the circle does not leak into
/// the flow.
cv::Mat ImageCircleMask(const CameraModel& camera, int margin_px);

/// Parameters of CameraFlow.
struct CameraFlowParams {
  /// Seam padding for wrapping cameras, pixels; < 0 picks DefaultSeamPad.
  int seam_pad_px = -1;
  /// Pixels dropped inside a fisheye's image-circle rim.
  int rim_margin_px = 3;
  /// The rows [row_begin, row_end) on which flow is estimated (row_end < 0: to the
  /// bottom); the other rows are invalid. A consumer that reads only a band of the
  /// image (the 2D sensor's horizon circle) saves the flow's cost on the rest.
  int row_begin = 0;
  int row_end = -1;
  ValidityParams validity;
  /// The scale the texture is judged at; unset: the estimator's texture_scale().
  std::optional<TextureScale> texture_scale;
};

/// One flow estimator applied to one camera's images: pads across the seam of
/// a wrapping panorama before estimating (and checks texture, at the estimator's
/// texture_scale(), and forward-backward consistency on the padded images, so
/// validity is also continuous across the seam), crops after, and marks invalid
/// every pixel outside the image circle or the row band, without texture, or
/// inconsistent. Move-only.
class CameraFlow {
 public:
  /// Throws std::invalid_argument if estimator is null, the seam pad exceeds the width
  /// or the row band is empty or outside the image.
  CameraFlow(const CameraModel& camera, std::unique_ptr<FlowEstimator> estimator,
             const CameraFlowParams& params = {});

  /// Flow from grey0 to grey1 (CV_8UC1, the camera's size). Throws
  /// std::invalid_argument naming the expected and actual sizes.
  PixelFlow Estimate(const cv::Mat& grey0, const cv::Mat& grey1);

  const CameraModel& camera() const { return camera_; }
  const FlowEstimator& estimator() const { return *estimator_; }
  /// The image-circle mask (see ImageCircleMask).
  const cv::Mat& camera_mask() const { return camera_mask_; }
  int seam_pad_px() const { return pad_px_; }
  /// The row band flow is estimated on, [first, second).
  std::pair<int, int> rows() const { return {row_begin_, row_end_}; }

 private:
  CameraModel camera_;
  std::unique_ptr<FlowEstimator> estimator_;
  CameraFlowParams params_;
  int pad_px_ = 0;
  int row_begin_ = 0, row_end_ = 0;
  cv::Mat camera_mask_;
};

}  // namespace wallflow::vision
