#include "render/true_flow.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "render/simd.h"
#include "vision/motion_field.h"

namespace wallflow::render {
namespace {

void CheckInputs(const RayTable& rays, const cv::Mat& depth, const char* name) {
  if (depth.type() != CV_32FC1 || depth.rows != rays.height() || depth.cols != rays.width()) {
    throw std::invalid_argument(std::string("true flow: ") + name + " must be CV_32FC1 " +
                                std::to_string(rays.width()) + "x" + std::to_string(rays.height()) +
                                ", got " + std::to_string(depth.cols) + "x" +
                                std::to_string(depth.rows) + " type " + std::to_string(depth.type()));
  }
}

void CheckPose(const Eigen::Isometry3d& X, const char* name) {
  if (!X.matrix().allFinite()) {
    throw std::invalid_argument(std::string("true flow: pose ") + name + " is not finite");
  }
}

/// Shared per-pixel core: the point of frame 1's pixel i expressed in camera 2.
struct Motion {
  Eigen::Matrix3d R_C2C1;
  Eigen::Vector3d p_C2C1_C2;
  Eigen::Matrix3d R_WC1;
  Eigen::Vector3d p_WC1, p_WC2;
  Motion(const RayTable& rays, const Eigen::Isometry3d& X_WB1, const Eigen::Isometry3d& X_WB2) {
    R_WC1 = X_WB1.linear() * rays.rig().R_BC;
    const Eigen::Matrix3d R_WC2 = X_WB2.linear() * rays.rig().R_BC;
    p_WC1 = X_WB1.translation();
    p_WC2 = X_WB2.translation();
    R_C2C1 = R_WC2.transpose() * R_WC1;
    p_C2C1_C2 = R_WC2.transpose() * (p_WC1 - p_WC2);
  }
};

void PrepareOutput(const RayTable& rays, vision::PixelFlow& out) {
  out.flow_px_per_frame.create(rays.height(), rays.width(), CV_32FC2);
  out.valid.create(rays.height(), rays.width(), CV_8UC1);
}

/// Any camera model: the point projected through CameraModel::RayToPixel in
/// double precision. visible(point_C1, point_C2, uv2) decides occlusion.
template <typename Visible>
void FlowCore(const RayTable& rays, const cv::Mat& depth1_m, const Motion& motion,
              const Visible& visible, vision::PixelFlow& out) {
  const int w = rays.width(), h = rays.height();
  PrepareOutput(rays, out);
  const vision::CameraModel& cam = rays.model();
  const bool wraps = cam.wraps_horizontally();
  tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& range) {
    for (int r = range.begin(); r != range.end(); ++r) {
      const float* d1 = depth1_m.ptr<float>(r);
      cv::Vec2f* flow = out.flow_px_per_frame.ptr<cv::Vec2f>(r);
      std::uint8_t* valid = out.valid.ptr<std::uint8_t>(r);
      for (int c = 0; c < w; ++c) {
        flow[c] = cv::Vec2f(0.0f, 0.0f);
        valid[c] = 0;
        const int i = r * w + c;
        const double range1 = d1[c];
        if (!rays.has_ray(i) || !std::isfinite(range1)) continue;
        const Eigen::Vector3d point_C1 = rays.ray_C(i).cast<double>() * range1;
        const Eigen::Vector3d point_C2 = motion.R_C2C1 * point_C1 + motion.p_C2C1_C2;
        const auto uv2 = cam.RayToPixel(point_C2);
        if (!uv2) continue;
        if (!visible(point_C1, point_C2, *uv2)) continue;
        double du = uv2->x() - (c + 0.5);
        const double dv = uv2->y() - (r + 0.5);
        if (wraps) {
          // Shortest horizontal difference on the periodic panorama.
          du -= w * std::floor(du / w + 0.5);
        }
        flow[c] = cv::Vec2f(static_cast<float>(du), static_cast<float>(dv));
        valid[c] = 255;
      }
    }
  });
}

}  // namespace

