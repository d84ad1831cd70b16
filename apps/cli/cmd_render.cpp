// `wallflow render`: images, depth and true optic flow of a world through a
// camera model, for one pose (and a second pose or a velocity) or for every
// row of a trajectory.csv: panoramic optic-flow dataset generation.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/cli/commands.h"
#include "apps/io/outputs.h"
#include "apps/io/parse.h"
#include "apps/io/progress.h"
#include "render/body_motion.h"
#include "render/image_io.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "render/true_flow.h"
#include "vision/camera_model.h"
#include "worlds/world.h"

namespace wallflow::apps {
namespace {

struct RenderArgs {
  std::string config, world = "corner_room", camera = "equirect:512x256", camera_rotation, pose,
                      pose2, velocity, angular_velocity, dt = "0.1", out, trajectory, max_triangles;
  bool allow_missing_textures = false;
  bool grey = false;
  bool no_antialias = false;
};

struct PoseRow {
  double t_s = 0.0;
  Eigen::Isometry3d X_WB;
};

Eigen::Isometry3d ParsePose(const std::string& text, const char* option) {
  const auto p = loop::ParseList(text, option, 4, 6, 3);
  return render::BodyPose({p[0], p[1], p[2]}, p[3], p.size() > 4 ? p[4] : 0.0,
                          p.size() > 5 ? p[5] : 0.0);
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
    out.push_back(cell);
  }
  return out;
}

/// Rows of a trajectory.csv (header with at least t, x, y, z, yaw; optional
/// pitch, roll; SI units).
std::vector<PoseRow> ReadTrajectory(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open trajectory file");
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(path + ":1: empty trajectory file");
  const auto header = SplitCsv(line);
  auto column = [&](const std::string& name, bool required) {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return static_cast<int>(i);
    }
    if (required) throw std::runtime_error(path + ":1: header has no column '" + name + "'");
    return -1;
  };
  const int ct = column("t", true), cx = column("x", true), cy = column("y", true),
            cz = column("z", true), cyaw = column("yaw", true), cpitch = column("pitch", false),
            croll = column("roll", false);
  std::vector<PoseRow> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const auto cells = SplitCsv(line);
    const std::string where = path + ":" + std::to_string(line_no);
    auto value = [&](int c) {
      if (c < 0) return 0.0;
      if (static_cast<std::size_t>(c) >= cells.size()) {
        throw std::runtime_error(where + ": missing column '" + header[c] + "'");
      }
      try {
        return loop::ParseFinite(cells[c], header[c]);
      } catch (const std::invalid_argument& e) {
        throw std::runtime_error(where + ": " + e.what());
      }
    };
    PoseRow row;
    row.t_s = value(ct);
    row.X_WB = render::BodyPose({value(cx), value(cy), value(cz)}, value(cyaw), value(cpitch), value(croll));
    rows.push_back(row);
  }
  if (rows.empty()) throw std::runtime_error(path + ": trajectory has no rows");
  return rows;
}

std::string Numbered(const std::string& stem, std::size_t k, const std::string& ext) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "_%06zu", k);
  return stem + buf + ext;
}

