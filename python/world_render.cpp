// load_world, World, Renderer and estimate_flow: the worlds/, render/ and
// vision/ libraries as `wallflow render` and `wallflow flow` use them.
#include <pybind11/stl.h>

#include <fmt/format.h>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>

#include "apps/io/parse.h"
#include "python/arrays.h"
#include "python/bindings.h"
#include "render/body_motion.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "render/true_flow.h"
#include "vision/camera_model.h"
#include "vision/flow_estimator.h"
#include "vision/panorama.h"
#include "worlds/world.h"

namespace wallflow::python {

std::vector<double> NumberList(const py::handle& value, const std::string& what, std::size_t min_n,
                               std::size_t max_n, std::size_t angles_from, bool allow_scalar) {
  if (py::isinstance<py::str>(value)) {
    return loop::ParseList(value.cast<std::string>(), what, min_n, max_n, angles_from);
  }
  std::vector<double> v;
  if (allow_scalar && (py::isinstance<py::float_>(value) || py::isinstance<py::int_>(value))) {
    v.push_back(value.cast<double>());
  } else {
    try {
      v = value.cast<std::vector<double>>();
    } catch (const py::cast_error&) {
      throw std::invalid_argument(fmt::format("{}: expected a sequence of numbers, got {}", what,
                                              py::repr(value).cast<std::string>()));
    }
  }
  if (v.size() < min_n || v.size() > max_n) {
    throw std::invalid_argument(fmt::format("{}: expected {} to {} numbers, got {}", what, min_n,
                                            max_n, v.size()));
  }
  for (double x : v) {
    if (!std::isfinite(x)) throw std::invalid_argument(fmt::format("{}: not finite: {}", what, x));
  }
  return v;
}

namespace {

/// (x, y, z, yaw[, pitch, roll]) in m and rad, or the command line's text.
Eigen::Isometry3d PoseArg(const py::handle& pose, const char* what) {
  const auto p = NumberList(pose, what, 4, 6, 3);
  return render::BodyPose({p[0], p[1], p[2]}, p[3], p.size() > 4 ? p[4] : 0.0,
                          p.size() > 5 ? p[5] : 0.0);
}

/// A loaded world, shared by the renderers made from it.
struct PyWorld {
  std::shared_ptr<const worlds::World> world;
};

/// A scene and a renderer of it through one camera rig (`wallflow render`).
class PyRenderer {
 public:
  PyRenderer(const PyWorld& w, const std::string& camera, const py::object& camera_rotation,
             bool antialias)
      : rig_{vision::CameraModel::Parse(camera)} {
    if (!camera_rotation.is_none()) {
      const auto r = NumberList(camera_rotation, "camera_rotation", 3, 3, 0);
      rig_.R_BC = render::BodyPose(Eigen::Vector3d::Zero(), r[0], r[1], r[2]).linear();
    }
    scene_ = std::make_unique<render::Scene>(w.world->meshes, w.world->materials);
    render::RenderOptions options;
    options.filter_textures = antialias;
    renderer_ = std::make_unique<render::Renderer>(*scene_, rig_, options);
  }

