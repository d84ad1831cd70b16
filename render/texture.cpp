#include "render/texture.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

namespace wallflow::render {
namespace {

/// Floor and wrap into [0, n): repeat addressing.
inline int Wrap(int i, int n) {
  const int r = i % n;
  return r < 0 ? r + n : r;
}

/// A well-mixed 32-bit integer hash (lowbias32, Chris Wellons).
inline std::uint32_t Hash(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

/// 256 unit gradients at evenly spaced angles, indexed by a hash byte.
struct GradientTable {
  std::array<double, 256> gx, gy;
  GradientTable() {
    for (int i = 0; i < 256; ++i) {
      gx[i] = std::cos(i * (6.283185307179586 / 256.0));
      gy[i] = std::sin(i * (6.283185307179586 / 256.0));
    }
  }
};
const GradientTable& Gradients() {
  static const GradientTable table;
  return table;
}

inline double Fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

/// Periodic 2D gradient noise with `cells` lattice cells per unit, value in
/// about [-0.7, 0.7].
double GradientNoise(double x, double y, int cells, std::uint32_t salt) {
  const double fx = x * cells, fy = y * cells;
  const double x0 = std::floor(fx), y0 = std::floor(fy);
  const double tx = fx - x0, ty = fy - y0;
  const int ix = static_cast<int>(x0), iy = static_cast<int>(y0);
  const GradientTable& g = Gradients();
  auto corner = [&](int dx, int dy) {
    const std::uint32_t cx = static_cast<std::uint32_t>(Wrap(ix + dx, cells));
    const std::uint32_t cy = static_cast<std::uint32_t>(Wrap(iy + dy, cells));
    const std::uint32_t h = Hash(cx + 0x9e3779b9U * (cy + 0x632be5abU * salt)) >> 24;
    return g.gx[h] * (tx - dx) + g.gy[h] * (ty - dy);
  };
  const double sx = Fade(tx), sy = Fade(ty);
  const double a = corner(0, 0) + sx * (corner(1, 0) - corner(0, 0));
  const double b = corner(0, 1) + sx * (corner(1, 1) - corner(0, 1));
  return a + sy * (b - a);
}

// Octave k has 8 * 2^k cells per period: the finest (k = 4) cell is 4 texels of
// a 512-texel tile, so every octave is resolved by the tile itself.
constexpr int kOctaves = 5;
constexpr double kOctaveGain = 0.8;  // Fine octaves nearly as strong as coarse: texture at every range.

}  // namespace

float ProceduralNoise(double x, double y, std::uint32_t seed) {
  double sum = 0.0, amplitude = 1.0, norm = 0.0;
  for (int k = 0; k < kOctaves; ++k) {
    sum += amplitude * GradientNoise(x, y, ProceduralTile::kFeaturesPerPeriod << k,
                                     Hash(seed * 31U + static_cast<std::uint32_t>(k) + 1U));
    norm += amplitude;
    amplitude *= kOctaveGain;
  }
  return static_cast<float>(sum / norm);
}

MipTexture::MipTexture(const cv::Mat& image) {
  if (image.empty()) throw std::invalid_argument("MipTexture: empty image");
  if (image.type() != CV_8UC3 && image.type() != CV_8UC4 && image.type() != CV_8UC1) {
    throw std::invalid_argument("MipTexture: unsupported image type " + std::to_string(image.type()) +
                                " (need 8-bit grey, BGR or BGRA)");
  }
  Level l0;
  l0.width = image.cols;
  l0.height = image.rows;
  l0.bgr.resize(static_cast<std::size_t>(l0.width) * l0.height * 3);
  const int ch = image.channels();
  for (int r = 0; r < image.rows; ++r) {
    const std::uint8_t* row = image.ptr<std::uint8_t>(r);
    for (int c = 0; c < image.cols; ++c) {
      float* out = &l0.bgr[(static_cast<std::size_t>(r) * l0.width + c) * 3];
      for (int k = 0; k < 3; ++k) out[k] = row[c * ch + (ch == 1 ? 0 : k)] * (1.0f / 255.0f);
    }
  }
  levels_.push_back(std::move(l0));
  BuildPyramid();
}

MipTexture MipTexture::FromFloat(const cv::Mat& image) {
  if (image.empty()) throw std::invalid_argument("MipTexture::FromFloat: empty image");
  if (image.type() != CV_32FC3 && image.type() != CV_32FC1) {
    throw std::invalid_argument("MipTexture::FromFloat: need CV_32FC3 or CV_32FC1");
  }
  MipTexture t;
  t.channels_ = image.channels();
  Level l0;
  l0.width = image.cols;
  l0.height = image.rows;
  l0.bgr.resize(static_cast<std::size_t>(l0.width) * l0.height * t.channels_);
  for (int r = 0; r < image.rows; ++r) {
    const float* row = image.ptr<float>(r);
    std::copy(row, row + static_cast<std::size_t>(image.cols) * t.channels_,
              &l0.bgr[static_cast<std::size_t>(r) * l0.width * t.channels_]);
  }
  t.levels_.push_back(std::move(l0));
  t.BuildPyramid();
  return t;
}

void MipTexture::BuildPyramid() {
  // Box-filter 2x2 halving (floor of odd sizes, the last row/column folded into
  // the previous texel's average) down to 1x1.
  while (levels_.back().width > 1 || levels_.back().height > 1) {
    const Level& src = levels_.back();
    Level dst;
    dst.width = std::max(1, src.width / 2);
    dst.height = std::max(1, src.height / 2);
    dst.bgr.assign(static_cast<std::size_t>(dst.width) * dst.height * channels_, 0.0f);
    for (int r = 0; r < dst.height; ++r) {
      const int r0 = std::min(src.height - 1, 2 * r);
      const int r1 = (r == dst.height - 1) ? src.height - 1 : std::min(src.height - 1, 2 * r + 1);
      for (int c = 0; c < dst.width; ++c) {
        const int c0 = std::min(src.width - 1, 2 * c);
        const int c1 = (c == dst.width - 1) ? src.width - 1 : std::min(src.width - 1, 2 * c + 1);
        const int ch = channels_;
        float acc[3] = {0, 0, 0};
        int n = 0;
        for (int rr = r0; rr <= r1; ++rr) {
          for (int cc = c0; cc <= c1; ++cc) {
            const float* p = &src.bgr[(static_cast<std::size_t>(rr) * src.width + cc) * ch];
            for (int k = 0; k < ch; ++k) acc[k] += p[k];
            ++n;
          }
        }
        float* out = &dst.bgr[(static_cast<std::size_t>(r) * dst.width + c) * ch];
        for (int k = 0; k < ch; ++k) out[k] = acc[k] / n;
      }
    }
    levels_.push_back(std::move(dst));
  }
  if (channels_ == 1) {
    for (const Level& l : levels_) {
      grey_offset_.push_back(static_cast<int>(grey_texels_.size()));
      grey_width_.push_back(l.width);
      grey_height_.push_back(l.height);
      grey_texels_.insert(grey_texels_.end(), l.bgr.begin(), l.bgr.end());
    }
  }
}

namespace {
/// floor for |x| < 2^31 without a libm call (std::floor is one without SSE4.1).
inline int FloorToInt(float x) {
  const int i = static_cast<int>(x);
  return x < static_cast<float>(i) ? i - 1 : i;
}

/// Splits a repeating coordinate (texel units, centres at i + 0.5) into the two
/// wrapped texel indices and the blend weight, without integer division.
inline void WrapPair(float coord01, int n, int* i0, int* i1, float* a) {
  const float f = coord01 - static_cast<float>(FloorToInt(coord01));  // [0, 1]
  const float x = f * static_cast<float>(n) - 0.5f;  // [-0.5, n - 0.5]
  int k = FloorToInt(x);  // -1 .. n - 1
  *a = x - static_cast<float>(k);
  if (k >= n) k -= n;
  *i0 = k < 0 ? k + n : k;
  *i1 = k + 1 >= n ? k + 1 - n : k + 1;
}
}  // namespace

Eigen::Vector3f MipTexture::SampleLevel(float s, float t, int level) const {
  const Level& l = levels_[std::clamp(level, 0, num_levels() - 1)];
  // Texel centres at (i + 0.5) / W; t = 1 is the top row.
  int x0, x1, y0, y1;
  float ax, ay;
  WrapPair(s, l.width, &x0, &x1, &ax);
  WrapPair(1.0f - t, l.height, &y0, &y1, &ay);
  const int ch = channels_;
  const float* p00 = &l.bgr[(static_cast<std::size_t>(y0) * l.width + x0) * ch];
  const float* p01 = &l.bgr[(static_cast<std::size_t>(y0) * l.width + x1) * ch];
  const float* p10 = &l.bgr[(static_cast<std::size_t>(y1) * l.width + x0) * ch];
  const float* p11 = &l.bgr[(static_cast<std::size_t>(y1) * l.width + x1) * ch];
  if (ch == 1) {
    const float top = p00[0] + ax * (p01[0] - p00[0]);
    const float bottom = p10[0] + ax * (p11[0] - p10[0]);
    return Eigen::Vector3f::Constant(top + ay * (bottom - top));
  }
  Eigen::Vector3f out;
  for (int k = 0; k < 3; ++k) {
    const float top = p00[k] + ax * (p01[k] - p00[k]);
    const float bottom = p10[k] + ax * (p11[k] - p10[k]);
    out[k] = top + ay * (bottom - top);
  }
  return out;
}

namespace {
/// log2 for LOD selection: exact at powers of two, linear in between (error
/// < 0.09 levels), continuous and monotonic, and free of libm.
inline float FastLog2(float x) {
  // x = (1 + m) 2^e for a normal positive float: e from the exponent bits, m
  // from the mantissa bits.
  std::uint32_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  const int e = static_cast<int>((bits >> 23) & 0xFFu) - 127;
  const float m = static_cast<float>(bits & 0x7FFFFFu) * (1.0f / 8388608.0f);
  return static_cast<float>(e) + m;
}
}  // namespace

namespace {
/// SampleLevel's one-channel arithmetic, inlined (same operations, same bits).
inline float GreyBilinear(const std::vector<float>& texels, int width, int height, float s, float t) {
  int x0, x1, y0, y1;
  float ax, ay;
  WrapPair(s, width, &x0, &x1, &ax);
  WrapPair(1.0f - t, height, &y0, &y1, &ay);
  const float* r0 = &texels[static_cast<std::size_t>(y0) * width];
  const float* r1 = &texels[static_cast<std::size_t>(y1) * width];
  const float top = r0[x0] + ax * (r0[x1] - r0[x0]);
  const float bottom = r1[x0] + ax * (r1[x1] - r1[x0]);
  return top + ay * (bottom - top);
}
}  // namespace

namespace {
/// The trilinear grey sample of Sample's one-channel path.
template <typename Level>
inline float GreyTrilinear(const std::vector<Level>& levels, float s, float t, float footprint_texels) {
  const int num_levels = static_cast<int>(levels.size());
  const Level& first = levels.front();
  if (!(footprint_texels > 1.0f)) return GreyBilinear(first.bgr, first.width, first.height, s, t);
  const float lod = std::min(FastLog2(footprint_texels), static_cast<float>(num_levels - 1));
  const int l0 = static_cast<int>(lod);
  const float frac = lod - l0;
  const Level& la = levels[l0];
  const float a = GreyBilinear(la.bgr, la.width, la.height, s, t);
  if (frac <= 0.0f || l0 + 1 >= num_levels) return a;
  const Level& lb = levels[l0 + 1];
  const float b = GreyBilinear(lb.bgr, lb.width, lb.height, s, t);
  return a + frac * (b - a);
}
}  // namespace

void MipTexture::SampleGrey(const float* s, const float* t, const float* footprint_texels, int n,
                            float* out) const {
  if (channels_ != 1) throw std::logic_error("MipTexture::SampleGrey on a three-channel texture");
  // GreyTrilinear without its branches (a packet's lanes straddle level and
  // footprint boundaries, so the branches mispredict): always two bilinear
  // samples, levels l0 and l1 = min(l0 + 1, last), blended by frac. Where
  // GreyTrilinear returns level l0 alone, frac is 0 here and a + 0 (b - a) = a,
  // the same bits (b is finite).
  const int last = num_levels() - 1;
  const float last_f = static_cast<float>(last);
  const Level* levels = levels_.data();
  for (int k = 0; k < n; ++k) {
    const float fp = footprint_texels[k];
    const float lod = fp > 1.0f ? std::min(FastLog2(fp), last_f) : 0.0f;
    const int l0 = static_cast<int>(lod);
    const float frac = lod - static_cast<float>(l0);
    const int l1 = std::min(l0 + 1, last);
    const Level& la = levels[l0];
    const Level& lb = levels[l1];
    const float a = GreyBilinear(la.bgr, la.width, la.height, s[k], t[k]);
    const float b = GreyBilinear(lb.bgr, lb.width, lb.height, s[k], t[k]);
    out[k] = a + frac * (b - a);
  }
}

Eigen::Vector3f MipTexture::Sample(float s, float t, float footprint_texels) const {
  if (channels_ == 1) {
    // The procedural tiles' path: one fused function, no Vector3f arithmetic.
    return Eigen::Vector3f::Constant(GreyTrilinear(levels_, s, t, footprint_texels));
  }
  if (!(footprint_texels > 1.0f)) return SampleLevel(s, t, 0);
  const float lod = std::min(FastLog2(footprint_texels), static_cast<float>(num_levels() - 1));
  const int l0 = static_cast<int>(lod);
  const float frac = lod - l0;
  const Eigen::Vector3f a = SampleLevel(s, t, l0);
  if (frac <= 0.0f || l0 + 1 >= num_levels()) return a;
  return a + frac * (SampleLevel(s, t, l0 + 1) - a);
}

namespace {
cv::Mat BakeProceduralImage(const ProceduralTexture& procedural) {
  const int n = ProceduralTile::kResolution;
  cv::Mat img(n, n, CV_32FC1);
  // Rows in parallel; each texel depends on its coordinates only.
  tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& rows) {
    for (int r = rows.begin(); r != rows.end(); ++r) {
      for (int c = 0; c < n; ++c) {
        // Row 0 is the top (t = 1): y = 1 - (r + 0.5) / n; the noise is periodic
        // so the orientation only matters for consistency with MipTexture.
        img.at<float>(r, c) = ProceduralNoise((c + 0.5) / n, 1.0 - (r + 0.5) / n, procedural.seed);
      }
    }
  });
  // Sums in a fixed order: the same bits whatever the thread count.
  double sum = 0.0, sum2 = 0.0;
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      const double value = img.at<float>(r, c);
      sum += value;
      sum2 += value * value;
    }
  }
  // Normalise to mean 0.55 and standard deviation 0.2: strong contrast at every
  // seed, clipped to [0.05, 1] so that no texel is black.
  const double count = static_cast<double>(n) * n;
  const double mean = sum / count;
  const double sd = std::sqrt(std::max(1e-12, sum2 / count - mean * mean));
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      float& v = img.at<float>(r, c);
      v = static_cast<float>(std::clamp(0.55 + 0.2 * (v - mean) / sd, 0.05, 1.0));
    }
  }
  return img;
}
}  // namespace

namespace {
const ProceduralTexture& Validated(const ProceduralTexture& procedural) {
  if (!(procedural.feature_size_m > 0.0) || !std::isfinite(procedural.feature_size_m)) {
    throw std::invalid_argument("procedural texture: feature_size_m must be finite and > 0, got " +
                                std::to_string(procedural.feature_size_m));
  }
  return procedural;
}
}  // namespace

ProceduralTile::ProceduralTile(const ProceduralTexture& procedural)
    : period_m_(kFeaturesPerPeriod * Validated(procedural).feature_size_m),
      inv_period_(1.0 / period_m_),
      texels_per_m_(kResolution / period_m_),
      texture_(MipTexture::FromFloat(BakeProceduralImage(procedural))) {}

}  // namespace wallflow::render
