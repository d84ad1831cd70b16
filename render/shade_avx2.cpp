#include <stdexcept>

#include "render/shading.h"
#include "render/simd.h"

// The same with AVX2, 8 lanes at a time, the same operations in the same
// order (no FMA: AVX2 alone does not enable it, so products are rounded as in
// ShadePacket and the bits agree; tested). Lanes of a packet nearly always
// share one or two records (one wall's triangle, or the sky), so records are
// broadcast per distinct index and blended, not gathered field by field.

namespace wallflow::render::detail {

#if WALLFLOW_HAVE_AVX2_KERNELS
namespace {

using simd::FloorToInt8;
using simd::StoreBgr48;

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

}  // namespace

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

#else
void RotatePacketAvx2(const Eigen::Matrix3f&, const float*, const float*, const float*, RayPacket16&) {
  throw std::logic_error("render: AVX2 rotation on a CPU without it");
}
void ShadePacketAvx2(const ShadingRecord*, const PaddedGrey*, const unsigned*, unsigned, const HitPacket16&,
                     const RayPacket16&, const float*, float, std::uint8_t, std::uint8_t*, std::uint8_t*,
                     std::uint8_t*, TexelPrefetch&) {
  throw std::logic_error("render: AVX2 shading on a CPU without it");
}
#endif

}  // namespace wallflow::render::detail