  py::dict Render(const py::object& pose, const py::object& velocity,
                  const py::object& angular_velocity, double dt_s, const py::object& pose2,
                  bool grey) const {
    const Eigen::Isometry3d X_WB = PoseArg(pose, "pose");
    std::optional<Eigen::Isometry3d> X_WB2;
    if (!pose2.is_none() && !velocity.is_none()) {
      throw std::invalid_argument("give either pose2 or velocity, not both");
    }
    if (!pose2.is_none()) X_WB2 = PoseArg(pose2, "pose2");
    if (!velocity.is_none()) {
      if (!(dt_s > 0) || !std::isfinite(dt_s)) {
        throw std::invalid_argument(fmt::format("dt: must be > 0 s, got {}", dt_s));
      }
      const auto v = NumberList(velocity, "velocity", 1, 3, 3, true);
      Eigen::Vector3d w_WB_B = Eigen::Vector3d::Zero();
      if (!angular_velocity.is_none()) {
        const auto w = NumberList(angular_velocity, "angular_velocity", 3, 3, 3);
        w_WB_B = {w[0], w[1], w[2]};
      }
      X_WB2 = render::PoseAfterMotion(
          X_WB, {v[0], v.size() > 1 ? v[1] : 0.0, v.size() > 2 ? v[2] : 0.0}, w_WB_B, dt_s);
    } else if (!angular_velocity.is_none()) {
      throw std::invalid_argument("angular_velocity needs velocity");
    }
    render::RenderedFrame f;
    std::optional<vision::PixelFlow> flow;
    {
      py::gil_scoped_release release;
      f = renderer_->Render(X_WB);
      if (X_WB2) flow = render::ComputeTrueFlow(renderer_->rays(), f.depth_m, X_WB, *X_WB2, *scene_);
    }
    py::dict out;
    out["image"] = ImageToNumpy(grey ? f.grey : f.bgr);
    out["depth"] = FloatToNumpy(f.depth_m);
    out["textured"] = MaskToNumpy(f.textured);
    if (flow) {
      out["flow"] = FloatToNumpy(flow->flow_px_per_frame);
      out["valid"] = MaskToNumpy(flow->valid);
    }
    return out;
  }

  const vision::CameraRig& rig() const { return rig_; }

