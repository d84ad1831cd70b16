// Texture images of the generated worlds (see gen_textures.h, docs/worlds.md).

#include "worlds/gen_textures.h"

#include "render/image_io.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

namespace wallflow::worlds {
namespace {

/// Texels per side of a procedural image.
constexpr int kTexels = 512;

/// One octave of periodic value noise: random values on a (cells_u x cells_v)
/// lattice that wraps around the image, blended with the C1 smoothstep weight.
/// Adds amplitude * (value - 0.5) to out (kTexels x kTexels, row-major).
void AddOctave(std::vector<double>& out, int cells_u, int cells_v, double amplitude,
               std::uint64_t seed) {
  std::vector<double> lattice(static_cast<std::size_t>(cells_u) * cells_v);
  for (std::size_t k = 0; k < lattice.size(); ++k) {
    lattice[k] =
        static_cast<double>(GenRng::Hash(seed ^ (k * 0xD1B54A32D192ED03ULL)) >> 11) * 0x1.0p-53 -
        0.5;
  }
  const auto weight = [](double f) { return f * f * (3.0 - 2.0 * f); };
  for (int y = 0; y < kTexels; ++y) {
    const double fy = static_cast<double>(y) * cells_v / kTexels;
    const int j0 = static_cast<int>(fy), j1 = (j0 + 1) % cells_v;
    const double wy = weight(fy - j0);
    for (int x = 0; x < kTexels; ++x) {
      const double fx = static_cast<double>(x) * cells_u / kTexels;
      const int i0 = static_cast<int>(fx), i1 = (i0 + 1) % cells_u;
      const double wx = weight(fx - i0);
      const double a = lattice[j0 * cells_u + i0], b = lattice[j0 * cells_u + i1];
      const double c = lattice[j1 * cells_u + i0], d = lattice[j1 * cells_u + i1];
      const double top = a + (b - a) * wx, bottom = c + (d - c) * wx;
      out[static_cast<std::size_t>(y) * kTexels + x] += amplitude * (top + (bottom - top) * wy);
    }
  }
}

/// Rescales values to the given mean and standard deviation (fractions of full
/// scale), clamped to [0.02, 0.98], as an 8-bit grey image.
cv::Mat ToImage(const std::vector<double>& v, int width, int height, double mean, double sd) {
  double m = 0.0, m2 = 0.0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  for (double x : v) m2 += (x - m) * (x - m);
  const double s = std::sqrt(m2 / static_cast<double>(v.size()));
  const double gain = s > 0.0 ? sd / s : 0.0;
  cv::Mat img(height, width, CV_8UC1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const double g =
          std::clamp(mean + gain * (v[static_cast<std::size_t>(y) * width + x] - m), 0.02, 0.98);
      img.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(g * 255.0 + 0.5);
    }
  }
  return img;
}

/// A procedural image: octaves of 2^k cells per side for k in [k0, k1], the
/// v-direction cells divided by `stretch` (1: isotropic), the amplitude of
/// octave k per_octave^k times a random factor in [0.5, 1.5) (per_octave 1:
/// equal amplitude per octave; 0.5: amplitude ~ 1 / cells).
std::vector<double> Noise(GenRng& rng, int k0, int k1, int stretch, double per_octave) {
  std::vector<double> v(static_cast<std::size_t>(kTexels) * kTexels, 0.0);
  const std::uint64_t seed = rng.Next();
  for (int k = k0; k <= k1; ++k) {
    const int cells = 1 << k;
    double amplitude = rng.Uniform(0.5, 1.5);
    for (int i = 0; i < k; ++i) amplitude *= per_octave;
    AddOctave(v, cells, std::max(1, cells / stretch), amplitude,
              GenRng::Hash(seed + static_cast<std::uint64_t>(k)));
  }
  return v;
}

/// A square crop of a photograph, converted to grey, its contrast and mean
/// rescaled.
cv::Mat PhotoCrop(GenRng& rng, double mean, double sd_scale, std::string* source) {
  const auto& files = PhotoFiles();
  const std::string path =
      DataDir() + "/" +
      files[static_cast<std::size_t>(rng.Int(0, static_cast<int>(files.size()) - 1))];
  const cv::Mat photo = render::ReadImageQuiet(path, cv::IMREAD_GRAYSCALE);
  if (photo.empty()) throw std::runtime_error(path + ": cannot read the photograph");
  const int max_side = std::min({photo.cols, photo.rows, 384});
  const int side = rng.Int(std::min(128, max_side), max_side);
  const int x0 = rng.Int(0, photo.cols - side), y0 = rng.Int(0, photo.rows - side);
  std::vector<double> v(static_cast<std::size_t>(side) * side);
  double m = 0.0, m2 = 0.0;
  for (int y = 0; y < side; ++y) {
    for (int x = 0; x < side; ++x) {
      v[static_cast<std::size_t>(y) * side + x] = photo.at<std::uint8_t>(y0 + y, x0 + x) / 255.0;
    }
  }
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  for (double x : v) m2 += (x - m) * (x - m);
  const double sd = std::sqrt(m2 / static_cast<double>(v.size()));
  *source = path;
  return ToImage(v, side, side, mean, sd * sd_scale);
}

}  // namespace

