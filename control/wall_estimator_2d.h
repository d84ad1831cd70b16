#pragma once
/// \file
/// The wall estimator: the second of the 2D controller's three parts
/// (control/wall_controller_2d.h). It owns the believed wall: which single-wall fits
/// of the measured flow enter it (fit gating), how they are averaged (a Kalman filter
/// of heading and distance, restarted on another wall), how it moves between fits
/// (dead reckoning from the measured yaw rate and speed it is given) and the kinematic
/// floor on the mu the distance regulation may use. It sees only what a vehicle's own
/// sensors report: the fits of its flow, its gyro's yaw rate, its speed.
/// docs/closed-loop.md, "The wall estimator".

#include "control/wall_law_2d.h"

namespace wallflow::control {

/// What the controller believes about the wall it follows, in the left-wall convention
/// of EQUATIONS.md (4).
struct WallBelief2D {
  bool valid = false;
  double theta_rad = 0;   ///< Heading relative to the wall, [0, 2 pi).
  double mu_per_s = 0;    ///< v / d, 1/s (> 0 when valid).
  /// Independent of `valid`: the least mu the nearest surface can have now given the
  /// regulated mu of the last step with flow (MuFloorAfter), 1/s; 0: no bound.
  double mu_floor_per_s = 0;
  /// The side the last command steered by measured flow used (kAuto: none yet).
  WallSide side = WallSide::kAuto;
  /// Filtered belief only (WallEstimator2DParams::belief_filter; 0 otherwise): the
  /// covariance of (theta, 1 / mu) (rad^2, rad s, s^2), and the number of consecutive
  /// fits of enough coverage the gate rejected (BeliefFilterParams::reset_after).
  double theta_var_rad2 = 0;
  double theta_inv_mu_cov_rad_s = 0;
  double inv_mu_var_s2 = 0;
  int rejected_in_a_row = 0;
};

/// The filtered belief: instead of the last fit, a Kalman filter of (theta, 1 / mu)
/// over the fits, dead-reckoned between them. One fit's error is noise of standard
/// deviation sigma / sqrt(coverage) (the fit's noise gain, SingleWallFit::coverage);
/// the wall's pose relative to the vehicle changes only by the measured motion
/// (PropagateBelief), so averaging the fits of a straight stretch leaves the heading
/// error far below one fit's. A fit outside the gate is not averaged in; `reset_after`
/// of them in a row with coverage >= `reset_coverage` mean another wall (a corner, a
/// side switch): the filter restarts from the fit. Defaults: the fit noise measured
/// in docs/closed-loop.md.
struct BeliefFilterParams {
  double theta_sigma_rad = 0.105;      ///< One full-coverage fit's theta noise (6 deg), > 0.
  double inv_mu_rel_sigma = 0.07;      ///< One full-coverage fit's 1/mu noise, relative, > 0.
  double theta_drift_rad_per_sqrt_s = 0.02;  ///< Process noise of theta, >= 0.
  double inv_mu_drift_s_per_sqrt_s = 0.05;   ///< Process noise of 1/mu, >= 0.
  double gate_sigmas = 3.0;            ///< Innovation gate: Mahalanobis distance, > 0.
  int reset_after = 10;                ///< Rejected fits in a row that restart, >= 1.
  double reset_coverage = 0.3;         ///< Least coverage of a fit that counts toward it, [0, 1].
};

/// Dead reckoning of a belief over dt_s of flight at speed_m_per_s (> 0) turning at
/// yaw_rate_rad_per_s, the wall assumed straight: theta' = theta + omega dt (the
/// paper's theta_dot = q) and d_dot = -v sin(theta) (theta in (0, pi) closes on the
/// wall) integrated exactly along the arc, d = v / mu, d' floored at 1 mm. Invalid
/// beliefs stay invalid.
WallBelief2D PropagateBelief(const WallBelief2D& belief, double yaw_rate_rad_per_s,
                             double speed_m_per_s, double dt_s);

/// PropagateBelief for a filtered belief: the same motion, and the covariance carried
/// through it (theta's error feeds 1/mu through d(1/mu)/dt = -sin(theta), linearised)
/// and grown by the process noise over dt_s. An unfiltered belief (zero variances)
/// stays unfiltered.
WallBelief2D PropagateBelief(const WallBelief2D& belief, double yaw_rate_rad_per_s,
                             double speed_m_per_s, double dt_s, const BeliefFilterParams& noise);

/// The kinematic bound on the regulated mu one step later: the distance to the
/// nearest surface is 1-Lipschitz in the position, so at speed v it grows by at most
/// v dt per step: d' <= d + v dt, i.e. mu' >= mu / (1 + mu dt). A measured mu below
/// it cannot be the nearest wall moving away; it is that wall going unmeasured.
/// Returns 0 for mu <= 0.
double MuFloorAfter(double mu_per_s, double dt_s);

/// Parameters of WallEstimator2D.
struct WallEstimator2DParams {
  /// true: the fits are filtered (BeliefFilterParams); false: the belief is the last
  /// accepted fit, dead-reckoned.
  bool belief_filter = false;
  BeliefFilterParams belief_filter_params{};
  /// Fits with coverage below this do not enter the belief, which is dead-reckoned
  /// instead. 0: every fit does. In [0, 1].
  double belief_min_coverage = 0.0;
};

/// The believed wall, stepped by the controller: Predict over each interval, then
/// Correct with that step's fit. Deterministic; copyable (a value type).
class WallEstimator2D {
 public:
  /// Throws std::invalid_argument naming the first bad parameter and its value.
  explicit WallEstimator2D(const WallEstimator2DParams& params);

  /// Dead reckoning over the interval dt_s (> 0) that ended now: the measured yaw rate
  /// (the gyro's mean over the interval, rad/s, anticlockwise positive, every rotation
  /// the vehicle made included) and speed (m/s, > 0 moves the belief), and the
  /// kinematic floor advanced by MuFloorAfter from the last step with flow.
  void Predict(double measured_yaw_rate_rad_per_s, double speed_m_per_s, double dt_s);

  /// This step's fit. `use_fit` false (the caller's command did not come from measured
  /// flow, or its policy judged the fit to be of another wall): the belief is kept.
  /// `regulated_mu_per_s` is the mu the command's distance regulation used when it had
  /// flow to steer on, measured or the believed wall's (nullopt otherwise): the next
  /// floor bounds it (without it, the floor keeps falling by MuFloorAfter).
  void Correct(const SingleWallFit& fit, WallSide side, bool use_fit,
               std::optional<double> regulated_mu_per_s);

  /// The belief after one fit, a pure function: `predicted` with `fit` (and the side of
  /// its command) gated and averaged in (the last fit itself without the filter); kept
  /// when the fit is not ok, has mu <= 0 or coverage below belief_min_coverage.
  WallBelief2D Corrected(const WallBelief2D& predicted, const SingleWallFit& fit,
                         WallSide side) const;

  const WallBelief2D& belief() const { return belief_; }
  const WallEstimator2DParams& params() const { return params_; }

 private:
  WallEstimator2DParams params_;
  WallBelief2D belief_{};
  /// The mu the next floor bounds: the last regulated mu with flow, else the floor.
  double floor_source_per_s_ = 0.0;
};

}  // namespace wallflow::control
