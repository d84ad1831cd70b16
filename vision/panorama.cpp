#include "vision/panorama.h"

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

namespace wallflow::vision {

int DefaultSeamPad(int width_px) { return std::min(std::max(width_px / 8, 16), width_px / 2); }

cv::Mat PadSeam(const cv::Mat& image, int pad_px) {
  if (pad_px < 0 || pad_px > image.cols) {
    throw std::invalid_argument("seam pad must be in [0, width " + std::to_string(image.cols) +
                                "], got " + std::to_string(pad_px));
  }
  cv::Mat out;
  cv::copyMakeBorder(image, out, 0, 0, pad_px, pad_px, cv::BORDER_WRAP);
  return out;
}

cv::Mat CropSeam(const cv::Mat& padded, int pad_px) {
  if (pad_px < 0 || 2 * pad_px > padded.cols) {
    throw std::invalid_argument("seam crop " + std::to_string(pad_px) + " too large for width " +
                                std::to_string(padded.cols));
  }
  return padded(cv::Rect(pad_px, 0, padded.cols - 2 * pad_px, padded.rows));
}

cv::Mat ImageCircleMask(const CameraModel& camera, int margin_px) {
  cv::Mat mask(camera.height(), camera.width(), CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < mask.rows; ++r) {
    auto* m = mask.ptr<std::uint8_t>(r);
    for (int c = 0; c < mask.cols; ++c) {
      m[c] = camera.PixelToRay(Eigen::Vector2d(c + 0.5, r + 0.5)) ? 255 : 0;
    }
  }
  if (margin_px > 0 && !camera.wraps_horizontally() && cv::countNonZero(mask) < int(mask.total())) {
    // Erode only where the mask has holes (a fisheye circle); a full mask
    // (pinhole) would otherwise lose its image border too.
    cv::erode(mask, mask,
              cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                        cv::Size(2 * margin_px + 1, 2 * margin_px + 1)),
              cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(255));
  }
  return mask;
}

CameraFlow::CameraFlow(const CameraModel& camera, std::unique_ptr<FlowEstimator> estimator,
                       const CameraFlowParams& params)
    : camera_(camera), estimator_(std::move(estimator)), params_(params) {
  if (!estimator_) throw std::invalid_argument("CameraFlow: no flow estimator");
  if (camera_.wraps_horizontally()) {
    pad_px_ = params_.seam_pad_px < 0 ? DefaultSeamPad(camera_.width()) : params_.seam_pad_px;
    if (pad_px_ > camera_.width()) {
      throw std::invalid_argument("seam pad " + std::to_string(pad_px_) + " exceeds the width of " +
                                  camera_.spec());
    }
  }
  row_begin_ = params_.row_begin;
  row_end_ = params_.row_end < 0 ? camera_.height() : params_.row_end;
  if (row_begin_ < 0 || row_end_ > camera_.height() || row_end_ - row_begin_ < estimator_->min_side_px()) {
    throw std::invalid_argument("CameraFlow: row band [" + std::to_string(row_begin_) + ", " +
                                std::to_string(row_end_) + ") must lie in the " +
                                std::to_string(camera_.height()) + " rows of " + camera_.spec() +
                                " and hold at least " + std::to_string(estimator_->min_side_px()) +
                                " rows for " + std::string(estimator_->name()));
  }
  camera_mask_ = ImageCircleMask(camera_, params_.rim_margin_px);
}

PixelFlow CameraFlow::Estimate(const cv::Mat& grey0, const cv::Mat& grey1) {
  const cv::Size expected(camera_.width(), camera_.height());
  for (const cv::Mat* g : {&grey0, &grey1}) {
    if (g->size() != expected) {
      throw std::invalid_argument("image is " + std::to_string(g->cols) + "x" +
                                  std::to_string(g->rows) + " but camera " + camera_.spec() +
                                  " is " + std::to_string(expected.width) + "x" +
                                  std::to_string(expected.height));
    }
  }
  const bool band = row_begin_ > 0 || row_end_ < camera_.height();
  const cv::Range rows(row_begin_, row_end_);
  // Row bands are copied: OpenCV's DIS needs continuous images.
  const cv::Mat b0 = band ? grey0.rowRange(rows).clone() : grey0;
  const cv::Mat b1 = band ? grey1.rowRange(rows).clone() : grey1;
  const cv::Mat p0 = pad_px_ > 0 ? PadSeam(b0, pad_px_) : b0;
  const cv::Mat p1 = pad_px_ > 0 ? PadSeam(b1, pad_px_) : b1;
  PixelFlow padded = estimator_->Estimate(p0, p1);
  cv::Mat valid = padded.valid & TextureMask(p0, params_.validity,
                                             params_.texture_scale.value_or(estimator_->texture_scale()),
                                             padded.flow_px_per_frame);
  if (params_.validity.max_forward_backward_px > 0.0) {
    const PixelFlow backward = estimator_->Estimate(p1, p0);
    valid &= ForwardBackwardMask(padded.flow_px_per_frame, backward.flow_px_per_frame,
                                 params_.validity.max_forward_backward_px);
  }
  PixelFlow out;
  if (!band) {
    out.flow_px_per_frame = CropSeam(padded.flow_px_per_frame, pad_px_).clone();
    out.valid = CropSeam(valid, pad_px_) & camera_mask_;
    return out;
  }
  out.flow_px_per_frame = cv::Mat(expected, CV_32FC2, cv::Scalar(0, 0));
  out.valid = cv::Mat(expected, CV_8UC1, cv::Scalar(0));
  CropSeam(padded.flow_px_per_frame, pad_px_).copyTo(out.flow_px_per_frame.rowRange(rows));
  cv::Mat band_valid = out.valid.rowRange(rows);
  cv::bitwise_and(CropSeam(valid, pad_px_), camera_mask_.rowRange(rows), band_valid);
  return out;
}

}  // namespace wallflow::vision
