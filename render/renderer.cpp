#include "render/renderer.h"

#include "control/frames.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "render/shading.h"
#include "render/simd.h"

namespace wallflow::render {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace

RayTable::RayTable(const vision::CameraRig& rig) : rig_(rig) {
  const int w = width(), h = height();
  const std::size_t n = static_cast<std::size_t>(w) * h;
  rays_C_.assign(n, Eigen::Vector3f::Zero());
  has_ray_.assign(n, 0);
  pixel_angle_rad_.assign(n, 0.0f);
  const vision::CameraModel& cam = rig_.model;
  tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
  for (int r = rows.begin(); r != rows.end(); ++r) {
    for (int c = 0; c < w; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * w + c;
      const Eigen::Vector2d centre(c + 0.5, r + 0.5);
      const auto ray = cam.PixelToRay(centre);
      if (!ray) continue;
      has_ray_[i] = 1;
      rays_C_[i] = ray->cast<float>();
      // Angular size from the rays through the midpoints of opposite edges; at
      // an image border (or a fisheye rim) the missing side is mirrored.
      double extent = 0.0;
      for (const Eigen::Vector2d& step : {Eigen::Vector2d(0.5, 0.0), Eigen::Vector2d(0.0, 0.5)}) {
        const auto a = cam.PixelToRay(centre - step), b = cam.PixelToRay(centre + step);
        double angle = 0.0;
        if (a && b) angle = AngleBetween(*a, *b);
        else if (a) angle = 2.0 * AngleBetween(*a, *ray);
        else if (b) angle = 2.0 * AngleBetween(*b, *ray);
        extent = std::max(extent, angle);
      }
      pixel_angle_rad_[i] = static_cast<float>(extent);
    }
  }
  });
  const int tiles_x = (w + kTile - 1) / kTile, tiles_y = (h + kTile - 1) / kTile;
  tile_begin_.reserve(static_cast<std::size_t>(tiles_x) * tiles_y + 1);
  tile_begin_.push_back(0);
  for (int ty = 0; ty < tiles_y; ++ty) {
    for (int tx = 0; tx < tiles_x; ++tx) {
      for (int r = ty * kTile; r < std::min(h, (ty + 1) * kTile); ++r) {
        for (int c = tx * kTile; c < std::min(w, (tx + 1) * kTile); ++c) {
          const int i = r * w + c;
          if (has_ray_[i]) tile_pixels_.push_back(i);
        }
      }
      tile_begin_.push_back(static_cast<int>(tile_pixels_.size()));
    }
  }
  packed_begin_.assign(1, 0);
  for (int t = 0; t < num_tiles(); ++t) {
    const int count = tile_begin_[t + 1] - tile_begin_[t];
    packed_begin_.push_back(packed_begin_.back() + (count + 15) / 16 * 16);
  }
  const std::size_t m = static_cast<std::size_t>(packed_begin_.back());
  packed_x_.resize(m);
  packed_y_.resize(m);
  packed_z_.resize(m);
  packed_angle_.resize(m);
  for (int t = 0; t < num_tiles(); ++t) {
    const auto pixels = tile_pixels(t);
    for (int k = packed_begin_[t]; k < packed_begin_[t + 1]; ++k) {
      const int local = std::min(k - packed_begin_[t], static_cast<int>(pixels.size()) - 1);
      const int i = pixels.empty() ? 0 : pixels[local];
      packed_x_[k] = rays_C_[i].x();
      packed_y_[k] = rays_C_[i].y();
      packed_z_[k] = rays_C_[i].z();
      packed_angle_[k] = pixel_angle_rad_[i];
    }
  }
  ray_x_.resize(n);
  ray_y_.resize(n);
  ray_z_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    ray_x_[i] = rays_C_[i].x();
    ray_y_[i] = rays_C_[i].y();
    ray_z_[i] = rays_C_[i].z();
    if (!has_ray_[i]) no_ray_pixels_.push_back(static_cast<int>(i));
  }
}

/// What the renderer keeps per scene: decoded textures and the shading records
/// (render/shading.h).
struct Renderer::Shading : detail::ShadingTables {
  using ShadingTables::ShadingTables;
};

Renderer::Renderer(const Scene& scene, const vision::CameraRig& rig, const RenderOptions& options)
    : scene_(&scene),
      options_(options),
      rays_(std::make_unique<RayTable>(rig)),
      shading_(std::make_unique<Shading>(scene, options)) {}

