#include "render/scene.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "control/frames.h"
#include "render/simd.h"

namespace wallflow::render {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

/// Embree stores 32-bit floats; a ray's tfar of 1e30 would survive, but we
/// clamp to float max so that a double max_range never becomes inf-then-NaN.
float ClampRange(double r) {
  if (!(r > 0.0)) return 0.0f;
  return r >= static_cast<double>(std::numeric_limits<float>::max())
             ? std::numeric_limits<float>::max()
             : static_cast<float>(r);
}

void ThrowOnDeviceError(RTCDevice device, const char* what) {
  const RTCError err = rtcGetDeviceError(device);
  if (err != RTC_ERROR_NONE) {
    throw std::runtime_error(std::string("Embree error ") + std::to_string(static_cast<int>(err)) +
                             " during " + what);
  }
}

void ValidateMesh(const Mesh& mesh, std::size_t index, std::size_t n_materials) {
  const std::string who = "mesh '" + mesh.name + "' (#" + std::to_string(index) + ")";
  if (mesh.positions_W.empty() || mesh.triangles.empty()) {
    throw std::runtime_error(who + " is empty: " + std::to_string(mesh.positions_W.size()) +
                             " vertices, " + std::to_string(mesh.triangles.size()) + " triangles");
  }
  if (mesh.positions_W.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    throw std::runtime_error(who + " has too many vertices for 32-bit indices");
  }
  for (std::size_t i = 0; i < mesh.positions_W.size(); ++i) {
    if (!mesh.positions_W[i].allFinite()) {
      throw std::runtime_error(who + ": vertex " + std::to_string(i) + " is not finite");
    }
  }
  const int n = static_cast<int>(mesh.positions_W.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      if (tri[k] < 0 || tri[k] >= n) {
        throw std::runtime_error(who + ": triangle " + std::to_string(t) + " index " +
                                 std::to_string(tri[k]) + " out of range [0, " +
                                 std::to_string(n) + ")");
      }
    }
  }
  if (!mesh.uvs.empty() && mesh.uvs.size() != mesh.positions_W.size()) {
    throw std::runtime_error(who + ": " + std::to_string(mesh.uvs.size()) + " uvs for " +
                             std::to_string(mesh.positions_W.size()) + " vertices");
  }
  if (mesh.material < 0 || static_cast<std::size_t>(mesh.material) >= n_materials) {
    throw std::runtime_error(who + ": material index " + std::to_string(mesh.material) +
                             " out of range [0, " + std::to_string(n_materials) + ")");
  }
}

/// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection,
/// 5.1.5): Voronoi-region tests, exact for degenerate triangles too.
Eigen::Vector3f ClosestPointOnTriangle(const Eigen::Vector3f& p, const Eigen::Vector3f& a,
                                       const Eigen::Vector3f& b, const Eigen::Vector3f& c) {
  const Eigen::Vector3f ab = b - a, ac = c - a, ap = p - a;
  const float d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0f && d2 <= 0.0f) return a;
  const Eigen::Vector3f bp = p - b;
  const float d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0f && d4 <= d3) return b;
  const float vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0f && d1 >= 0.0f && d3 <= 0.0f) {
    const float v = d1 / (d1 - d3);
    return a + v * ab;
  }
  const Eigen::Vector3f cp = p - c;
  const float d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0f && d5 <= d6) return c;
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0f && d2 >= 0.0f && d6 <= 0.0f) {
    const float w = d2 / (d2 - d6);
    return a + w * ac;
  }
  const float va = d3 * d6 - d5 * d4;
  if (va <= 0.0f && (d4 - d3) >= 0.0f && (d5 - d6) >= 0.0f) {
    const float w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return b + w * (c - b);
  }
  const float denom = 1.0f / (va + vb + vc);
  const float v = vb * denom, w = vc * denom;
  return a + ab * v + ac * w;
}

struct PointQueryUser {
  const std::vector<Mesh>* meshes;
  Eigen::Vector3f p;
  float best_sq;
};

