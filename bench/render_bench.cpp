// Renderer speed in the corner_room world at the start pose, equirect
// 256x128 / 512x256 / 1024x512, on 1 and 2 threads (tbb::global_control):
//   RawEmbree      primary rays only: rtcIntersect16 over the same 16x16 tiles
//                  and the same scene flags as render::Scene, no shading, no output
//   Depth          Renderer::RenderDepth (Scene::IntersectMany + depth image)
//   Render         Renderer::Render: image (BGR + grey) + depth + textured mask
//   RenderInto     the same into one RenderedFrame reused across calls (no allocation)
//   TrueFlowDepth  true flow with occlusion judged on frame 2's depth
//   TrueFlowRays   true flow with occlusion by casting segments
//   FrameAndFlow   steady state of a dataset: render frame k (image + depth) and
//                  the true flow k-1 -> k from the two depth images
//   FrameAndFlowInto  the same into a reused frame and flow (a dataset loop's or a
//                  sensor's steady state)
//   PrefetchAB     RenderInto with and without RenderOptions::prefetch_texels,
//                  frames alternating in one process (kernel: 512 AVX-512, 2 AVX2);
//                  counters on_ms / off_ms (medians of the frames' wall times) and
//                  off_over_on, a comparison that the machine's drift between
//                  processes does not blur
// Counters: rays_per_s (pixels per second), ms_per_frame (both of real time).
// CPU time is the whole process's (MeasureProcessCPUTime), so the 2-thread rows
// count both threads.
//   AntiAliasing   not a speed test: for filter 0/1 (footprint mip-mapping off/on)
//                  in a world, the endpoint error of DIS flow against the true
//                  flow and the temporal shimmer (mean |grey change| where the
//                  true flow is under 0.05 px) for a 512x256 equirect.
// render_bench --export_obj=DIR writes the scene for bench/cycles/ and exits.
#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <fstream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "render/renderer.h"
#include "render/scene.h"
#include "render/texture.h"
#include "render/true_flow.h"
#include "vision/camera_model.h"
#include "vision/flow_estimator.h"
#include "vision/flow_metrics.h"
#include "worlds/world.h"

namespace {

using wallflow::render::BodyPose;
using wallflow::render::RayTable;
using wallflow::render::Renderer;
using wallflow::render::Scene;

struct Fixture {
  wallflow::worlds::World world;
  std::unique_ptr<Scene> scene;
  Fixture() : world(wallflow::worlds::MakeBuiltinWorld("corner_room")) {
    scene = std::make_unique<Scene>(world.meshes, world.materials);
  }
};

Fixture& World() {
  static Fixture f;
  return f;
}

Eigen::Isometry3d StartPose() {
  const auto& s = World().world.start;
  return BodyPose(s.p_WB, s.yaw_rad);
}

/// A bare Embree scene of the same meshes with render::Scene's settings.
struct RawEmbree {
  RTCDevice device;
  RTCScene scene;
  explicit RawEmbree(const std::vector<wallflow::render::Mesh>& meshes) {
    device = rtcNewDevice(nullptr);
    scene = rtcNewScene(device);
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
    for (const auto& m : meshes) {
      RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                            12, m.positions_W.size() + 1));
      for (std::size_t i = 0; i < m.positions_W.size(); ++i) {
        v[3 * i] = m.positions_W[i].x();
        v[3 * i + 1] = m.positions_W[i].y();
        v[3 * i + 2] = m.positions_W[i].z();
      }
      auto* idx = static_cast<unsigned*>(
          rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, m.triangles.size()));
      for (std::size_t t = 0; t < m.triangles.size(); ++t) {
        for (int k = 0; k < 3; ++k) idx[3 * t + k] = static_cast<unsigned>(m.triangles[t][k]);
      }
      rtcCommitGeometry(g);
      rtcAttachGeometry(scene, g);
      rtcReleaseGeometry(g);
    }
    rtcCommitScene(scene);
  }
  ~RawEmbree() {
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);
  }
};

