#pragma once
/// \file
/// Textures for the renderer: mip-mapped images sampled trilinearly by a pixel
/// footprint, and the procedural texture baked into a periodic mip-mapped tile.
///
/// Filtering matters for optic flow: a texture sampled below its Nyquist rate
/// shimmers as the camera moves, and shimmer is false flow. Sampling level
/// log2(footprint) of a box-filtered pyramid keeps each pixel's value the mean of
/// the texture over (roughly) its footprint.

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "render/mesh.h"

namespace wallflow::render {

/// A mip-mapped texture: float B, G, R in [0, 1] (or one grey channel,
/// returned replicated), repeat addressing. Texture coordinates (s, t) follow the OpenGL/assimp convention:
/// s = 0 the image's left edge, t = 0 its BOTTOM edge (t = 1 the top row), one
/// unit the whole image. Immutable once built; safe to sample from many threads.
class MipTexture {
 public:
  /// From an 8-bit image: CV_8UC3 (BGR), CV_8UC4 (BGRA, alpha ignored) or
  /// CV_8UC1 (grey). Throws std::invalid_argument on an empty image or another type.
  explicit MipTexture(const cv::Mat& image);

  /// From a float image CV_32FC3 (BGR) or CV_32FC1 (grey, stored as one
  /// channel) with values in [0, 1].
  static MipTexture FromFloat(const cv::Mat& image);

  int width() const { return levels_.front().width; }
  int height() const { return levels_.front().height; }
  int num_levels() const { return static_cast<int>(levels_.size()); }

  /// Trilinear sample at (s, t). footprint_texels is the width of the pixel's
  /// footprint in level-0 texels; <= 1 samples level 0 bilinearly. The level of
  /// detail is log2(footprint) at powers of two and linear in the footprint in
  /// between (a cheap, continuous, monotonic log2).
  Eigen::Vector3f Sample(float s, float t, float footprint_texels) const;

  /// Channels stored: 1 (grey) or 3 (B, G, R).
  int channels() const { return channels_; }

  /// Grey textures (channels() == 1) only, many samples at once:
  /// out[k] = Sample(s[k], t[k], footprint_texels[k]).x() for k in [0, n), same
  /// bits. Throws std::logic_error on a three-channel texture.
  void SampleGrey(const float* s, const float* t, const float* footprint_texels, int n,
                  float* out) const;

  /// Bilinear sample of one pyramid level (level clamped to the valid range).
  Eigen::Vector3f SampleLevel(float s, float t, int level) const;

  /// A grey texture's pyramid as one array (for vectorised sampling): level l
  /// is width[l] x height[l] texels, row-major, row 0 = top, starting at
  /// texels[offset[l]]. Valid while the texture lives; empty (num_levels 0)
  /// for a three-channel texture.
  struct GreyLevels {
    const float* texels = nullptr;
    const int* offset = nullptr;
    const int* width = nullptr;
    const int* height = nullptr;
    int num_levels = 0;
  };
  GreyLevels grey_levels() const {
    return {grey_texels_.data(), grey_offset_.data(), grey_width_.data(), grey_height_.data(),
            static_cast<int>(grey_offset_.size())};
  }

 private:
  struct Level {
    int width = 0;
    int height = 0;
    std::vector<float> bgr;  ///< Row-major, channels_ floats per texel, row 0 = top.
  };
  int channels_ = 3;
  MipTexture() = default;
  void BuildPyramid();
  std::vector<Level> levels_;
  std::vector<float> grey_texels_;  ///< channels_ == 1: all levels, concatenated.
  std::vector<int> grey_offset_, grey_width_, grey_height_;
};

/// The procedural texture of a Material baked into one periodic tile: multi-
/// octave gradient (Perlin) noise, deterministic in (feature_size_m, seed).
/// The tile repeats every period_m() metres in both surface coordinates.
class ProceduralTile {
 public:
  /// Throws std::invalid_argument if feature_size_m is not finite and > 0.
  explicit ProceduralTile(const ProceduralTexture& procedural);
  /// Grey value in [0, 1] (replicated in 3 channels) at surface coordinates
  /// (u, v) in metres, filtered over a footprint of footprint_m metres.
  Eigen::Vector3f Sample(double u_m, double v_m, double footprint_m) const {
    return texture_.Sample(static_cast<float>(u_m * inv_period_), static_cast<float>(v_m * inv_period_),
                           static_cast<float>(footprint_m * texels_per_m_));
  }
  double period_m() const { return period_m_; }
  double texels_per_m() const { return texels_per_m_; }
  const MipTexture& texture() const { return texture_; }

  /// Texels per side of the tile and coarsest features per period.
  static constexpr int kResolution = 512;
  static constexpr int kFeaturesPerPeriod = 8;

 private:
  double period_m_;
  double inv_period_;
  double texels_per_m_;
  MipTexture texture_;
};

/// The unfiltered multi-octave noise the tile is baked from, at tile coordinates
/// (x, y) in [0, 1) (periodic): value in [0, 1]. For tests.
float ProceduralNoise(double x, double y, std::uint32_t seed);

}  // namespace wallflow::render