namespace {

/// What the panoramic projection needs, per camera pair.
struct PanoramaParams {
  Eigen::Matrix3f R;   ///< R_C2C1.
  Eigen::Vector3f p;   ///< p_C2C1_C2.
  float fw, fh;        ///< Image width and height, pixels.
  float u_per_rad, v_per_rad;
  float focal;         ///< Cylinder: v = H/2 - focal tan(beta).
};

/// One image row of the panoramic projection, branch-free so that the compiler
/// vectorises it (render/ builds with -fno-math-errno -fno-trapping-math): per
/// pixel c, the flow (du, dv), the image point (u2, v2) in camera 2 wrapped into
/// the image, the range from camera 2, and ok = 1 where the point projects
/// (finite depth; the cylinder: inside its band).
template <bool kEquirect>
[[gnu::always_inline]] inline void ProjectRow(const PanoramaParams& q, const float* __restrict rx, const float* __restrict ry,
                const float* __restrict rz, const float* __restrict depth1, int w, float centre_v,
                float* __restrict du_out, float* __restrict dv_out, float* __restrict u2_out,
                float* __restrict v2_out, float* __restrict range2_out, float* __restrict ok_out) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  constexpr float kTiny = std::numeric_limits<float>::min();
  // Everything in locals: the loop body then reads only the row arrays.
  const float r00 = q.R(0, 0), r01 = q.R(0, 1), r02 = q.R(0, 2);
  const float r10 = q.R(1, 0), r11 = q.R(1, 1), r12 = q.R(1, 2);
  const float r20 = q.R(2, 0), r21 = q.R(2, 1), r22 = q.R(2, 2);
  const float px = q.p.x(), py = q.p.y(), pz = q.p.z();
  const float fw = q.fw, fh = q.fh, u_per_rad = q.u_per_rad, v_per_rad = q.v_per_rad, focal = q.focal;
  for (int c = 0; c < w; ++c) {
    const float d = depth1[c];
    const float x = rx[c], y = ry[c], z = rz[c];
    const float x1 = x * d, y1 = y * d, z1 = z * d;
    const float x2 = r00 * x1 + r01 * y1 + r02 * z1 + px;
    const float y2 = r10 * x1 + r11 * y1 + r12 * z1 + py;
    const float z2 = r20 * x1 + r21 * y1 + r22 * z1 + pz;
    const float rho2 = std::sqrt(x2 * x2 + y2 * y2);
    const float range2 = std::sqrt(rho2 * rho2 + z2 * z2);
    // Azimuth grows to the image's left: du = -(W / 2 pi) d(alpha), in
    // (-W/2, W/2] from atan2, folded into [-W/2, W/2).
    float du = -u_per_rad * Atan2Fast(x * y2 - y * x2, x * x2 + y * y2);
    const float du_folded = du - fw;
    du = du >= 0.5f * fw ? du_folded : du;
    float dv, v2, ok;
    if constexpr (kEquirect) {
      const float rho1 = std::sqrt(x * x + y * y);
      dv = -v_per_rad * Atan2Fast(z2 * rho1 - z * rho2, rho1 * rho2 + z * z2);
      v2 = centre_v + dv;
      ok = (d < kInf && range2 > 0.0f) ? 1.0f : 0.0f;
    } else {
      v2 = 0.5f * fh - focal * z2 / std::max(rho2, kTiny);
      dv = v2 - centre_v;
      ok = (d < kInf && rho2 > 0.0f && v2 >= 0.0f && v2 <= fh) ? 1.0f : 0.0f;
    }
    float u2 = static_cast<float>(c) + 0.5f + du;
    const float u2_up = u2 + fw;
    u2 = u2 < 0.0f ? u2_up : u2;
    const float u2_down = u2 - fw;
    u2 = u2 >= fw ? u2_down : u2;
    du_out[c] = du;
    dv_out[c] = dv;
    u2_out[c] = u2;
    v2_out[c] = v2;
    range2_out[c] = range2;
    ok_out[c] = ok;
  }
}

// ProjectRow compiled twice, for AVX2 and for the baseline, chosen once at
// load time (GCC's target_clones): 8 lanes instead of 4. No FMA in either
// (AVX2 does not enable it), so both give the same bits.
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
#define WALLFLOW_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define WALLFLOW_CLONES
#endif

