#include "control/looming_reflex_2d.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "control/format.h"
#include "control/median.h"

namespace wallflow::control {

Looming2D MeasureLooming(const CircleFlow& flow, const LoomingReflex2DParams& params) {
  const double lo = params.sector_min_deg * kPi / 180.0;
  const double hi = params.sector_max_deg * kPi / 180.0;
  std::vector<double> left, right;
  for (std::size_t i = 0; i < flow.size(); ++i) {
    if (!flow.valid[i]) continue;
    const double a = WrapPi(flow.grid.alpha_rad(i));
    if (std::abs(a) < lo || std::abs(a) > hi) continue;
    const double L = flow.flow_rad_per_s[i] / (std::sin(a) * std::cos(a));
    (a > 0 ? left : right).push_back(L);
  }
  Looming2D out;
  out.left_per_s = left.empty() ? 0.0 : Median(left);
  out.right_per_s = right.empty() ? 0.0 : Median(right);
  if (left.size() + right.size() < params.min_valid_bearings) return out;
  std::vector<double> both = left;
  both.insert(both.end(), right.begin(), right.end());
  out.measured = true;
  out.looming_per_s = Median(std::move(both));
  return out;
}

LoomingReflex2D::LoomingReflex2D(const LoomingReflex2DParams& params) : params_(params) {
  const auto bad = [](const char* name, double value, const char* range) {
    throw std::invalid_argument(std::string("looming reflex parameter ") + name + " must be " +
                                range + ", got " + ExactNumber(value));
  };
  if (!(params.sector_min_deg > 0.0 && params.sector_min_deg < params.sector_max_deg &&
        params.sector_max_deg < 90.0)) {
    bad("sector_min_deg", params.sector_min_deg, "in (0, sector_max_deg) with sector_max_deg < 90");
  }
  if (!(params.trigger_distance_ratio > 0.0 && std::isfinite(params.trigger_distance_ratio))) {
    bad("trigger_distance_ratio", params.trigger_distance_ratio, "positive and finite");
  }
  if (!(params.yaw_rate_per_mu > 0.0 && std::isfinite(params.yaw_rate_per_mu))) {
    bad("yaw_rate_per_mu", params.yaw_rate_per_mu, "positive and finite");
  }
}

Command2D LoomingReflex2D::Apply(const CircleFlow& flow, double mu_ref_per_s,
                                 double max_yaw_rate_rad_per_s, WallSide wall_side,
                                 Command2D command) const {
  if (!params_.enabled) return command;
  const Looming2D looming = MeasureLooming(flow, params_);
  if (!looming.measured || !(looming.looming_per_s > mu_ref_per_s / params_.trigger_distance_ratio)) {
    return command;
  }
  // Away from the side that looms more: anticlockwise (+) when the right looms more;
  // within 5 % of each other (head-on), away from the followed wall.
  double away = looming.right_per_s > looming.left_per_s ? 1.0 : -1.0;
  if (std::abs(looming.right_per_s - looming.left_per_s) <= 0.05 * looming.looming_per_s) {
    away = wall_side == WallSide::kRight ? 1.0 : -1.0;
  }
  const double rate = std::min(params_.yaw_rate_per_mu * mu_ref_per_s, max_yaw_rate_rad_per_s);
  command.yaw_rate_rad_per_s = away * std::max(rate, away * command.yaw_rate_rad_per_s);
  command.reflex = true;
  return command;
}

}  // namespace wallflow::control
