// The single-plane accuracy check of docs/generalization.md: one textured wall 1 m to
// the left of the vehicle, which flies along it at the loop's speed while yawing, seen by
// the rendered 2D sensor and by the ideal one at the same poses. For every texture class
// of the generated worlds (worlds/gen_textures.h) and a range of seeds it prints, per
// flight, the fraction of the bearings that see the plane whose sample is valid, and the
// circle flow's RMS error over the ideal sensor's mean |flow| (bearings valid in both).
//
//   single_plane_flow [--flow METHOD] [--camera SPEC] [--seeds A..B] [--yaw-rate W]
//                     [--distance D] [--speed V] [--rate HZ] [--dump DIR]
//                     [--dis-finest-scale L] [--dis-patch P] [--dis-stride S] [--dis-refinement N]
//                     [--dis-mean-norm 0|1] [--row-margin PX] [--max-flow-sd PX] [--max-flow-sd-rel R]
//                     [--min-local-snr X] [--image-noise GREY]
//
// Writes a TSV table on stdout, one row per (class, seed), then one summary row per
// class (medians). The bracketed sensor options change the rendered sensor's defaults
// (apps/sim/rendered_sensor.h; -1 keeps a DIS preset's value). --dump DIR also writes, per flight, the two grey frames (PNG) and the
// estimated and the renderer's true pixel flow (raw float32 du,dv per pixel, row-major,
// with a validity byte image as PNG) for offline analysis. Exit 2 on a bad argument.

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "apps/run/sense_run.h"
#include "apps/sim/rendered_sensor.h"
#include "render/ideal_sensor.h"
#include "render/scene.h"
#include "render/true_flow.h"
#include "worlds/gen_common.h"
#include "worlds/gen_textures.h"
#include "worlds/primitives.h"

namespace {

using namespace wallflow;

struct Options {
  std::string flow = "dis-fast";
  std::string camera = "cylinder:360x48:60";
  std::uint32_t seed_first = 1, seed_last = 10;
  double yaw_rate_rad_per_s = 0.3, distance_m = 1.0, speed_m_per_s = 0.5, rate_hz = 20.0;
  std::string dump_dir;  ///< Empty: no dump.
  loop::RenderedSensorParams sensor;  ///< camera and flow_method are set from the fields above.
};

struct Row {
  double valid_fraction = 0;  ///< Of the bearings that see the plane.
  double rms_fraction = 0;    ///< RMS(measured - ideal) / mean |ideal|, bearings valid in both.
  std::size_t seen = 0;       ///< Bearings whose ray meets the plane.
  double flow_ms = 0;         ///< Wall time of the flow stage (estimate + validity).
};

Options Parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) throw std::invalid_argument("option " + a + " needs a value");
    const std::string v = argv[++i];
    if (a == "--flow") o.flow = v;
    else if (a == "--camera") o.camera = v;
    else if (a == "--yaw-rate") o.yaw_rate_rad_per_s = std::stod(v);
    else if (a == "--distance") o.distance_m = std::stod(v);
    else if (a == "--speed") o.speed_m_per_s = std::stod(v);
    else if (a == "--rate") o.rate_hz = std::stod(v);
    else if (a == "--dump") o.dump_dir = v;
    else if (a == "--dis-finest-scale") o.sensor.dis.finest_scale = std::stoi(v);
    else if (a == "--dis-stride") o.sensor.dis.patch_stride = std::stoi(v);
    else if (a == "--dis-patch") o.sensor.dis.patch_size = std::stoi(v);
    else if (a == "--dis-refinement") o.sensor.dis.variational_refinement_iter = std::stoi(v);
    else if (a == "--dis-mean-norm") o.sensor.dis.mean_normalization = std::stoi(v);
    else if (a == "--row-margin") o.sensor.flow_row_margin_px = std::stoi(v);
    else if (a == "--max-flow-sd") o.sensor.camera_flow.validity.max_flow_sd_px = std::stod(v);
    else if (a == "--max-flow-sd-rel") o.sensor.camera_flow.validity.max_flow_sd_rel = std::stod(v);
    else if (a == "--min-local-snr") o.sensor.camera_flow.validity.min_local_snr = std::stod(v);
    else if (a == "--image-noise") o.sensor.image_noise_grey_levels = std::stod(v);
    else if (a == "--seeds") {
      const auto dots = v.find("..");
      if (dots == std::string::npos) throw std::invalid_argument("--seeds: expected A..B, got " + v);
      o.seed_first = static_cast<std::uint32_t>(std::stoul(v.substr(0, dots)));
      o.seed_last = static_cast<std::uint32_t>(std::stoul(v.substr(dots + 2)));
    } else {
      throw std::invalid_argument("unknown option " + a);
    }
  }
  if (!(o.distance_m > 0 && o.speed_m_per_s > 0 && o.rate_hz > 0) || o.seed_last < o.seed_first) {
    throw std::invalid_argument("distance, speed and rate must be > 0 and A <= B in --seeds");
  }
  return o;
}

/// One wall along x at y = distance (the vehicle's left), 40 m long, 3 m tall.
worlds::World PlaneWorld(worlds::TextureClass cls, std::uint32_t seed, double distance_m) {
  worlds::World w;
  w.name = std::string("plane-") + worlds::TextureClassName(cls) + "-" + std::to_string(seed);
  worlds::GenRng rng(seed);
  const worlds::GenSurface surface = worlds::MakeSurface(w.name, cls, rng);
  const int material = worlds::gen::AddSurfaceMaterial(w, surface);
  worlds::AddWall(w.meshes, w.name, {20.0, distance_m}, {-20.0, distance_m}, 0.0, 3.0, material,
                  {}, -1);
  for (auto& m : w.meshes) worlds::MapUvs(m, surface);
  return w;
}