WALLFLOW_CLONES void ProjectPanoramaRow(bool equirect, const PanoramaParams& q, const float* __restrict rx,
                                        const float* __restrict ry, const float* __restrict rz,
                                        const float* __restrict depth1, int w, float centre_v,
                                        float* __restrict du, float* __restrict dv, float* __restrict u2,
                                        float* __restrict v2, float* __restrict range2, float* __restrict ok) {
  if (equirect) ProjectRow<true>(q, rx, ry, rz, depth1, w, centre_v, du, dv, u2, v2, range2, ok);
  else ProjectRow<false>(q, rx, ry, rz, depth1, w, centre_v, du, dv, u2, v2, range2, ok);
}

/// floor for |x| < 2^31 without a libm call.
inline int FloorToInt(float x) {
  const int i = static_cast<int>(x);
  return x < static_cast<float>(i) ? i - 1 : i;
}

/// A projected panorama row's flow and validity with the occlusion test of
/// DepthVisibility (panoramas wrap), columns [c_begin, w), branch-free: the same
/// operations as DepthVisibility, the same bits. Lanes that do not project are
/// looked up at a harmless (0.5, 0.5) and then masked.
void FinishRowDepth(const float* du, const float* dv, const float* u2, const float* v2,
                    const float* range2, const float* ok, const std::uint8_t* has_ray,
                    const float* depth2, int c_begin, int w, int h, float rel, float abs_m, float* flow,
                    std::uint8_t* valid) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const int r_max = std::max(0, h - 2);
  for (int c = c_begin; c < w; ++c) {
    const bool projects = (ok[c] != 0.0f) & (has_ray[c] != 0);
    const float u = projects ? u2[c] : 0.5f, v = projects ? v2[c] : 0.5f;
    const int c0 = FloorToInt(u - 0.5f);
    const int r0 = std::min(std::max(FloorToInt(v - 0.5f), 0), r_max);
    const int r1 = std::min(r0 + 1, h - 1);
    const int ca = c0 < 0 ? c0 + w : c0;
    const int cb = c0 + 1 >= w ? c0 + 1 - w : c0 + 1;
    const float aa = depth2[r0 * w + ca], ab = depth2[r0 * w + cb];
    const float ba = depth2[r1 * w + ca], bb = depth2[r1 * w + cb];
    const float lo = std::min(std::min(aa, ab), std::min(ba, bb));
    const float hi = std::max(std::max(aa, ab), std::max(ba, bb));
    const float nearer = range2[c] * (1.0f - rel) - abs_m - (hi - lo);
    const bool shown = projects & ((hi == kInf) | !(hi < nearer));
    flow[2 * c] = shown ? du[c] : 0.0f;
    flow[2 * c + 1] = shown ? dv[c] : 0.0f;
    valid[c] = shown ? 255 : 0;
  }
}

#if WALLFLOW_HAVE_AVX2_KERNELS
using simd::CpuHasAvx2;
using simd::FloorToInt8;

