#include "control/wall_controller_2d.h"

#include <optional>
#include <stdexcept>

#include "control/single_wall.h"

namespace wallflow::control {

std::string ControllerPresetName(ControllerPreset preset) {
  return preset == ControllerPreset::kPaper ? "paper" : "robust";
}

ControllerPreset ParseControllerPreset(const std::string& text, const std::string& option) {
  if (text == "paper") return ControllerPreset::kPaper;
  if (text == "robust") return ControllerPreset::kRobust;
  throw std::invalid_argument(option + ": expected paper or robust, got '" + text + "'");
}

WallController2DParams PresetParams(ControllerPreset preset, const WallLaw2DParams& law) {
  WallController2DParams p;
  p.law = law;
  p.policy.limit_mu_drop = true;
  if (preset == ControllerPreset::kPaper) return p;
  // docs/closed-loop.md measures each of these in the rendered loop.
  p.policy.antipode_policy = AntipodePolicy::kBelievedWall;
  p.policy.lambda_on_regulated_mu = true;
  p.policy.far_fit_ratio = 0.7;
  p.policy.side_hold_coverage = 0.3;
  p.policy.side_switch_ratio = 0.3;
  p.policy.no_data = NoDataAction::kBelievedWall;
  p.policy.gap_fill_max_deg = 170.0;
  p.estimator.belief_filter = true;
  p.estimator.belief_min_coverage = 0.1;
  return p;
}

WallController2D::WallController2D(const WallController2DParams& params)
    : params_(params),
      law_(params.law),
      policy_(params.policy),
      estimator_(params.estimator),
      reflex_(params.reflex) {}

ControlStep2D WallController2D::Step(const CircleFlow& flow, double measured_yaw_rate_rad_per_s,
                                     double speed_m_per_s, double dt_s) {
  estimator_.Predict(measured_yaw_rate_rad_per_s, speed_m_per_s, dt_s);
  ControlStep2D out{Command(flow, estimator_.belief()), estimator_.belief()};
  const Command2D& c = out.command;
  estimator_.Correct(c.fit, c.side, TakesFit(c),
                     c.flow_available ? std::optional<double>(c.mu_regulation_per_s)
                                      : std::nullopt);
  return out;
}

bool WallController2D::TakesFit(const Command2D& command) {
  return command.flow_available && !command.held && !command.far_fit;
}

Command2D WallController2D::Command(const CircleFlow& measured,
                                     const WallBelief2D& belief) const {
  const std::optional<CircleFlow> filled = policy_.FillGaps(measured);
  const CircleFlow& flow = filled ? *filled : measured;
  const BearingGrid& grid = flow.grid;
  const ExtendedFlow ext = policy_.Kappa(flow, belief);
  const SingleWallFit fit = FitSingleWall(grid, ext);
  const bool far_fit = policy_.IsFarFit(fit, belief);
  const WallSide requested = params_.law.side;
  const LawModifiers modifiers = policy_.Modifiers(belief);
  const WallSide side = policy_.MeasuredSide(requested, fit, far_fit, belief);
  Command2D cmd = law_.Steer(grid, ext, fit, side, modifiers);
  if (side == WallSide::kAuto && policy_.KeepsSide(cmd, belief)) {
    const double cost_left = cmd.cost_left, cost_right = cmd.cost_right;
    cmd = law_.Steer(grid, ext, fit, belief.side, modifiers);
    cmd.cost_left = cost_left;
    cmd.cost_right = cost_right;
  }
  if (policy_.SteersOnBelief(cmd.flow_available, belief)) {
    // Nothing usable measured: the believed wall's flow on the full circle stands in.
    const ExtendedFlow believed =
        control::Kappa(SingleWallCircleFlow(grid, belief.theta_rad, belief.mu_per_s),
                       AntipodePolicy::kRequireBoth);
    cmd = law_.Steer(grid, believed, FitSingleWall(grid, believed),
                     MissingFlowPolicy2D::BeliefSide(requested, belief), modifiers);
    cmd.held = true;
  }
  cmd.usable_fraction = UsableFraction(grid, ext);
  cmd.fit = fit;
  cmd.far_fit = far_fit;
  return reflex_.Apply(flow, params_.law.mu_ref_per_s, params_.law.max_yaw_rate_rad_per_s,
                       cmd.side, cmd);
}

}  // namespace wallflow::control
