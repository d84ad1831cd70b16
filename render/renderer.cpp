#include "render/renderer.h"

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

#include "render/simd.h"

namespace wallflow::render {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
/// Cosines of incidence below this are clamped when estimating the footprint:
/// a surface seen exactly edge-on would otherwise ask for an infinite blur.
constexpr float kMinCosIncidence = 0.02f;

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

namespace {

/// One triangle's shading record (unit normal, Lambert factor, texture
/// coordinates, footprint scale, and its mesh's material): one cache line, flat
/// over all meshes (record = first_record[mesh] + triangle), so that a hit
/// costs one table look-up rather than geometry.
struct alignas(64) ShadingRecord {
  /// Texture coordinates at vertex 0 and their change along the edges to
  /// vertices 1 and 2 (Embree's barycentrics u, v): tile units for a
  /// procedural material, image (s, t) for an image texture.
  float s0 = 0.0f, t0 = 0.0f, ds1 = 0.0f, dt1 = 0.0f, ds2 = 0.0f, dt2 = 0.0f;
  float n_x = 0.0f, n_y = 0.0f, n_z = 1.0f;  ///< Unit geometric normal, world frame.
  float lambert = 1.0f;       ///< ambient + (1 - ambient) |n . l| (the light is fixed).
  float texels_per_m = 0.0f;  ///< Level-0 texels per metre on the surface.
  float albedo_b = 0.7f, albedo_g = 0.7f, albedo_r = 0.7f;
  std::uint16_t grey = 0;     ///< Procedural tile (one channel): index into grey_textures, 0 none.
  std::uint16_t image = 0;    ///< Image texture: index into image_textures, 0 none.
  std::uint8_t textured = 0;  ///< 255 if the material is not textureless.
};
static_assert(sizeof(ShadingRecord) == 64);

/// A grey pyramid for the AVX2 kernel: each row followed by a copy of its
/// first texel, so that the two texels of a bilinear row (i0 and i0 + 1
/// wrapped) are one unaligned 64-bit load, and the level tables in 16 slots
/// (looked up by register permutes instead of gathers).
struct PaddedGrey {
  static constexpr int kMaxLevels = 16;  ///< Up to 32768 texels a side.
  std::vector<float> texels;
  alignas(32) int width[kMaxLevels] = {}, height[kMaxLevels] = {}, offset[kMaxLevels] = {};
  int num_levels = 0;  ///< 0 if the texture has more levels than kMaxLevels.
  PaddedGrey() = default;
  explicit PaddedGrey(const MipTexture::GreyLevels& g) {
    if (g.num_levels > kMaxLevels) return;
    num_levels = g.num_levels;
    for (int l = 0; l < g.num_levels; ++l) {
      width[l] = g.width[l];
      height[l] = g.height[l];
      offset[l] = static_cast<int>(texels.size());
      for (int r = 0; r < g.height[l]; ++r) {
        const float* row = g.texels + g.offset[l] + static_cast<std::size_t>(r) * g.width[l];
        texels.insert(texels.end(), row, row + g.width[l]);
        texels.push_back(row[0]);
      }
    }
  }
};

/// What the SIMD kernels remember between packets to prefetch texels (one per
/// thread's run of tiles; TraceTiles sets tile and packet). At 1024 pixels
/// wide the texels a frame reads at the fine mip levels (megabytes over the
/// walls' pyramids) come from beyond L2 and the kernel would wait for them. A
/// packet is one 16-pixel row of a tile and the next packet the row below, so
/// lane k's texel address moves by nearly the same step from one packet to the
/// next: after sampling a packet the kernels prefetch each level's two
/// bilinear rows at a + (a - previous a), which arrive during the next
/// packet's ray casting (one thread, 1024 x 512: about 9 % of RenderInto's
/// time with the AVX-512 kernel, 5 % with the AVX2 one; docs/performance.md).
/// A tile's first two packets are not prefetched (extrapolating them from
/// the previous tile's measured no faster).
/// Prefetching changes no value, only when lines arrive.
struct TexelPrefetch {
  /// One trilinear level's texel addresses (slot 0 the finer level, 1 the
  /// coarser): indices into `texels` at rows y0 and y1 for 16 lanes, taken at
  /// packet `packet` of tile `tile` (texels nullptr: none yet).
  struct Slot {
    alignas(64) std::int32_t at[2][16] = {};
    const float* texels = nullptr;
    int tile = -1, packet = -1;
  };
  Slot slot[2];  ///< The AVX-512 kernel's, per level slot.
  Slot slot8[2][2];  ///< The AVX2 kernel's: [level slot][group of 8 lanes], lanes 0-7 used.
  int tile = 0, packet = 0;  ///< The packet being shaded: its tile, and its index in the tile.
  bool enabled = true;       ///< RenderOptions::prefetch_texels.
};

/// Texture coordinates (texture units, repeating with period 1) that the
/// kernels can wrap: their integer part must fit the int32 the kernels floor
/// into, and beyond 2^22 a float has no fractional part left to sample.
/// Vertex 0's coordinates beyond that are reduced modulo 1 (in double), and
/// a triangle spanning more than that many periods (or non-finite ones, from a
/// hostile file) is sampled at vertex 0 only. Scenes within range keep their
/// coordinates, bit for bit.
constexpr float kMaxTexCoord = 4194304.0f;  // 2^22

void KeepTexCoordsInRange(Eigen::Vector2f uv[3]) {
  for (int c = 0; c < 2; ++c) {
    const float span = std::max(std::abs(uv[1][c] - uv[0][c]), std::abs(uv[2][c] - uv[0][c]));
    if (!std::isfinite(uv[0][c])) uv[0][c] = 0.0f;
    if (!(span <= kMaxTexCoord)) {
      uv[1][c] = uv[2][c] = uv[0][c];
    }
    if (std::abs(uv[0][c]) + span > kMaxTexCoord) {
      const double shift = std::floor(static_cast<double>(uv[0][c]));
      for (int v = 0; v < 3; ++v) uv[v][c] = static_cast<float>(uv[v][c] - shift);
    }
  }
}

}  // namespace

/// What the renderer keeps per scene: decoded textures and the shading records.
struct Renderer::Shading {
  using Record = ShadingRecord;
  std::vector<std::unique_ptr<MipTexture>> images;
  std::vector<std::unique_ptr<ProceduralTile>> tiles;
  std::vector<const MipTexture*> grey_textures{nullptr}, image_textures{nullptr};
  std::vector<PaddedGrey> grey_padded{PaddedGrey{}};  ///< Of grey_textures, for the AVX2 kernel.
  bool padded_ok = true;  ///< Every grey texture has at most PaddedGrey::kMaxLevels levels.
  std::vector<Record> records;  ///< All meshes' triangles, then the sky record.
  std::vector<unsigned> first_record;  ///< Per mesh.
  unsigned sky_record = 0;  ///< Flat sky grey, Lambert 1, not textured.
};

Renderer::Renderer(const Scene& scene, const vision::CameraRig& rig, const RenderOptions& options)
    : scene_(&scene),
      options_(options),
      rays_(std::make_unique<RayTable>(rig)),
      shading_(std::make_unique<Shading>()) {
  Shading& sh = *shading_;
  std::map<const cv::Mat*, const MipTexture*> image_of;
  std::map<std::pair<double, std::uint32_t>, const ProceduralTile*> tile_of;
  // Per material: the texture (if any) and the scale from surface units to texels.
  struct MaterialTexture {
    const MipTexture* image = nullptr;
    const ProceduralTile* tile = nullptr;
  };
  const auto& materials = scene.materials();
  std::vector<MaterialTexture> texture_of(materials.size());
  for (std::size_t m = 0; m < materials.size(); ++m) {
    const Material& mat = materials[m];
    if (mat.textureless) continue;
    if (mat.texture && !mat.texture->empty()) {
      auto it = image_of.find(mat.texture.get());
      if (it == image_of.end()) {
        sh.images.push_back(std::make_unique<MipTexture>(*mat.texture));
        it = image_of.emplace(mat.texture.get(), sh.images.back().get()).first;
      }
      texture_of[m].image = it->second;
    } else if (mat.procedural.enabled) {
      const auto key = std::make_pair(mat.procedural.feature_size_m, mat.procedural.seed);
      auto it = tile_of.find(key);
      if (it == tile_of.end()) {
        try {
          sh.tiles.push_back(std::make_unique<ProceduralTile>(mat.procedural));
        } catch (const std::invalid_argument& e) {
          throw std::invalid_argument("material '" + mat.name + "': " + e.what());
        }
        it = tile_of.emplace(key, sh.tiles.back().get()).first;
      }
      texture_of[m].tile = it->second;
    }
  }
  const Eigen::Vector3f light = options_.light_dir_W.normalized();
  const auto& meshes = scene.meshes();
  sh.first_record.resize(meshes.size());
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    const Mesh& mesh = meshes[k];
    Shading::Record base;  // The mesh's material, shared by its triangles.
    MaterialTexture tex;
    if (mesh.material >= 0 && static_cast<std::size_t>(mesh.material) < materials.size()) {
      const Material& mat = materials[mesh.material];
      base.albedo_b = mat.albedo_rgb.z();
      base.albedo_g = mat.albedo_rgb.y();
      base.albedo_r = mat.albedo_rgb.x();
      base.textured = mat.textureless ? 0 : 255;
      tex = texture_of[mesh.material];
    }
    const auto index_of = [](std::vector<const MipTexture*>& list, const MipTexture* texture) {
      if (!texture) return std::uint16_t{0};
      auto it = std::find(list.begin(), list.end(), texture);
      if (it == list.end()) {
        if (list.size() > 0xFFFF) throw std::invalid_argument("render: more than 65535 textures");
        it = list.insert(list.end(), texture);
      }
      return static_cast<std::uint16_t>(it - list.begin());
    };
    base.image = index_of(sh.image_textures, tex.image);
    base.grey = index_of(sh.grey_textures, tex.tile ? &tex.tile->texture() : nullptr);
    // Texture units per surface unit, and texels per texture unit.
    const float unit_scale = tex.tile ? static_cast<float>(1.0 / tex.tile->period_m()) : 1.0f;
    const float texels_per_unit =
        tex.tile ? static_cast<float>(ProceduralTile::kResolution)
        : tex.image
            ? std::sqrt(static_cast<float>(tex.image->width()) * static_cast<float>(tex.image->height()))
            : 0.0f;
    const bool has_uvs = mesh.uvs.size() == mesh.positions_W.size() && !mesh.uvs.empty();
    sh.first_record[k] = static_cast<unsigned>(sh.records.size());
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const Eigen::Vector3i& tri = mesh.triangles[t];
      Shading::Record ts = base;
      const Eigen::Vector3f& p0 = mesh.positions_W[tri[0]];
      const Eigen::Vector3f e1 = mesh.positions_W[tri[1]] - p0;
      const Eigen::Vector3f e2 = mesh.positions_W[tri[2]] - p0;
      const Eigen::Vector3f cross = e1.cross(e2);
      const float area_w = cross.norm();
      const Eigen::Vector3f n = area_w > 0.0f ? Eigen::Vector3f(cross / area_w) : Eigen::Vector3f::UnitZ();
      ts.n_x = n.x();
      ts.n_y = n.y();
      ts.n_z = n.z();
      ts.lambert = options_.ambient + (1.0f - options_.ambient) * std::abs(n.dot(light));
      // Surface coordinates of the three vertices: the mesh's uvs, or a planar
      // projection along the dominant normal axis in metres (linear, so the
      // barycentric interpolation of the vertices' values is exact).
      Eigen::Vector2f uv[3];
      float uv_per_m = 1.0f;
      if (has_uvs) {
        for (int v = 0; v < 3; ++v) uv[v] = mesh.uvs[tri[v]];
        const Eigen::Vector2f f1 = uv[1] - uv[0], f2 = uv[2] - uv[0];
        const float area_uv = std::abs(f1.x() * f2.y() - f1.y() * f2.x());
        uv_per_m = area_w > 0.0f ? std::sqrt(area_uv / area_w) : 0.0f;
      } else {
        const Eigen::Vector3f an = n.cwiseAbs();
        for (int v = 0; v < 3; ++v) {
          const Eigen::Vector3f& p = mesh.positions_W[tri[v]];
          if (an.z() >= an.x() && an.z() >= an.y()) uv[v] = {p.x(), p.y()};
          else if (an.x() >= an.y()) uv[v] = {p.y(), p.z()};
          else uv[v] = {p.x(), p.z()};
        }
      }
      for (int v = 0; v < 3; ++v) uv[v] *= unit_scale;
      KeepTexCoordsInRange(uv);
      ts.s0 = uv[0].x();
      ts.t0 = uv[0].y();
      ts.ds1 = uv[1].x() - uv[0].x();
      ts.dt1 = uv[1].y() - uv[0].y();
      ts.ds2 = uv[2].x() - uv[0].x();
      ts.dt2 = uv[2].y() - uv[0].y();
      ts.texels_per_m = uv_per_m * unit_scale * texels_per_unit;
      if (!(ts.texels_per_m <= 1e30f)) ts.texels_per_m = ts.texels_per_m > 0.0f ? 1e30f : 0.0f;
      sh.records.push_back(ts);
    }
  }
  // The sky: colour = sky grey x 1 x 1, zero texture coordinates and footprint.
  Shading::Record sky;
  sky.albedo_b = sky.albedo_g = sky.albedo_r = options_.sky_grey;
  sh.sky_record = static_cast<unsigned>(sh.records.size());
  sh.records.push_back(sky);
  for (std::size_t k = 1; k < sh.grey_textures.size(); ++k) {
    sh.grey_padded.push_back(PaddedGrey(sh.grey_textures[k]->grey_levels()));
    sh.padded_ok = sh.padded_ok && sh.grey_padded.back().num_levels > 0;
  }
}