/// FinishRowDepth with AVX2, 8 columns at a time (gathers for the four depth
/// pixels), the tail by FinishRowDepth. The same operations: the same bits.
WALLFLOW_AVX2 void FinishRowDepthAvx2(const float* du, const float* dv, const float* u2, const float* v2,
                                      const float* range2, const float* ok, const std::uint8_t* has_ray,
                                      const float* depth2, int w, int h, float rel, float abs_m, float* flow,
                                      std::uint8_t* valid) {
  const __m256i vw = _mm256_set1_epi32(w), one = _mm256_set1_epi32(1), zero = _mm256_setzero_si256();
  const __m256i r_max = _mm256_set1_epi32(std::max(0, h - 2)), h_1 = _mm256_set1_epi32(h - 1);
  const __m256i w_1 = _mm256_set1_epi32(w - 1);
  const __m256 half = _mm256_set1_ps(0.5f), keep = _mm256_set1_ps(1.0f - rel), abs_v = _mm256_set1_ps(abs_m);
  const __m256 inf = _mm256_set1_ps(std::numeric_limits<float>::infinity());
  int c = 0;
  for (; c + 8 <= w; c += 8) {
    const __m128i ray8 = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(has_ray + c));
    const __m256i has = _mm256_cvtepu8_epi32(ray8);
    const __m256 projects = _mm256_and_ps(
        _mm256_cmp_ps(_mm256_loadu_ps(ok + c), _mm256_setzero_ps(), _CMP_NEQ_UQ),
        _mm256_castsi256_ps(_mm256_xor_si256(_mm256_cmpeq_epi32(has, zero), _mm256_set1_epi32(-1))));
    const __m256 u = _mm256_blendv_ps(half, _mm256_loadu_ps(u2 + c), projects);
    const __m256 v = _mm256_blendv_ps(half, _mm256_loadu_ps(v2 + c), projects);
    const __m256i c0 = FloorToInt8(_mm256_sub_ps(u, half));
    const __m256i r0 = _mm256_min_epi32(_mm256_max_epi32(FloorToInt8(_mm256_sub_ps(v, half)), zero), r_max);
    const __m256i r1 = _mm256_min_epi32(_mm256_add_epi32(r0, one), h_1);
    const __m256i ca = _mm256_add_epi32(c0, _mm256_and_si256(_mm256_cmpgt_epi32(zero, c0), vw));
    const __m256i c1 = _mm256_add_epi32(c0, one);
    const __m256i cb = _mm256_sub_epi32(c1, _mm256_and_si256(_mm256_cmpgt_epi32(c1, w_1), vw));
    const __m256i row0 = _mm256_mullo_epi32(r0, vw), row1 = _mm256_mullo_epi32(r1, vw);
    const __m256 aa = _mm256_i32gather_ps(depth2, _mm256_add_epi32(row0, ca), 4);
    const __m256 ab = _mm256_i32gather_ps(depth2, _mm256_add_epi32(row0, cb), 4);
    const __m256 ba = _mm256_i32gather_ps(depth2, _mm256_add_epi32(row1, ca), 4);
    const __m256 bb = _mm256_i32gather_ps(depth2, _mm256_add_epi32(row1, cb), 4);
    // std::min(a, b) = b < a ? b : a and std::max(a, b) = a < b ? b : a; with
    // no NaN (depths are >= 0 or +inf) min_ps/max_ps pick the same values.
    const __m256 lo = _mm256_min_ps(_mm256_min_ps(aa, ab), _mm256_min_ps(ba, bb));
    const __m256 hi = _mm256_max_ps(_mm256_max_ps(aa, ab), _mm256_max_ps(ba, bb));
    const __m256 nearer = _mm256_sub_ps(_mm256_sub_ps(_mm256_mul_ps(_mm256_loadu_ps(range2 + c), keep), abs_v),
                                        _mm256_sub_ps(hi, lo));
    const __m256 visible = _mm256_or_ps(_mm256_cmp_ps(hi, inf, _CMP_EQ_OQ), _mm256_cmp_ps(hi, nearer, _CMP_NLT_UQ));
    const __m256 shown = _mm256_and_ps(projects, visible);
    const __m256 fu = _mm256_and_ps(shown, _mm256_loadu_ps(du + c));
    const __m256 fv = _mm256_and_ps(shown, _mm256_loadu_ps(dv + c));
    // Interleave (du, dv) pairs: lanes 0-3 then 4-7.
    const __m256 lo_pairs = _mm256_unpacklo_ps(fu, fv), hi_pairs = _mm256_unpackhi_ps(fu, fv);
    _mm256_storeu_ps(flow + 2 * c, _mm256_permute2f128_ps(lo_pairs, hi_pairs, 0x20));
    _mm256_storeu_ps(flow + 2 * c + 8, _mm256_permute2f128_ps(lo_pairs, hi_pairs, 0x31));
    const __m256i m = _mm256_castps_si256(shown);
    const __m128i m16 = _mm_packs_epi32(_mm256_castsi256_si128(m), _mm256_extracti128_si256(m, 1));
    const __m128i m8 = _mm_packs_epi16(m16, m16);
    _mm_storel_epi64(reinterpret_cast<__m128i*>(valid + c), m8);  // -1 = 255.
  }
  FinishRowDepth(du, dv, u2, v2, range2, ok, has_ray, depth2, c, w, h, rel, abs_m, flow, valid);
}
#else
using simd::CpuHasAvx2;
void FinishRowDepthAvx2(const float*, const float*, const float*, const float*, const float*, const float*,
                        const std::uint8_t*, const float*, int, int, float, float, float*, std::uint8_t*) {
  throw std::logic_error("true flow: AVX2 path on a CPU without it");
}
#endif

struct DepthVisibility;