Renderer::Renderer(Renderer&&) noexcept = default;
Renderer::~Renderer() = default;

namespace {

void CheckPose(const Eigen::Isometry3d& X_WB) {
  if (!X_WB.matrix().allFinite()) {
    throw std::invalid_argument("render: body pose is not finite (NaN or inf in X_WB)");
  }
}

using detail::PacketBytes;
using detail::RotatePacketAvx2;
using detail::ShadePacket;
using detail::ShadePacketAvx2;
using detail::ShadePacketAvx512;
using detail::TexelPrefetch;
using detail::ToByte;
using simd::CpuHasAvx2;

/// Casts every tile's rays from X_WB as 16-wide packets and calls
/// shade(pixels, n, rays, hits, pixel_angles, prefetch) per packet (n <= 16
/// lanes; prefetch is the calling thread's, its tile and packet set); avx2
/// rotates the rays with AVX2 (the same bits).
template <typename Shade>
void TraceTiles(const Scene& scene, const RayTable& rays, const Eigen::Isometry3d& X_WB, bool avx2,
                const Shade& shade) {
  const Eigen::Matrix3f R = (X_WB.linear() * rays.rig().R_BC).cast<float>();
  const Eigen::Vector3f p_WC = X_WB.translation().cast<float>();
  const float* rx = rays.packed_ray_x();
  const float* ry = rays.packed_ray_y();
  const float* rz = rays.packed_ray_z();
  const float* angle = rays.packed_pixel_angle();
  tbb::parallel_for(tbb::blocked_range<int>(0, rays.num_tiles()), [&](const tbb::blocked_range<int>& range) {
    RayPacket16 packet;
    HitPacket16 hits;
    TexelPrefetch prefetch;
    for (int tile = range.begin(); tile != range.end(); ++tile) {
      prefetch.tile = tile;
      const auto pixels = rays.tile_pixels(tile);
      const int count = static_cast<int>(pixels.size());
      for (int start = 0; start < count; start += 16) {
        const int n = std::min(16, count - start);
        const int o = rays.packed_begin(tile) + start;
        if (avx2) {
          RotatePacketAvx2(R, rx + o, ry + o, rz + o, packet);
        } else {
          for (int k = 0; k < 16; ++k) {  // All 16 lanes (padded): vectorised.
            const float x = rx[o + k], y = ry[o + k], z = rz[o + k];
            packet.dir_x[k] = R(0, 0) * x + R(0, 1) * y + R(0, 2) * z;
            packet.dir_y[k] = R(1, 0) * x + R(1, 1) * y + R(1, 2) * z;
            packet.dir_z[k] = R(2, 0) * x + R(2, 1) * y + R(2, 2) * z;
          }
        }
        scene.IntersectPacket(p_WC, packet, n, hits);
        prefetch.packet = start / 16;
        shade(pixels.data() + start, n, packet, hits, angle + o, prefetch);
      }
    }
  });
}
}  // namespace

RenderedFrame Renderer::Render(const Eigen::Isometry3d& X_WB) const {
  RenderedFrame f;
  Render(X_WB, f);
  return f;
}