wallflow::vision::CameraRig Rig(int width) {
  return wallflow::vision::CameraRig{
      wallflow::vision::CameraModel::Parse("equirect:" + std::to_string(width) + "x" + std::to_string(width / 2))};
}

void Report(benchmark::State& state, int width) {
  const double pixels = static_cast<double>(width) * (width / 2);
  state.counters["rays_per_s"] =
      benchmark::Counter(pixels, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["ms_per_frame"] = benchmark::Counter(
      1e-3, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_RawEmbree(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, state.range(1));
  static RawEmbree raw(World().world.meshes);
  const RayTable rays(Rig(width));
  const Eigen::Isometry3d X = StartPose();
  const Eigen::Matrix3f R_WC = X.linear().cast<float>();
  const Eigen::Vector3f p = X.translation().cast<float>();
  // World directions precomputed: this measures Embree alone.
  std::vector<Eigen::Vector3f> dirs(static_cast<std::size_t>(rays.width()) * rays.height());
  for (std::size_t i = 0; i < dirs.size(); ++i) dirs[i] = R_WC * rays.ray_C(static_cast<int>(i));
  std::vector<float> tfar(dirs.size());
  for (auto _ : state) {
    tbb::parallel_for(tbb::blocked_range<int>(0, rays.num_tiles()), [&](const tbb::blocked_range<int>& range) {
      for (int tile = range.begin(); tile != range.end(); ++tile) {
        const auto px = rays.tile_pixels(tile);
        for (std::size_t s = 0; s < px.size(); s += 16) {
          const std::size_t n = std::min<std::size_t>(16, px.size() - s);
          // Gather the directions first, then fill the packet in one branch-free
          // loop: written as one loop with the gather inside, this measured about
          // 30 % slower (likely scalar stores that Embree's vector loads wait
          // for; docs/performance.md).
          alignas(64) float dx[16], dy[16], dz[16];
          for (std::size_t k = 0; k < 16; ++k) {
            const Eigen::Vector3f& d = dirs[px[s + (k < n ? k : 0)]];
            dx[k] = d.x();
            dy[k] = d.y();
            dz[k] = d.z();
          }
          alignas(64) RTCRayHit16 rh;
          alignas(64) int valid[16];
          for (std::size_t k = 0; k < 16; ++k) {
            valid[k] = k < n ? -1 : 0;
            rh.ray.org_x[k] = p.x();
            rh.ray.org_y[k] = p.y();
            rh.ray.org_z[k] = p.z();
            rh.ray.dir_x[k] = dx[k];
            rh.ray.dir_y[k] = dy[k];
            rh.ray.dir_z[k] = dz[k];
            rh.ray.tnear[k] = 0.0f;
            rh.ray.tfar[k] = std::numeric_limits<float>::max();
            rh.ray.time[k] = 0.0f;
            rh.ray.mask[k] = 0xFFFFFFFFu;
            rh.ray.id[k] = 0;
            rh.ray.flags[k] = 0;
            rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
          }
          RTCIntersectContext ctx;
          rtcInitIntersectContext(&ctx);
          ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
          rtcIntersect16(valid, raw.scene, &ctx, &rh);
          for (std::size_t k = 0; k < n; ++k) tfar[px[s + k]] = rh.ray.tfar[k];
        }
      }
    });
    benchmark::DoNotOptimize(tfar.data());
  }
  Report(state, width);
}

void BM_Depth(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, state.range(1));
  const Renderer renderer(*World().scene, Rig(width));
  const Eigen::Isometry3d X = StartPose();
  for (auto _ : state) benchmark::DoNotOptimize(renderer.RenderDepth(X).data);
  Report(state, width);
}

void BM_Render(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, state.range(1));
  const Renderer renderer(*World().scene, Rig(width));
  const Eigen::Isometry3d X = StartPose();
  for (auto _ : state) benchmark::DoNotOptimize(renderer.Render(X).bgr.data);
  Report(state, width);
}