Renderer::Renderer(Renderer&&) noexcept = default;
Renderer::~Renderer() = default;

namespace {

void CheckPose(const Eigen::Isometry3d& X_WB) {
  if (!X_WB.matrix().allFinite()) {
    throw std::invalid_argument("render: body pose is not finite (NaN or inf in X_WB)");
  }
}

#if WALLFLOW_HAVE_AVX2_KERNELS
/// TraceTiles' rotation of 16 rays by R with AVX2: the same products and sums
/// in the same order (no FMA), so the same bits as the portable loop.
WALLFLOW_AVX2 void RotatePacketAvx2(const Eigen::Matrix3f& R, const float* x, const float* y, const float* z,
                                    RayPacket16& packet) {
  float* out[3] = {packet.dir_x, packet.dir_y, packet.dir_z};
  for (int j = 0; j < 16; j += 8) {
    const __m256 vx = _mm256_loadu_ps(x + j), vy = _mm256_loadu_ps(y + j), vz = _mm256_loadu_ps(z + j);
    for (int row = 0; row < 3; ++row) {
      const __m256 v = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(R(row, 0)), vx),
                                                   _mm256_mul_ps(_mm256_set1_ps(R(row, 1)), vy)),
                                     _mm256_mul_ps(_mm256_set1_ps(R(row, 2)), vz));
      _mm256_store_ps(out[row] + j, v);
    }
  }
}
#else
void RotatePacketAvx2(const Eigen::Matrix3f&, const float*, const float*, const float*, RayPacket16&) {
  throw std::logic_error("render: AVX2 rotation on a CPU without it");
}
#endif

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

inline std::uint8_t ToByte(float v) {
  return static_cast<std::uint8_t>(std::clamp(v, 0.0f, 1.0f) * 255.0f + 0.5f);
}

