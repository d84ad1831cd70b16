// `wallflow worlds`: one generated world (gen:FAMILY:SEED) written as files
// that assimp and the YAML scene loader read back, with a top-view picture.

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

#include "apps/cli/commands.h"
#include "apps/io/outputs.h"
#include "apps/io/plots.h"
#include "render/image_io.h"
#include "render/scene.h"
#include "worlds/gen_export.h"
#include "worlds/gen_worlds.h"

namespace wallflow::apps {
namespace {

struct WorldsArgs {
  std::string config, family, seed, out;
};

/// Ground height seen from above (downward rays on a grid), colour-coded, with
/// the start marked: for the 3D families.
cv::Mat DrawElevation(const render::Scene& scene, const worlds::StartPose& start,
                      const std::string& title) {
  const Eigen::AlignedBox3d b = scene.bounds_W();
  const double step = std::max(0.1, std::max(b.sizes().x(), b.sizes().y()) / 800.0);
  const int w = static_cast<int>(b.sizes().x() / step) + 1,
            h = static_cast<int>(b.sizes().y() / step) + 1;
  cv::Mat z(h, w, CV_64F, cv::Scalar(std::numeric_limits<double>::quiet_NaN()));
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const Eigen::Vector3d o(b.min().x() + c * step, b.max().y() - r * step, b.max().z() + 1.0);
      if (const auto hit = scene.Intersect(o, -Eigen::Vector3d::UnitZ())) {
        const double zz = o.z() - hit->range_m;
        z.at<double>(r, c) = zz;
        lo = std::min(lo, zz);
        hi = std::max(hi, zz);
      }
    }
  }
  cv::Mat grey(h, w, CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const double v = z.at<double>(r, c);
      if (std::isfinite(v))
        grey.at<std::uint8_t>(r, c) =
            static_cast<std::uint8_t>(255.0 * (v - lo) / std::max(1e-9, hi - lo));
    }
  }
  cv::Mat img;
  cv::applyColorMap(grey, img, cv::COLORMAP_VIRIDIS);
  const cv::Point p(static_cast<int>((start.p_WB.x() - b.min().x()) / step),
                    static_cast<int>((b.max().y() - start.p_WB.y()) / step));
  const cv::Point q = p + cv::Point(static_cast<int>(20 * std::cos(start.yaw_rad)),
                                    static_cast<int>(-20 * std::sin(start.yaw_rad)));
  cv::circle(img, p, 6, cv::Scalar(0, 0, 255), 2, cv::LINE_AA);
  cv::line(img, p, q, cv::Scalar(0, 0, 255), 2, cv::LINE_AA);
  cv::Mat framed(img.rows + 40, img.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  img.copyTo(framed(cv::Rect(0, 40, img.cols, img.rows)));
  cv::putText(
      framed,
      fmt::format("{}: height {:.1f} (dark) to {:.1f} m (yellow), start in red", title, lo, hi),
      {8, 26}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return framed;
}

void Run(const WorldsArgs& a) {
  if (a.family.empty())
    throw std::invalid_argument("--family is required (rooms, halls, basins, canyons, hills)");
  if (a.seed.empty()) throw std::invalid_argument("--seed is required");
  const std::uint32_t seed = worlds::ParseGenSeed(a.seed, "--seed");
  worlds::World world;
  try {
    world = worlds::GenerateWorld(a.family, seed);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--family: ") + e.what());
  }
  const std::filesystem::path out_dir =
      a.out.empty() ? loop::DefaultOutDir("worlds") : std::filesystem::path(a.out);
  loop::OutputDir out(out_dir);
  const std::filesystem::path dir = out.Path("world.yaml").parent_path();
  worlds::WriteWorldFiles(world, dir);

  const render::Scene scene(world.meshes, world.materials);
  const double slice_z = world.start.p_WB.z();
  const auto walls = render::SliceAtHeight(scene.meshes(), slice_z);
  std::vector<bool> flat(walls.size(), false);
  std::string csv = "x0,y0,x1,y1,textureless,mesh\n";
  for (std::size_t i = 0; i < walls.size(); ++i) {
    const auto& m = scene.meshes()[static_cast<std::size_t>(walls[i].mesh)];
    flat[i] = scene.material_of(static_cast<unsigned>(walls[i].mesh)).textureless;
    csv += fmt::format("{:.9g},{:.9g},{:.9g},{:.9g},{},{}\n", walls[i].a_W.x(), walls[i].a_W.y(),
                       walls[i].b_W.x(), walls[i].b_W.y(), flat[i] ? 1 : 0, m.name);
  }
  loop::WriteFileAtomic(out.Path("walls.csv"), csv);
  loop::MapPath path;
  path.start_W = path.end_W = world.start.p_WB.head<2>();
  path.start_yaw_rad = path.end_yaw_rad = world.start.yaw_rad;
  path.p_W = {path.start_W};
  path.t_s = {0.0};
  path.clearance_m = {0.0};
  render::WritePng(out.Path("top.png").string(),
                   loop::DrawMap(walls, flat, path,
                                 fmt::format("{}: slice at z = {:.2f} m", world.name, slice_z)));
  if (world.is_3d)
    render::WritePng(out.Path("elevation.png").string(),
                     DrawElevation(scene, world.start, world.name));

  std::map<std::string, int> classes;
  for (const auto& m : world.materials) {
    classes[m.textureless ? std::string("textureless") : m.name.substr(m.name.rfind('/') + 1)] += 1;
  }
  nlohmann::ordered_json j;
  j["world"] = world.name;
  j["is_3d"] = world.is_3d;
  j["start"] = {world.start.p_WB.x(), world.start.p_WB.y(), world.start.p_WB.z(),
                world.start.yaw_rad};
  j["meshes"] = world.meshes.size();
  j["materials"] = world.materials.size();
  j["texture_classes"] = classes;
  j["wall_segments_at_start_height"] = walls.size();
  loop::WriteFileAtomic(out.Path("world.json"), j.dump(2) + "\n");
  out.Commit();
  std::printf("%s: %s, %zu meshes, %zu materials (world.yaml, world.obj, top.png)\n",
              out_dir.string().c_str(), world.name.c_str(), world.meshes.size(),
              world.materials.size());
}

}  // namespace

void AddWorldsCommand(CLI::App& app) {
  auto a = std::make_shared<WorldsArgs>();
  CLI::App* sub = AddCommand(app, "worlds", R"(
Write one generated world (the one --world gen:FAMILY:SEED flies) as files:
world.yaml (a scene `--world DIR/world.yaml` loads: start pose, is_3d), world.obj +
world.mtl + textures/*.png, textureless.obj for the textureless sections, walls.csv
(the horizontal slice at the start height), top.png (that slice with the start),
elevation.png (3D families) and world.json (counts, texture classes).
Families: rooms, halls (2D); basins, canyons, hills (3D). docs/worlds.md.
Example: wallflow worlds --family rooms --seed 7 --out runs/rooms7
)", &a->config);
  sub->add_option("--family", a->family, "rooms, halls, basins, canyons or hills");
  sub->add_option("--seed", a->seed, "Integer in [0, 2^32); 1-200 development, 1001-1100 test");
  sub->add_option("--out", a->out, "Output folder (default: a fresh folder under runs/)");
  sub->callback([a] { Run(*a); });
}

}  // namespace wallflow::apps
