#pragma once
/// \file
/// render/'s shading internals (not a public header). The Renderer builds the
/// shading tables once per scene (shading.cpp: one record per triangle, the
/// decoded textures, the padded grey pyramids), then per packet of 16 hits one
/// of three kernels turns records and hits into bytes: the portable reference
/// (shade_portable.cpp), AVX2 (shade_avx2.cpp) and AVX-512 (shade_avx512.cpp).
/// The SIMD kernels do the same operations in the same order without FMA, so
/// all three give the same bits (tests/render/renderer_test.cpp compares them).

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <memory>
#include <vector>

#include "render/renderer.h"
#include "render/scene.h"
#include "render/texture.h"

namespace wallflow::render::detail {

/// Cosines of incidence below this are clamped when estimating the footprint:
/// a surface seen exactly edge-on would otherwise ask for an infinite blur.
constexpr float kMinCosIncidence = 0.02f;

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

/// What the renderer keeps per scene: decoded textures and the shading records.
struct ShadingTables {
  /// Decodes the scene's textures and builds one record per triangle (the
  /// light and ambient term of `options`). Throws std::invalid_argument naming a
  /// material whose procedural texture is invalid, or for more than 65535 textures.
  ShadingTables(const Scene& scene, const RenderOptions& options);

  std::vector<std::unique_ptr<MipTexture>> images;
  std::vector<std::unique_ptr<ProceduralTile>> tiles;
  std::vector<const MipTexture*> grey_textures{nullptr}, image_textures{nullptr};
  std::vector<PaddedGrey> grey_padded{PaddedGrey{}};  ///< Of grey_textures, for the AVX2 kernel.
  bool padded_ok = true;  ///< Every grey texture has at most PaddedGrey::kMaxLevels levels.
  std::vector<ShadingRecord> records;  ///< All meshes' triangles, then the sky record.
  std::vector<unsigned> first_record;  ///< Per mesh.
  unsigned sky_record = 0;  ///< Flat sky grey, Lambert 1, not textured.
};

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
                 float filter, std::uint8_t sky, PacketBytes& out);

/// ShadePacket for AVX2 (shade_avx2.cpp): the records from the hits
/// (first_record[mesh] + triangle, sky_record for a miss), the 16 lanes' bytes
/// written to bgr[0, 48), grey[0, 16) and textured[0, 16) (an output row's run,
/// or staging), prefetching the next packet's texels through `prefetch`. Grey
/// tiles only (no colour images). Call only when simd::CpuHasAvx2(); throws
/// std::logic_error in a build without the SIMD kernels.
void ShadePacketAvx2(const ShadingRecord* records, const PaddedGrey* grey_levels,
                     const unsigned* first_record, unsigned sky_record, const HitPacket16& hits,
                     const RayPacket16& rays, const float* pixel_angle, float filter,
                     std::uint8_t sky, std::uint8_t* bgr, std::uint8_t* grey,
                     std::uint8_t* textured, TexelPrefetch& prefetch);

/// ShadePacketAvx2 for AVX-512 (shade_avx512.cpp; same arguments, same bytes).
/// Call only when simd::CpuHasAvx512().
void ShadePacketAvx512(const ShadingRecord* records, const PaddedGrey* grey_levels,
                       const unsigned* first_record, unsigned sky_record, const HitPacket16& hits,
                       const RayPacket16& rays, const float* pixel_angle, float filter,
                       std::uint8_t sky, std::uint8_t* bgr, std::uint8_t* grey,
                       std::uint8_t* textured, TexelPrefetch& prefetch);

/// The rotation of 16 rays (x, y, z: the packet's rays in C) by R into
/// packet.dir_*, with AVX2 (shade_avx2.cpp): the same products and sums in the
/// same order (no FMA) as the portable loop in the Renderer, so the same bits.
void RotatePacketAvx2(const Eigen::Matrix3f& R, const float* x, const float* y, const float* z,
                      RayPacket16& packet);

}  // namespace wallflow::render::detail