/// A shaded packet's bytes, lane k at k (B, G, R at 3k).
struct PacketBytes {
  alignas(64) std::uint8_t bgr[48];
  alignas(16) std::uint8_t grey[16];
  alignas(16) std::uint8_t textured[16];
};

/// Shades 16 lanes from their records: texture coordinates from the
/// barycentrics, footprint = range x pixel angle / |cos(incidence)| x texels
/// per metre, trilinear grey sample (or a colour image's), colour = albedo x
/// (sample x Lambert), bytes. The reference for ShadePacketAvx2 (same bits).
void ShadePacket(const ShadingRecord* records, const MipTexture* const* grey_textures,
                 const MipTexture* const* image_textures, const unsigned* index,
                 const HitPacket16& hits, const RayPacket16& rays, const float* pixel_angle,
                 float filter, std::uint8_t sky, PacketBytes& out) {
  alignas(64) float s[16], t[16], footprint[16], sample[16];
  for (int k = 0; k < 16; ++k) {
    const ShadingRecord& r = records[index[k]];
    const bool hit = hits.mesh[k] != HitPacket16::kNoHit;
    // Misses carry no barycentrics: zero them, so that their (unused)
    // texture coordinates stay finite and in range.
    const float b1 = hit ? hits.bary_u[k] : 0.0f, b2 = hit ? hits.bary_v[k] : 0.0f;
    s[k] = r.s0 + b1 * r.ds1 + b2 * r.ds2;
    t[k] = r.t0 + b1 * r.dt1 + b2 * r.dt2;
    const float cos_inc = std::max(
        kMinCosIncidence, std::abs(r.n_x * rays.dir_x[k] + r.n_y * rays.dir_y[k] + r.n_z * rays.dir_z[k]));
    const float range = hit ? hits.range_m[k] : 0.0f;
    footprint[k] = filter * (range * pixel_angle[k] / cos_inc * r.texels_per_m);
    sample[k] = 1.0f;
  }
  // Grey tiles: all 16 lanes sampled with one texture per call (a packet is 16
  // neighbouring pixels, nearly always on one wall), kept where the lane's
  // record uses that texture; lanes without one keep 1 (flat albedo).
  std::uint32_t pending = 0;
  for (int k = 0; k < 16; ++k) pending |= (records[index[k]].grey != 0 ? 1u : 0u) << k;
  while (pending != 0) {
    const std::uint16_t tex = records[index[__builtin_ctz(pending)]].grey;
    alignas(64) float tmp[16];
    grey_textures[tex]->SampleGrey(s, t, footprint, 16, tmp);
    for (int k = 0; k < 16; ++k) {
      const bool mine = records[index[k]].grey == tex;
      sample[k] = mine ? tmp[k] : sample[k];
      pending &= mine ? ~(1u << k) : ~0u;
    }
  }
  for (int k = 0; k < 16; ++k) {
    const ShadingRecord& r = records[index[k]];
    float c0, c1, c2;
    if (r.image != 0) {
      const Eigen::Vector3f colour = image_textures[r.image]->Sample(s[k], t[k], footprint[k]) * r.lambert;
      c0 = colour[0];
      c1 = colour[1];
      c2 = colour[2];
    } else {
      const float shade = sample[k] * r.lambert;
      c0 = r.albedo_b * shade;
      c1 = r.albedo_g * shade;
      c2 = r.albedo_r * shade;
    }
    out.bgr[3 * k] = ToByte(c0);
    out.bgr[3 * k + 1] = ToByte(c1);
    out.bgr[3 * k + 2] = ToByte(c2);
    const std::uint8_t g = ToByte(0.114f * c0 + 0.587f * c1 + 0.299f * c2);
    out.grey[k] = hits.mesh[k] == HitPacket16::kNoHit ? sky : g;
    out.textured[k] = r.textured;
  }
}

// The same with AVX2, 8 lanes at a time, the same operations in the same
// order (no FMA: AVX2 alone does not enable it, so products are rounded as in
// ShadePacket and the bits agree; tested). Lanes of a packet nearly always
// share one or two records (one wall's triangle, or the sky), so records are
// broadcast per distinct index and blended, not gathered field by field.
#if WALLFLOW_HAVE_AVX2_KERNELS
using simd::CpuHasAvx2;
using simd::FloorToInt8;

/// texture.cpp's WrapPair for 8 lanes: texel indices i0, i1 in [0, n) and weight.
WALLFLOW_AVX2 inline void WrapPair8(__m256 coord, __m256i n, __m256i* i0, __m256i* i1, __m256* a) {
  const __m256 f = _mm256_sub_ps(coord, _mm256_cvtepi32_ps(FloorToInt8(coord)));
  const __m256 x = _mm256_sub_ps(_mm256_mul_ps(f, _mm256_cvtepi32_ps(n)), _mm256_set1_ps(0.5f));
  __m256i k = FloorToInt8(x);
  *a = _mm256_sub_ps(x, _mm256_cvtepi32_ps(k));
  const __m256i one = _mm256_set1_epi32(1);
  const __m256i n_minus_1 = _mm256_sub_epi32(n, one);
  // k >= n <=> k > n - 1.
  k = _mm256_sub_epi32(k, _mm256_and_si256(_mm256_cmpgt_epi32(k, n_minus_1), n));
  *i0 = _mm256_add_epi32(k, _mm256_and_si256(_mm256_cmpgt_epi32(_mm256_setzero_si256(), k), n));
  const __m256i k1 = _mm256_add_epi32(k, one);
  *i1 = _mm256_sub_epi32(k1, _mm256_and_si256(_mm256_cmpgt_epi32(k1, n_minus_1), n));
}

/// table[l] per lane for a 16-entry table (l in [0, 16)): two permutes.
WALLFLOW_AVX2 inline __m256i Lookup16(const int* table, __m256i l) {
  const __m256i lo = _mm256_permutevar8x32_epi32(_mm256_load_si256(reinterpret_cast<const __m256i*>(table)), l);
  const __m256i hi = _mm256_permutevar8x32_epi32(_mm256_load_si256(reinterpret_cast<const __m256i*>(table + 8)), l);
  return _mm256_blendv_epi8(lo, hi, _mm256_cmpgt_epi32(l, _mm256_set1_epi32(7)));
}

/// Texel pairs (i, i + 1) at per-lane texel index `at`: the first in .first,
/// the second in .second, lanes in order.
WALLFLOW_AVX2 inline void GatherPairs(const float* texels, __m256i at, __m256* first, __m256* second) {
  // Eight 64-bit loads: cheaper than AVX2's gathers on the AMD cores measured.
  alignas(32) int i[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(i), at);
  // _mm_loadl_epi64 is an unaligned 64-bit load (texel pairs sit at any float).
  const auto pair = [texels](int k) { return _mm_loadl_epi64(reinterpret_cast<const __m128i*>(texels + k)); };
  const __m128i q0 = _mm_unpacklo_epi64(pair(i[0]), pair(i[1]));
  const __m128i q1 = _mm_unpacklo_epi64(pair(i[2]), pair(i[3]));
  const __m128i q2 = _mm_unpacklo_epi64(pair(i[4]), pair(i[5]));
  const __m128i q3 = _mm_unpacklo_epi64(pair(i[6]), pair(i[7]));
  const __m256 a = _mm256_castsi256_ps(_mm256_set_m128i(q1, q0));
  const __m256 b = _mm256_castsi256_ps(_mm256_set_m128i(q3, q2));
  // a = lanes 0-3 as (x, y) pairs, b = lanes 4-7; shuffle gives lanes
  // (0 1 4 5 | 2 3 6 7), the 64-bit permute puts them in order.
  *first = _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(a, b, 0x88)), 0xD8));
  *second = _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(a, b, 0xDD)), 0xD8));
}

