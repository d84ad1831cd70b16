// Scene queries in the corner room: raw Embree (rtcIntersect1, rtcIntersect16,
// rtcIntersect1M) against Scene::Ranges / Intersect / Clearance, the calls the
// ideal sensor and the collision check make every control step.
//
//   build-*/bin/scene_bench --benchmark_min_time=0.5
//
// Rays: a horizontal ring of 80 bearings (the default sensor) at 1 m height from
// an origin that moves through the room, so no two consecutive calls repeat.

#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>

#include <cmath>
#include <algorithm>
#include <limits>
#include <optional>
#include <random>
#include <vector>

#include "control/frames.h"
#include "render/scene.h"
#include "worlds/world.h"

namespace {

using wallflow::kTwoPi;

constexpr int kBearings = 80;
constexpr int kOrigins = 4096;

struct Fixture {
  wallflow::worlds::World world = wallflow::worlds::MakeBuiltinWorld("corner_room");
  wallflow::render::Scene scene{world.meshes, world.materials};
  std::vector<Eigen::Vector3f> dirs;
  std::vector<Eigen::Vector3d> origins;
  RTCDevice device = nullptr;
  RTCScene raw = nullptr;

  Fixture() {
    for (int i = 0; i < kBearings; ++i) {
      const double a = kTwoPi * (i + 0.5) / kBearings;  // the BearingGrid's half step
      dirs.emplace_back(static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)), 0.0f);
    }
    // Origins inside the room's lower arm (x in [1, 9], y in [1, 3]), 1 m up.
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> ux(1.0, 9.0), uy(1.0, 3.0);
    for (int i = 0; i < kOrigins; ++i) origins.emplace_back(ux(rng), uy(rng), 1.0);
    // The same triangles in a plain Embree scene (default flags), for the raw rate.
    device = rtcNewDevice(nullptr);
    raw = rtcNewScene(device);
    for (const auto& m : world.meshes) {
      RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
          g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), m.positions_W.size() + 1));
      for (std::size_t k = 0; k < m.positions_W.size(); ++k) {
        for (int c = 0; c < 3; ++c) v[3 * k + c] = m.positions_W[k][c];
      }
      auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
          g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), m.triangles.size()));
      for (std::size_t t = 0; t < m.triangles.size(); ++t) {
        for (int c = 0; c < 3; ++c) idx[3 * t + c] = static_cast<unsigned>(m.triangles[t][c]);
      }
      rtcCommitGeometry(g);
      rtcAttachGeometry(raw, g);
      rtcReleaseGeometry(g);
    }
    rtcCommitScene(raw);
  }
  ~Fixture() {
    rtcReleaseScene(raw);
    rtcReleaseDevice(device);
  }
};

Fixture& F() {
  static Fixture f;
  return f;
}

void SetRay(RTCRay& r, const Eigen::Vector3d& o, const Eigen::Vector3f& d) {
  r.org_x = static_cast<float>(o.x());
  r.org_y = static_cast<float>(o.y());
  r.org_z = static_cast<float>(o.z());
  r.dir_x = d.x();
  r.dir_y = d.y();
  r.dir_z = d.z();
  r.tnear = 0.0f;
  r.tfar = std::numeric_limits<float>::infinity();
  r.time = 0.0f;
  r.mask = ~0u;
  r.id = 0;
  r.flags = 0;
}

void BM_EmbreeIntersect1(benchmark::State& state) {
  Fixture& f = F();
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  std::size_t k = 0;
  float sum = 0.0f;
  for (auto _ : state) {
    const Eigen::Vector3d& o = f.origins[k++ % kOrigins];
    for (int i = 0; i < kBearings; ++i) {
      RTCRayHit rh;
      SetRay(rh.ray, o, f.dirs[i]);
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(f.raw, &ctx, &rh);
      sum += rh.ray.tfar;
    }
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations() * kBearings);
}
BENCHMARK(BM_EmbreeIntersect1);

