#pragma once
/// \file
/// `wallflow qcurve` as a library: q(theta) for the single infinite wall, its
/// equilibria, the basin of theta_r, and the files that show them.

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "apps/io/outputs.h"
#include "control/qcurve.h"

namespace wallflow::loop {

struct NamedMask {
  std::string label;
  std::vector<std::pair<double, double>> ranges_rad;
};

struct QCurveConfig {
  double theta_ref_rad = 0.0;
  std::vector<std::pair<double, double>> mask_ranges_rad;  ///< Empty: full flow.
  std::string mask_text;                                   ///< As given, for labels.
  std::size_t bearings = 80;
  std::size_t points = 720;  ///< theta_j = 2 pi j / points.
  control::DerivativeForm form = control::DerivativeForm::kPaperTan;
  std::vector<NamedMask> overlay_masks;
};

struct QCurveOverlay {
  std::string label;
  std::vector<double> q;
  double slope_at_theta_r = 0.0;
};

struct QCurveResult {
  std::vector<double> theta_rad, q;
  std::vector<control::Equilibrium> equilibria;
  std::optional<control::Basin> basin;
  std::string basin_note;  ///< Why there is no basin, when there is none.
  double slope_at_theta_r = 0.0;  ///< dq/dtheta at theta_r (central difference).
  double usable_fraction = 1.0;   ///< Of the bearings, Section 3's delta.
  std::vector<QCurveOverlay> overlays;
};

/// "paper" | "regularized" | "model"; throws std::invalid_argument naming `option`.
control::DerivativeForm ParseDerivativeForm(const std::string& text, const std::string& option);

/// Throws std::invalid_argument for a bad bearing count or point count.
QCurveResult ComputeQCurve(const QCurveConfig& config);

/// The equilibria and the basin as the `qcurve` commands print them (2D and 3D).
std::string EquilibriaText(const std::vector<control::Equilibrium>& equilibria,
                           const std::optional<control::Basin>& basin,
                           const std::string& basin_note);

/// qcurve.csv: the header theta_rad,q, then one row per point at full precision.
std::string QCurveCsv(const std::vector<double>& theta_rad, const std::vector<double>& q);

/// Writes "equilibria" (theta_rad, slope, stable) and "basin" (lower_rad, upper_rad,
/// or null with "basin_note") into a summary, for the 2D and 3D q curves alike.
void AddEquilibriaJson(const std::vector<control::Equilibrium>& equilibria,
                       const std::optional<control::Basin>& basin, const std::string& basin_note,
                       nlohmann::ordered_json& j);

/// qcurve.csv (theta_rad,q), qcurve.png, summary.json into `out`.
void WriteQCurveOutputs(const QCurveConfig& config, const QCurveResult& result,
                        const OutputDir& out);

}  // namespace wallflow::loop