/// PrefetchRows16 for 8 lanes: lanes 0, 4 and 7 of each row.
WALLFLOW_AVX2 __attribute__((always_inline)) inline void PrefetchRows8(const PaddedGrey& g, __m256i row0,
                                                                        __m256i row1) {
  const __m256i lo = _mm256_setzero_si256(), hi = _mm256_set1_epi32(static_cast<int>(g.texels.size()) - 2);
  alignas(32) std::int32_t at[2][8];
  simd::Store8(at[0], _mm256_min_epi32(_mm256_max_epi32(row0, lo), hi));
  simd::Store8(at[1], _mm256_min_epi32(_mm256_max_epi32(row1, lo), hi));
  for (const auto& row : at) {
    for (const int k : {0, 4, 7}) _mm_prefetch(reinterpret_cast<const char*>(g.texels.data() + row[k]), _MM_HINT_T0);
  }
}

/// PrefetchNext16 for the group of 8 lanes starting at lane j.
WALLFLOW_AVX2 inline void PrefetchNext8(const PaddedGrey& g, TexelPrefetch& pf, int slot, int j, __m256i a0,
                                        __m256i a1) {
  TexelPrefetch::Slot& last = pf.slot8[slot][j / 8];
  const float* texels = g.texels.data();
  if (last.texels == texels && last.tile == pf.tile && last.packet == pf.packet - 1) {
    const __m256i b0 = simd::Load8(last.at[0]), b1 = simd::Load8(last.at[1]);
    PrefetchRows8(g, _mm256_sub_epi32(_mm256_add_epi32(a0, a0), b0), _mm256_sub_epi32(_mm256_add_epi32(a1, a1), b1));
  }
  simd::Store8(last.at[0], a0);
  simd::Store8(last.at[1], a1);
  last.texels = texels;
  last.tile = pf.tile;
  last.packet = pf.packet;
}

/// GreyBilinear for 8 lanes at per-lane levels, given those levels' width w,
/// height h and offset into g.texels.
WALLFLOW_AVX2 inline __m256 GreyBilinear8(const PaddedGrey& g, __m256i w, __m256i h, __m256i offset, __m256 s,
                                          __m256 t, TexelPrefetch* pf, int slot, int j) {
  __m256i x0, x1, y0, y1;
  __m256 ax, ay;
  WrapPair8(s, w, &x0, &x1, &ax);
  WrapPair8(_mm256_sub_ps(_mm256_set1_ps(1.0f), t), h, &y0, &y1, &ay);
  // Padded rows: pitch w + 1, texel x1 is the one after x0 (the pad copies
  // column 0 when x0 = w - 1), so x1 itself is not needed.
  const __m256i pitch = _mm256_add_epi32(w, _mm256_set1_epi32(1));
  const __m256i r0 = _mm256_add_epi32(offset, _mm256_mullo_epi32(y0, pitch));
  const __m256i r1 = _mm256_add_epi32(offset, _mm256_mullo_epi32(y1, pitch));
  const __m256i a0 = _mm256_add_epi32(r0, x0), a1 = _mm256_add_epi32(r1, x0);
  __m256 p00, p01, p10, p11;
  GatherPairs(g.texels.data(), a0, &p00, &p01);
  GatherPairs(g.texels.data(), a1, &p10, &p11);
  if (pf) PrefetchNext8(g, *pf, slot, j, a0, a1);
  (void)x1;  // Implied by the padding.
  const __m256 top = _mm256_add_ps(p00, _mm256_mul_ps(ax, _mm256_sub_ps(p01, p00)));
  const __m256 bottom = _mm256_add_ps(p10, _mm256_mul_ps(ax, _mm256_sub_ps(p11, p10)));
  return _mm256_add_ps(top, _mm256_mul_ps(ay, _mm256_sub_ps(bottom, top)));
}

/// GreyBilinear8 at per-lane level l: the level tables looked up by permutes,
/// or broadcast when all 8 lanes are at one level (the common case: a group's
/// footprints rarely straddle a power of two). The same bits either way.
WALLFLOW_AVX2 inline __m256 GreyBilinear8(const PaddedGrey& g, __m256i l, __m256 s, __m256 t, TexelPrefetch* pf,
                                          int slot, int j) {
  const int l_first = _mm256_cvtsi256_si32(l);
  if (_mm256_movemask_epi8(_mm256_cmpeq_epi32(l, _mm256_set1_epi32(l_first))) == -1) {
    return GreyBilinear8(g, _mm256_set1_epi32(g.width[l_first]), _mm256_set1_epi32(g.height[l_first]),
                         _mm256_set1_epi32(g.offset[l_first]), s, t, pf, slot, j);
  }
  return GreyBilinear8(g, Lookup16(g.width, l), Lookup16(g.height, l), Lookup16(g.offset, l), s, t, pf, slot, j);
}

/// MipTexture::SampleGrey for 8 lanes. The second level is skipped when no
/// lane needs it (every lane's fraction 0, e.g. magnified, or at the last
/// level): a + 0 x (b - a) is a, so the bits are those of the full blend.
WALLFLOW_AVX2 inline __m256 GreyTrilinear8(const PaddedGrey& g, __m256 s, __m256 t, __m256 fp, TexelPrefetch* pf,
                                           int j) {
  const int last = g.num_levels - 1;
  // FastLog2: exponent plus mantissa fraction, from the bits.
  const __m256i bits = _mm256_castps_si256(fp);
  const __m256i e = _mm256_sub_epi32(_mm256_and_si256(_mm256_srli_epi32(bits, 23), _mm256_set1_epi32(0xFF)),
                                     _mm256_set1_epi32(127));
  const __m256 m = _mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_and_si256(bits, _mm256_set1_epi32(0x7FFFFF))),
                                 _mm256_set1_ps(1.0f / 8388608.0f));
  const __m256 log2 = _mm256_min_ps(_mm256_add_ps(_mm256_cvtepi32_ps(e), m), _mm256_set1_ps(static_cast<float>(last)));
  const __m256 lod = _mm256_and_ps(_mm256_cmp_ps(fp, _mm256_set1_ps(1.0f), _CMP_GT_OQ), log2);
  const __m256i l0 = _mm256_cvttps_epi32(lod);
  const __m256 frac = _mm256_sub_ps(lod, _mm256_cvtepi32_ps(l0));
  const __m256i l1 = _mm256_min_epi32(_mm256_add_epi32(l0, _mm256_set1_epi32(1)), _mm256_set1_epi32(last));
  const __m256 a = GreyBilinear8(g, l0, s, t, pf, 0, j);
  // A lane needs level l1 if its fraction is not 0 and l1 is not l0 (else b = a).
  const __m256 needs_l1 = _mm256_andnot_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(l0, l1)),
                                           _mm256_cmp_ps(frac, _mm256_setzero_ps(), _CMP_NEQ_UQ));
  if (_mm256_movemask_ps(needs_l1) == 0) return a;
  const __m256 b = GreyBilinear8(g, l1, s, t, pf, 1, j);
  return _mm256_add_ps(a, _mm256_mul_ps(frac, _mm256_sub_ps(b, a)));
}

/// ToByte for 8 lanes, as 32-bit integers.
WALLFLOW_AVX2 inline __m256i ToByte8(__m256 v) {
  const __m256 c = _mm256_min_ps(_mm256_max_ps(v, _mm256_setzero_ps()), _mm256_set1_ps(1.0f));
  return _mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(c, _mm256_set1_ps(255.0f)), _mm256_set1_ps(0.5f)));
}

/// v = x where mask is set (all lanes if first).
WALLFLOW_AVX2 inline void Pick(bool first, __m256 mask, float x, __m256& v) {
  v = first ? _mm256_set1_ps(x) : _mm256_blendv_ps(v, _mm256_set1_ps(x), mask);
}

