#pragma once
/// \file
/// The paper's 2D wide-field wall-following law (EQUATIONS.md eqs (1)-(8), Sections 3-4):
/// the first of the controller's three parts (control/wall_controller_2d.h composes it
/// with the wall estimator, control/wall_estimator_2d.h, and the missing-flow policy,
/// control/missing_flow_policy_2d.h). Stateless.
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
#include <optional>
#include <vector>

#include "control/circle_flow.h"

namespace wallflow::control {

/// Which wall the law tracks: theta_r base 0 (wall on the left), pi (wall on the
/// right), or the paper's switching (Section 4): evaluate E for both references
/// and take the smaller, ties to the left.
enum class WallSide { kLeft, kRight, kAuto };

/// How kappa(alpha) = phi(alpha) + phi(alpha + pi) is formed when only one of
/// alpha, alpha + pi is measured.
/// kRequireBoth: kappa is valid only where both are valid (the literal eq (1)).
/// kOneSided: kappa is the one measured value (valid if either is); exact when the
///   unmeasured ray would have seen nothing (escaped), wrong when it hit a surface.
/// kBelievedWall: kOneSided, except where the unmeasured member lies on the visible
///   arc of a believed wall of heading theta_b (bearings in (-theta_b, pi - theta_b)):
///   that ray hit the wall, whose flow is unknown (a textureless section), not zero, so
///   the pair is dropped as with kRequireBoth. Without a believed heading it is
///   kOneSided. docs/closed-loop.md, "The missing-flow policy".
enum class AntipodePolicy { kRequireBoth, kOneSided, kBelievedWall };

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
/// case where one of the two is not measured (`believed_theta_rad`: the believed wall's
/// heading for kBelievedWall; without one it is kOneSided). Throws std::invalid_argument
/// if the flow's vectors do not match its grid size or a valid sample is not finite.
ExtendedFlow Kappa(const CircleFlow& flow, AntipodePolicy policy,
                   std::optional<double> believed_theta_rad = std::nullopt);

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

/// The fraction of bearings in the usable set of `kappa` (UsableSet), in [0, 1].
double UsableFraction(const BearingGrid& grid, const ExtendedFlow& kappa);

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

/// The paper's parameters and the singularity treatment. Units in the names; radians.
struct WallLaw2DParams {
  WallSide side = WallSide::kAuto;
  /// theta_r = atan(k (mu_r - mu)) on the left, pi - atan(k (mu_r - mu)) on the right;
  /// false: theta_r = 0 (left) or pi (right).
  bool distance_control = true;
  double mu_ref_per_s = 1.0;    ///< v_nominal / d_desired, > 0
  double gain_k_s = 1.0;        ///< k in theta_r = atan(k (mu_r - mu)), seconds, > 0
  double steering_gain = 1.0;   ///< yaw rate = steering_gain * q (the paper: theta_dot = q), > 0
  double max_yaw_rate_rad_per_s = std::numeric_limits<double>::infinity();  ///< > 0
  /// Defaults chosen by the Monte Carlo in docs/control-2d.md: the model fit has the
  /// least noise and no bias; the regularised tan bounds the noise gain while leaving
  /// the paper's pointwise form unchanged more than ~6 deg away from a = +-pi/2.
  MuEstimator mu_estimator = MuEstimator::kModelFit;
  DerivativeForm derivative_form = DerivativeForm::kRegularizedTan;
  double tan_regularization = 0.1;  ///< eps of kRegularizedTan, > 0 and finite
  /// At or below this mu (1/s) the flow carries no direction: q = 0 and
  /// flow_available = false. >= 0.
  double min_mu_per_s = 1e-9;
};

/// What the missing-flow policy changes in one evaluation of the law
/// (control/missing_flow_policy_2d.h); the defaults leave the paper's law.
struct LawModifiers {
  /// theta_r is computed from max(mu, floor) (Command2D::mu_regulation_per_s), 1/s;
  /// 0: from the measured mu.
  double mu_floor_per_s = 0.0;
  /// Eq (3) normalised by the regulated mu, lambda = kappa / max(mu, floor), instead of
  /// the measured one.
  bool lambda_on_regulated_mu = false;
};

/// One control update.
struct Command2D {
  double yaw_rate_rad_per_s = 0;  ///< clamp(steering_gain * q, +-max_yaw_rate)
  double q = 0;                   ///< raw command at the chosen reference, rad/s per unit gain
  double mu_per_s = 0;            ///< estimated v/d, 1/s
  double mu_regulation_per_s = 0; ///< the mu theta_r was computed from (LawModifiers)
  double theta_ref_rad = 0;       ///< chosen reference heading, in [0, 2 pi)
  double cost = 0;                ///< E at the chosen theta_r
  double usable_fraction = 0;     ///< fraction of bearings with delta = 1 (Section 3)
  bool flow_available = false;    ///< false: no usable samples or mu <= min_mu, q = 0
  WallSide side = WallSide::kLeft;  ///< side actually used (kLeft or kRight)
  double cost_left = 0;           ///< E for the left reference (when evaluated)
  double cost_right = 0;          ///< E for the right reference (when evaluated)
  SingleWallFit fit;              ///< The single-wall fit of the measured kappa.
  /// Set by the missing-flow policy (control/missing_flow_policy_2d.h), false from the
  /// law alone: the command came from the believed wall (nothing usable measured);
  /// the fit failed the far-wall test.
  bool held = false;
  bool far_fit = false;
  /// Set by the looming reflex (control/looming_reflex_2d.h): a surface ahead loomed
  /// and the yaw rate turns away from it.
  bool reflex = false;
};

/// The paper's law. Stateless: every call is a pure function of its arguments.
class WallLaw2D {
 public:
  /// Throws std::invalid_argument naming the first bad parameter and its value.
  explicit WallLaw2D(const WallLaw2DParams& params);

  /// The paper's controller on one measurement: kappa by `policy` (the literal eq (1)
  /// by default), mu, theta_r, the side and q, with fit and usable_fraction of that
  /// kappa. Throws std::invalid_argument if the flow's vectors do not match its grid
  /// or a valid sample is not finite.
  Command2D Update(const CircleFlow& flow,
                   AntipodePolicy policy = AntipodePolicy::kRequireBoth) const;

  /// mu (the fit's for MuEstimator::kModelFit, `fit` being FitSingleWall of `kappa`),
  /// theta_r, the side (`side`; kAuto: Section 4's smaller E) and q for an extended
  /// flow, as changed by `modifiers`. Leaves fit, usable_fraction, held and far_fit at
  /// their defaults (the caller's).
  Command2D Steer(const BearingGrid& grid, const ExtendedFlow& kappa, const SingleWallFit& fit,
                  WallSide side, const LawModifiers& modifiers = {}) const;

  const WallLaw2DParams& params() const { return params_; }

 private:
  WallLaw2DParams params_;
};

}  // namespace wallflow::control
