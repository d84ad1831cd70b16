#pragma once
/// \file
/// The missing-flow policy: the third of the 2D controller's three parts
/// (control/wall_controller_2d.h). What the controller does where the flow it needs
/// was not measured (textureless surfaces, rays out of view): gaps filled by the plane
/// through their edges, how kappa treats a pair with one member missing, the far-wall
/// test, the side hold, the kinematic floor in the distance regulation, and what to
/// steer on when nothing usable is left. Stateless: every decision is a function of
/// the step's flow, its fit and the believed wall (control/wall_estimator_2d.h). docs/closed-loop.md, "The missing-flow policy".

#include <optional>

#include "control/wall_estimator_2d.h"
#include "control/wall_law_2d.h"

namespace wallflow::control {

/// The command when the Section 3 usable set is empty (no bearing with lambda valid at
/// alpha and alpha + pi/2, or no mu).
/// kStraight: q = 0 (the paper; the vehicle flies on).
/// kBelievedWall: with a valid belief, the law on the believed wall's exact
///   full-circle flow (Command2D::held); else q = 0.
enum class NoDataAction { kStraight, kBelievedWall };

/// Parameters of MissingFlowPolicy2D; the defaults are the paper's controller (no
/// reaction to missing flow beyond the Section 3 form). Units in the names.
struct MissingFlowPolicy2DParams {
  /// How kappa treats a pair with one member unmeasured; kBelievedWall uses the
  /// believed wall's heading.
  AntipodePolicy antipode_policy = AntipodePolicy::kRequireBoth;
  /// Distance regulation on max(mu, WallBelief2D::mu_floor_per_s): a measured mu below
  /// the kinematic floor is the nearest wall going unmeasured, not receding.
  bool limit_mu_drop = false;
  /// With limit_mu_drop: eq (3) normalised by that bounded mu as well.
  bool lambda_on_regulated_mu = false;
  /// The far-wall test: with a valid belief, a fit whose mu is below far_fit_ratio times
  /// the kinematic floor describes a wall farther than the nearest surface can be, so
  /// the nearest one is unmeasured: the Section 4 side switch keeps the belief's side
  /// and the estimator does not take that fit (Command2D::far_fit). 0: off. In [0, 1].
  double far_fit_ratio = 0.0;
  /// Below this fit coverage the Section 4 side switch is not evaluated: the side stays
  /// the belief's. 0: off. In [0, 1].
  double side_hold_coverage = 0.0;
  /// Hysteresis of the Section 4 side switch: where it is evaluated and the belief has
  /// a side, the law moves to the other side only if that side's E is below this
  /// fraction of the belief side's E (a near tie keeps the side instead of following
  /// the flow's noise). 1: the paper (the smaller E). In (0, 1].
  double side_switch_ratio = 1.0;
  NoDataAction no_data = NoDataAction::kStraight;
  /// Gap filling: a run of unmeasured bearings at most this wide (degrees), with
  /// measured flow on both sides, is taken to be one plane through its edges: the
  /// plane's flow sin a (P cos a + Q sin a) is fitted to the gap_fill_edge_deg of
  /// measured samples either side and stands in for the run (FillGaps). 0: off.
  /// In [0, 180).
  double gap_fill_max_deg = 0.0;
  /// The measured samples either side of a gap the plane is fitted to, degrees (at
  /// least one sample a side). > 0.
  double gap_fill_edge_deg = 9.0;
  /// The measured samples within this many degrees of a gap are passed over when the
  /// plane is fitted to its edges, where a side has that many and gap_fill_edge_deg more
  /// (a side shorter than that gives its samples from the gap on). A camera's flow at a
  /// gap's boundary comes from a matching window that reaches into the gap, across the
  /// edge between two surfaces, and is the least reliable of the run. 0: none. >= 0.
  double gap_fill_skip_deg = 0.0;
  /// A bearing of a gap is filled only where the plane's flow there is known to within
  /// this many times one edge sample's noise: sqrt(b^T G^-1 b) <= gap_fill_max_gain,
  /// b = (sin a cos a, sin^2 a) and G the Gram matrix of the edge samples (a wide gap
  /// seen from near its middle has edges at grazing bearings, whose flow says little
  /// of the plane's distance). 0: no bound. >= 0.
  double gap_fill_max_gain = 0.0;
};

/// The policy's decisions. Value type.
class MissingFlowPolicy2D {
 public:
  /// Throws std::invalid_argument naming the first bad parameter and its value.
  explicit MissingFlowPolicy2D(const MissingFlowPolicy2DParams& params);

  /// `flow` with every gap that the rule below accepts filled by the plane through its
  /// edges (and marked valid); nullopt when nothing was filled (gap filling off, no gap,
  /// or none accepted), so that the caller goes on with `flow` itself, uncopied. A gap is
  /// kept unmeasured if it is wider than gap_fill_max_deg, if the fitted plane does not
  /// lie in front of every bearing of the gap and of its edges (the edges are then not
  /// on one surface), or if the fit is degenerate. The fill is exact for a plane and
  /// needs no speed: flow is v / distance and the plane's distance scales with v.
  std::optional<CircleFlow> FillGaps(const CircleFlow& flow) const;

  /// Eq (1) by antipode_policy (the believed wall's heading when `belief` is valid).
  ExtendedFlow Kappa(const CircleFlow& flow, const WallBelief2D& belief) const;

  /// The far-wall test on `fit` against the belief's kinematic floor (false when off,
  /// without a valid belief or without a fit).
  bool IsFarFit(const SingleWallFit& fit, const WallBelief2D& belief) const;

  /// The side the law may use on the measured flow: `requested` (the law's side),
  /// except that a requested kAuto becomes the belief's side when the belief has one
  /// and the fit is of a farther wall (`far_fit`) or covers less than side_hold_coverage.
  WallSide MeasuredSide(WallSide requested, const SingleWallFit& fit, bool far_fit,
                        const WallBelief2D& belief) const;

  /// Whether a command the law steered with the side free (kAuto) must go back to the
  /// belief's side: it chose the other side, yet that side's E is not below
  /// side_switch_ratio times the belief side's (Command2D::cost_left, cost_right).
  bool KeepsSide(const Command2D& free_choice, const WallBelief2D& belief) const;

  /// The law's modifiers: the floor (limit_mu_drop) and the normalisation.
  LawModifiers Modifiers(const WallBelief2D& belief) const;

  /// Whether to steer on the believed wall: nothing usable was measured
  /// (`measured_flow_available` false), NoDataAction::kBelievedWall, a valid belief.
  bool SteersOnBelief(bool measured_flow_available, const WallBelief2D& belief) const;

  /// The side for steering on the belief: the belief's when `requested` is kAuto and it
  /// has one, else `requested`.
  static WallSide BeliefSide(WallSide requested, const WallBelief2D& belief);

  const MissingFlowPolicy2DParams& params() const { return params_; }

 private:
  MissingFlowPolicy2DParams params_;
};

}  // namespace wallflow::control