 private:
  vision::CameraRig rig_;
  std::unique_ptr<render::Scene> scene_;
  std::unique_ptr<render::Renderer> renderer_;
};

py::array EstimateFlow(const py::array& frame0, const py::array& frame1, const std::string& method,
                       const py::object& camera, int threads) {
  if (threads < 1 || threads > 256) {
    throw std::invalid_argument(fmt::format("threads: must be an integer in 1..256 (got {})", threads));
  }
  auto estimator = vision::MakeFlowEstimator(method, {threads});
  const cv::Mat g0 = GreyFromNumpy(frame0, "frame0");
  const cv::Mat g1 = GreyFromNumpy(frame1, "frame1");
  if (g0.size() != g1.size()) {
    throw std::invalid_argument(fmt::format("frame0 is {}x{} but frame1 is {}x{}", g0.cols, g0.rows,
                                            g1.cols, g1.rows));
  }
  std::unique_ptr<vision::CameraFlow> camera_flow;
  if (!camera.is_none()) {
    const auto spec = camera.cast<std::string>();
    const auto cam = vision::CameraModel::Parse(spec);
    if (cam.width() != g0.cols || cam.height() != g0.rows) {
      throw std::invalid_argument(fmt::format("camera: '{}' is {}x{} but the frames are {}x{}", spec,
                                              cam.width(), cam.height(), g0.cols, g0.rows));
    }
    camera_flow = std::make_unique<vision::CameraFlow>(cam, std::move(estimator));
  } else if (g0.cols < estimator->min_side_px() || g0.rows < estimator->min_side_px()) {
    throw std::invalid_argument(fmt::format("frames: {}x{}, too small for {} (each side >= {} px)",
                                            g0.cols, g0.rows, method, estimator->min_side_px()));
  }
  vision::PixelFlow flow;
  {
    py::gil_scoped_release release;
    flow = camera_flow ? camera_flow->Estimate(g0, g1) : estimator->Estimate(g0, g1);
    if (camera_flow) {  // Unmeasured pixels (seam pad, textureless, outside the image circle).
      const cv::Vec2f nan(std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::quiet_NaN());
      flow.flow_px_per_frame.setTo(nan, flow.valid == 0);
    }
  }
  return FloatToNumpy(flow.flow_px_per_frame);
}

}  // namespace

void AddWorldAndRender(py::module_& m) {
  py::class_<PyWorld>(m, "World", "A world: meshes, materials and a suggested start (load_world).")
      .def_property_readonly("name", [](const PyWorld& w) { return w.world->name; })
      .def_property_readonly("is_3d", [](const PyWorld& w) { return w.world->is_3d; },
                             "Meant for the 3D controller (terrain, canyon, plane).")
      .def_property_readonly(
          "start",
          [](const PyWorld& w) {
            const auto& s = w.world->start;
            return py::make_tuple(s.p_WB.x(), s.p_WB.y(), s.p_WB.z(), s.yaw_rad);
          },
          "The suggested start (x, y, z, yaw) in m and rad.")
      .def_property_readonly("mesh_count", [](const PyWorld& w) { return w.world->meshes.size(); })
      .def("__repr__", [](const PyWorld& w) {
        return fmt::format("<wallflow.World '{}': {} meshes>", w.world->name, w.world->meshes.size());
      });

  m.def(
      "load_world",
      [](const std::string& name_or_path, bool allow_missing_textures, std::size_t max_triangles) {
        worlds::LoadOptions o;
        o.allow_missing_textures = allow_missing_textures;
        o.max_triangles = max_triangles;
        std::shared_ptr<worlds::World> w;
        {
          py::gil_scoped_release release;
          w = std::make_shared<worlds::World>(worlds::LoadWorld(name_or_path, o));
        }
        return PyWorld{std::move(w)};
      },
      py::arg("name_or_path"), py::arg("allow_missing_textures") = false,
      py::arg("max_triangles") = 0,
      "A built-in world (corner_room, corridor, gaps, ...), a mesh file assimp reads or a YAML\n"
      "scene, as `wallflow sim --world`. max_triangles: the world's triangle limit (0: the\n"
      "default, 4,000,000), as --max-triangles. Raises ValueError naming the file or name.");

  py::class_<PyRenderer>(m, "Renderer", "Renders a world through a camera model (`wallflow render`).")
      .def(py::init<const PyWorld&, const std::string&, const py::object&, bool>(), py::arg("world"),
           py::arg("camera") = "equirect:512x256", py::arg("camera_rotation") = py::none(),
           py::arg("antialias") = true,
           "camera: a camera spec (equirect:WxH, cylinder:WxH:VFOV, fisheye:..., kb:FILE, pinhole:...);\n"
           "camera_rotation: (yaw, pitch, roll) of the camera in the body, rad.")
      .def("render", &PyRenderer::Render, py::arg("pose"), py::arg("velocity") = py::none(),
           py::arg("angular_velocity") = py::none(), py::arg("dt") = 0.05, py::arg("pose2") = py::none(),
           py::arg("grey") = false,
           "pose: (x, y, z, yaw[, pitch, roll]) in m and rad (R_WB = Rz(yaw) Ry(-pitch) Rx(roll)), or\n"
           "the command line's text ('6,1,1,180deg'). Returns a dict of numpy arrays: image (H, W, 3)\n"
           "uint8 RGB, or (H, W) grey with grey=True; depth (H, W) float32, range along each ray in\n"
           "m, inf where nothing is hit; textured (H, W) bool; and with velocity (vx[, vy, vz] m/s in\n"
           "the body, optionally angular_velocity (wx, wy, wz) rad/s, over dt s) or pose2: the true\n"
           "flow (H, W, 2) float32 in pixels from this frame to the second and valid (H, W) bool.")
      .def_property_readonly("width", [](const PyRenderer& r) { return r.rig().model.width(); })
      .def_property_readonly("height", [](const PyRenderer& r) { return r.rig().model.height(); });

  std::string methods;
  for (const auto& name : vision::FlowMethodNames()) methods += (methods.empty() ? "" : ", ") + name;
  m.def("estimate_flow", &EstimateFlow, py::arg("frame0"), py::arg("frame1"),
        py::arg("method") = "dis-fast", py::arg("camera") = py::none(), py::arg("threads") = 1,
        ("Dense optic flow from frame0 to frame1 (uint8, (H, W) grey or (H, W, 3) RGB), as\n"
         "`wallflow flow`: (H, W, 2) float32 in pixels. With camera (a spec of the frames'\n"
         "camera) panoramas are padded across the seam and unmeasured pixels are NaN.\n"
         "Methods: " + methods + ".").c_str());
}

}  // namespace wallflow::python