/// One 8-lane group's bytes, as 32-bit integers per lane.
struct GroupBytes {
  __m256i b, g, r, grey, textured;
};

/// Shades lanes [j, j + 8) of a packet that are not all misses: records, texture
/// coordinates, footprint, sample, colour, bytes (ShadePacket's operations),
/// prefetching the next packet's texels through `prefetch`.
WALLFLOW_AVX2 inline GroupBytes ShadeGroup8(const ShadingRecord* records, const PaddedGrey* grey_levels,
                                            const unsigned* first_record, unsigned sky_record,
                                            const HitPacket16& hits, const RayPacket16& rays,
                                            const float* pixel_angle, float filter, std::uint8_t sky, int j,
                                            TexelPrefetch& prefetch) {
  const __m256i mesh = _mm256_load_si256(reinterpret_cast<const __m256i*>(hits.mesh + j));
  const __m256i miss_i = _mm256_cmpeq_epi32(mesh, _mm256_set1_epi32(-1));
  const __m256 miss = _mm256_castsi256_ps(miss_i);
  const unsigned miss_bits = static_cast<unsigned>(_mm256_movemask_ps(miss));
  // Each lane's record: its triangle's, or the sky record for a miss. Nearly
  // always the hits share one mesh (a wall): one vector add.
  alignas(32) unsigned index[8];
  const unsigned m_first = hits.mesh[j + __builtin_ctz(~miss_bits & 0xFFu)];
  const unsigned same_mesh = static_cast<unsigned>(
      _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(mesh, _mm256_set1_epi32(static_cast<int>(m_first))))));
  __m256i idx;
  if ((same_mesh | miss_bits) == 0xFFu) {
    const __m256i tri = _mm256_load_si256(reinterpret_cast<const __m256i*>(hits.triangle + j));
    idx = _mm256_blendv_epi8(_mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(first_record[m_first])), tri),
                             _mm256_set1_epi32(static_cast<int>(sky_record)), miss_i);
    _mm256_store_si256(reinterpret_cast<__m256i*>(index), idx);
  } else {
    for (int k = 0; k < 8; ++k) {
      const unsigned m = hits.mesh[j + k];
      index[k] = m != HitPacket16::kNoHit ? first_record[m] + hits.triangle[j + k] : sky_record;
    }
    idx = _mm256_load_si256(reinterpret_cast<const __m256i*>(index));
  }
  // The record fields per lane: broadcast each distinct record, blend.
  __m256 s0, t0, ds1, dt1, ds2, dt2, nx, ny, nz, lambert, texels, ab, ag, ar;
  __m256i grey_id, textured;
  {
    unsigned todo = 0xFFu;
    bool first = true;
    while (todo != 0) {
      const unsigned r = index[__builtin_ctz(todo)];
      const ShadingRecord& rec = records[r];
      const __m256i same = _mm256_cmpeq_epi32(idx, _mm256_set1_epi32(static_cast<int>(r)));
      const __m256 mask = _mm256_castsi256_ps(same);
      Pick(first, mask, rec.s0, s0);
      Pick(first, mask, rec.t0, t0);
      Pick(first, mask, rec.ds1, ds1);
      Pick(first, mask, rec.dt1, dt1);
      Pick(first, mask, rec.ds2, ds2);
      Pick(first, mask, rec.dt2, dt2);
      Pick(first, mask, rec.n_x, nx);
      Pick(first, mask, rec.n_y, ny);
      Pick(first, mask, rec.n_z, nz);
      Pick(first, mask, rec.lambert, lambert);
      Pick(first, mask, rec.texels_per_m, texels);
      Pick(first, mask, rec.albedo_b, ab);
      Pick(first, mask, rec.albedo_g, ag);
      Pick(first, mask, rec.albedo_r, ar);
      const __m256i g = _mm256_set1_epi32(rec.grey), tx = _mm256_set1_epi32(rec.textured);
      grey_id = first ? g : _mm256_blendv_epi8(grey_id, g, same);
      textured = first ? tx : _mm256_blendv_epi8(textured, tx, same);
      first = false;
      todo &= ~static_cast<unsigned>(_mm256_movemask_ps(mask));
    }
  }
  const __m256 b1 = _mm256_andnot_ps(miss, _mm256_load_ps(hits.bary_u + j));
  const __m256 b2 = _mm256_andnot_ps(miss, _mm256_load_ps(hits.bary_v + j));
  const __m256 s = _mm256_add_ps(_mm256_add_ps(s0, _mm256_mul_ps(b1, ds1)), _mm256_mul_ps(b2, ds2));
  const __m256 t = _mm256_add_ps(_mm256_add_ps(t0, _mm256_mul_ps(b1, dt1)), _mm256_mul_ps(b2, dt2));
  const __m256 dot = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(nx, _mm256_load_ps(rays.dir_x + j)),
                                                 _mm256_mul_ps(ny, _mm256_load_ps(rays.dir_y + j))),
                                   _mm256_mul_ps(nz, _mm256_load_ps(rays.dir_z + j)));
  const __m256 abs_dot = _mm256_andnot_ps(_mm256_set1_ps(-0.0f), dot);
  const __m256 cos_inc = _mm256_max_ps(abs_dot, _mm256_set1_ps(kMinCosIncidence));
  const __m256 range = _mm256_andnot_ps(miss, _mm256_load_ps(hits.range_m + j));
  const __m256 fp = _mm256_mul_ps(
      _mm256_set1_ps(filter),
      _mm256_mul_ps(_mm256_div_ps(_mm256_mul_ps(range, _mm256_loadu_ps(pixel_angle + j)), cos_inc), texels));
  __m256 sample = _mm256_set1_ps(1.0f);
  {
    alignas(32) int ids[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(ids), grey_id);
    unsigned todo = static_cast<unsigned>(
        _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpgt_epi32(grey_id, _mm256_setzero_si256()))));
    TexelPrefetch* pf = prefetch.enabled ? &prefetch : nullptr;  // The first texture prefetches.
    while (todo != 0) {
      const int id = ids[__builtin_ctz(todo)];
      const __m256 mine = _mm256_castsi256_ps(_mm256_cmpeq_epi32(grey_id, _mm256_set1_epi32(id)));
      sample = _mm256_blendv_ps(sample, GreyTrilinear8(grey_levels[id], s, t, fp, pf, j), mine);
      pf = nullptr;
      todo &= ~static_cast<unsigned>(_mm256_movemask_ps(mine));
    }
  }
  const __m256 shade = _mm256_mul_ps(sample, lambert);
  const __m256 c0 = _mm256_mul_ps(ab, shade), c1 = _mm256_mul_ps(ag, shade), c2 = _mm256_mul_ps(ar, shade);
  const __m256 luma = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(0.114f), c0),
                                                  _mm256_mul_ps(_mm256_set1_ps(0.587f), c1)),
                                    _mm256_mul_ps(_mm256_set1_ps(0.299f), c2));
  const __m256i g = _mm256_blendv_epi8(ToByte8(luma), _mm256_set1_epi32(sky), _mm256_castps_si256(miss));
  return {ToByte8(c0), ToByte8(c1), ToByte8(c2), g, textured};
}

/// 16 lanes' bytes from two groups' 32-bit values (each in [0, 255]), in lane order.
WALLFLOW_AVX2 inline __m128i Bytes16(__m256i lo, __m256i hi) {
  // Per 128-bit half: lo 0-3, hi 0-3 | lo 4-7, hi 4-7 as 16 bits, then as bytes;
  // the 32-bit interleave of the halves puts lo 0-7, hi 0-7 in order.
  const __m256i p16 = _mm256_packus_epi32(lo, hi);
  const __m256i p8 = _mm256_packus_epi16(p16, p16);
  return _mm_unpacklo_epi32(_mm256_castsi256_si128(p8), _mm256_extracti128_si256(p8, 1));
}

