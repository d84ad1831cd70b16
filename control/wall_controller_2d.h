#pragma once
/// \file
/// The 2D wall-following controller every user steps (`wallflow sim`, `sense`,
/// `video`): the paper's law (control/wall_law_2d.h), the wall estimator
/// (control/wall_estimator_2d.h) and the missing-flow policy
/// (control/missing_flow_policy_2d.h) composed, with two named presets.
/// docs/closed-loop.md states the design and measures the presets.

#include <string>

#include "control/circle_flow.h"
#include "control/looming_reflex_2d.h"
#include "control/missing_flow_policy_2d.h"
#include "control/wall_estimator_2d.h"
#include "control/wall_law_2d.h"

namespace wallflow::control {

/// kPaper: the paper's controller: eq (1) literally (kRequireBoth), straight on with no
///   usable sample, no side hold, the belief the last fit; its one addition is the
///   kinematic floor on the regulated mu (MissingFlowPolicy2DParams::limit_mu_drop),
///   with which the paper's figures are reproduced (docs/paper-2d.md).
/// kRobust: for flow measured through a camera, where textureless surfaces leave
///   bearings unmeasured: gaps up to 170 deg filled by the plane through their edges,
///   the believed-wall antipode policy, lambda on the bounded mu,
///   the far-wall test (0.7), side hold (0.3) and side-switch hysteresis (0.3), the
///   filtered belief of fits of coverage >= 0.1, and the law on the believed wall when
///   nothing usable is left.
enum class ControllerPreset { kPaper, kRobust };

/// "paper", "robust".
std::string ControllerPresetName(ControllerPreset preset);
/// Parses "paper" or "robust"; throws std::invalid_argument naming `option` and the text.
ControllerPreset ParseControllerPreset(const std::string& text, const std::string& option);

struct WallController2DParams {
  WallLaw2DParams law;
  WallEstimator2DParams estimator;
  MissingFlowPolicy2DParams policy;
  LoomingReflex2DParams reflex;  ///< off in both presets (docs/closed-loop.md)
};

/// The estimator's and the policy's parameters of `preset` (see ControllerPreset), with
/// the law's parameters `law` (the paper's parameters are the user's: side, distance,
/// gains; the presets do not change them).
WallController2DParams PresetParams(ControllerPreset preset, const WallLaw2DParams& law = {});

/// One step's output: the command and the belief it was computed with.
struct ControlStep2D {
  Command2D command;
  WallBelief2D belief;
};

/// The composed controller. Holds the estimator's state (the believed wall); a value
/// type, deterministic: a function of its parameters and the sequence of Step inputs.
class WallController2D {
 public:
  /// Throws std::invalid_argument naming the first bad parameter and its value.
  explicit WallController2D(const WallController2DParams& params);

  /// One control step on the flow measured over the interval dt_s (> 0) that just
  /// ended, in which the vehicle turned at `measured_yaw_rate_rad_per_s` (its gyro's
  /// mean, every rotation included) at `speed_m_per_s`: the estimator dead-reckons the
  /// belief over the interval, the policy and the law turn flow and belief into the
  /// command, the estimator takes the step's fit. Throws std::invalid_argument if the
  /// flow's vectors do not match its grid or a valid sample is not finite.
  ControlStep2D Step(const CircleFlow& flow, double measured_yaw_rate_rad_per_s,
                     double speed_m_per_s, double dt_s);

  /// The command for `flow` given `belief`, the state untouched: the policy and the law
  /// alone (Step without the estimator).
  Command2D Command(const CircleFlow& flow, const WallBelief2D& belief) const;

  /// Whether the estimator takes the fit of `command` (Command's output): the command
  /// steered on measured flow and its fit passed the far-wall test.
  static bool TakesFit(const Command2D& command);

  const WallBelief2D& belief() const { return estimator_.belief(); }
  const WallController2DParams& params() const { return params_; }

 private:
  WallController2DParams params_;
  WallLaw2D law_;
  MissingFlowPolicy2D policy_;
  WallEstimator2D estimator_;
  LoomingReflex2D reflex_;
};

}  // namespace wallflow::control
