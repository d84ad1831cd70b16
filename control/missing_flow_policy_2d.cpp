#include "control/missing_flow_policy_2d.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <optional>
#include <utility>
#include <vector>

#include "control/format.h"

namespace wallflow::control {

MissingFlowPolicy2D::MissingFlowPolicy2D(const MissingFlowPolicy2DParams& params)
    : params_(params) {
  const auto check = [](bool ok, const char* name, double value, const char* range) {
    if (!ok) {
      throw std::invalid_argument(std::string("missing-flow policy parameter ") + name +
                                  " must be " + range + ", got " + ExactNumber(value));
    }
  };
  for (const auto& [value, name] : {std::pair{params.far_fit_ratio, "far_fit_ratio"},
                                    std::pair{params.side_hold_coverage, "side_hold_coverage"}}) {
    check(value >= 0.0 && value <= 1.0, name, value, "in [0, 1]");
  }
  check(params.side_switch_ratio > 0.0 && params.side_switch_ratio <= 1.0, "side_switch_ratio",
        params.side_switch_ratio, "in (0, 1]");
  check(params.gap_fill_max_deg >= 0.0 && params.gap_fill_max_deg < 180.0, "gap_fill_max_deg",
        params.gap_fill_max_deg, "in [0, 180)");
  check(params.gap_fill_max_gain >= 0.0 && std::isfinite(params.gap_fill_max_gain),
        "gap_fill_max_gain", params.gap_fill_max_gain, ">= 0");
  check(params.gap_fill_edge_deg > 0.0 && std::isfinite(params.gap_fill_edge_deg),
        "gap_fill_edge_deg", params.gap_fill_edge_deg, "positive");
  check(params.gap_fill_skip_deg >= 0.0 && std::isfinite(params.gap_fill_skip_deg),
        "gap_fill_skip_deg", params.gap_fill_skip_deg, ">= 0");
}

namespace {

// A plane at distance D whose normal is at bearing b, seen from a body moving at v
// along +x, has flow v sin a cos(a - b) / D = sin a (P cos a + Q sin a) at the bearings
// a whose rays meet it (P cos a + Q sin a > 0), with (P, Q) = (v / D) (cos b, sin b).
// Least squares of (P, Q) on the samples `idx`; false if degenerate.
struct PlaneFit {
  double p = 0, q = 0;
  double g11 = 0, g12 = 0, g22 = 0;  // the Gram matrix of the basis over the samples
  /// sqrt(b^T G^-1 b) at bearing a: the fitted flow's noise there in units of one
  /// sample's noise.
  double Gain(double a) const {
    const double b1 = std::sin(a) * std::cos(a), b2 = std::sin(a) * std::sin(a);
    const double det = g11 * g22 - g12 * g12;
    return std::sqrt((g22 * b1 * b1 - 2.0 * g12 * b1 * b2 + g11 * b2 * b2) / det);
  }
};

bool FitPlane(const CircleFlow& flow, const std::vector<std::size_t>& idx, PlaneFit* fit) {
  double g11 = 0, g12 = 0, g22 = 0, r1 = 0, r2 = 0;
  for (std::size_t i : idx) {
    const double a = flow.grid.alpha_rad(i);
    const double b1 = std::sin(a) * std::cos(a), b2 = std::sin(a) * std::sin(a);
    g11 += b1 * b1;
    g12 += b1 * b2;
    g22 += b2 * b2;
    r1 += b1 * flow.flow_rad_per_s[i];
    r2 += b2 * flow.flow_rad_per_s[i];
  }
  const double det = g11 * g22 - g12 * g12;
  if (!(det > 1e-12 * (g11 + g22) * (g11 + g22))) return false;
  fit->p = (g22 * r1 - g12 * r2) / det;
  fit->q = (g11 * r2 - g12 * r1) / det;
  fit->g11 = g11;
  fit->g12 = g12;
  fit->g22 = g22;
  return std::isfinite(fit->p) && std::isfinite(fit->q);
}

}  // namespace

std::optional<CircleFlow> MissingFlowPolicy2D::FillGaps(const CircleFlow& flow) const {
  const std::size_t n = flow.size();
  if (params_.gap_fill_max_deg <= 0.0 || flow.valid.size() != n) return std::nullopt;
  const auto first = std::find(flow.valid.begin(), flow.valid.end(), std::uint8_t{1});
  if (first == flow.valid.end()) return std::nullopt;  // nothing measured: no edges
  if (std::find(flow.valid.begin(), flow.valid.end(), std::uint8_t{0}) == flow.valid.end()) {
    return std::nullopt;  // no gap
  }
  const auto first_valid = static_cast<std::size_t>(first - flow.valid.begin());
  const double step_deg = 360.0 / static_cast<double>(n);
  const auto max_run = static_cast<std::size_t>(std::floor(params_.gap_fill_max_deg / step_deg));
  const std::size_t edge = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::lround(params_.gap_fill_edge_deg / step_deg)));
  const auto skip = static_cast<std::size_t>(std::lround(params_.gap_fill_skip_deg / step_deg));
  std::optional<CircleFlow> out;
  // Walk the circle once from a measured sample; each run of unmeasured samples is
  // bounded by measured ones.
  std::size_t k = 0;
  while (k < n) {
    const std::size_t i = (first_valid + k) % n;
    if (flow.valid[i]) {
      ++k;
      continue;
    }
    std::size_t len = 0;
    while (k + len < n && !flow.valid[(first_valid + k + len) % n]) ++len;
    const std::size_t begin = i;  // first unmeasured; the run is begin .. begin + len - 1
    k += len;
    if (len > max_run) continue;
    // The edge samples of one side: the measured samples walking away from the run,
    // passing over the first `skip` where the side has `edge` more beyond them.
    std::vector<std::size_t> idx;
    const auto add_side = [&](std::size_t boundary, bool before) {
      const auto at = [&](std::size_t j) {
        return before ? (boundary + n - j) % n : (boundary + j) % n;
      };
      std::size_t measured = 0;
      while (measured < skip + edge && measured < n && flow.valid[at(measured)]) ++measured;
      const std::size_t from = measured >= skip + edge ? skip : 0;
      for (std::size_t j = from; j < std::min(measured, from + edge); ++j) idx.push_back(at(j));
    };
    add_side((begin + n - 1) % n, true);  // from the sample just before the run, back
    add_side((begin + len) % n, false);   // from the sample just after it, on
    PlaneFit fit;
    if (!FitPlane(flow, idx, &fit)) continue;
    const auto in_front = [&](std::size_t s) {
      const double a = flow.grid.alpha_rad(s);
      return fit.p * std::cos(a) + fit.q * std::sin(a) > 0.0;
    };
    bool ok = true;
    for (std::size_t s : idx) ok = ok && in_front(s);
    for (std::size_t j = 0; j < len && ok; ++j) ok = in_front((begin + j) % n);
    if (!ok) continue;
    for (std::size_t j = 0; j < len; ++j) {
      const std::size_t s = (begin + j) % n;
      const double a = flow.grid.alpha_rad(s);
      if (params_.gap_fill_max_gain > 0.0 && !(fit.Gain(a) <= params_.gap_fill_max_gain)) {
        continue;
      }
      if (!out) out = flow;
      out->flow_rad_per_s[s] = std::sin(a) * (fit.p * std::cos(a) + fit.q * std::sin(a));
      out->valid[s] = 1;
    }
  }
  return out;
}