bool PointQueryCallback(RTCPointQueryFunctionArguments* args) {
  auto* user = static_cast<PointQueryUser*>(args->userPtr);
  const Mesh& mesh = (*user->meshes)[args->geomID];
  const Eigen::Vector3i& tri = mesh.triangles[args->primID];
  const Eigen::Vector3f q = ClosestPointOnTriangle(
      user->p, mesh.positions_W[tri[0]], mesh.positions_W[tri[1]], mesh.positions_W[tri[2]]);
  const float d_sq = (q - user->p).squaredNorm();
  if (d_sq < user->best_sq) {
    user->best_sq = d_sq;
    // Shrinking the query radius lets Embree cull the rest of the BVH.
    args->query->radius = std::sqrt(d_sq);
    return true;
  }
  return false;
}

void FillHit(const RTCRayHit& rh, Hit& hit) {
  hit.range_m = rh.ray.tfar;
  hit.mesh = rh.hit.geomID;
  hit.triangle = rh.hit.primID;
  hit.bary_u = rh.hit.u;
  hit.bary_v = rh.hit.v;
  hit.normal_W = {rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z};
}

}  // namespace

struct Scene::Impl {
  std::vector<Mesh> meshes;
  std::vector<Material> materials;
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  Eigen::AlignedBox3d bounds_W;

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

Scene::Scene(std::vector<Mesh> meshes, std::vector<Material> materials)
    : impl_(std::make_unique<Impl>()) {
  if (materials.empty()) {
    Material fallback;
    fallback.name = "default";
    materials.push_back(std::move(fallback));
  }
  for (std::size_t i = 0; i < meshes.size(); ++i) ValidateMesh(meshes[i], i, materials.size());
  impl_->meshes = std::move(meshes);
  impl_->materials = std::move(materials);

  // One device per scene keeps scenes independent; Embree's internal BVH build
  // uses TBB, and its result does not depend on the thread count.
  impl_->device = rtcNewDevice(nullptr);
  if (!impl_->device) {
    throw std::runtime_error("Embree: rtcNewDevice failed (error " +
                             std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) + ")");
  }
  impl_->scene = rtcNewScene(impl_->device);
  // Robust: rays grazing shared edges of the zero-thickness walls must not slip
  // through the crack between two triangles.
  rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
  for (std::size_t i = 0; i < impl_->meshes.size(); ++i) {
    const Mesh& mesh = impl_->meshes[i];
    RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    // Embree may read 16 bytes from the last vertex: pad the buffer by one.
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
        mesh.positions_W.size() + 1));
    for (std::size_t k = 0; k < mesh.positions_W.size(); ++k) {
      v[3 * k + 0] = mesh.positions_W[k].x();
      v[3 * k + 1] = mesh.positions_W[k].y();
      v[3 * k + 2] = mesh.positions_W[k].z();
      impl_->bounds_W.extend(mesh.positions_W[k].cast<double>());
    }
    v[3 * mesh.positions_W.size() + 0] = v[3 * mesh.positions_W.size() + 1] =
        v[3 * mesh.positions_W.size() + 2] = 0.0f;
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
        mesh.triangles.size()));
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      for (int k = 0; k < 3; ++k) idx[3 * t + k] = static_cast<unsigned>(mesh.triangles[t][k]);
    }
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(impl_->scene, geom, static_cast<unsigned>(i));
    rtcReleaseGeometry(geom);
    ThrowOnDeviceError(impl_->device, ("building mesh '" + mesh.name + "'").c_str());
  }
  rtcCommitScene(impl_->scene);
  ThrowOnDeviceError(impl_->device, "rtcCommitScene");
}

Scene::~Scene() = default;
Scene::Scene(Scene&&) noexcept = default;
Scene& Scene::operator=(Scene&&) noexcept = default;

const std::vector<Mesh>& Scene::meshes() const { return impl_->meshes; }
const std::vector<Material>& Scene::materials() const { return impl_->materials; }
const Material& Scene::material_of(unsigned mesh) const {
  return impl_->materials.at(static_cast<std::size_t>(impl_->meshes.at(mesh).material));
}
Eigen::AlignedBox3d Scene::bounds_W() const { return impl_->bounds_W; }

std::optional<Hit> Scene::Intersect(const Eigen::Vector3d& origin_W, const Eigen::Vector3d& dir_W,
                                    double max_range_m) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(origin_W.x());
  rh.ray.org_y = static_cast<float>(origin_W.y());
  rh.ray.org_z = static_cast<float>(origin_W.z());
  rh.ray.dir_x = static_cast<float>(dir_W.x());
  rh.ray.dir_y = static_cast<float>(dir_W.y());
  rh.ray.dir_z = static_cast<float>(dir_W.z());
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = ClampRange(max_range_m);
  rh.ray.time = 0.0f;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  Hit hit;
  FillHit(rh, hit);
  return hit;
}