void BM_RenderInto(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, state.range(1));
  const Renderer renderer(*World().scene, Rig(width));
  const Eigen::Isometry3d X = StartPose();
  wallflow::render::RenderedFrame frame;
  for (auto _ : state) {
    renderer.Render(X, frame);
    benchmark::DoNotOptimize(frame.bgr.data);
  }
  Report(state, width);
}

void BM_PrefetchAB(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, state.range(1));
  wallflow::render::RenderOptions on, off;
  on.avx512 = off.avx512 = state.range(2) == 512;
  off.prefetch_texels = false;
  const Renderer with(*World().scene, Rig(width), on), without(*World().scene, Rig(width), off);
  const Eigen::Isometry3d X = StartPose();
  wallflow::render::RenderedFrame frame;
  std::vector<double> ms[2];  // [0] with prefetching, [1] without.
  for (auto _ : state) {
    // Alternate which goes first, so that neither always follows the other.
    const int first = static_cast<int>(ms[0].size() % 2);
    for (const int k : {first, 1 - first}) {
      const auto t0 = std::chrono::steady_clock::now();
      (k == 0 ? with : without).Render(X, frame);
      benchmark::DoNotOptimize(frame.bgr.data);
      ms[k].push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
  }
  for (auto& v : ms) std::sort(v.begin(), v.end());
  state.counters["on_ms"] = ms[0][ms[0].size() / 2];
  state.counters["off_ms"] = ms[1][ms[1].size() / 2];
  state.counters["off_over_on"] = ms[1][ms[1].size() / 2] / ms[0][ms[0].size() / 2];
}

Eigen::Isometry3d NextPose() {
  // 1 m/s forward for 1/30 s, turning at 0.5 rad/s.
  const auto& s = World().world.start;
  const Eigen::Isometry3d X = StartPose();
  return BodyPose(s.p_WB + X.linear() * Eigen::Vector3d(1.0 / 30, 0, 0), s.yaw_rad + 0.5 / 30);
}

void BM_TrueFlowDepth(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, state.range(1));
  const Renderer renderer(*World().scene, Rig(width));
  const Eigen::Isometry3d X1 = StartPose(), X2 = NextPose();
  const cv::Mat d1 = renderer.RenderDepth(X1), d2 = renderer.RenderDepth(X2);
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        wallflow::render::ComputeTrueFlow(renderer.rays(), d1, X1, X2, d2).flow_px_per_frame.data);
  }
  Report(state, width);
}

void BM_TrueFlowRays(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, state.range(1));
  const Renderer renderer(*World().scene, Rig(width));
  const Eigen::Isometry3d X1 = StartPose(), X2 = NextPose();
  const cv::Mat d1 = renderer.RenderDepth(X1);
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        wallflow::render::ComputeTrueFlow(renderer.rays(), d1, X1, X2, *World().scene).flow_px_per_frame.data);
  }
  Report(state, width);
}

void BM_FrameAndFlow(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, state.range(1));
  const Renderer renderer(*World().scene, Rig(width));
  const Eigen::Isometry3d X1 = StartPose(), X2 = NextPose();
  const cv::Mat d1 = renderer.RenderDepth(X1);
  for (auto _ : state) {
    const auto frame = renderer.Render(X2);
    benchmark::DoNotOptimize(
        wallflow::render::ComputeTrueFlow(renderer.rays(), d1, X1, X2, frame.depth_m).flow_px_per_frame.data);
  }
  Report(state, width);
}

void BM_FrameAndFlowInto(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, state.range(1));
  const Renderer renderer(*World().scene, Rig(width));
  const Eigen::Isometry3d X1 = StartPose(), X2 = NextPose();
  const cv::Mat d1 = renderer.RenderDepth(X1);
  wallflow::render::RenderedFrame frame;
  wallflow::vision::PixelFlow flow;
  for (auto _ : state) {
    renderer.Render(X2, frame);
    wallflow::render::ComputeTrueFlow(renderer.rays(), d1, X1, X2, frame.depth_m, flow);
    benchmark::DoNotOptimize(flow.flow_px_per_frame.data);
  }
  Report(state, width);
}

