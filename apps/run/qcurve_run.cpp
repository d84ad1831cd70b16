#include "apps/run/qcurve_run.h"

#include <cmath>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "apps/io/plots.h"
#include "control/frames.h"

namespace wallflow::loop {

std::string EquilibriaText(const std::vector<control::Equilibrium>& equilibria,
                           const std::optional<control::Basin>& basin,
                           const std::string& basin_note) {
  std::string out = "equilibria (q = 0):\n";
  for (const auto& e : equilibria) {
    out += fmt::format("  theta = {:.6f} rad = {:7.2f} deg = {:.4f} pi   slope dq/dtheta = {:+.6f}   {}\n",
                       e.theta_rad, e.theta_rad * 180.0 / kPi, e.theta_rad / kPi, e.slope,
                       e.stable ? "stable" : "unstable");
  }
  if (basin) {
    out += fmt::format("basin of theta_r: ({:.6f}, {:.6f}) rad = ({:.4f} pi, {:.4f} pi)\n",
                       basin->lower_rad, basin->upper_rad, basin->lower_rad / kPi,
                       basin->upper_rad / kPi);
  } else {
    out += fmt::format("basin of theta_r: none ({})\n", basin_note);
  }
  return out;
}

void AddEquilibriaJson(const std::vector<control::Equilibrium>& equilibria,
                       const std::optional<control::Basin>& basin, const std::string& basin_note,
                       nlohmann::ordered_json& j) {
  nlohmann::ordered_json eq = nlohmann::ordered_json::array();
  for (const auto& e : equilibria) {
    eq.push_back({{"theta_rad", e.theta_rad}, {"slope", e.slope}, {"stable", e.stable}});
  }
  j["equilibria"] = eq;
  if (basin) {
    j["basin"] = {{"lower_rad", basin->lower_rad}, {"upper_rad", basin->upper_rad}};
  } else {
    j["basin"] = nullptr;
    j["basin_note"] = basin_note;
  }
}
namespace {

double Slope(const std::function<double(double)>& q, double theta) {
  // Central difference; q is smooth in theta (a trigonometric polynomial on a
  // fixed grid), so h = 1e-5 rad leaves ~1e-10 truncation and rounding error.
  constexpr double kH = 1e-5;
  return (q(theta + kH) - q(theta - kH)) / (2 * kH);
}

}  // namespace

control::DerivativeForm ParseDerivativeForm(const std::string& text, const std::string& option) {
  if (text == "paper") return control::DerivativeForm::kPaperTan;
  if (text == "regularized") return control::DerivativeForm::kRegularizedTan;
  if (text == "model") return control::DerivativeForm::kModelFit;
  throw std::invalid_argument(
      fmt::format("{}: expected paper, regularized or model, got '{}'", option, text));
}

QCurveResult ComputeQCurve(const QCurveConfig& c) {
  if (c.points < 8) throw std::invalid_argument(fmt::format("--points: must be >= 8, got {}", c.points));
  const control::BearingGrid grid(c.bearings);
  control::SingleWallQOptions opt;
  opt.derivative_form = c.form;
  auto make_q = [&](const std::vector<std::pair<double, double>>& ranges) {
    std::vector<std::uint8_t> mask;
    if (!ranges.empty()) mask = control::MaskFromRanges(grid, ranges);
    return [grid, mask, opt, tr = c.theta_ref_rad](double theta) {
      return control::QForSingleWall(grid, theta, tr, mask, opt);
    };
  };
  QCurveResult r;
  const auto q = make_q(c.mask_ranges_rad);
  for (std::size_t j = 0; j < c.points; ++j) {
    const double th = kTwoPi * static_cast<double>(j) / static_cast<double>(c.points);
    r.theta_rad.push_back(th);
    r.q.push_back(q(th));
  }
  r.equilibria = control::FindEquilibria(q);
  r.slope_at_theta_r = Slope(q, c.theta_ref_rad);
  try {
    r.basin = control::BasinOfAttraction(r.equilibria, WrapTwoPi(c.theta_ref_rad));
  } catch (const std::invalid_argument& e) {
    r.basin_note = e.what();
  }
  if (!c.mask_ranges_rad.empty()) {
    const auto mask = control::MaskFromRanges(grid, c.mask_ranges_rad);
    std::vector<std::uint8_t> lambda_valid(grid.size(), 0);
    for (std::size_t i = 0; i < grid.size(); ++i) {
      lambda_valid[i] = (mask[i] || mask[grid.antipode(i)]) ? 1 : 0;
    }
    const auto delta = control::UsableSet(grid, lambda_valid);
    std::size_t n = 0;
    for (auto d : delta) n += d ? 1 : 0;
    r.usable_fraction = static_cast<double>(n) / static_cast<double>(grid.size());
  }
  for (const auto& m : c.overlay_masks) {
    QCurveOverlay o;
    o.label = m.label;
    const auto qo = make_q(m.ranges_rad);
    for (double th : r.theta_rad) o.q.push_back(qo(th));
    o.slope_at_theta_r = Slope(qo, c.theta_ref_rad);
    r.overlays.push_back(std::move(o));
  }
  return r;
}

std::string QCurveCsv(const std::vector<double>& theta_rad, const std::vector<double>& q) {
  std::string csv = "theta_rad,q\n";
  for (std::size_t j = 0; j < theta_rad.size(); ++j) {
    csv += fmt::format("{:.17g},{:.17g}\n", theta_rad[j], q[j]);
  }
  return csv;
}

void WriteQCurveOutputs(const QCurveConfig& c, const QCurveResult& r, const OutputDir& out) {
  WriteFileAtomic(out.Path("qcurve.csv"), QCurveCsv(r.theta_rad, r.q));

  std::vector<std::vector<double>> curves{r.q};
  std::vector<std::string> labels{c.mask_text.empty() ? "full flow" : "mask " + c.mask_text};
  for (const auto& o : r.overlays) {
    curves.push_back(o.q);
    labels.push_back("mask " + o.label);
  }
  std::vector<CurveMark> marks;
  for (const auto& e : r.equilibria) marks.push_back({e.theta_rad, e.stable});
  const std::string title =
      fmt::format("q(theta), single wall, theta_r = {:.4f} pi, N = {}", c.theta_ref_rad / kPi,
                  c.bearings);
  WriteFileAtomic(out.Path("qcurve.png"),
                  EncodePng(DrawQCurve(r.theta_rad, curves, labels, marks, c.theta_ref_rad, title)));

  nlohmann::ordered_json j;
  j["theta_r_rad"] = c.theta_ref_rad;
  j["bearings"] = c.bearings;
  j["points"] = c.points;
  j["mask"] = c.mask_text;
  j["usable_fraction"] = r.usable_fraction;
  j["slope_at_theta_r"] = r.slope_at_theta_r;
  AddEquilibriaJson(r.equilibria, r.basin, r.basin_note, j);
  nlohmann::ordered_json ov = nlohmann::ordered_json::array();
  for (const auto& o : r.overlays) {
    ov.push_back({{"mask", o.label}, {"slope_at_theta_r", o.slope_at_theta_r}});
  }
  j["overlays"] = ov;
  WriteFileAtomic(out.Path("summary.json"), j.dump(2) + "\n");
}

}  // namespace wallflow::loop