/// Equirect and cylinder (the panoramas): the projection into camera 2 in float,
/// as angle differences from frame 1's ray, so the flow carries rounding of the
/// motion (~1e-7 relative) rather than of the absolute angle: du from the change
/// of azimuth, atan2(h1 x h2, h1 . h2) of the horizontal components; dv from the
/// change of elevation (equirect) or the cylinder's tan(beta) row law. A row is
/// projected in one vectorised pass (ProjectRow), then
/// visible(pixel, range1, u2, v2, range2) decides occlusion pixel by pixel.
template <typename Visible>
void PanoramaFlowCore(const RayTable& rays, const cv::Mat& depth1_m, const Motion& motion,
                      const Visible& visible, vision::PixelFlow& out) {
  const int w = rays.width(), h = rays.height();
  PrepareOutput(rays, out);
  const bool equirect = rays.model().projection() == vision::Projection::kEquirect;
  PanoramaParams q;
  q.R = motion.R_C2C1.cast<float>();
  q.p = motion.p_C2C1_C2.cast<float>();
  q.fw = static_cast<float>(w);
  q.fh = static_cast<float>(h);
  q.u_per_rad = static_cast<float>(w / (2.0 * 3.14159265358979323846));
  q.v_per_rad = static_cast<float>(h / 3.14159265358979323846);
  // Cylinder: v = H/2 - f tan(beta), f = (H/2) / tan(VFOV/2).
  q.focal = equirect ? 0.0f : static_cast<float>(0.5 * h / std::tan(0.5 * rays.model().fov_rad()));
  tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& range) {
    std::vector<float> scratch(6 * static_cast<std::size_t>(w));
    float* du = scratch.data();
    float* dv = du + w;
    float* u2 = dv + w;
    float* v2 = u2 + w;
    float* range2 = v2 + w;
    float* ok = range2 + w;
    for (int r = range.begin(); r != range.end(); ++r) {
      const float* d1 = depth1_m.ptr<float>(r);
      const std::size_t row = static_cast<std::size_t>(r) * w;
      const float centre_v = static_cast<float>(r) + 0.5f;
      const float *rx = rays.ray_x() + row, *ry = rays.ray_y() + row, *rz = rays.ray_z() + row;
      ProjectPanoramaRow(equirect, q, rx, ry, rz, d1, w, centre_v, du, dv, u2, v2, range2, ok);
      cv::Vec2f* flow = out.flow_px_per_frame.ptr<cv::Vec2f>(r);
      std::uint8_t* valid = out.valid.ptr<std::uint8_t>(r);
      if constexpr (std::is_same_v<Visible, DepthVisibility>) {
        const std::uint8_t* has = rays.has_ray_data() + row;
        const float* depth2 = visible.depth2_m.template ptr<float>();
        float* flow_f = reinterpret_cast<float*>(flow);
        if (visible.simd && CpuHasAvx2()) {
          FinishRowDepthAvx2(du, dv, u2, v2, range2, ok, has, depth2, w, h, visible.rel, visible.abs_m, flow_f,
                             valid);
        } else {
          FinishRowDepth(du, dv, u2, v2, range2, ok, has, depth2, 0, w, h, visible.rel, visible.abs_m, flow_f,
                         valid);
        }
      } else {
        for (int c = 0; c < w; ++c) {
          const int i = r * w + c;
          const bool shown = ok[c] != 0.0f && rays.has_ray(i) && visible(i, d1[c], u2[c], v2[c], range2[c]);
          flow[c] = shown ? cv::Vec2f(du[c], dv[c]) : cv::Vec2f(0.0f, 0.0f);
          valid[c] = shown ? 255 : 0;
        }
      }
    }
  });
}

bool IsPanorama(const RayTable& rays) {
  const vision::Projection p = rays.model().projection();
  return p == vision::Projection::kEquirect || p == vision::Projection::kCylinder;
}

