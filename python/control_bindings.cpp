// qcurve (as `wallflow qcurve`) and the 2D controller (as `wallflow sense`
// steers): control::WallController2D on a circle flow.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <stdexcept>

#include "apps/io/parse.h"
#include "apps/run/qcurve_run.h"
#include "apps/sim/closed_loop.h"
#include "control/wall_controller_2d.h"
#include "python/bindings.h"

namespace wallflow::python {
namespace {

double AngleArg(const py::handle& value, const char* what) {
  if (py::isinstance<py::str>(value)) return loop::ParseAngleRad(value.cast<std::string>(), what);
  const double v = value.cast<double>();
  if (!std::isfinite(v)) throw std::invalid_argument(fmt::format("{}: not finite: {}", what, v));
  return v;
}

/// None, the command line's text ("0:40deg,100:130deg") or a sequence of (lo, hi) in rad.
std::vector<std::pair<double, double>> MaskArg(const py::object& mask, std::string* text) {
  if (mask.is_none()) return {};
  if (py::isinstance<py::str>(mask)) {
    *text = mask.cast<std::string>();
    return loop::ParseRanges(*text, "mask");
  }
  std::vector<std::pair<double, double>> ranges;
  for (const auto& item : mask) {
    const auto r = NumberList(item, "mask", 2, 2, 0);
    ranges.emplace_back(r[0], r[1]);
    *text += fmt::format("{}{}:{}", text->empty() ? "" : ",", r[0], r[1]);
  }
  return ranges;
}

py::tuple QCurve(const py::object& theta_r, std::size_t bearings, const py::object& mask,
                 std::size_t points, const std::string& form) {
  loop::QCurveConfig c;
  c.theta_ref_rad = AngleArg(theta_r, "theta_r");
  c.mask_ranges_rad = MaskArg(mask, &c.mask_text);
  c.bearings = bearings;
  c.points = points;
  c.form = loop::ParseDerivativeForm(form, "form");
  loop::QCurveResult r;
  {
    py::gil_scoped_release release;
    r = loop::ComputeQCurve(c);
  }
  return py::make_tuple(py::array_t<double>(r.theta_rad.size(), r.theta_rad.data()),
                        py::array_t<double>(r.q.size(), r.q.data()));
}

control::WallLaw2DParams FollowerArgs(const std::string& side, bool distance_control,
                                      double mu_ref, double gain_k, double steering_gain,
                                      double max_yaw_rate) {
  control::WallLaw2DParams p;
  p.side = loop::ParseWallSide(side, "side");
  p.distance_control = distance_control;
  p.mu_ref_per_s = mu_ref;
  p.gain_k_s = gain_k;
  p.steering_gain = steering_gain;
  if (max_yaw_rate > 0) p.max_yaw_rate_rad_per_s = max_yaw_rate;
  return p;
}

py::dict CommandDict(const control::Command2D& k) {
  py::dict d;
  d["yaw_rate"] = k.yaw_rate_rad_per_s;
  d["q"] = k.q;
  d["mu"] = k.mu_per_s;
  d["theta_r"] = k.theta_ref_rad;
  d["cost"] = k.cost;
  d["side"] = loop::WallSideName(k.side);
  d["usable_fraction"] = k.usable_fraction;
  d["flow_available"] = k.flow_available;
  return d;
}

py::dict Update(control::WallController2D& follower, const py::array_t<double>& flow,
                const py::object& valid, double yaw_rate, double speed, double dt) {
  if (flow.ndim() != 1) {
    throw std::invalid_argument(fmt::format("flow: expected a 1-D array of N bearings, got {} dimensions",
                                            flow.ndim()));
  }
  const auto n = static_cast<std::size_t>(flow.shape(0));
  control::CircleFlow f(n);  // Throws unless N is a positive multiple of 4.
  const auto fv = flow.unchecked<1>();
  for (std::size_t i = 0; i < n; ++i) f.flow_rad_per_s[i] = fv(static_cast<py::ssize_t>(i));
  if (!valid.is_none()) {
    const auto v = valid.cast<py::array_t<bool, py::array::c_style | py::array::forcecast>>();
    if (v.ndim() != 1 || static_cast<std::size_t>(v.shape(0)) != n) {
      throw std::invalid_argument(fmt::format("valid: expected {} booleans like flow", n));
    }
    for (std::size_t i = 0; i < n; ++i) f.valid[i] = v.data()[i] ? 1 : 0;
  }
  control::Command2D k;
  {
    py::gil_scoped_release release;
    k = follower.Step(f, yaw_rate, speed, dt).command;
  }
  return CommandDict(k);
}

}  // namespace

void AddControl(py::module_& m) {
  m.def("qcurve", &QCurve, py::arg("theta_r"), py::arg("bearings") = 80, py::arg("mask") = py::none(),
        py::arg("points") = 720, py::arg("form") = "paper",
        "The raw command q(theta) for the single infinite wall at reference theta_r (rad, or the\n"
        "command line's text such as '3pi/2'), as `wallflow qcurve`: (theta, q) numpy arrays,\n"
        "theta_j = 2 pi j / points. mask: where flow is measured, the command line's text\n"
        "('0:40deg,100:130deg') or a sequence of (lo, hi) bearings in rad; form: paper,\n"
        "regularized or model.");

  m.def("bearings", [](std::size_t n) {
    const control::BearingGrid grid(n);
    py::array_t<double> a(n);
    for (std::size_t i = 0; i < n; ++i) a.mutable_data()[i] = grid.alpha_rad(i);
    return a;
  }, py::arg("n") = 80, "The bearings alpha_i = 2 pi (i + 1/2) / N (rad) a circle flow is sampled at.");

  py::class_<control::WallController2D>(
      m, "WallFollower2D",
      "The 2D wall controller (control::WallController2D: the paper's law, the wall estimator\n"
      "and the missing-flow policy) with a preset, as `wallflow sim`, `sense` and `video` step it.\n"
      "Each update is one step; the believed wall carries over between updates.")
      .def(py::init([](const std::string& side, bool distance_control, double mu_ref, double gain_k,
                       double steering_gain, double max_yaw_rate, const std::string& preset) {
             return control::WallController2D(control::PresetParams(
                 control::ParseControllerPreset(preset, "preset"),
                 FollowerArgs(side, distance_control, mu_ref, gain_k, steering_gain, max_yaw_rate)));
           }),
           py::arg("side") = "auto", py::arg("distance_control") = true, py::arg("mu_ref") = 1.0,
           py::arg("gain_k") = 1.0, py::arg("steering_gain") = 1.0, py::arg("max_yaw_rate") = 0.0,
           py::arg("preset") = "paper",
           "side: left, right or auto (the smaller E); mu_ref = v / d_desired (1/s); gain_k (s) of\n"
           "theta_r = atan(k (mu_ref - mu)); yaw rate = steering_gain * q, limited to max_yaw_rate\n"
           "(rad/s, 0: none); preset: paper or robust (docs/closed-loop.md).")
      .def("update", &Update, py::arg("flow"), py::arg("valid") = py::none(),
           py::arg("yaw_rate") = 0.0, py::arg("speed") = 1.0, py::arg("dt") = 0.05,
           "flow: translational flow (rad/s, anticlockwise positive) at the N bearings of\n"
           "wallflow.bearings(N); valid: N booleans (False: not measured); yaw_rate (rad/s),\n"
           "speed (m/s) and dt (s): the gyro's mean rate, the speed and the length of the\n"
           "interval the flow was measured over (the estimator's dead reckoning). Returns the\n"
           "command: yaw_rate (rad/s), q, mu (1/s), theta_r (rad), cost (E), side,\n"
           "usable_fraction, flow_available.");
}

}  // namespace wallflow::python
