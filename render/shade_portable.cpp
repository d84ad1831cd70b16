#include <algorithm>
#include <cmath>

#include "render/shading.h"

namespace wallflow::render::detail {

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

}  // namespace wallflow::render::detail
