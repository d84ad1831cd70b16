// Vision stage speed per control step: dense flow (with seam padding and the
// texture mask) + derotation + resampling onto the circle, on frames rendered
// once in the corner_room world (1 m/s forward, 0.5 rad/s yaw, 20 Hz), for
//   cameras  cylinder:360x48:60, equirect:256x128, equirect:512x256
//   threads  1 and 2 (OpenCV threads of the estimator; TBB backend)
//   methods  dis-ultrafast, dis-fast, dis-medium, farneback, sparsetodense, pcaflow
// Step = CameraFlow::Estimate + CircleResampler::Resample (derotation is done
// in ray space inside the resampler). Also: Resample alone, dense Derotator
// alone, and the texture mask alone. Time is wall clock, CPU the main
// thread's CPU time (for 2 threads the worker's time is not in it).
#include <benchmark/benchmark.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "apps/sim/rendered_sensor.h"
#include "render/renderer.h"
#include "vision/derotation.h"
#include "vision/flow_estimator.h"
#include "vision/panorama.h"
#include "vision/resampling.h"
#include "vision/validity.h"
#include "worlds/world.h"

namespace {

using namespace wallflow;

struct Frames {
  cv::Mat grey0, grey1;
};

const Frames& RenderedFrames(const std::string& camera) {
  static std::map<std::string, Frames> cache;
  auto it = cache.find(camera);
  if (it != cache.end()) return it->second;
  static worlds::World world = worlds::MakeBuiltinWorld("corner_room");
  static render::Scene scene(world.meshes, world.materials);
  const vision::CameraRig rig{vision::CameraModel::Parse(camera)};
  const render::Renderer renderer(scene, rig);
  const Eigen::Isometry3d X0 = render::BodyPose(world.start.p_WB, world.start.yaw_rad);
  const Eigen::Isometry3d X1 = loop::RenderedSensor2D::MovedPose(
      X0, Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, 0.5), 0.05);
  Frames f{renderer.Render(X0).grey, renderer.Render(X1).grey};
  return cache.emplace(camera, f).first->second;
}

void Step(benchmark::State& state, std::string camera, std::string method, int threads) {
  const Frames& f = RenderedFrames(camera);
  const vision::CameraRig rig{vision::CameraModel::Parse(camera)};
  vision::CameraFlow flow(rig.model, vision::MakeFlowEstimator(method, {threads}));
  const vision::CircleResampler resampler(rig, {80, 0.0, 1, 1, 0.75, 0.5});
  const Eigen::Vector3d w(0, 0, 0.5);
  for (auto _ : state) {
    const vision::PixelFlow p = flow.Estimate(f.grey0, f.grey1);
    const control::CircleFlow c = resampler.Resample(p, 0.05, w);
    benchmark::DoNotOptimize(c.flow_rad_per_s.data());
  }
}

void ResampleOnly(benchmark::State& state, std::string camera) {
  const Frames& f = RenderedFrames(camera);
  const vision::CameraRig rig{vision::CameraModel::Parse(camera)};
  vision::CameraFlow flow(rig.model, vision::MakeFlowEstimator("dis-ultrafast"));
  const vision::PixelFlow p = flow.Estimate(f.grey0, f.grey1);
  const vision::CircleResampler resampler(rig, {80, 0.0, 1, 1, 0.75, 0.5});
  for (auto _ : state) {
    const control::CircleFlow c = resampler.Resample(p, 0.05, Eigen::Vector3d(0, 0, 0.5));
    benchmark::DoNotOptimize(c.flow_rad_per_s.data());
  }
}

void DenseDerotation(benchmark::State& state, std::string camera) {
  const vision::Derotator d(vision::CameraRig{vision::CameraModel::Parse(camera)});
  for (auto _ : state) {
    cv::Mat rot = d.RotationalFlow(Eigen::Vector3d(0.1, 0.2, 0.5), 0.05);
    benchmark::DoNotOptimize(rot.data);
  }
}

void TextureOnly(benchmark::State& state, std::string camera) {
  const Frames& f = RenderedFrames(camera);
  for (auto _ : state) {
    cv::Mat m = vision::TextureMask(f.grey0, {});
    benchmark::DoNotOptimize(m.data);
  }
}

const int kRegistered = [] {
  const std::vector<std::string> cameras = {"cylinder:360x48:60", "equirect:256x128", "equirect:512x256"};
  const std::vector<std::string> methods = {"dis-ultrafast", "dis-fast", "dis-medium",
                                            "farneback", "sparsetodense", "pcaflow"};
  for (const auto& cam : cameras) {
    for (const auto& m : methods) {
      // PCAFlow needs 64 rows (OpenCV 4.6 corrupts its heap at 48).
      if (m == "pcaflow" && cam.rfind("cylinder", 0) == 0) continue;
      for (int t : {1, 2}) {
        benchmark::RegisterBenchmark(("Step/" + cam + "/" + m + "/threads:" + std::to_string(t)).c_str(),
                                     Step, cam, m, t)
            ->Unit(benchmark::kMillisecond)
            ->MinTime(0.2);
      }
    }
    benchmark::RegisterBenchmark(("ResampleOnly/" + cam).c_str(), ResampleOnly, cam)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("DenseDerotation/" + cam).c_str(), DenseDerotation, cam)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("TextureMask/" + cam).c_str(), TextureOnly, cam)
        ->Unit(benchmark::kMicrosecond);
  }
  return 0;
}();

}  // namespace

BENCHMARK_MAIN();