const char* TextureClassName(TextureClass c) {
  switch (c) {
    case TextureClass::kFine:
      return "fine";
    case TextureClass::kCoarse:
      return "coarse";
    case TextureClass::kStripes:
      return "stripes";
    case TextureClass::kLowContrast:
      return "low_contrast";
    case TextureClass::kPhoto:
      return "photo";
  }
  return "?";
}

const std::vector<std::string>& PhotoFiles() {
  static const std::vector<std::string> files = {
      "middlebury/RubberWhale/frame10.png",  "textures/dimetrodon_frame10.png",
      "meshes/spot/spot_texture.png",        "meshes/spider_obj/wal67ar_small.jpg",
      "meshes/spider_obj/wal69ar_small.jpg", "meshes/spider_obj/drkwood2.jpg",
      "meshes/spider_obj/SpiderTex.jpg"};
  return files;
}

std::string DataDir() {
  if (const char* env = std::getenv("WALLFLOW_DATA_DIR"); env && *env) return env;
  return WALLFLOW_DATA_DIR;
}

GenSurface MakeSurface(const std::string& name, TextureClass cls, GenRng& rng) {
  GenSurface s;
  s.cls = cls;
  // Mean brightness: albedo times this surface's light level.
  const double mean = rng.Uniform(0.3, 0.85) * rng.Uniform(0.5, 1.0);
  const double sd = rng.Uniform(0.08, 0.22);
  cv::Mat img;
  std::string source = std::string("generated:") + TextureClassName(cls);
  switch (cls) {
    case TextureClass::kFine:  // 2..128 cells per tile, equal amplitude per octave
      s.tile_m = rng.Uniform(0.5, 1.5);
      img = ToImage(Noise(rng, 1, 7, 1, 1.0), kTexels, kTexels, mean, sd);
      break;
    case TextureClass::kCoarse:  // 2..16 cells, amplitude ~ 1/c (a red spectrum)
      s.tile_m = rng.Uniform(2.0, 6.0);
      img = ToImage(Noise(rng, 1, 4, 1, 0.5), kTexels, kTexels, mean, sd);
      break;
    case TextureClass::kStripes:  // cells 8 or 16 times finer across the stripes
      s.tile_m = rng.Uniform(1.0, 3.0);
      img = ToImage(Noise(rng, 3, 7, rng.Chance(0.5) ? 8 : 16, 1.0), kTexels, kTexels, mean, sd);
      break;
    case TextureClass::kLowContrast:  // broadband, 1.5-5 % standard deviation
      s.tile_m = rng.Uniform(0.5, 3.0);
      img = ToImage(Noise(rng, 1, 7, 1, rng.Chance(0.5) ? 1.0 : 0.7), kTexels, kTexels, mean,
                    rng.Uniform(0.015, 0.05));
      break;
    case TextureClass::kPhoto:
      s.tile_m = rng.Uniform(1.0, 4.0);
      img = PhotoCrop(rng, mean, rng.Uniform(0.5, 1.2), &source);
      break;
  }
  // Pattern orientation: a uniform point in the unit disc's ring, normalised.
  double cx = 1.0, cy = 0.0;
  for (int i = 0; i < 64; ++i) {
    const double x = rng.Uniform(-1.0, 1.0), y = rng.Uniform(-1.0, 1.0), r2 = x * x + y * y;
    if (r2 > 0.04 && r2 <= 1.0) {
      cx = x / std::sqrt(r2);
      cy = y / std::sqrt(r2);
      break;
    }
  }
  s.cos_a = cx;
  s.sin_a = cy;
  s.material.name = name + "/" + TextureClassName(cls);
  s.material.albedo_rgb = Eigen::Vector3f::Constant(static_cast<float>(mean));
  s.material.texture = std::make_shared<const cv::Mat>(std::move(img));
  s.material.texture_source = source;
  return s;
}

GenSurface DrawSurface(const std::string& name, GenRng& rng) {
  // fine 25 %, coarse 20 %, stripes 15 %, low contrast 15 %, photo 25 %.
  const double u = rng.Uniform01();
  const TextureClass cls = u < 0.25   ? TextureClass::kFine
                           : u < 0.45 ? TextureClass::kCoarse
                           : u < 0.60 ? TextureClass::kStripes
                           : u < 0.75 ? TextureClass::kLowContrast
                                      : TextureClass::kPhoto;
  return MakeSurface(name, cls, rng);
}

void MapUvs(render::Mesh& mesh, const GenSurface& s) {
  for (auto& uv : mesh.uvs) {
    const double u = uv.x(), v = uv.y();
    uv = Eigen::Vector2f(static_cast<float>((s.cos_a * u - s.sin_a * v) / s.tile_m),
                         static_cast<float>((s.sin_a * u + s.cos_a * v) / s.tile_m));
  }
}

}  // namespace wallflow::worlds