void Renderer::Render(const Eigen::Isometry3d& X_WB, RenderedFrame& f) const {
  CheckPose(X_WB);
  const int w = rays_->width(), h = rays_->height();
  f.bgr.create(h, w, CV_8UC3);
  f.grey.create(h, w, CV_8UC1);
  f.depth_m.create(h, w, CV_32FC1);
  f.textured.create(h, w, CV_8UC1);
  std::uint8_t* bgr = f.bgr.ptr<std::uint8_t>();
  std::uint8_t* grey = f.grey.ptr<std::uint8_t>();
  float* depth = f.depth_m.ptr<float>();
  std::uint8_t* textured = f.textured.ptr<std::uint8_t>();
  for (const int i : rays_->no_ray_pixels()) {
    bgr[3 * static_cast<std::size_t>(i)] = bgr[3 * static_cast<std::size_t>(i) + 1] =
        bgr[3 * static_cast<std::size_t>(i) + 2] = 0;
    grey[i] = 0;
    depth[i] = kInf;
    textured[i] = 0;
  }
  const Shading& sh = *shading_;
  const detail::ShadingRecord* records = sh.records.data();
  const unsigned* first_record = sh.first_record.data();
  const unsigned sky_record = sh.sky_record;
  const float filter = options_.filter_textures ? 1.0f : 0.0f;
  const std::uint8_t sky = ToByte(options_.sky_grey);
  const bool avx2 = options_.simd && sh.padded_ok && CpuHasAvx2();
  const bool avx512 = avx2 && options_.avx512 && simd::CpuHasAvx512();
  const bool has_images = sh.image_textures.size() > 1;
  const bool prefetch_texels = options_.prefetch_texels;

  TraceTiles(*scene_, *rays_, X_WB, avx2, [&](const int* pixels, int n, const RayPacket16& rays,
                                              const HitPacket16& hits, const float* pixel_angle,
                                              TexelPrefetch& prefetch) {
    const int first = pixels[0];
    const bool run = pixels[n - 1] - first == n - 1;  // n consecutive pixels (tile_pixels ascend).
    // Each lane's shading record: its triangle's, or the sky record for a miss
    // or a masked-off lane (lanes >= n are misses). The AVX2 kernel finds them
    // itself; colour images need the portable kernel.
    alignas(64) unsigned index[16];
    bool any_image = false;
    if (has_images || !avx2) {
      for (int k = 0; k < 16; ++k) {
        const unsigned m = hits.mesh[k];
        const bool hit = m != HitPacket16::kNoHit;
        index[k] = hit ? first_record[hit ? m : 0] + hits.triangle[k] : sky_record;
      }
      if (has_images) {
        for (int k = 0; k < 16; ++k) any_image |= records[index[k]].image != 0;
      }
    }
    PacketBytes out;
    if (avx2 && !any_image) {
      prefetch.enabled = prefetch_texels;
      const auto kernel = avx512 ? ShadePacketAvx512 : ShadePacketAvx2;
      if (run && n == 16) {
        // Straight into the output rows.
        kernel(records, sh.grey_padded.data(), first_record, sky_record, hits, rays, pixel_angle, filter, sky,
               bgr + 3 * static_cast<std::size_t>(first), grey + first, textured + first, prefetch);
        std::memcpy(depth + first, hits.range_m, sizeof(float) * 16);
        return;
      }
      kernel(records, sh.grey_padded.data(), first_record, sky_record, hits, rays, pixel_angle, filter, sky,
             out.bgr, out.grey, out.textured, prefetch);
    } else {
      ShadePacket(records, sh.grey_textures.data(), sh.image_textures.data(), index, hits, rays,
                  pixel_angle, filter, sky, out);
    }
    if (run) {
      std::memcpy(depth + first, hits.range_m, sizeof(float) * n);
      std::memcpy(bgr + 3 * static_cast<std::size_t>(first), out.bgr, 3 * static_cast<std::size_t>(n));
      std::memcpy(grey + first, out.grey, n);
      std::memcpy(textured + first, out.textured, n);
    } else {
      for (int k = 0; k < n; ++k) {
        const int i = pixels[k];
        depth[i] = hits.range_m[k];
        std::memcpy(bgr + 3 * static_cast<std::size_t>(i), out.bgr + 3 * k, 3);
        grey[i] = out.grey[k];
        textured[i] = out.textured[k];
      }
    }
  });
}

cv::Mat Renderer::RenderDepth(const Eigen::Isometry3d& X_WB) const {
  cv::Mat depth;
  RenderDepth(X_WB, depth);
  return depth;
}

void Renderer::RenderDepth(const Eigen::Isometry3d& X_WB, cv::Mat& depth_m) const {
  CheckPose(X_WB);
  depth_m.create(rays_->height(), rays_->width(), CV_32FC1);
  float* d = depth_m.ptr<float>();
  for (const int i : rays_->no_ray_pixels()) d[i] = kInf;
  TraceTiles(*scene_, *rays_, X_WB, options_.simd && CpuHasAvx2(),
             [&](const int* pixels, int n, const RayPacket16&, const HitPacket16& hits, const float*,
                 TexelPrefetch&) {
    for (int k = 0; k < n; ++k) d[pixels[k]] = hits.range_m[k];
  });
}

Eigen::Isometry3d BodyPose(const Eigen::Vector3d& p_WB, double yaw_rad, double pitch_rad,
                           double roll_rad) {
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.linear() = RotationFromYawPitchRoll(yaw_rad, pitch_rad, roll_rad);
  X_WB.translation() = p_WB;
  return X_WB;
}

}  // namespace wallflow::render