namespace {

/// Sets a packet's per-ray constants (lanes >= n masked off) and casts it:
/// the caller has filled rh.ray.org_* and rh.ray.dir_* for the lanes < n.
/// Branch-free lane loop, so the compiler vectorises it.
void Intersect16(RTCScene scene, std::size_t n, RTCRayHit16& rh) {
  alignas(64) int valid[16];
  for (std::size_t k = 0; k < 16; ++k) {
    const bool on = k < n;
    valid[k] = -static_cast<int>(on);
    rh.ray.tnear[k] = 0.0f;
    rh.ray.tfar[k] = on ? std::numeric_limits<float>::max() : -1.0f;
    rh.ray.time[k] = 0.0f;
    rh.ray.mask[k] = 0xFFFFFFFFu;
    rh.ray.id[k] = static_cast<unsigned>(k);
    rh.ray.flags[k] = 0;
    rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
  }
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  // Coherent: the rays of one packet come from one origin or one image tile.
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect16(valid, scene, &ctx, &rh);
}

/// Casts up to 16 rays as one packet. org/dir are per-lane; lanes >= n are
/// masked off. Results land in rh.
void CastPacket16(RTCScene scene, const Eigen::Vector3f* origins, bool shared_origin,
                  const Eigen::Vector3f* dirs, std::size_t n, RTCRayHit16& rh) {
  for (std::size_t k = 0; k < 16; ++k) {
    const bool on = k < n;
    const Eigen::Vector3f& o = shared_origin ? origins[0] : origins[on ? k : 0];
    const Eigen::Vector3f& d = dirs[on ? k : 0];
    rh.ray.org_x[k] = o.x();
    rh.ray.org_y[k] = o.y();
    rh.ray.org_z[k] = o.z();
    rh.ray.dir_x[k] = d.x();
    rh.ray.dir_y[k] = d.y();
    rh.ray.dir_z[k] = d.z();
  }
  Intersect16(scene, n, rh);
}

}  // namespace

void Scene::Ranges(const Eigen::Vector3d& origin_W, std::span<const Eigen::Vector3f> dirs_W,
                   std::span<float> ranges_m) const {
  if (dirs_W.size() != ranges_m.size()) {
    throw std::invalid_argument("Scene::Ranges: " + std::to_string(dirs_W.size()) +
                                " directions but " + std::to_string(ranges_m.size()) +
                                " range slots");
  }
  const Eigen::Vector3f o = origin_W.cast<float>();
  alignas(64) RTCRayHit16 rh;
  for (std::size_t start = 0; start < dirs_W.size(); start += 16) {
    const std::size_t n = std::min<std::size_t>(16, dirs_W.size() - start);
    CastPacket16(impl_->scene, &o, true, dirs_W.data() + start, n, rh);
    for (std::size_t k = 0; k < n; ++k) {
      ranges_m[start + k] = rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID ? kInf : rh.ray.tfar[k];
    }
  }
}

void Scene::IntersectMany(std::span<const Eigen::Vector3f> origins_W,
                          std::span<const Eigen::Vector3f> dirs_W,
                          std::span<std::optional<Hit>> hits) const {
  if (origins_W.size() != dirs_W.size() || dirs_W.size() != hits.size()) {
    throw std::invalid_argument("Scene::IntersectMany: sizes differ: " +
                                std::to_string(origins_W.size()) + " origins, " +
                                std::to_string(dirs_W.size()) + " directions, " +
                                std::to_string(hits.size()) + " hit slots");
  }
  alignas(64) RTCRayHit16 rh;
  for (std::size_t start = 0; start < dirs_W.size(); start += 16) {
    const std::size_t n = std::min<std::size_t>(16, dirs_W.size() - start);
    CastPacket16(impl_->scene, origins_W.data() + start, false, dirs_W.data() + start, n, rh);
    for (std::size_t k = 0; k < n; ++k) {
      if (rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) {
        hits[start + k].reset();
        continue;
      }
      Hit& h = hits[start + k].emplace();
      h.range_m = rh.ray.tfar[k];
      h.mesh = rh.hit.geomID[k];
      h.triangle = rh.hit.primID[k];
      h.bary_u = rh.hit.u[k];
      h.bary_v = rh.hit.v[k];
      h.normal_W = {rh.hit.Ng_x[k], rh.hit.Ng_y[k], rh.hit.Ng_z[k]};
    }
  }
}