/// The occlusion test against frame 2's depth (TrueFlowOptions): the four depth
/// pixels around (u2, v2), wrapped across a panorama's seam.
struct DepthVisibility {
  const cv::Mat& depth2_m;
  int w, h;
  bool wraps;
  float rel, abs_m;
  bool simd;
  bool operator()(float u2, float v2, float range2) const {
    // At a border the pair is shifted inwards (not clamped onto one row or
    // column) so that their spread sees the gradient.
    int c0 = FloorToInt(u2 - 0.5f);
    int r0 = FloorToInt(v2 - 0.5f);
    r0 = std::clamp(r0, 0, std::max(0, h - 2));
    if (!wraps) c0 = std::clamp(c0, 0, std::max(0, w - 2));
    // c0 >= -1 and u2 < w on a panorama, so one fold wraps a column.
    const int ca = wraps && c0 < 0 ? c0 + w : c0;
    const int cb = wraps ? (c0 + 1 >= w ? c0 + 1 - w : c0 + 1) : std::min(c0 + 1, w - 1);
    const float* d2a = depth2_m.ptr<float>(r0);
    const float* d2b = depth2_m.ptr<float>(std::min(r0 + 1, h - 1));
    const float lo = std::min(std::min(d2a[ca], d2a[cb]), std::min(d2b[ca], d2b[cb]));
    const float hi = std::max(std::max(d2a[ca], d2a[cb]), std::max(d2b[ca], d2b[cb]));
    if (std::isinf(hi)) return true;  // Sky around it: nothing in front.
    // At a border the point may lie outside the four centres, up to half a
    // pixel beyond them: allow their spread once more.
    const float nearer = range2 * (1.0f - rel) - abs_m - (hi - lo);
    return !(hi < nearer);
  }
};

/// The occlusion test by casting the segment from camera 2 to the point.
struct RayVisibility {
  const Scene& scene;
  const Motion& motion;
  bool operator()(const Eigen::Vector3d& point_C1, double range2) const {
    const Eigen::Vector3d p_W = motion.p_WC1 + motion.R_WC1 * point_C1;
    // Stop short of the surface itself: Embree's float hit point lies within
    // ~1e-6 relative of it; 1e-4 m + 1e-4 range spares the surface but not an
    // occluder in front.
    const double stop = range2 - (1e-4 + 1e-4 * range2);
    if (!(stop > 0.0)) return true;
    const Eigen::Vector3d end = motion.p_WC2 + (p_W - motion.p_WC2) * (stop / range2);
    return !scene.SegmentBlocked(motion.p_WC2, end);
  }
};

}  // namespace

vision::PixelFlow ComputeTrueFlow(const RayTable& rays, const cv::Mat& depth1_m,
                                  const Eigen::Isometry3d& X_WB1, const Eigen::Isometry3d& X_WB2,
                                  const cv::Mat& depth2_m, const TrueFlowOptions& options) {
  vision::PixelFlow out;
  ComputeTrueFlow(rays, depth1_m, X_WB1, X_WB2, depth2_m, out, options);
  return out;
}

void ComputeTrueFlow(const RayTable& rays, const cv::Mat& depth1_m, const Eigen::Isometry3d& X_WB1,
                     const Eigen::Isometry3d& X_WB2, const cv::Mat& depth2_m, vision::PixelFlow& out,
                     const TrueFlowOptions& options) {
  CheckInputs(rays, depth1_m, "frame 1 depth");
  CheckInputs(rays, depth2_m, "frame 2 depth");
  CheckPose(X_WB1, "X_WB1");
  CheckPose(X_WB2, "X_WB2");
  const Motion motion(rays, X_WB1, X_WB2);
  const DepthVisibility visible{depth2_m, rays.width(), rays.height(), rays.model().wraps_horizontally(),
                                static_cast<float>(options.occlusion_rel),
                                static_cast<float>(options.occlusion_abs_m), options.simd};
  if (IsPanorama(rays)) {
    // DepthVisibility itself: PanoramaFlowCore runs its vectorised row form.
    PanoramaFlowCore(rays, depth1_m, motion, visible, out);
    return;
  }
  FlowCore(rays, depth1_m, motion,
           [&](const Eigen::Vector3d&, const Eigen::Vector3d& point_C2, const Eigen::Vector2d& uv2) {
             return visible(static_cast<float>(uv2.x()), static_cast<float>(uv2.y()),
                            static_cast<float>(point_C2.norm()));
           },
           out);
}