ExtendedFlow MissingFlowPolicy2D::Kappa(const CircleFlow& flow, const WallBelief2D& belief) const {
  return control::Kappa(flow, params_.antipode_policy,
                        belief.valid ? std::optional<double>(belief.theta_rad) : std::nullopt);
}

bool MissingFlowPolicy2D::IsFarFit(const SingleWallFit& fit, const WallBelief2D& belief) const {
  // The nearest surface is at most v / floor away, so a fit at v / mu_fit > v / (ratio
  // floor) is of a farther wall; the nearest is unmeasured.
  return params_.far_fit_ratio > 0.0 && belief.valid && fit.ok &&
         fit.mu_per_s < params_.far_fit_ratio * belief.mu_floor_per_s;
}

WallSide MissingFlowPolicy2D::MeasuredSide(WallSide requested, const SingleWallFit& fit,
                                           bool far_fit, const WallBelief2D& belief) const {
  const bool keep = requested == WallSide::kAuto && belief.valid &&
                    belief.side != WallSide::kAuto &&
                    (far_fit || fit.coverage < params_.side_hold_coverage);
  return keep ? belief.side : requested;
}

bool MissingFlowPolicy2D::KeepsSide(const Command2D& free_choice,
                                    const WallBelief2D& belief) const {
  if (!free_choice.flow_available || !belief.valid || belief.side == WallSide::kAuto ||
      free_choice.side == belief.side) {
    return false;
  }
  const bool left = belief.side == WallSide::kLeft;
  const double held = left ? free_choice.cost_left : free_choice.cost_right;
  const double other = left ? free_choice.cost_right : free_choice.cost_left;
  return !(other < params_.side_switch_ratio * held);
}

LawModifiers MissingFlowPolicy2D::Modifiers(const WallBelief2D& belief) const {
  LawModifiers m;
  if (params_.limit_mu_drop) {
    m.mu_floor_per_s = belief.mu_floor_per_s;
    m.lambda_on_regulated_mu = params_.lambda_on_regulated_mu;
  }
  return m;
}

bool MissingFlowPolicy2D::SteersOnBelief(bool measured_flow_available,
                                         const WallBelief2D& belief) const {
  return !measured_flow_available && params_.no_data == NoDataAction::kBelievedWall &&
         belief.valid;
}

WallSide MissingFlowPolicy2D::BeliefSide(WallSide requested, const WallBelief2D& belief) {
  return requested == WallSide::kAuto && belief.side != WallSide::kAuto ? belief.side
                                                                         : requested;
}

}  // namespace wallflow::control