#if WALLFLOW_HAVE_AVX2_KERNELS
namespace {
using simd::Load8;
using simd::Store8;

/// Scene::IntersectPacket with AVX2 moves: the same packet (Intersect16's
/// constants, the rays, lanes >= n masked off) and the same hits, 8 lanes per
/// instruction instead of SSE2's 4 and the scalar valid/tfar lanes.
WALLFLOW_AVX2 void IntersectPacketAvx2(RTCScene scene, const Eigen::Vector3f& origin_W, const RayPacket16& rays,
                                       int n, HitPacket16& hits) {
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];
  const __m256i lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256i count = _mm256_set1_epi32(n);
  const __m256i zero = _mm256_setzero_si256(), all = _mm256_set1_epi32(-1);
  const __m256i ox = _mm256_castps_si256(_mm256_set1_ps(origin_W.x()));
  const __m256i oy = _mm256_castps_si256(_mm256_set1_ps(origin_W.y()));
  const __m256i oz = _mm256_castps_si256(_mm256_set1_ps(origin_W.z()));
  const __m256i far = _mm256_castps_si256(_mm256_set1_ps(std::numeric_limits<float>::max()));
  const __m256i off = _mm256_castps_si256(_mm256_set1_ps(-1.0f));
  for (int j = 0; j < 16; j += 8) {
    const __m256i k = _mm256_add_epi32(lanes, _mm256_set1_epi32(j));
    const __m256i on = _mm256_cmpgt_epi32(count, k);
    Store8(valid + j, on);
    Store8(rh.ray.org_x + j, ox);
    Store8(rh.ray.org_y + j, oy);
    Store8(rh.ray.org_z + j, oz);
    Store8(rh.ray.dir_x + j, Load8(rays.dir_x + j));
    Store8(rh.ray.dir_y + j, Load8(rays.dir_y + j));
    Store8(rh.ray.dir_z + j, Load8(rays.dir_z + j));
    Store8(rh.ray.tnear + j, zero);
    Store8(rh.ray.tfar + j, _mm256_blendv_epi8(off, far, on));
    Store8(rh.ray.time + j, zero);
    Store8(rh.ray.mask + j, all);
    Store8(rh.ray.id + j, k);
    Store8(rh.ray.flags + j, zero);
    Store8(rh.hit.geomID + j, all);
    Store8(rh.hit.instID[0] + j, all);
  }
  static_assert(RTC_INVALID_GEOMETRY_ID == ~0u);
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect16(valid, scene, &ctx, &rh);
  const __m256i inf = _mm256_castps_si256(_mm256_set1_ps(kInf));
  for (int j = 0; j < 16; j += 8) {
    const __m256i geom = Load8(rh.hit.geomID + j);
    Store8(hits.range_m + j, _mm256_blendv_epi8(Load8(rh.ray.tfar + j), inf, _mm256_cmpeq_epi32(geom, all)));
    Store8(hits.mesh + j, geom);
    Store8(hits.triangle + j, Load8(rh.hit.primID + j));
    Store8(hits.bary_u + j, Load8(rh.hit.u + j));
    Store8(hits.bary_v + j, Load8(rh.hit.v + j));
  }
}

}  // namespace
#endif

void Scene::IntersectPacket(const Eigen::Vector3f& origin_W, const RayPacket16& rays, int n,
                            HitPacket16& hits) const {
#if WALLFLOW_HAVE_AVX2_KERNELS
  if (simd::CpuHasAvx2()) {
    IntersectPacketAvx2(impl_->scene, origin_W, rays, n, hits);
    return;
  }
#endif
  alignas(64) RTCRayHit16 rh;
  // Whole-array lane loops (vectorised): lanes >= n are masked off by
  // Intersect16, so their directions are ignored.
  const float ox = origin_W.x(), oy = origin_W.y(), oz = origin_W.z();
  for (int k = 0; k < 16; ++k) {
    rh.ray.org_x[k] = ox;
    rh.ray.org_y[k] = oy;
    rh.ray.org_z[k] = oz;
    rh.ray.dir_x[k] = rays.dir_x[k];
    rh.ray.dir_y[k] = rays.dir_y[k];
    rh.ray.dir_z[k] = rays.dir_z[k];
  }
  Intersect16(impl_->scene, static_cast<std::size_t>(n), rh);
  static_assert(HitPacket16::kNoHit == RTC_INVALID_GEOMETRY_ID);
  for (int k = 0; k < 16; ++k) {
    hits.range_m[k] = rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID ? rh.ray.tfar[k] : kInf;
    hits.mesh[k] = rh.hit.geomID[k];
    hits.triangle[k] = rh.hit.primID[k];
    hits.bary_u[k] = rh.hit.u[k];
    hits.bary_v[k] = rh.hit.v[k];
  }
}