const char* const kAaWorlds[] = {"corner_room", "long_wall", "plane"};

void BM_AntiAliasing(benchmark::State& state) {
  const std::string world_name = kAaWorlds[state.range(0)];
  const bool filter = state.range(1) != 0;
  const std::string method = state.range(2) ? "dis-medium" : "dis-fast";
  const wallflow::worlds::World world = wallflow::worlds::MakeBuiltinWorld(world_name);
  const Scene scene(world.meshes, world.materials);
  wallflow::render::RenderOptions options;
  options.filter_textures = filter;
  const Renderer renderer(scene, Rig(512), options);
  Eigen::Vector3d p = world.start.p_WB;
  if (world_name == "plane") p.z() = 2.0;
  const Eigen::Isometry3d X1 = BodyPose(p, world.start.yaw_rad);
  // 1 m/s forward at 20 frames/s, turning at 0.3 rad/s.
  const Eigen::Isometry3d X2 =
      BodyPose(p + X1.linear() * Eigen::Vector3d(0.05, 0, 0), world.start.yaw_rad + 0.015);
  const Eigen::Isometry3d X_tiny = BodyPose(p + X1.linear() * Eigen::Vector3d(0.001, 0, 0), world.start.yaw_rad);
  double epe = 0, shimmer = 0;
  std::size_t shimmer_n = 0, epe_n = 0;
  for (auto _ : state) {
    const auto f1 = renderer.Render(X1), f2 = renderer.Render(X2), ft = renderer.Render(X_tiny);
    const auto truth = wallflow::render::ComputeTrueFlow(renderer.rays(), f1.depth_m, X1, X2, scene);
    auto estimator = wallflow::vision::MakeFlowEstimator(method);
    const auto est = estimator->Estimate(f1.grey, f2.grey);
    cv::Mat mask;
    cv::bitwise_and(truth.valid, f1.textured, mask);
    // Leave out the rows near the poles, where equirect flow is huge and
    // meaningless for the comparison.
    mask.rowRange(0, 32).setTo(0);
    mask.rowRange(224, 256).setTo(0);
    const auto e = wallflow::vision::ComputeEndpointError(est.flow_px_per_frame, truth.flow_px_per_frame, mask);
    epe = e.mean_px;
    epe_n = e.count;
    const auto tiny = wallflow::render::ComputeTrueFlow(renderer.rays(), f1.depth_m, X1, X_tiny, scene);
    double sum = 0;
    std::size_t n = 0;
    for (int r = 0; r < 256; ++r) {
      for (int c = 0; c < 512; ++c) {
        if (!tiny.valid.at<std::uint8_t>(r, c) || !f1.textured.at<std::uint8_t>(r, c)) continue;
        if (cv::norm(tiny.flow_px_per_frame.at<cv::Vec2f>(r, c)) > 0.05) continue;
        sum += std::abs(int(f1.grey.at<std::uint8_t>(r, c)) - int(ft.grey.at<std::uint8_t>(r, c)));
        ++n;
      }
    }
    shimmer = n ? sum / n : 0;
    shimmer_n = n;
  }
  state.SetLabel(world_name + (filter ? " filtered " : " unfiltered ") + method);
  state.counters["epe_px"] = epe;
  state.counters["epe_pixels"] = static_cast<double>(epe_n);
  state.counters["shimmer_grey"] = shimmer;
  state.counters["shimmer_pixels"] = static_cast<double>(shimmer_n);
}

void Args(benchmark::internal::Benchmark* b) {
  for (int threads : {1, 2}) {
    for (int width : {256, 512, 1024}) b->Args({width, threads});
  }
  b->ArgNames({"width", "threads"})->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
}