void BM_EmbreeIntersect16(benchmark::State& state) {
  Fixture& f = F();
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  std::size_t k = 0;
  float sum = 0.0f;
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];
  for (int i = 0; i < 16; ++i) valid[i] = -1;
  for (auto _ : state) {
    const Eigen::Vector3d& o = f.origins[k++ % kOrigins];
    for (int p = 0; p < kBearings; p += 16) {
      for (int i = 0; i < 16; ++i) {
        const Eigen::Vector3f& d = f.dirs[p + i];
        rh.ray.org_x[i] = static_cast<float>(o.x());
        rh.ray.org_y[i] = static_cast<float>(o.y());
        rh.ray.org_z[i] = static_cast<float>(o.z());
        rh.ray.dir_x[i] = d.x();
        rh.ray.dir_y[i] = d.y();
        rh.ray.dir_z[i] = d.z();
        rh.ray.tnear[i] = 0.0f;
        rh.ray.tfar[i] = std::numeric_limits<float>::infinity();
        rh.ray.time[i] = 0.0f;
        rh.ray.mask[i] = ~0u;
        rh.ray.id[i] = 0;
        rh.ray.flags[i] = 0;
        rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
      }
      rtcIntersect16(valid, f.raw, &ctx, &rh);
      sum += rh.ray.tfar[0];
    }
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations() * kBearings);
}
BENCHMARK(BM_EmbreeIntersect16);

void BM_EmbreeIntersect1M(benchmark::State& state) {
  Fixture& f = F();
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  std::vector<RTCRayHit> rays(kBearings);
  std::size_t k = 0;
  float sum = 0.0f;
  for (auto _ : state) {
    const Eigen::Vector3d& o = f.origins[k++ % kOrigins];
    for (int i = 0; i < kBearings; ++i) {
      SetRay(rays[i].ray, o, f.dirs[i]);
      rays[i].hit.geomID = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect1M(f.raw, &ctx, rays.data(), kBearings, sizeof(RTCRayHit));
    sum += rays[0].ray.tfar;
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations() * kBearings);
}
BENCHMARK(BM_EmbreeIntersect1M);

void BM_SceneRanges80(benchmark::State& state) {
  Fixture& f = F();
  std::vector<float> ranges(kBearings);
  std::size_t k = 0;
  for (auto _ : state) {
    f.scene.Ranges(f.origins[k++ % kOrigins], f.dirs, ranges);
    benchmark::DoNotOptimize(ranges.data());
  }
  state.SetItemsProcessed(state.iterations() * kBearings);
}
BENCHMARK(BM_SceneRanges80);

/// Full hits (mesh, triangle, barycentrics, normal) for the 80 rays: what the
/// ideal sensor calls, since it needs the material of each hit.
void BM_SceneIntersectMany80(benchmark::State& state) {
  Fixture& f = F();
  std::vector<Eigen::Vector3f> origins(kBearings);
  std::vector<std::optional<wallflow::render::Hit>> hits(kBearings);
  std::size_t k = 0;
  for (auto _ : state) {
    const Eigen::Vector3f o = f.origins[k++ % kOrigins].cast<float>();
    std::fill(origins.begin(), origins.end(), o);
    f.scene.IntersectMany(origins, f.dirs, hits);
    benchmark::DoNotOptimize(hits.data());
  }
  state.SetItemsProcessed(state.iterations() * kBearings);
}
BENCHMARK(BM_SceneIntersectMany80);

void BM_SceneIntersect(benchmark::State& state) {
  Fixture& f = F();
  std::size_t k = 0;
  float sum = 0.0f;
  for (auto _ : state) {
    const auto& o = f.origins[k++ % kOrigins];
    for (int i = 0; i < kBearings; ++i) {
      const auto hit = f.scene.Intersect(o, f.dirs[i].cast<double>());
      sum += hit ? hit->range_m : 0.0f;
    }
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations() * kBearings);
}
BENCHMARK(BM_SceneIntersect);

void BM_SceneClearance(benchmark::State& state) {
  Fixture& f = F();
  std::size_t k = 0;
  double sum = 0.0;
  for (auto _ : state) sum += f.scene.Clearance(f.origins[k++ % kOrigins]);
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SceneClearance);

/// Clearance with a search radius (the collision check only needs "within 2 m?").
void BM_SceneClearanceRadius2m(benchmark::State& state) {
  Fixture& f = F();
  std::size_t k = 0;
  double sum = 0.0;
  for (auto _ : state) sum += f.scene.Clearance(f.origins[k++ % kOrigins], 2.0);
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SceneClearanceRadius2m);

}  // namespace

BENCHMARK_MAIN();