void Run(const RenderArgs& a) {
  // Validate everything cheap before touching the world or the output folder.
  vision::CameraRig rig{vision::CameraModel::Parse(a.camera)};
  if (!a.camera_rotation.empty()) {
    const auto r = loop::ParseList(a.camera_rotation, "--camera-rotation", 3, 3, 0);
    rig.R_BC = render::BodyPose(Eigen::Vector3d::Zero(), r[0], r[1], r[2]).linear();
  }
  std::vector<PoseRow> poses;
  std::optional<Eigen::Isometry3d> X_WB2;
  if (!a.trajectory.empty()) {
    if (!a.pose.empty() || !a.pose2.empty() || !a.velocity.empty()) {
      throw std::invalid_argument("--trajectory replaces --pose, --pose2 and --velocity");
    }
    poses = ReadTrajectory(a.trajectory);
  } else {
    if (a.pose.empty()) throw std::invalid_argument("--pose X,Y,Z,YAW[,PITCH,ROLL] or --trajectory FILE is required");
    poses.push_back({0.0, ParsePose(a.pose, "--pose")});
    if (!a.pose2.empty() && !a.velocity.empty()) {
      throw std::invalid_argument("give either --pose2 or --velocity, not both");
    }
    if (!a.pose2.empty()) X_WB2 = ParsePose(a.pose2, "--pose2");
    if (!a.velocity.empty()) {
      const auto v = loop::ParseList(a.velocity, "--velocity", 1, 3);
      const Eigen::Vector3d v_WB_B(v[0], v.size() > 1 ? v[1] : 0.0, v.size() > 2 ? v[2] : 0.0);
      Eigen::Vector3d w_WB_B = Eigen::Vector3d::Zero();
      if (!a.angular_velocity.empty()) {
        const auto w = loop::ParseList(a.angular_velocity, "--angular-velocity", 3, 3);
        w_WB_B = {w[0], w[1], w[2]};
      }
      const double dt = loop::ParseDurationS(a.dt, "--dt");
      X_WB2 = render::PoseAfterMotion(poses.front().X_WB, v_WB_B, w_WB_B, dt);
    } else if (!a.angular_velocity.empty()) {
      throw std::invalid_argument("--angular-velocity needs --velocity");
    }
  }

  worlds::LoadOptions load;
  load.allow_missing_textures = a.allow_missing_textures;
  if (!a.max_triangles.empty()) {
    load.max_triangles = loop::ParseCount(a.max_triangles, "--max-triangles", false);
  }
  loop::InstallSigintHandler();
  load.interrupted = [] { return loop::SigintRequested(); };
  worlds::World world = worlds::LoadWorld(a.world, load);
  loop::RestoreDefaultSignals();  // Rendering does not poll the flag: Ctrl-C stops it.
  const render::Scene scene(std::move(world.meshes), std::move(world.materials));
  render::RenderOptions options;
  options.filter_textures = !a.no_antialias;
  const render::Renderer renderer(scene, rig, options);

  const std::filesystem::path out_dir =
      a.out.empty() ? loop::DefaultOutDir("render") : std::filesystem::path(a.out);
  loop::OutputDir out(out_dir);
  const bool sequence = !a.trajectory.empty();
  auto name = [&](const std::string& stem, std::size_t k, const std::string& ext) {
    return out.Path(sequence ? Numbered(stem, k, ext) : stem + ext).string();
  };
  std::size_t flows = 0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const render::RenderedFrame f = renderer.Render(poses[k].X_WB);
    render::WritePng(name("image", k, ".png"), a.grey ? f.grey : f.bgr);
    render::WriteDepthExr(name("depth", k, ".exr"), f.depth_m);
    render::WritePng(name("textured", k, ".png"), f.textured);
    std::optional<Eigen::Isometry3d> next = X_WB2;
    if (sequence && k + 1 < poses.size()) next = poses[k + 1].X_WB;
    if (next) {
      const vision::PixelFlow flow =
          render::ComputeTrueFlow(renderer.rays(), f.depth_m, poses[k].X_WB, *next, scene);
      render::WriteFlo(name("flow", k, ".flo"), flow.flow_px_per_frame, flow.valid);
      render::WritePng(name("valid", k, ".png"), flow.valid);
      ++flows;
    }
  }
  out.Commit();
  std::printf("%s: %zu frame(s) %dx%d (%s), %zu flow field(s)\n", out_dir.string().c_str(),
              poses.size(), rig.model.width(), rig.model.height(), a.camera.c_str(), flows);
}

}  // namespace

void AddRenderCommand(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  CLI::App* sub = AddCommand(app, "render", R"(
Render a world through a camera model: image.png (8-bit colour, or grey with --grey),
depth.exr (range along each ray, m; +inf where nothing is hit), textured.png (255 where
the surface has texture), and with --pose2 or --velocity the true forward optic flow
flow.flo (pixels, Middlebury; unknown = 1e10) and valid.png (hit, in view in both
frames, not occluded). With --trajectory FILE (a trajectory.csv from sim) every row is
rendered into numbered files, flow_K from row K to row K+1.
Cameras: equirect:WxH, cylinder:WxH:VFOV, fisheye:WxH:FOV:equidistant|equisolid|
stereographic|orthographic, kb:CALIB.yaml (OpenCV fisheye), pinhole:WxH:HFOV (degrees).
Example: wallflow render --world corner_room --camera equirect:512x256 \
           --pose 6,1,1,180deg --velocity 1 --dt 0.05 --out runs/r1
)", &a->config);
  sub->add_option("--world", a->world, "Built-in world name or a mesh/YAML scene file")
      ->capture_default_str();
  sub->add_option("--camera", a->camera, "Camera spec (see above)")->capture_default_str();
  sub->add_option("--camera-rotation", a->camera_rotation,
                  "YAW,PITCH,ROLL of the camera in the body (R_BC, same convention as --pose)");
  sub->add_option("--pose", a->pose,
                  "X,Y,Z,YAW[,PITCH,ROLL] (m, rad or deg suffix); R_WB = Rz(yaw) Ry(-pitch) Rx(roll)");
  sub->add_option("--pose2", a->pose2, "Second pose for the true flow, as --pose");
  sub->add_option("--velocity", a->velocity, "VX[,VY,VZ] body velocity (m/s) for the second pose");
  sub->add_option("--angular-velocity", a->angular_velocity, "WX,WY,WZ body rates (rad/s), with --velocity");
  sub->add_option("--dt", a->dt, "Time between the two frames with --velocity (s)")->capture_default_str();
  sub->add_option("--trajectory", a->trajectory, "trajectory.csv (t,x,y,z,yaw[,pitch,roll]) to render row by row");
  sub->add_option("--out", a->out, "Output folder (default: a fresh folder under runs/)");
  sub->add_option("--max-triangles", a->max_triangles,
                  "Most triangles the world may have (default 4,000,000, kMaxWorldTriangles; up to 1e9 "
                  "where the memory allows: about 150 bytes a triangle)");
  sub->add_flag("--allow-missing-textures", a->allow_missing_textures,
                "Render materials whose texture file is missing flat (with a warning)");
  sub->add_flag("--grey", a->grey, "Write image.png as 8-bit grey instead of colour");
  sub->add_flag("--no-antialias", a->no_antialias,
                "Sample textures unfiltered (aliased; for measuring what filtering buys)");
  sub->callback([a] { Run(*a); });
}

}  // namespace wallflow::apps