vision::PixelFlow ComputeTrueFlow(const RayTable& rays, const cv::Mat& depth1_m,
                                  const Eigen::Isometry3d& X_WB1, const Eigen::Isometry3d& X_WB2,
                                  const Scene& scene) {
  CheckInputs(rays, depth1_m, "frame 1 depth");
  CheckPose(X_WB1, "X_WB1");
  CheckPose(X_WB2, "X_WB2");
  const Motion motion(rays, X_WB1, X_WB2);
  const RayVisibility visible{scene, motion};
  vision::PixelFlow out;
  if (IsPanorama(rays)) {
    PanoramaFlowCore(rays, depth1_m, motion,
                     [&](int i, float range1, float, float, float) {
                       const Eigen::Vector3d point_C1 = rays.ray_C(i).cast<double>() * double(range1);
                       return visible(point_C1, (motion.R_C2C1 * point_C1 + motion.p_C2C1_C2).norm());
                     },
                     out);
    return out;
  }
  FlowCore(rays, depth1_m, motion,
           [&](const Eigen::Vector3d& point_C1, const Eigen::Vector3d& point_C2, const Eigen::Vector2d&) {
             return visible(point_C1, point_C2.norm());
           },
           out);
  return out;
}

cv::Mat AnalyticAngularFlow(const RayTable& rays, const cv::Mat& depth_m,
                            const Eigen::Vector3d& v_WB_B, const Eigen::Vector3d& w_WB_B) {
  CheckInputs(rays, depth_m, "depth");
  const int w = rays.width(), h = rays.height();
  cv::Mat out(h, w, CV_32FC3, cv::Scalar(0, 0, 0));
  const Eigen::Matrix3d& R_BC = rays.rig().R_BC;
  tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& range) {
    for (int r = range.begin(); r != range.end(); ++r) {
      const float* d = depth_m.ptr<float>(r);
      cv::Vec3f* o = out.ptr<cv::Vec3f>(r);
      for (int c = 0; c < w; ++c) {
        const int i = r * w + c;
        if (!rays.has_ray(i)) continue;
        const Eigen::Vector3d ray_B = (R_BC * rays.ray_C(i).cast<double>()).normalized();
        const Eigen::Vector3d g = vision::TranslationalFlow(ray_B, d[c], v_WB_B) +
                                  vision::RotationalFlow(ray_B, w_WB_B);
        o[c] = cv::Vec3f(static_cast<float>(g.x()), static_cast<float>(g.y()), static_cast<float>(g.z()));
      }
    }
  });
  return out;
}

vision::PixelFlow AnalyticPixelFlowRate(const RayTable& rays, const cv::Mat& depth_m,
                                        const Eigen::Vector3d& v_WB_B,
                                        const Eigen::Vector3d& w_WB_B) {
  const cv::Mat g = AnalyticAngularFlow(rays, depth_m, v_WB_B, w_WB_B);
  const int w = rays.width(), h = rays.height();
  vision::PixelFlow out;
  out.flow_px_per_frame = cv::Mat(h, w, CV_32FC2, cv::Scalar(0.0f, 0.0f));
  out.valid = cv::Mat::zeros(h, w, CV_8UC1);
  const Eigen::Matrix3d R_CB = rays.rig().R_BC.transpose();
  const vision::CameraModel& cam = rays.model();
  tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& range) {
    for (int r = range.begin(); r != range.end(); ++r) {
      const cv::Vec3f* gi = g.ptr<cv::Vec3f>(r);
      cv::Vec2f* o = out.flow_px_per_frame.ptr<cv::Vec2f>(r);
      std::uint8_t* valid = out.valid.ptr<std::uint8_t>(r);
      for (int c = 0; c < w; ++c) {
        const int i = r * w + c;
        if (!rays.has_ray(i)) continue;
        const Eigen::Vector3d ray_C = rays.ray_C(i).cast<double>().normalized();
        const Eigen::Matrix<double, 2, 3> J = cam.ProjectionJacobian(ray_C);
        if (J.isZero(0.0)) continue;
        const Eigen::Vector2d uv_rate = J * (R_CB * Eigen::Vector3d(gi[c][0], gi[c][1], gi[c][2]));
        o[c] = cv::Vec2f(static_cast<float>(uv_rate.x()), static_cast<float>(uv_rate.y()));
        valid[c] = 255;
      }
    }
  });
  return out;
}

}  // namespace wallflow::render
