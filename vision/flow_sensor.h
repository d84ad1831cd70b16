#pragma once
/// \file
/// The flow-sensor interfaces of the closed loops: whatever yields a CircleFlow (2D) or
/// a SphereFlow (3D) for a pose and a motion. The ideal sensors (render/ideal_sensor.h,
/// render/ideal_sphere_sensor.h, exact flow from ray-cast ranges) and the rendered ones
/// (apps/sim/rendered_sensor.h, camera + dense flow + derotation + resampling)
/// implement them, so every controller runs unchanged on either.

#include <Eigen/Core>
#include <random>

#include "control/circle_flow.h"
#include "control/sphere_flow.h"

namespace wallflow::vision {

/// Wall-clock time per stage of a loop, summed over the steps (ms).
struct StageTimes {
  double render_ms = 0, flow_ms = 0, resample_ms = 0, control_ms = 0, ideal_ms = 0;
};

/// The flow sensor of a 2D loop: the ideal one (exact translational flow at
/// the current pose) or the rendered one (one frame per step; the flow of a
/// step is that between the previous frame and the current one, derotated with
/// the simulated gyro's reading of the previous step's yaw rate). The first
/// step of a rendered run has no previous frame: the loop primes the camera
/// with a frame rendered one step back along the start heading.
class FlowSensor2D {
 public:
  virtual ~FlowSensor2D() = default;
  /// The circle flow at the body pose (R_WB, p_WB) reached after a step of dt_s
  /// flown with body velocity v_WB_B and body rate w_WB_B. The reference stays
  /// valid until the next call.
  virtual const control::CircleFlow& Measure(const Eigen::Matrix3d& R_WB,
                                             const Eigen::Vector3d& p_WB,
                                             const Eigen::Vector3d& v_WB_B,
                                             const Eigen::Vector3d& w_WB_B, double dt_s) = 0;
  /// A bound (m) on the distance to the nearest surface seen by the last
  /// measurement (its minimum range; +inf if it saw none).
  virtual double nearest_seen_m() const = 0;
};


/// What a 3D flow sensor is told at each step of the loop.
struct SphereSensorInput3D {
  Eigen::Matrix3d R_WB = Eigen::Matrix3d::Identity();  ///< body orientation now
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();      ///< body origin now (m)
  Eigen::Vector3d v_WB_B = Eigen::Vector3d::Zero();    ///< body velocity in B (m/s)
  /// The constant body rate (rad/s, in B) that turns the previous step's orientation
  /// into this one, R_B0B1 = exp([w]x dt) (what an integrating gyro reports); zero at
  /// the first step.
  Eigen::Vector3d w_WB_B = Eigen::Vector3d::Zero();
  double dt_s = 0.02;   ///< the step, > 0
  bool want_B = true;   ///< the wall law needs the B-frame flow
  bool want_P = true;   ///< the terrain law needs the P-frame flow
};

/// The flow sensor of the 3D loop (as FlowSensor2D is the 2D loop's): flow on the
/// SphereGrid of B (identity R_BS) and of P (control::PitchFrame_R_BP()), vectors
/// in that frame, rad/s. The ideal sensor measures at the current pose; the rendered
/// one returns the flow from the previous frame to this one (one step of lag).
class SphereFlowSensor3D {
 public:
  virtual ~SphereFlowSensor3D() = default;
  /// Measures the grids in.want_B / in.want_P (the others keep their last value);
  /// any noise is drawn from rng.
  virtual void Measure(const SphereSensorInput3D& in, std::mt19937_64& rng) = 0;
  virtual const control::SphereFlow& flow_B() const = 0;
  virtual const control::SphereFlow& flow_P() const = 0;
  /// Wall-clock time per stage so far (ms; the control stage is the loop's).
  const StageTimes& stage_times() const { return times_; }
  StageTimes& mutable_stage_times() { return times_; }

 protected:
  StageTimes times_;
};

}  // namespace wallflow::vision
