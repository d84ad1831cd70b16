#include <stdexcept>

#include "render/shading.h"
#include "render/simd.h"

namespace wallflow::render::detail {

#if WALLFLOW_HAVE_AVX2_KERNELS
// GCC 12's AVX-512 headers start some intrinsics from _mm512_undefined_*(),
// which -Wmaybe-uninitialized reports once inlined (GCC bug 105593).
// Clang has no such warning (and warns about the unknown name).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
// The same kernel for AVX-512: all 16 lanes of a packet in one register, so a
// packet is one dependency chain of half the instructions (the AVX2 kernel's
// two groups run one after the other), the level tables one permute each, the
// texel pairs two 64-bit gathers, bytes by the saturating narrowing moves.
// Same operations in the same order, no FMA (render/simd.h): the same bits.

namespace {

using simd::StoreBgr48;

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
}  // namespace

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
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#else
void ShadePacketAvx512(const ShadingRecord*, const PaddedGrey*, const unsigned*, unsigned, const HitPacket16&,
                       const RayPacket16&, const float*, float, std::uint8_t, std::uint8_t*, std::uint8_t*,
                       std::uint8_t*, TexelPrefetch&) {
  throw std::logic_error("render: AVX-512 shading on a CPU without it");
}
#endif

}  // namespace wallflow::render::detail
