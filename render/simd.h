#pragma once
/// \file
/// render/'s internal AVX2 helpers (not a public header): the runtime CPU test
/// and the function attribute that compiles one function for AVX2. Kernels
/// marked WALLFLOW_AVX2 are called only when CpuHasAvx2(); AVX2 alone does not
/// enable FMA, so their products and sums round exactly as the portable code's
/// (the kernels' tests compare bits).

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>

#include <cstdint>
#define WALLFLOW_HAVE_AVX2_KERNELS 1
#define WALLFLOW_AVX2 __attribute__((target("avx2")))
/// AVX-512 (F, BW, DQ, VL: the Skylake-X / Zen 4 set) for one function. The
/// FMA instructions come with AVX-512F, so render/ compiles with
/// -ffp-contract=off: a product and a sum stay two roundings, as in the
/// portable code.
#define WALLFLOW_AVX512 __attribute__((target("avx512f,avx512bw,avx512dq,avx512vl")))
#else
#define WALLFLOW_HAVE_AVX2_KERNELS 0
#endif

namespace wallflow::render::simd {

/// True if this CPU runs AVX2 (asked once).
inline bool CpuHasAvx2() {
#if WALLFLOW_HAVE_AVX2_KERNELS
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
#else
  return false;
#endif
}

/// True if this CPU runs AVX-512 F, BW, DQ and VL (asked once).
inline bool CpuHasAvx512() {
#if WALLFLOW_HAVE_AVX2_KERNELS
  static const bool has = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                          __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
  return has;
#else
  return false;
#endif
}

#if WALLFLOW_HAVE_AVX2_KERNELS
/// floor to int32 per lane, |x| < 2^31, as the scalar FloorToInt helpers:
/// truncate, then subtract 1 where x < the truncation (the mask is -1).
WALLFLOW_AVX2 inline __m256i FloorToInt8(__m256 x) {
  const __m256i i = _mm256_cvttps_epi32(x);
  return _mm256_add_epi32(i, _mm256_castps_si256(_mm256_cmp_ps(x, _mm256_cvtepi32_ps(i), _CMP_LT_OQ)));
}

/// Aligned 32-byte load and store of any 8 x 32-bit lanes (floats or ints, as bits).
WALLFLOW_AVX2 inline __m256i Load8(const void* at) { return _mm256_load_si256(static_cast<const __m256i*>(at)); }
WALLFLOW_AVX2 inline void Store8(void* at, __m256i v) { _mm256_store_si256(static_cast<__m256i*>(at), v); }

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
#endif

}  // namespace wallflow::render::simd
