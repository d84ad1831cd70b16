#pragma once
/// \file
/// The paper's 2D wide-field wall follower (EQUATIONS.md eqs (1)-(8), Sections 3-4).
///
/// Input: translational flow on the circle of bearings (control/circle_flow.h),
/// rotational flow already removed. Output: a yaw-rate command for a unicycle.
/// Derivations, the treatment of the csc^2 and tan singularities and their
/// measured noise are in docs/control-2d.md.
///
/// All integrals over alpha are grid quadratures: sum over samples times the grid
/// step 2 pi / N. The grid's half-step offset keeps every sample off 0, pi/2, pi,
/// 3 pi/2, so the paper's literal forms are finite (if large) on every sample.

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "control/circle_flow.h"

namespace wallflow::control {

/// Which wall the controller tracks: theta_r base 0 (wall on the left), pi (wall on
/// the right), or the paper's switching (Section 4): evaluate E for both references
/// and take the smaller, ties to the left.
enum class WallSide { kLeft, kRight, kAuto };

/// How kappa(alpha) = phi(alpha) + phi(alpha + pi) is formed when only one of
/// alpha, alpha + pi is measured.
/// kRequireBoth: kappa is valid only where both are valid (the literal eq (1)).
/// kOneSided: kappa is the one measured value (valid if either is); exact when the
///   unmeasured ray would have seen nothing (escaped), wrong when it hit a surface.
/// kBelievedWall: kOneSided, except where the unmeasured member lies on the visible
///   arc of the wall the controller believes it follows (bearings in (-theta_b,
///   pi - theta_b), WallBelief2D): that ray hit the believed wall, whose flow is
///   unknown (a textureless section), not zero, so the pair is dropped as with
///   kRequireBoth. Without a belief it is kOneSided. docs/closed-loop.md derives it.
enum class AntipodePolicy { kRequireBoth, kOneSided, kBelievedWall };

/// What the controller believes about the wall it follows: the single-wall fit of
/// the last step with enough data (SingleWallFit), dead-reckoned since
/// (PropagateBelief). Left-wall convention of EQUATIONS.md (4).
struct WallBelief2D {
  bool valid = false;
  double theta_rad = 0;   ///< Heading relative to the wall, [0, 2 pi).
  double mu_per_s = 0;    ///< v / d, 1/s (> 0 when valid).
  /// Independent of `valid`: the least mu the distance regulation may use at the next
  /// update (WallFollower2DParams::limit_mu_drop), 1/s; 0: no bound. See MuFloorAfter.
  double mu_floor_per_s = 0;
  /// The side the last command steered by measured flow used (kAuto: none yet); the
  /// side held while the measurement cannot be trusted (WallFollower2DParams::far_fit_ratio,
  /// side_hold_coverage).
  WallSide side = WallSide::kAuto;
  /// Filtered belief only (WallFollower2DParams::belief_filter; 0 otherwise): the
  /// covariance of (theta, 1 / mu) (rad^2, rad s, s^2), and the number of consecutive
  /// fits of enough coverage the gate rejected (BeliefFilterParams::reset_after).
  double theta_var_rad2 = 0;
  double theta_inv_mu_cov_rad_s = 0;
  double inv_mu_var_s2 = 0;
  int rejected_in_a_row = 0;
};

/// The filtered belief (docs/closed-loop.md, "Fix 5"): instead of the last fit, a
/// Kalman filter of (theta, 1 / mu) over the fits, dead-reckoned between them.
/// One fit's error is noise of standard deviation sigma / sqrt(coverage) (the fit's
/// noise gain, SingleWallFit::coverage); the wall's pose relative to the vehicle
/// changes only by the known motion (PropagateBelief), so averaging the fits of a
/// straight stretch leaves the heading error far below one fit's. A fit outside
/// the gate is not averaged in; `reset_after` of them in a row with coverage
/// >= `reset_coverage` mean another wall (a corner, a side switch): the filter
/// restarts from the fit. Defaults: the fit noise measured in docs/closed-loop.md.
struct BeliefFilterParams {
  double theta_sigma_rad = 0.105;      ///< One full-coverage fit's theta noise (6 deg), > 0.
  double inv_mu_rel_sigma = 0.07;      ///< One full-coverage fit's 1/mu noise, relative, > 0.
  double theta_drift_rad_per_sqrt_s = 0.02;  ///< Process noise of theta, >= 0.
  double inv_mu_drift_s_per_sqrt_s = 0.05;   ///< Process noise of 1/mu, >= 0.
  double gate_sigmas = 3.0;            ///< Innovation gate: Mahalanobis distance, > 0.
  int reset_after = 10;                ///< Rejected fits in a row that restart, >= 1.
  double reset_coverage = 0.3;         ///< Least coverage of a fit that counts toward it, [0, 1].
};

/// PropagateBelief for a filtered belief: the same motion, and the covariance carried
/// through it (theta's error feeds 1/mu through d(1/mu)/dt = -sin(theta), linearised)
/// and grown by the process noise over dt_s. An unfiltered belief (zero variances)
/// stays unfiltered.
WallBelief2D PropagateBelief(const WallBelief2D& belief, double yaw_rate_rad_per_s,
                             double speed_m_per_s, double dt_s, const BeliefFilterParams& noise);

/// The kinematic bound on the regulated mu one step later: the distance to the
/// nearest surface is 1-Lipschitz in the position, so at speed v it grows by at most
/// v dt per step: d' <= d + v dt, i.e. mu' >= mu / (1 + mu dt). A measured mu below
/// it cannot be the nearest wall moving away; it is that wall going unmeasured
/// (docs/closed-loop.md, "gaps"). Returns 0 for mu <= 0.
double MuFloorAfter(double mu_per_s, double dt_s);

/// Dead reckoning of a belief over dt_s of flight at speed_m_per_s (> 0) turning at
/// yaw_rate_rad_per_s, the wall assumed straight: theta' = theta + omega dt (the
/// paper's theta_dot = q) and d_dot = -v sin(theta) (theta in (0, pi) closes on the
/// wall) integrated exactly along the arc, d = v / mu, d' floored at 1 mm. Invalid
/// beliefs stay invalid.
WallBelief2D PropagateBelief(const WallBelief2D& belief, double yaw_rate_rad_per_s,
                             double speed_m_per_s, double dt_s);

/// Estimator of the scale mu = v/d (1/s) from kappa. See docs/control-2d.md.
/// The fits need at least 2 (3) valid samples in distinct directions; the Gram
/// matrix must be well conditioned (smallest/largest eigenvalue > 1e-10).
/// kPaperCscSquared: eq (2), mu^2 = (1/pi) int csc^2(a) kappa^2 da, literally; on a
///   partial mask the integral over the valid samples is scaled by 2 pi / (valid
///   measure) (biased unless the pattern is uniform; noise amplified by csc^2 and
///   biased high by N var(kappa) in mu^2: +6 % at the paper's noise level).
/// kHarmonicFit: least squares of kappa on {1, cos 2a, sin 2a} over valid samples,
///   mu = 2 sqrt(b^2 + c^2). Exact for any single wall, bounded noise gain.
/// kModelFit: least squares of kappa on {sin^2 a, sin a cos a} (the single-wall model
///   kappa = sin a (mu cos(theta) sin a + mu sin(theta) cos a)), mu = |(A, B)|.
///   Exact for any single wall (and for two parallel walls), fewest unknowns.
enum class MuEstimator { kPaperCscSquared, kHarmonicFit, kModelFit };

/// How d lambda / d theta (alpha) is formed in q (eq (7) and the Section 3 form).
/// kPaperTan: lambda(a + pi/2) tan(a) (and -lambda(a) cot(a) for the quarter-shifted
///   term), literally. Noise gain up to cot(pi/N) next to a = pi/2, 3pi/2.
/// kRegularizedTan: tan(a) -> sin a cos a / (cos^2 a + eps^2) and
///   cot(a) -> sin a cos a / (sin^2 a + eps^2), eps = tan_regularization. Noise gain
///   at most 1/(2 eps); biased only where |cos a| (resp. |sin a|) is below ~eps.
/// kModelFit: the derivative of the least-squares single-wall fit of lambda,
///   sin a (A cos a - B sin a); uses every valid kappa sample (no pi/2 partner needed).
enum class DerivativeForm { kPaperTan, kRegularizedTan, kModelFit };

/// Extended flow kappa (eq (1)) in rad/s, on the same grid as the input flow.
/// kappa[i] == kappa[antipode(i)] and valid[i] == valid[antipode(i)] by construction.
struct ExtendedFlow {
  std::vector<double> kappa;
  std::vector<std::uint8_t> valid;
};

/// Eq (1): kappa(alpha) = phi(alpha) + phi(alpha + pi), with `policy` deciding the
/// case where one of the two is not measured (`belief`: for kBelievedWall; null or
/// invalid makes it kOneSided). Throws std::invalid_argument if the flow's vectors do
/// not match its grid size or a valid sample is not finite.
ExtendedFlow Kappa(const CircleFlow& flow, AntipodePolicy policy,
                   const WallBelief2D* belief = nullptr);

/// Scale estimate mu (1/s) from kappa (see MuEstimator). Returns 0 when no sample is
/// valid (or the fit is degenerate: fewer valid directions than unknowns).
double EstimateMu(const BearingGrid& grid, const ExtendedFlow& kappa, MuEstimator estimator);

/// The least-squares single-wall fit of kappa behind MuEstimator::kModelFit:
/// kappa(a) ~ sin a (A sin a + B cos a) over the valid samples, where for one wall
/// (A, B) = mu (cos theta, sin theta) (EQUATIONS.md (4) times mu).
struct SingleWallFit {
  bool ok = false;        ///< false: fewer than 2 valid directions or a degenerate Gram matrix.
  double mu_per_s = 0;    ///< |(A, B)|, 1/s.
  double theta_rad = 0;   ///< atan2(B, A): the heading relative to the wall the flow implies,
                          ///< in the left-wall convention (0: parallel, wall at bearing +pi/2).
  /// Smallest eigenvalue of the fit's Gram matrix (quadrature weight included) over
  /// that of the full circle (pi/4): 1 on the full circle, -> 0 as the valid samples
  /// shrink to one bearing pair. The fit's noise gain is at most 1/sqrt(coverage) times
  /// the full circle's.
  double coverage = 0;
};
SingleWallFit FitSingleWall(const BearingGrid& grid, const ExtendedFlow& kappa);

/// Reference pattern lambda(alpha; theta_r) = sin(a) sin(a + theta_r) at every
/// bearing of `grid` (eq (3)/(4) evaluated at the desired heading theta_ref_rad).
std::vector<double> ReferencePattern(const BearingGrid& grid, double theta_ref_rad);

/// Section 3 usable set: delta[i] = 1 where lambda is valid at alpha_i and at
/// alpha_i + pi/2. For an antipodally symmetric `lambda_valid` (as Kappa returns)
/// the result is invariant under quarter turns.
std::vector<std::uint8_t> UsableSet(const BearingGrid& grid,
                                    const std::vector<std::uint8_t>& lambda_valid);

/// Cost and command for one reference heading.
struct CostAndCommand {
  double cost = 0;            ///< E (rad: lambda is dimensionless): eq (8) / Section 3 form
  double q = 0;               ///< raw command, rad/s per unit gain: -dE/dtheta
  std::size_t usable = 0;     ///< samples that entered the sums
};

/// E and q for normalised measured flow `lambda` (valid where `lambda_valid`) against
/// the reference heading theta_ref_rad. With every sample valid this is eq (8) and
/// eq (7); otherwise the Section 3 form E = sum_i int_{S_a,i}^{S_b,i} [(Dl(a))^2 +
/// (Dl(a + pi/2))^2] da over the first-quadrant pieces of delta, which equals eq (8)
/// on a full mask (docs/control-2d.md), and q = -dE/dtheta with both the tan and the
/// cot terms. `form` and `tan_regularization` (> 0, used by kRegularizedTan) choose
/// the derivative estimate; with kModelFit the usable set is every valid sample
/// (and nothing is usable if the fit is degenerate). Returns usable = 0, q = 0 when
/// no sample qualifies. Throws std::invalid_argument on mismatched sizes or, for
/// kRegularizedTan, a tan_regularization that is not finite and > 0.
CostAndCommand EvaluateReference(const BearingGrid& grid, const std::vector<double>& lambda,
                                 const std::vector<std::uint8_t>& lambda_valid,
                                 double theta_ref_rad, DerivativeForm form,
                                 double tan_regularization);

/// The command when no sample is usable (no bearing with lambda valid at alpha and
/// alpha + pi/2, or no mu). kStraight: q = 0 (the paper; the vehicle flies on).
/// kModelFit: if the single-wall fit of the valid kappa exists, q from it
/// (DerivativeForm::kModelFit, which needs no quarter-turn partner); else q = 0.
/// kBelievedWall: with a valid belief, the law on the believed wall's full-circle flow
/// (as WallFollower2DParams::min_fit_coverage's hold; Command2D::held); else q = 0.
/// kAwayFromBelief: with a valid belief on a known side, the believed wall's law with its
/// reference capped at parallel (never closing in) where it turns away from that wall,
/// else q = 0: blind, never turn toward it (Command2D::guarded; docs/closed-loop.md, "Fix 4").
/// docs/closed-loop.md, "Mechanism 3", measures them.
enum class NoDataAction { kStraight, kModelFit, kBelievedWall, kAwayFromBelief };

/// Parameters of WallFollower2D. Units in the names; angles in radians.
struct WallFollower2DParams {
  WallSide side = WallSide::kAuto;
  /// theta_r = atan(k (mu_r - mu)) on the left, pi - atan(k (mu_r - mu)) on the right;
  /// false: theta_r = 0 (left) or pi (right).
  bool distance_control = true;
  double mu_ref_per_s = 1.0;    ///< v_nominal / d_desired, > 0
  double gain_k_s = 1.0;        ///< k in theta_r = atan(k (mu_r - mu)), seconds, > 0
  double steering_gain = 1.0;   ///< yaw rate = steering_gain * q (the paper: theta_dot = q), > 0
  double max_yaw_rate_rad_per_s = std::numeric_limits<double>::infinity();  ///< > 0
  AntipodePolicy antipode_policy = AntipodePolicy::kRequireBoth;
  /// Defaults chosen by the Monte Carlo in docs/control-2d.md: the model fit has the
  /// least noise and no bias; the regularised tan bounds the noise gain while leaving
  /// the paper's pointwise form unchanged more than ~6 deg away from a = +-pi/2.
  MuEstimator mu_estimator = MuEstimator::kModelFit;
  DerivativeForm derivative_form = DerivativeForm::kRegularizedTan;
  double tan_regularization = 0.1;  ///< eps of kRegularizedTan, > 0 and finite
  /// At or below this mu (1/s) the flow carries no direction: q = 0 and
  /// flow_available = false. >= 0.
  double min_mu_per_s = 1e-9;
  /// Too little data (docs/closed-loop.md, "Holding"): when the single-wall fit's
  /// coverage (SingleWallFit::coverage) is below this and a valid belief is given,
  /// the command is the paper's law on the flow the believed wall would give (the
  /// full circle of SingleWallCircleFlow(theta_b, mu_b)) instead of the measured
  /// flow; Command2D::held says so. 0 disables it (the paper's controller). In [0, 1].
  double min_fit_coverage = 0.0;
  /// Distance regulation on the kinematically bounded mu: theta_r uses
  /// max(mu, belief->mu_floor_per_s) when a belief is given (Command2D::mu_regulation_per_s).
  bool limit_mu_drop = false;
  /// Eq (3) normalised by the regulated mu instead of the measured one (with
  /// limit_mu_drop: lambda = kappa / max(mu, floor)). Experimental, off by default
  /// (docs/closed-loop.md, "Mechanism 3").
  bool lambda_on_regulated_mu = false;
  /// The far-wall test (docs/closed-loop.md, "Mechanism 3"): with a valid belief, a fit
  /// whose mu is below far_fit_ratio times the kinematic floor (WallBelief2D::mu_floor_per_s)
  /// describes a wall farther than the nearest surface can be (MuFloorAfter), so the
  /// nearest one is unmeasured: the Section 4 side switch keeps the belief's side and
  /// the belief is not replaced by that fit (Command2D::far_fit). 0 disables it. In [0, 1].
  double far_fit_ratio = 0.0;
  /// What to do when the Section 3 usable set is empty (flow_available would be false).
  NoDataAction no_data = NoDataAction::kStraight;
  /// Below this fit coverage the Section 4 side switch is not evaluated: the side stays
  /// the belief's (WallBelief2D::side). 0 disables it. In [0, 1].
  double side_hold_coverage = 0.0;
  /// Fits with coverage below this do not replace the belief (NextBelief keeps the
  /// dead-reckoned one; docs/closed-loop.md, "Fix 4"). 0: every usable fit does. In [0, 1].
  double belief_min_coverage = 0.0;
  /// NextBelief filters the fits (BeliefFilterParams) instead of taking the last one.
  bool belief_filter = false;
  BeliefFilterParams belief_filter_params{};
};

/// One control update.
struct Command2D {
  double yaw_rate_rad_per_s = 0;  ///< clamp(steering_gain * q, +-max_yaw_rate)
  double q = 0;                   ///< raw command at the chosen reference, rad/s per unit gain
  double mu_per_s = 0;            ///< estimated v/d, 1/s
  double mu_regulation_per_s = 0; ///< the mu theta_r was computed from (limit_mu_drop)
  double theta_ref_rad = 0;       ///< chosen reference heading, in [0, 2 pi)
  double cost = 0;                ///< E at the chosen theta_r
  double usable_fraction = 0;     ///< fraction of bearings with delta = 1 (Section 3)
  bool flow_available = false;    ///< false: no usable samples or mu <= min_mu, q = 0
  WallSide side = WallSide::kLeft;  ///< side actually used (kLeft or kRight)
  double cost_left = 0;           ///< E for the left reference (when evaluated)
  double cost_right = 0;          ///< E for the right reference (when evaluated)
  SingleWallFit fit;              ///< The single-wall fit of the measured kappa.
  bool held = false;              ///< The command came from the belief (min_fit_coverage,
                                  ///< NoDataAction::kBelievedWall).
  bool far_fit = false;           ///< The fit failed the far-wall test (far_fit_ratio).
  bool guarded = false;           ///< No data: NoDataAction::kAwayFromBelief decided the yaw rate.
};

/// The paper's controller. Stateless: Update is a pure function of the flow and the
/// belief it is given (the caller keeps the belief, apps/sim/closed_loop.cpp).
class WallFollower2D {
 public:
  /// Throws std::invalid_argument naming the first bad parameter and its value.
  explicit WallFollower2D(const WallFollower2DParams& params);
  /// Throws std::invalid_argument if the flow's vectors do not match its grid or a
  /// valid sample is not finite. `belief` (may be null) feeds kBelievedWall and the
  /// hold of min_fit_coverage; without one the update is a function of the flow.
  Command2D Update(const CircleFlow& flow, const WallBelief2D* belief = nullptr) const;
  /// The belief after a command: its fit when that had enough coverage and a
  /// direction (not held, mu above min_mu), else `previous`; with belief_filter, that
  /// fit's Kalman update of `previous` (BeliefFilterParams). Not yet propagated.
  WallBelief2D NextBelief(const Command2D& command, const WallBelief2D& previous) const;
  const WallFollower2DParams& params() const { return params_; }

 private:
  /// mu, theta_r, the side choice and q for the extended flow `ext` (measured or the
  /// belief's), into `cmd`; the side is `side` (kAuto: Section 4's smaller E), q's
  /// derivative estimate `form`.
  /// Update without NoDataAction::kAwayFromBelief's rule.
  Command2D UpdateOnFlow(const CircleFlow& flow, const WallBelief2D* belief) const;
  /// Steer on the believed wall's exact full-circle flow (cmd->held = true).
  void SteerOnBelief(const BearingGrid& grid, const WallBelief2D& belief, WallSide side,
                     bool close_in, Command2D* cmd) const;
  /// `close_in` false: the reference never closes on the wall (theta_r's base
  /// atan(k (mu_r - mu)) capped at 0: parallel, or away when too near).
  void Steer(const BearingGrid& grid, const ExtendedFlow& ext, WallSide side,
             DerivativeForm form, const WallBelief2D* belief, Command2D* cmd,
             bool close_in = true) const;

  WallFollower2DParams params_;
};

}  // namespace wallflow::control