double Scene::Clearance(const Eigen::Vector3d& p_W, double max_radius_m) const {
  PointQueryUser user{&impl_->meshes, p_W.cast<float>(), kInf};
  alignas(16) RTCPointQuery query;
  query.x = user.p.x();
  query.y = user.p.y();
  query.z = user.p.z();
  query.time = 0.0f;
  query.radius = ClampRange(max_radius_m);
  alignas(16) RTCPointQueryContext ctx;
  rtcInitPointQueryContext(&ctx);
  rtcPointQuery(impl_->scene, &query, &ctx, PointQueryCallback, &user);
  const double d = std::sqrt(static_cast<double>(user.best_sq));
  // best_sq stays +inf when no triangle's bounds meet the query sphere; a
  // triangle whose bounds meet it may still lie farther than the radius.
  if (!(d <= max_radius_m)) return std::numeric_limits<double>::infinity();
  return d;
}

bool Scene::SegmentBlocked(const Eigen::Vector3d& a_W, const Eigen::Vector3d& b_W) const {
  const Eigen::Vector3d d = b_W - a_W;
  const double len = d.norm();
  if (!(len > 0.0)) return false;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay ray;
  ray.org_x = static_cast<float>(a_W.x());
  ray.org_y = static_cast<float>(a_W.y());
  ray.org_z = static_cast<float>(a_W.z());
  const Eigen::Vector3d u = d / len;
  ray.dir_x = static_cast<float>(u.x());
  ray.dir_y = static_cast<float>(u.y());
  ray.dir_z = static_cast<float>(u.z());
  ray.tnear = 0.0f;
  ray.tfar = static_cast<float>(len);
  ray.time = 0.0f;
  ray.mask = 0xFFFFFFFFu;
  ray.id = 0;
  ray.flags = 0;
  rtcOccluded1(impl_->scene, &ctx, &ray);
  // Embree sets tfar to -inf when the ray is occluded.
  return ray.tfar < 0.0f;
}

WallGeometry NearestWall(const Scene& scene, const Eigen::Vector2d& p_W, double height_m,
                         double yaw_rad, double clearance_m) {
  WallGeometry g;
  // Central differences of the distance field at 1 mm; the bounded queries
  // (clearance + 2 h) return the same distances as unbounded ones.
  constexpr double kH_m = 1e-3;
  const double bound = clearance_m + 2 * kH_m + 1e-6;
  auto c = [&](const Eigen::Vector2d& p) {
    return scene.Clearance(Eigen::Vector3d(p.x(), p.y(), height_m), bound);
  };
  const Eigen::Vector2d ex(kH_m, 0), ey(0, kH_m);
  const Eigen::Vector2d grad((c(p_W + ex) - c(p_W - ex)) / (2 * kH_m),
                             (c(p_W + ey) - c(p_W - ey)) / (2 * kH_m));
  if (!std::isfinite(clearance_m) || !grad.allFinite() || !(grad.norm() > 0.5)) return g;
  g.valid = true;
  g.away_W = grad.normalized();
  const Eigen::Vector2d heading(std::cos(yaw_rad), std::sin(yaw_rad));
  g.heading_error_rad = std::asin(std::clamp(heading.dot(g.away_W), -1.0, 1.0));
  // The wall lies along -away_W; its bearing in the body is that direction's
  // angle minus the yaw, and theta = pi/2 - bearing (EQUATIONS.md (4)).
  const double bearing = std::atan2(-g.away_W.y(), -g.away_W.x()) - yaw_rad;
  g.theta_rad = WrapTwoPi(kPi / 2 - bearing);
  return g;
}

}  // namespace wallflow::render