/// pshufb masks interleaving 16 B, 16 G and 16 R bytes into 48 BGR bytes:
/// mask[part][channel][i] picks lane p / 3 for output byte p = 16 part + i
/// where p % 3 is the channel, else 0x80 (zero).
struct BgrShuffle {
  alignas(16) std::int8_t mask[3][3][16];
};
constexpr BgrShuffle MakeBgrShuffle() {
  BgrShuffle s{};
  for (int part = 0; part < 3; ++part) {
    for (int channel = 0; channel < 3; ++channel) {
      for (int i = 0; i < 16; ++i) {
        const int p = 16 * part + i;
        s.mask[part][channel][i] = static_cast<std::int8_t>(p % 3 == channel ? p / 3 : 0x80);
      }
    }
  }
  return s;
}
constexpr BgrShuffle kBgrShuffle = MakeBgrShuffle();

/// Writes 16 lanes' B, G, R as 48 interleaved bytes.
WALLFLOW_AVX2 inline void StoreBgr48(__m128i b, __m128i g, __m128i r, std::uint8_t* out) {
  for (int part = 0; part < 3; ++part) {
    const __m128i* m = reinterpret_cast<const __m128i*>(kBgrShuffle.mask[part]);
    const __m128i v = _mm_or_si128(_mm_or_si128(_mm_shuffle_epi8(b, _mm_load_si128(m)),
                                                _mm_shuffle_epi8(g, _mm_load_si128(m + 1))),
                                   _mm_shuffle_epi8(r, _mm_load_si128(m + 2)));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + 16 * part), v);
  }
}

/// ShadePacket for AVX2: the records from the hits (first_record[mesh] +
/// triangle, sky_record for a miss), the 16 lanes' bytes written to bgr[0, 48),
/// grey[0, 16) and textured[0, 16) (an output row's run, or staging). A group
/// of 8 misses is the sky's constant bytes (ShadePacket's values for the sky
/// record: sky grey x sample 1 x Lambert 1), a packet of 16 four stores.
WALLFLOW_AVX2 void ShadePacketAvx2(const ShadingRecord* records, const PaddedGrey* grey_levels,
                                   const unsigned* first_record, unsigned sky_record, const HitPacket16& hits,
                                   const RayPacket16& rays, const float* pixel_angle, float filter,
                                   std::uint8_t sky, std::uint8_t* bgr, std::uint8_t* grey,
                                   std::uint8_t* textured, TexelPrefetch& prefetch) {
  const __m256i no_hit = _mm256_set1_epi32(-1);
  const __m256i mesh_lo = _mm256_load_si256(reinterpret_cast<const __m256i*>(hits.mesh));
  const __m256i mesh_hi = _mm256_load_si256(reinterpret_cast<const __m256i*>(hits.mesh + 8));
  const bool sky_lo = _mm256_movemask_epi8(_mm256_cmpeq_epi32(mesh_lo, no_hit)) == -1;
  const bool sky_hi = _mm256_movemask_epi8(_mm256_cmpeq_epi32(mesh_hi, no_hit)) == -1;
  if (sky_lo && sky_hi) {
    const __m128i v = _mm_set1_epi8(static_cast<char>(sky));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(bgr), v);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(bgr + 16), v);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(bgr + 32), v);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(grey), v);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(textured), _mm_setzero_si128());
    return;
  }
  const __m256i sky8 = _mm256_set1_epi32(sky);
  const GroupBytes sky_group{sky8, sky8, sky8, sky8, _mm256_setzero_si256()};
  const GroupBytes lo = sky_lo ? sky_group
                               : ShadeGroup8(records, grey_levels, first_record, sky_record, hits, rays,
                                             pixel_angle, filter, sky, 0, prefetch);
  const GroupBytes hi = sky_hi ? sky_group
                               : ShadeGroup8(records, grey_levels, first_record, sky_record, hits, rays,
                                             pixel_angle, filter, sky, 8, prefetch);
  StoreBgr48(Bytes16(lo.b, hi.b), Bytes16(lo.g, hi.g), Bytes16(lo.r, hi.r), bgr);
  _mm_storeu_si128(reinterpret_cast<__m128i*>(grey), Bytes16(lo.grey, hi.grey));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(textured), Bytes16(lo.textured, hi.textured));
}

// GCC 12's AVX-512 headers start some intrinsics from _mm512_undefined_*(),
// which -Wmaybe-uninitialized reports once inlined (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
// The same kernel for AVX-512: all 16 lanes of a packet in one register, so a
// packet is one dependency chain of half the instructions (the AVX2 kernel's
// two groups run one after the other), the level tables one permute each, the
// texel pairs two 64-bit gathers, bytes by the saturating narrowing moves.
// Same operations in the same order, no FMA (render/simd.h): the same bits.

/// FloorToInt8 for 16 lanes.
WALLFLOW_AVX512 inline __m512i FloorToInt16(__m512 x) {
  const __m512i i = _mm512_cvttps_epi32(x);
  const __mmask16 lt = _mm512_cmp_ps_mask(x, _mm512_cvtepi32_ps(i), _CMP_LT_OQ);
  return _mm512_mask_sub_epi32(i, lt, i, _mm512_set1_epi32(1));
}

/// WrapPair8 for 16 lanes.
WALLFLOW_AVX512 inline void WrapPair16(__m512 coord, __m512i n, __m512i* i0, __m512i* i1, __m512* a) {
  const __m512 f = _mm512_sub_ps(coord, _mm512_cvtepi32_ps(FloorToInt16(coord)));
  const __m512 x = _mm512_sub_ps(_mm512_mul_ps(f, _mm512_cvtepi32_ps(n)), _mm512_set1_ps(0.5f));
  __m512i k = FloorToInt16(x);
  *a = _mm512_sub_ps(x, _mm512_cvtepi32_ps(k));
  const __m512i n_minus_1 = _mm512_sub_epi32(n, _mm512_set1_epi32(1));
  k = _mm512_mask_sub_epi32(k, _mm512_cmpgt_epi32_mask(k, n_minus_1), k, n);
  *i0 = _mm512_mask_add_epi32(k, _mm512_cmpgt_epi32_mask(_mm512_setzero_si512(), k), k, n);
  const __m512i k1 = _mm512_add_epi32(k, _mm512_set1_epi32(1));
  *i1 = _mm512_mask_sub_epi32(k1, _mm512_cmpgt_epi32_mask(k1, n_minus_1), k1, n);
}

/// GatherPairs for 16 lanes.
WALLFLOW_AVX512 inline void GatherPairs16(const float* texels, __m512i at, __m512* first, __m512* second) {
  const __m512 lo = _mm512_castsi512_ps(_mm512_i32gather_epi64(_mm512_castsi512_si256(at), texels, 4));
  const __m512 hi = _mm512_castsi512_ps(_mm512_i32gather_epi64(_mm512_extracti64x4_epi64(at, 1), texels, 4));
  // lo = lanes 0-7 as (x, y) pairs, hi = lanes 8-15: the even floats are the
  // first texels, the odd ones the second.
  const __m512i even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
  *first = _mm512_permutex2var_ps(lo, even, hi);
  *second = _mm512_permutex2var_ps(lo, _mm512_add_epi32(even, _mm512_set1_epi32(1)), hi);
}

/// Prefetches the lines of lanes 0, 4, 8, 12 and 15 of two rows of 16 texel
/// indices, clamped into the pyramid (a prediction may fall outside it).
/// always_inline: as a plain inline function GCC 12 dropped its calls (a
/// function whose only effects are prefetches counts as pure; the object had
/// no prefetcht0).
WALLFLOW_AVX512 __attribute__((always_inline)) inline void PrefetchRows16(const PaddedGrey& g, __m512i row0,
                                                                          __m512i row1) {
  const __m512i lo = _mm512_setzero_si512(), hi = _mm512_set1_epi32(static_cast<int>(g.texels.size()) - 2);
  alignas(64) std::int32_t at[2][16];
  _mm512_store_si512(at[0], _mm512_min_epi32(_mm512_max_epi32(row0, lo), hi));
  _mm512_store_si512(at[1], _mm512_min_epi32(_mm512_max_epi32(row1, lo), hi));
  for (const auto& row : at) {
    for (const int k : {0, 4, 8, 12, 15}) {
      _mm_prefetch(reinterpret_cast<const char*>(g.texels.data() + row[k]), _MM_HINT_T0);
    }
  }
}