BENCHMARK(BM_RawEmbree)->Apply(Args);
BENCHMARK(BM_Depth)->Apply(Args);
BENCHMARK(BM_Render)->Apply(Args);
BENCHMARK(BM_RenderInto)->Apply(Args);
BENCHMARK(BM_TrueFlowDepth)->Apply(Args);
BENCHMARK(BM_TrueFlowRays)->Apply(Args);
BENCHMARK(BM_FrameAndFlow)->Apply(Args);
BENCHMARK(BM_FrameAndFlowInto)->Apply(Args);
BENCHMARK(BM_PrefetchAB)
    ->ArgsProduct({{256, 512, 1024}, {1, 2}, {512, 2}})
    ->ArgNames({"width", "threads", "kernel"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();
BENCHMARK(BM_AntiAliasing)
    ->ArgsProduct({{0, 1, 2}, {0, 1}, {0, 1}})
    ->ArgNames({"world", "filter", "medium"})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

/// --export_obj=DIR (for bench/cycles/): writes DIR/corner_room.obj + .mtl (the
/// world's meshes, texture coordinates in tile units), DIR/tile_<m>.png (each
/// procedural material's baked tile, level 0, 8-bit grey) and DIR/pose.txt
/// (start position x y z in metres, yaw in rad), then exits.
int ExportObj(const std::string& dir) {
  const auto& world = World().world;
  std::ofstream mtl(dir + "/corner_room.mtl");
  for (std::size_t m = 0; m < world.materials.size(); ++m) {
    const auto& mat = world.materials[m];
    mtl << "newmtl m" << m << "\nKd " << mat.albedo_rgb.x() << ' ' << mat.albedo_rgb.y() << ' '
        << mat.albedo_rgb.z() << "\n";
    if (!mat.textureless && mat.procedural.enabled) {
      const wallflow::render::ProceduralTile tile(mat.procedural);
      const int n = wallflow::render::ProceduralTile::kResolution;
      cv::Mat img(n, n, CV_8UC1);
      for (int r = 0; r < n; ++r) {
        for (int c = 0; c < n; ++c) {
          const float v = tile.texture().SampleLevel((c + 0.5f) / n, 1.0f - (r + 0.5f) / n, 0).x();
          img.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(std::clamp(v, 0.0f, 1.0f) * 255.0f + 0.5f);
        }
      }
      const std::string png = "tile_" + std::to_string(m) + ".png";
      cv::imwrite(dir + "/" + png, img);
      mtl << "map_Kd " << png << "\n# period_m " << tile.period_m() << "\n";
    }
  }
  std::ofstream obj(dir + "/corner_room.obj");
  obj << "mtllib corner_room.mtl\n";
  std::size_t base = 1;
  for (const auto& mesh : world.meshes) {
    const auto& mat = world.materials.at(mesh.material);
    const bool proc = !mat.textureless && mat.procedural.enabled;
    const double period = proc ? wallflow::render::ProceduralTile(mat.procedural).period_m() : 1.0;
    obj << "o " << mesh.name << "\nusemtl m" << mesh.material << "\n";
    for (const auto& p : mesh.positions_W) obj << "v " << p.x() << ' ' << p.y() << ' ' << p.z() << "\n";
    const bool uv = mesh.uvs.size() == mesh.positions_W.size();
    if (uv) for (const auto& t : mesh.uvs) obj << "vt " << t.x() / period << ' ' << t.y() / period << "\n";
    for (const auto& t : mesh.triangles) {
      obj << 'f';
      for (int k = 0; k < 3; ++k) {
        obj << ' ' << base + t[k];
        if (uv) obj << '/' << base + t[k];
      }
      obj << "\n";
    }
    base += mesh.positions_W.size();
  }
  std::ofstream pose(dir + "/pose.txt");
  pose << world.start.p_WB.x() << ' ' << world.start.p_WB.y() << ' ' << world.start.p_WB.z() << ' '
       << world.start.yaw_rad << "\n";
  return obj && mtl && pose ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.rfind("--export_obj=", 0) == 0) return ExportObj(arg.substr(13));
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