void WriteFloat2(const cv::Mat& flow, const std::string& path) {
  std::ofstream f(path, std::ios::binary);
  for (int r = 0; r < flow.rows; ++r) {
    f.write(reinterpret_cast<const char*>(flow.ptr<cv::Vec2f>(r)),
            static_cast<std::streamsize>(flow.cols * sizeof(cv::Vec2f)));
  }
  if (!f) throw std::runtime_error("cannot write " + path);
}

/// The flight's frames and pixel flows under dir/NAME.* (see the file comment).
void Dump(const worlds::World& world, const render::Scene& scene,
          loop::RenderedSensor2D& rendered, const loop::RenderedMeasurement& m,
          const Eigen::Isometry3d& X_WB0, const Eigen::Isometry3d& X_WB1, const std::string& dir) {
  const std::string stem = dir + "/" + world.name;
  cv::imwrite(stem + ".grey0.png", m.frame0.grey);
  cv::imwrite(stem + ".grey1.png", m.frame1.grey);
  WriteFloat2(m.pixel_flow.flow_px_per_frame, stem + ".est.f32");
  cv::imwrite(stem + ".est_valid.png", m.pixel_flow.valid);
  const vision::PixelFlow truth =
      render::ComputeTrueFlow(rendered.renderer().rays(), m.frame0.depth_m, X_WB0, X_WB1, scene);
  WriteFloat2(truth.flow_px_per_frame, stem + ".true.f32");
  cv::imwrite(stem + ".true_valid.png", truth.valid);
}

Row Measure(const worlds::World& world, const Options& o) {
  const render::Scene scene(world.meshes, world.materials);
  loop::RenderedSensorParams p = o.sensor;
  p.camera = o.camera;
  p.flow_method = o.flow;
  loop::RenderedSensor2D rendered(scene, p);
  const render::IdealSensor2D ideal(scene, {});
  const double dt = 1.0 / o.rate_hz;
  const Eigen::Vector3d v_WB_B(o.speed_m_per_s, 0, 0), w_WB_B(0, 0, o.yaw_rate_rad_per_s);
  // The pair of frames is centred on the pose where the vehicle is parallel to the wall.
  Eigen::Isometry3d X_WB0 = Eigen::Isometry3d::Identity();
  X_WB0.linear() = Eigen::AngleAxisd(-0.5 * o.yaw_rate_rad_per_s * dt, Eigen::Vector3d::UnitZ())
                       .toRotationMatrix();
  X_WB0.translation() = Eigen::Vector3d(-0.5 * o.speed_m_per_s * dt, 0, 1.0);
  const Eigen::Isometry3d X_WB1 = loop::RenderedSensor2D::MovedPose(X_WB0, v_WB_B, w_WB_B, dt);
  const loop::RenderedMeasurement m = rendered.Measure(X_WB0, X_WB1, w_WB_B, dt);
  if (!o.dump_dir.empty()) Dump(world, scene, rendered, m, X_WB0, X_WB1, o.dump_dir);
  std::mt19937_64 rng(1);
  const render::IdealMeasurement truth =
      ideal.Measure(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1.0), v_WB_B, rng);
  Row r;
  std::size_t valid = 0;
  for (std::size_t i = 0; i < truth.ranges_m.size(); ++i) {
    if (!std::isfinite(truth.ranges_m[i])) continue;
    ++r.seen;
    if (m.flow.valid[i]) ++valid;
  }
  r.valid_fraction = r.seen ? double(valid) / double(r.seen) : 0.0;
  r.flow_ms = m.flow_ms;
  r.rms_fraction = loop::RmsFractionVsIdeal(m.flow, truth.flow);
  return r;
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  try {
    o = Parse(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "single_plane_flow: %s\n", e.what());
    return 2;
  }
  const worlds::TextureClass classes[] = {worlds::TextureClass::kFine, worlds::TextureClass::kCoarse,
                                          worlds::TextureClass::kStripes,
                                          worlds::TextureClass::kLowContrast,
                                          worlds::TextureClass::kPhoto};
  std::printf("class\tseed\tseen\tvalid_fraction\trms_fraction\n");
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> by_class;
  std::vector<double> flow_ms;
  for (const auto cls : classes) {
    for (std::uint32_t seed = o.seed_first; seed <= o.seed_last; ++seed) {
      const Row r = Measure(PlaneWorld(cls, seed, o.distance_m), o);
      const char* name = worlds::TextureClassName(cls);
      std::printf("%s\t%u\t%zu\t%.3f\t%.4f\n", name, seed, r.seen, r.valid_fraction, r.rms_fraction);
      by_class[name].first.push_back(r.valid_fraction);
      flow_ms.push_back(r.flow_ms);
      if (std::isfinite(r.rms_fraction)) by_class[name].second.push_back(r.rms_fraction);
    }
  }
  std::printf("# medians over seeds %u..%u, flow %s, camera %s\n", o.seed_first, o.seed_last,
              o.flow.c_str(), o.camera.c_str());
  std::printf("# flow stage %.3f ms (median wall time of one estimate, first of each flight)\n",
              Median(flow_ms));
  for (const auto& [name, v] : by_class) {
    std::printf("# %s\tvalid %.3f\trms %.4f\n", name.c_str(), Median(v.first), Median(v.second));
  }
  return 0;
}