/// TexelPrefetch: level `slot` of the packet being shaded was sampled at
/// texel indices a0 (row y0) and a1 (row y1); prefetch the next packet's
/// predicted rows, 2 a - (the previous packet's), and remember these.
WALLFLOW_AVX512 inline void PrefetchNext16(const PaddedGrey& g, TexelPrefetch& pf, int slot, __m512i a0,
                                           __m512i a1) {
  TexelPrefetch::Slot& last = pf.slot[slot];
  const float* texels = g.texels.data();
  if (last.texels == texels && last.tile == pf.tile && last.packet == pf.packet - 1) {
    const __m512i b0 = _mm512_load_si512(last.at[0]), b1 = _mm512_load_si512(last.at[1]);
    PrefetchRows16(g, _mm512_sub_epi32(_mm512_add_epi32(a0, a0), b0),
                   _mm512_sub_epi32(_mm512_add_epi32(a1, a1), b1));
  }
  _mm512_store_si512(last.at[0], a0);
  _mm512_store_si512(last.at[1], a1);
  last.texels = texels;
  last.tile = pf.tile;
  last.packet = pf.packet;
}

/// GreyBilinear8 for 16 lanes; pf (nullptr: none) prefetches as level `slot`.
WALLFLOW_AVX512 inline __m512 GreyBilinear16(const PaddedGrey& g, __m512i w, __m512i h, __m512i offset, __m512 s,
                                             __m512 t, TexelPrefetch* pf, int slot) {
  __m512i x0, x1, y0, y1;
  __m512 ax, ay;
  WrapPair16(s, w, &x0, &x1, &ax);
  WrapPair16(_mm512_sub_ps(_mm512_set1_ps(1.0f), t), h, &y0, &y1, &ay);
  const __m512i pitch = _mm512_add_epi32(w, _mm512_set1_epi32(1));
  const __m512i r0 = _mm512_add_epi32(offset, _mm512_mullo_epi32(y0, pitch));
  const __m512i r1 = _mm512_add_epi32(offset, _mm512_mullo_epi32(y1, pitch));
  const __m512i a0 = _mm512_add_epi32(r0, x0), a1 = _mm512_add_epi32(r1, x0);
  __m512 p00, p01, p10, p11;
  GatherPairs16(g.texels.data(), a0, &p00, &p01);
  GatherPairs16(g.texels.data(), a1, &p10, &p11);
  if (pf) PrefetchNext16(g, *pf, slot, a0, a1);
  (void)x1;  // Implied by the padding.
  const __m512 top = _mm512_add_ps(p00, _mm512_mul_ps(ax, _mm512_sub_ps(p01, p00)));
  const __m512 bottom = _mm512_add_ps(p10, _mm512_mul_ps(ax, _mm512_sub_ps(p11, p10)));
  return _mm512_add_ps(top, _mm512_mul_ps(ay, _mm512_sub_ps(bottom, top)));
}

/// GreyBilinear16 at per-lane level l (tables broadcast when all lanes share it).
WALLFLOW_AVX512 inline __m512 GreyBilinear16(const PaddedGrey& g, __m512i l, __m512 s, __m512 t, TexelPrefetch* pf,
                                             int slot) {
  const int l_first = _mm_cvtsi128_si32(_mm512_castsi512_si128(l));
  if (_mm512_cmpeq_epi32_mask(l, _mm512_set1_epi32(l_first)) == 0xFFFF) {
    return GreyBilinear16(g, _mm512_set1_epi32(g.width[l_first]), _mm512_set1_epi32(g.height[l_first]),
                          _mm512_set1_epi32(g.offset[l_first]), s, t, pf, slot);
  }
  return GreyBilinear16(g, _mm512_permutexvar_epi32(l, _mm512_loadu_si512(g.width)),
                        _mm512_permutexvar_epi32(l, _mm512_loadu_si512(g.height)),
                        _mm512_permutexvar_epi32(l, _mm512_loadu_si512(g.offset)), s, t, pf, slot);
}

/// GreyTrilinear8 for 16 lanes, prefetching through pf (nullptr: not).
WALLFLOW_AVX512 inline __m512 GreyTrilinear16(const PaddedGrey& g, __m512 s, __m512 t, __m512 fp,
                                              TexelPrefetch* pf) {
  const int last = g.num_levels - 1;
  const __m512i bits = _mm512_castps_si512(fp);
  const __m512i e = _mm512_sub_epi32(_mm512_and_si512(_mm512_srli_epi32(bits, 23), _mm512_set1_epi32(0xFF)),
                                     _mm512_set1_epi32(127));
  const __m512 m = _mm512_mul_ps(_mm512_cvtepi32_ps(_mm512_and_si512(bits, _mm512_set1_epi32(0x7FFFFF))),
                                 _mm512_set1_ps(1.0f / 8388608.0f));
  const __m512 log2 = _mm512_min_ps(_mm512_add_ps(_mm512_cvtepi32_ps(e), m), _mm512_set1_ps(static_cast<float>(last)));
  const __m512 lod = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(fp, _mm512_set1_ps(1.0f), _CMP_GT_OQ), log2);
  const __m512i l0 = _mm512_cvttps_epi32(lod);
  const __m512 frac = _mm512_sub_ps(lod, _mm512_cvtepi32_ps(l0));
  const __m512i l1 = _mm512_min_epi32(_mm512_add_epi32(l0, _mm512_set1_epi32(1)), _mm512_set1_epi32(last));
  const __m512 a = GreyBilinear16(g, l0, s, t, pf, 0);
  const __mmask16 needs_l1 = _mm512_cmp_ps_mask(frac, _mm512_setzero_ps(), _CMP_NEQ_UQ) &
                             static_cast<__mmask16>(~_mm512_cmpeq_epi32_mask(l0, l1));
  if (needs_l1 == 0) return a;
  const __m512 b = GreyBilinear16(g, l1, s, t, pf, 1);
  return _mm512_add_ps(a, _mm512_mul_ps(frac, _mm512_sub_ps(b, a)));
}

/// ToByte8 for 16 lanes, as 32-bit integers.
WALLFLOW_AVX512 inline __m512i ToByte16(__m512 v) {
  const __m512 c = _mm512_min_ps(_mm512_max_ps(v, _mm512_setzero_ps()), _mm512_set1_ps(1.0f));
  return _mm512_cvttps_epi32(_mm512_add_ps(_mm512_mul_ps(c, _mm512_set1_ps(255.0f)), _mm512_set1_ps(0.5f)));
}

WALLFLOW_AVX512 inline void Pick16(bool first, __mmask16 mask, float x, __m512& v) {
  v = first ? _mm512_set1_ps(x) : _mm512_mask_mov_ps(v, mask, _mm512_set1_ps(x));
}

