#include "control/missing_flow_policy_2d.h"

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace wallflow::control {

MissingFlowPolicy2D::MissingFlowPolicy2D(const MissingFlowPolicy2DParams& params)
    : params_(params) {
  for (const auto& [value, name] : {std::pair{params.far_fit_ratio, "far_fit_ratio"},
                                    std::pair{params.side_hold_coverage, "side_hold_coverage"}}) {
    if (!(value >= 0.0 && value <= 1.0)) {
      std::ostringstream os;
      os.precision(17);
      os << "missing-flow policy parameter " << name << " must be in [0, 1], got " << value;
      throw std::invalid_argument(os.str());
    }
  }
  if (!(params.side_switch_ratio > 0.0 && params.side_switch_ratio <= 1.0)) {
    std::ostringstream os;
    os.precision(17);
    os << "missing-flow policy parameter side_switch_ratio must be in (0, 1], got "
       << params.side_switch_ratio;
    throw std::invalid_argument(os.str());
  }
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
