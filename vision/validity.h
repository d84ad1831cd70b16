#pragma once
/// \file
/// Where optic flow is measured: a texture test on the image and a
/// forward-backward consistency test on the flow. Pixels that fail become
/// invalid (the paper's "no flow measured", Section 3), never zero flow.

#include <opencv2/core.hpp>

namespace wallflow::vision {

/// The scale at which a flow method matches the image (FlowEstimator::texture_scale):
/// the pyramid level of its finest estimate (the image shrunk 2^level times by
/// pixel-area averaging, as DIS builds its pyramid) and the side of the patch it
/// matches there; zero_mean if it subtracts each patch's mean before matching (DIS's
/// mean normalisation), which makes a patch's mean gradient (a brightness ramp)
/// carry no information about the displacement.
struct TextureScale {
  int level = 0;
  int patch_px = 5;
  bool zero_mean = false;
};

/// Which displacement the texture must determine.
enum class TextureAperture {
  kBoth,        ///< Both components: the smaller eigenvalue of the patch's structure tensor.
  kHorizontal,  ///< The horizontal one, the vertical left free: Sxx - Sxy^2 / Syy.
};

/// Parameters of the validity tests.
struct ValidityParams {
  /// Standard deviation of the sensor's noise on the full-resolution image, grey
  /// levels. The 8-bit rounding of every pyramid level (1/sqrt(12) level) is
  /// always added; the level's noise is noise / 2^level (the mean of 4^level pixels).
  double noise_grey_levels = 1.0;
  /// A pixel is textured if the noise alone would leave the displacement of the
  /// patch around it, at the flow's scale, a standard deviation of at most this
  /// many full-resolution pixels (the least-squares bound noise / sqrt(information)).
  double max_flow_sd_px = 0.1;
  /// ... or of at most this fraction of the displacement measured there (when the
  /// mask is given the flow): what the wide-field integrals need is the error
  /// relative to the flow, and a surface close by, whose texture the camera sees
  /// magnified and therefore smooth, moves by many pixels. 0: the absolute bound alone.
  double max_flow_sd_rel = 0.0;
  /// A pixel is also flat (untextured) if the gradient energy of its own 3 x 3
  /// neighbourhood at the flow's level is below this many times what the noise alone
  /// gives there on average: patch matching lends such a pixel (a textureless sky or
  /// plain wall beside a textured surface) the displacement of texture up to half a
  /// patch away. 0 disables the test.
  double min_local_snr = 4.0;
  TextureAperture aperture = TextureAperture::kBoth;
  /// Largest |forward(p) + backward(p + forward(p))|, pixels, for a consistent
  /// pixel. <= 0 disables the test (it needs a second, backward flow).
  double max_forward_backward_px = 0.0;
};

/// The predicted standard deviation (full-resolution pixels, CV_32FC1 of grey's size)
/// of the displacement that patch matching at `scale` measures around each pixel, if
/// image noise were its only error: at the pyramid level, with gradients gx, gy
/// (3x3 Sobel / 8, grey levels per level pixel) summed over the patch into the
/// structure tensor S (after removing the patch means if scale.zero_mean), the
/// information is S's smaller eigenvalue (kBoth) or Sxx - Sxy^2 / Syy (kHorizontal),
/// and sd = 2^level sigma_level / sqrt(information), sigma_level^2 =
/// (noise / 2^level)^2 + 1/12. +inf where there is no information or the pixel is
/// flat (ValidityParams::min_local_snr). Throws
/// std::invalid_argument on a non-grey image or bad params.
cv::Mat PredictedFlowSd(const cv::Mat& grey, const ValidityParams& params, const TextureScale& scale);

/// CV_8UC1, 255 where grey (CV_8UC1) is textured at the flow's scale:
/// PredictedFlowSd <= max(params.max_flow_sd_px, params.max_flow_sd_rel |flow|), with
/// |flow| the length of `flow_px` (CV_32FC2 of grey's size, pixels; empty: 0).
/// Throws std::invalid_argument on a non-grey image, a flow of another size or type,
/// or bad params.
cv::Mat TextureMask(const cv::Mat& grey, const ValidityParams& params, const TextureScale& scale = {},
                    const cv::Mat& flow_px = {});

/// CV_8UC1, 255 where the forward flow (frame 0 -> 1) and the backward flow
/// (1 -> 0), both CV_32FC2 pixels/frame of the same size, agree: the backward
/// flow sampled bilinearly at p + forward(p) cancels forward(p) to within
/// max_px. Pixels whose end point leaves the image are inconsistent (0).
cv::Mat ForwardBackwardMask(const cv::Mat& forward_px, const cv::Mat& backward_px, double max_px);

}  // namespace wallflow::vision