/// ShadePacketAvx2 for AVX-512 (same arguments, same bytes), prefetching the
/// next packet's texels through `prefetch` (TexelPrefetch).
WALLFLOW_AVX512 void ShadePacketAvx512(const ShadingRecord* records, const PaddedGrey* grey_levels,
                                       const unsigned* first_record, unsigned sky_record, const HitPacket16& hits,
                                       const RayPacket16& rays, const float* pixel_angle, float filter,
                                       std::uint8_t sky, std::uint8_t* bgr, std::uint8_t* grey,
                                       std::uint8_t* textured, TexelPrefetch& prefetch) {
  const __m512i mesh = _mm512_load_si512(hits.mesh);
  const __mmask16 miss = _mm512_cmpeq_epi32_mask(mesh, _mm512_set1_epi32(-1));
  if (miss == 0xFFFF) {
    const __m128i v = _mm_set1_epi8(static_cast<char>(sky));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(bgr), v);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(bgr + 16), v);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(bgr + 32), v);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(grey), v);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(textured), _mm_setzero_si128());
    return;
  }
  const __mmask16 hit = static_cast<__mmask16>(~miss);
  alignas(64) unsigned index[16];
  const unsigned m_first = hits.mesh[__builtin_ctz(hit)];
  const __mmask16 same_mesh = _mm512_cmpeq_epi32_mask(mesh, _mm512_set1_epi32(static_cast<int>(m_first)));
  __m512i idx;
  if (static_cast<__mmask16>(same_mesh | miss) == 0xFFFF) {
    const __m512i tri = _mm512_load_si512(hits.triangle);
    idx = _mm512_mask_mov_epi32(_mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(first_record[m_first])), tri),
                                miss, _mm512_set1_epi32(static_cast<int>(sky_record)));
    _mm512_store_si512(index, idx);
  } else {
    for (int k = 0; k < 16; ++k) {
      const unsigned m = hits.mesh[k];
      index[k] = m != HitPacket16::kNoHit ? first_record[m] + hits.triangle[k] : sky_record;
    }
    idx = _mm512_load_si512(index);
  }
  __m512 s0, t0, ds1, dt1, ds2, dt2, nx, ny, nz, lambert, texels, ab, ag, ar;
  __m512i grey_id, textured_id;
  {
    unsigned todo = 0xFFFFu;
    bool first = true;
    while (todo != 0) {
      const unsigned r = index[__builtin_ctz(todo)];
      const ShadingRecord& rec = records[r];
      const __mmask16 same = _mm512_cmpeq_epi32_mask(idx, _mm512_set1_epi32(static_cast<int>(r)));
      Pick16(first, same, rec.s0, s0);
      Pick16(first, same, rec.t0, t0);
      Pick16(first, same, rec.ds1, ds1);
      Pick16(first, same, rec.dt1, dt1);
      Pick16(first, same, rec.ds2, ds2);
      Pick16(first, same, rec.dt2, dt2);
      Pick16(first, same, rec.n_x, nx);
      Pick16(first, same, rec.n_y, ny);
      Pick16(first, same, rec.n_z, nz);
      Pick16(first, same, rec.lambert, lambert);
      Pick16(first, same, rec.texels_per_m, texels);
      Pick16(first, same, rec.albedo_b, ab);
      Pick16(first, same, rec.albedo_g, ag);
      Pick16(first, same, rec.albedo_r, ar);
      const __m512i g = _mm512_set1_epi32(rec.grey), tx = _mm512_set1_epi32(rec.textured);
      grey_id = first ? g : _mm512_mask_mov_epi32(grey_id, same, g);
      textured_id = first ? tx : _mm512_mask_mov_epi32(textured_id, same, tx);
      first = false;
      todo &= ~static_cast<unsigned>(same);
    }
  }
  const __m512 b1 = _mm512_maskz_mov_ps(hit, _mm512_load_ps(hits.bary_u));
  const __m512 b2 = _mm512_maskz_mov_ps(hit, _mm512_load_ps(hits.bary_v));
  const __m512 s = _mm512_add_ps(_mm512_add_ps(s0, _mm512_mul_ps(b1, ds1)), _mm512_mul_ps(b2, ds2));
  const __m512 t = _mm512_add_ps(_mm512_add_ps(t0, _mm512_mul_ps(b1, dt1)), _mm512_mul_ps(b2, dt2));
  const __m512 dot = _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(nx, _mm512_load_ps(rays.dir_x)),
                                                 _mm512_mul_ps(ny, _mm512_load_ps(rays.dir_y))),
                                   _mm512_mul_ps(nz, _mm512_load_ps(rays.dir_z)));
  const __m512 abs_dot = _mm512_castsi512_ps(
      _mm512_andnot_si512(_mm512_castps_si512(_mm512_set1_ps(-0.0f)), _mm512_castps_si512(dot)));
  const __m512 cos_inc = _mm512_max_ps(abs_dot, _mm512_set1_ps(kMinCosIncidence));
  const __m512 range = _mm512_maskz_mov_ps(hit, _mm512_load_ps(hits.range_m));
  const __m512 fp = _mm512_mul_ps(
      _mm512_set1_ps(filter),
      _mm512_mul_ps(_mm512_div_ps(_mm512_mul_ps(range, _mm512_loadu_ps(pixel_angle)), cos_inc), texels));
  __m512 sample = _mm512_set1_ps(1.0f);
  {
    alignas(64) int ids[16];
    _mm512_store_si512(ids, grey_id);
    unsigned todo = _mm512_cmpgt_epi32_mask(grey_id, _mm512_setzero_si512());
    // The first texture prefetches (a packet on two walls is rare).
    TexelPrefetch* pf = prefetch.enabled ? &prefetch : nullptr;
    while (todo != 0) {
      const int id = ids[__builtin_ctz(todo)];
      const __mmask16 mine = _mm512_cmpeq_epi32_mask(grey_id, _mm512_set1_epi32(id));
      sample = _mm512_mask_mov_ps(sample, mine, GreyTrilinear16(grey_levels[id], s, t, fp, pf));
      pf = nullptr;
      todo &= ~static_cast<unsigned>(mine);
    }
  }
  const __m512 shade = _mm512_mul_ps(sample, lambert);
  const __m512 c0 = _mm512_mul_ps(ab, shade), c1 = _mm512_mul_ps(ag, shade), c2 = _mm512_mul_ps(ar, shade);
  const __m512 luma = _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(_mm512_set1_ps(0.114f), c0),
                                                  _mm512_mul_ps(_mm512_set1_ps(0.587f), c1)),
                                    _mm512_mul_ps(_mm512_set1_ps(0.299f), c2));
  const __m512i g = _mm512_mask_mov_epi32(ToByte16(luma), miss, _mm512_set1_epi32(sky));
  // Every value is in [0, 255]: the saturating narrowing keeps it.
  StoreBgr48(_mm512_cvtusepi32_epi8(ToByte16(c0)), _mm512_cvtusepi32_epi8(ToByte16(c1)),
             _mm512_cvtusepi32_epi8(ToByte16(c2)), bgr);
  _mm_storeu_si128(reinterpret_cast<__m128i*>(grey), _mm512_cvtusepi32_epi8(g));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(textured), _mm512_cvtusepi32_epi8(textured_id));
}
#pragma GCC diagnostic pop
#else
using simd::CpuHasAvx2;
void ShadePacketAvx2(const ShadingRecord*, const PaddedGrey*, const unsigned*, unsigned, const HitPacket16&,
                     const RayPacket16&, const float*, float, std::uint8_t, std::uint8_t*, std::uint8_t*,
                     std::uint8_t*, TexelPrefetch&) {
  throw std::logic_error("render: AVX2 shading on a CPU without it");
}
void ShadePacketAvx512(const ShadingRecord*, const PaddedGrey*, const unsigned*, unsigned, const HitPacket16&,
                       const RayPacket16&, const float*, float, std::uint8_t, std::uint8_t*, std::uint8_t*,
                       std::uint8_t*, TexelPrefetch&) {
  throw std::logic_error("render: AVX-512 shading on a CPU without it");
}
#endif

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
  const Shading::Record* records = sh.records.data();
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
  X_WB.linear() = (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(-pitch_rad, Eigen::Vector3d::UnitY()) *
                   Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
                      .toRotationMatrix();
  X_WB.translation() = p_WB;
  return X_WB;
}

}  // namespace wallflow::render
