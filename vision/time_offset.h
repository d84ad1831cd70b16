#pragma once
/// \file
/// The gyro-to-video time offset: the shift of the gyro log that best explains
/// the rotations fitted to the video's frame pairs (vision/rotation_fit.h),
/// and how well defined that best shift is.
///
/// Time: a video frame at video time t was recorded at log time t + offset_s.

#include <limits>
#include <utility>
#include <vector>

#include "vision/gyro_log.h"
#include "vision/rotation_fit.h"

namespace wallflow::vision {

/// The frame times and per-pair rotation fits the offset estimate works from.
struct OffsetProblem {
  std::vector<double> t0_s, t1_s;  ///< Video times of each pair.
  std::vector<RotationFit> fits;
};

/// Below these the offset is reported unsynchronisable (docs/video.md has the
/// figures they were set from).
inline constexpr double kMinSyncDepth = 0.2;      ///< Explained fraction above the curve's median.
inline constexpr double kMinSyncExplained = 0.3;  ///< Explained fraction at the best offset.
inline constexpr double kMinSyncRotation_rad_per_s = 0.05;

/// How well the data pin the offset down, from the coarse curve of explained
/// fraction against offset.
struct SyncConfidence {
  /// The best explained fraction minus the median over the searched offsets:
  /// how far the minimum of the unexplained flow sinks below its surroundings.
  double depth = std::numeric_limits<double>::quiet_NaN();
  /// Width (s) of the run of offsets around the best whose explained fraction
  /// is within depth / 2 of the best: how sharp the minimum is (reported,
  /// not a test: a slow, smooth rotation gives a broad minimum at the right place).
  double width_s = std::numeric_limits<double>::quiet_NaN();
  /// RMS over pairs with a fit of the rotation the flow shows (rad/s): the
  /// rotation content the sync works from.
  double rotation_rms_rad_per_s = 0.0;
  /// depth >= kMinSyncDepth, the best explained fraction >= kMinSyncExplained
  /// and rotation_rms >= kMinSyncRotation_rad_per_s.
  bool synchronisable = false;
};

/// Result of the offset search.
struct OffsetFit {
  double offset_s = 0.0;
  bool estimated = false;
  /// 1 - sum_k J_k(w_gyro) / sum_k J_k(0) at the offset: the fraction of the
  /// measured flow (squared, over fitted samples) the gyro's rotation explains.
  double explained_fraction = 0.0;
  double explained_fraction_zero_offset = 0.0;  ///< The same at offset 0 (NaN if not covered).
  double search_lo_s = 0.0, search_hi_s = 0.0;
  std::vector<std::pair<double, double>> curve;  ///< (offset_s, explained_fraction), coarse grid.
  SyncConfidence confidence;  ///< Filled by EstimateTimeOffset (not for a given offset).
};

/// 1 - sum_k J_k(w_gyro(offset)) / sum_k J_k(0): the fraction of the fitted
/// flow the gyro's rotation at this offset explains; NaN if no pair has a fit
/// or the log does not cover every pair at this offset.
double ExplainedFraction(const OffsetProblem& problem, const GyroLog& gyro_C, double offset_s);

/// The result for a given offset: explained fractions at it and at zero.
OffsetFit GivenOffset(const OffsetProblem& problem, const GyroLog& gyro_C, double offset_s);

/// Maximises the agreement of the gyro (rates mapped into C) with the
/// measured rotations: minimises sum_k J_k(MeanRate(t0_k + d, t1_k + d)) over
/// offsets d in [center - half, center + half] where the log covers every
/// pair, on a 5 ms grid, then refines on 0.2 ms around the best. Throws
/// std::runtime_error naming the gyro file if no offset in the range covers
/// the video, std::invalid_argument if no pair has a rotation fit.
OffsetFit EstimateTimeOffset(const OffsetProblem& problem, const GyroLog& gyro_C,
                             double center_s, double half_range_s);

}  // namespace wallflow::vision
